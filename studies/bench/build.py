"""Benchmark: first-time model build with the kernel libraries compiled one after another
against concurrently (:func:`casgla.kernels.compile_kernels`), and the cached build.

Each build runs in a fresh process with an empty kernel cache (``CASGLA_CACHE`` a new
folder); ``CASGLA_BUILD_WORKERS=1`` gives the serial build. The machine's core count and
load average are recorded: the concurrent build can only gain where cores are free.

Usage: ``python studies/bench/build.py [--models uav ...] [--force]`` (writes
``studies/bench/results/build.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

OUT = Path(__file__).resolve().parent / "results" / "build.json"

_BUILD = r"""
import json, sys, time
from casgla.aircraft import load_aircraft
from casgla.system import build_system
ac = load_aircraft(sys.argv[1])
t0 = time.perf_counter()
s = build_system(ac)
s.assembled
print(json.dumps({"model_build_s": time.perf_counter() - t0,
                  "compiled": bool(s.assembled.compiled)}))
"""


def _run(model: str, cache: str, workers: str | None) -> dict:
    env = dict(os.environ, CASGLA_CACHE=cache)
    env.pop("CASGLA_BUILD_WORKERS", None)
    if workers is not None:
        env["CASGLA_BUILD_WORKERS"] = workers
    p = subprocess.run([sys.executable, "-c", _BUILD, model], env=env, capture_output=True,
                       text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", nargs="+", default=["uav"])
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)
    if OUT.exists() and not a.force:
        print(f"{OUT} exists; pass --force to replace it", file=sys.stderr)
        return 1
    res = {"cores": len(os.sched_getaffinity(0)), "load_average_start": os.getloadavg()[0],
           "models": {}}
    for m in a.models:
        r = {}
        with tempfile.TemporaryDirectory() as c1, tempfile.TemporaryDirectory() as c2:
            r["first_serial"] = _run(m, c1, "1")
            r["first_concurrent"] = _run(m, c2, None)
            r["cached"] = _run(m, c2, None)
        r["speed_up"] = r["first_serial"]["model_build_s"] / r["first_concurrent"][
            "model_build_s"]
        res["models"][m] = r
        print(m, json.dumps(r), flush=True)
    res["load_average_end"] = os.getloadavg()[0]
    from casgla.io import write_json

    write_json(OUT, res, force=True)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
