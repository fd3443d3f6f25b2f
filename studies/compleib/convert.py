"""Convert a local copy of COMPleib 1.1 (Leibfritz 2004) to one ``.npz`` per problem.

COMPleib is not redistributed with casgla. Given the directory that holds ``COMPleib.m``
(and its ``.mat`` files), this script runs GNU Octave on every problem name found in
``COMPleib.m`` and writes ``<out>/<NAME>.npz`` with ``A, B1, B, C1, C, D11, D12, D21``
(COMPleib's own names and conventions) and ``source`` (the path and SHA-256 of the
``COMPleib.m`` read). Problems whose data Octave cannot produce (a missing ``.mat``
file) are listed in ``<out>/failed.json``.

Usage: ``python studies/compleib/convert.py COMPLEIB_DIR OUT_DIR`` (needs ``octave-cli``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import scipy.io as sio

NAMES = re.compile(r"strmatch\('([A-Za-z0-9]+)'\s*,\s*ex")


def problem_names(src: Path) -> list[str]:
    """Problem names in the order COMPleib.m defines them."""
    text = src.read_text(errors="replace")
    seen: list[str] = []
    for m in NAMES.finditer(text):
        if m.group(1) not in seen:
            seen.append(m.group(1))
    return seen


def convert_one(lib: Path, name: str, out: Path, sha: str, timeout: float) -> str | None:
    """Write ``out/name.npz``; returns an error message or None."""
    with tempfile.TemporaryDirectory() as tmp:
        mat = Path(tmp) / "p.mat"
        code = (f"[A,B1,B,C1,C,D11,D12,D21]=COMPleib('{name}');"
                f"A=full(A);B1=full(B1);B=full(B);C1=full(C1);C=full(C);"
                f"D11=full(D11);D12=full(D12);D21=full(D21);"
                f"save('-v7','{mat}','A','B1','B','C1','C','D11','D12','D21');")
        try:
            r = subprocess.run(["octave-cli", "-q", "--no-gui", "--eval", code], cwd=lib,
                               capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return f"octave: no result within {timeout:g} s"
        if not mat.exists():
            return f"octave: {r.stderr.strip()[-300:]}"
        d = sio.loadmat(mat)
    arrays = {k: np.atleast_2d(np.asarray(d[k], dtype=float)) for k in
              ("A", "B1", "B", "C1", "C", "D11", "D12", "D21")}
    n = arrays["A"].shape[0]
    if n == 0:
        return "empty A"
    tmp_out = out / f".{name}.npz.tmp"
    with open(tmp_out, "wb") as fh:
        np.savez(fh, **arrays, source=np.array(f"COMPleib 1.1 ({lib / 'COMPleib.m'}, "
                                                 f"sha256 {sha}), problem {name}"))
    tmp_out.replace(out / f"{name}.npz")
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("compleib_dir", type=Path)
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--timeout", type=float, default=120.0, help="per problem [s]")
    args = ap.parse_args(argv)
    src = args.compleib_dir / "COMPleib.m"
    if not src.exists():
        print(f"compleib_dir: no COMPleib.m in {args.compleib_dir}", file=sys.stderr)
        return 2
    if shutil.which("octave-cli") is None:
        print("octave-cli not found (Debian package 'octave')", file=sys.stderr)
        return 2
    sha = hashlib.sha256(src.read_bytes()).hexdigest()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    failed = {}
    for name in problem_names(src):
        err = convert_one(args.compleib_dir.resolve(), name, args.out_dir, sha, args.timeout)
        print(f"{name:8s} {'ok' if err is None else err}", flush=True)
        if err is not None:
            failed[name] = err
    (args.out_dir / "failed.json").write_text(json.dumps(failed, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
