"""Study: Riccati (ε-continuation where singular) vs LMI on the COMPleib problems.

Reads the ``.npz`` files written by ``convert.py`` (COMPleib is not shipped with casgla),
keeps the continuous-time problems of moderate size (``n <= --max-states``, B1 and C1
given), and for each: both designs, each verified independently by ``synthesise`` (closed
loop from the returned controller matrices, norm by Hamiltonian bisection and a dense
grid). The optimum estimate is the best verified norm of the two methods; each method's
gap to it is recorded, with every failure and its message.

The study is incremental: one JSON per problem in ``--out-dir`` (written atomically when
the problem is done), problems already there are skipped, so an interrupted run resumes
where it stopped; ``--redo lmi`` (or ``riccati``) recomputes one method and keeps the
other. ``--table`` only prints the Markdown table of the results present.

Usage::

    python studies/compleib/run.py NPZ_DIR [--out-dir DIR] [--max-states 30]
                                   [--only AC1 AC2 ...] [--redo lmi] [--table]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from casgla.control import LMI, Riccati, SynthesisError, VerificationError, synthesise
from casgla.control import benchmarks as bm
from casgla.control.types import _jsonable

HERE = Path(__file__).resolve().parent
METHODS = ("riccati", "lmi")


def strategies():
    return {"riccati": Riccati(), "lmi": LMI(time_limit=300.0)}


def revision() -> str:
    """Git revision of the code that made a record (``unknown`` outside a checkout)."""
    try:
        return subprocess.run(["git", "-C", str(HERE), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (subprocess.CalledProcessError, FileNotFoundError):
        return "unknown"


def run(P, strategy):
    t0 = time.perf_counter()
    rec = {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            K = synthesise(P, strategy)
    except VerificationError as exc:
        rec.update(status="verification_error", message=str(exc)[:300],
                   gamma_reported=exc.gamma_reported, gamma_verified=exc.gamma_verified)
    except (SynthesisError, ValueError, np.linalg.LinAlgError) as exc:
        rec.update(status=type(exc).__name__, message=str(exc)[:300])
    else:
        d = K.diagnostics
        rec.update(status="ok", gamma_reported=K.gamma_reported,
                   gamma_verified=K.gamma_verified, gamma_optimal=K.gamma_optimal,
                   order=K.order, infimum_zero=bool(d.get("infimum_zero")),
                   optimal=d.get("optimal"), continuation=bool(d.get("continuation")),
                   formulation=d.get("formulation"), note=d.get("optimality_note"))
    rec["time"] = time.perf_counter() - t0
    return rec


def gaps(row: dict) -> None:
    """Best verified γ of the methods and each method's relative gap to it (in place)."""
    ok = [row[m]["gamma_verified"] for m in METHODS if m in row and row[m]["status"] == "ok"]
    row.pop("gamma_best", None)
    if not ok:
        return
    best = min(ok)
    row["gamma_best"] = best
    for m in METHODS:
        r = row.get(m)
        if r is not None and r["status"] == "ok":
            r["gap_to_best"] = r["gamma_verified"] / best - 1.0 if best > 0 else 0.0


def write_json(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(_jsonable(obj), indent=1))
    tmp.replace(path)


def table(out_dir: Path) -> str:
    """Markdown table of the per-problem records in ``out_dir``."""
    lines = ["| problem | n | regular | γ Riccati | γ LMI | LMI vs Riccati | LMI time [s] | "
             "note |", "|---|---|---|---|---|---|---|---|"]
    counts = {"problems": 0, "skipped": 0, "lmi_fail": 0, "ric_fail": 0, "within": 0,
              "both": 0}
    for f in sorted(out_dir.glob("*.json"), key=lambda p: (p.stem.rstrip("0123456789"),
                                                            len(p.stem), p.stem)):
        row = json.loads(f.read_text())
        if "skipped" in row:
            counts["skipped"] += 1
            continue
        counts["problems"] += 1
        ric, lmi = row.get("riccati", {}), row.get("lmi", {})

        def g(r):
            return f"{r['gamma_verified']:.6g}" if r.get("status") == "ok" else \
                f"fails ({r.get('status')})"
        note = []
        if ric.get("status") != "ok":
            counts["ric_fail"] += 1
        if lmi.get("status") != "ok":
            counts["lmi_fail"] += 1
            note.append(str(lmi.get("message", ""))[:90].replace("|", "/"))
        if ric.get("infimum_zero") or lmi.get("infimum_zero"):
            note.append("infimum 0")
        if lmi.get("status") == "ok" and lmi.get("optimal") is False:
            note.append("LMI says: not optimal")
        rel = ""
        if ric.get("status") == "ok" and lmi.get("status") == "ok":
            counts["both"] += 1
            gr, gl = ric["gamma_verified"], lmi["gamma_verified"]
            if gr > 0:
                rel = f"{gl / gr - 1.0:+.2%}"
                if gl <= gr * (1 + 1e-3):
                    counts["within"] += 1
        lines.append(f"| {row['problem']} | {row['n']} | {'yes' if row['regular'] else 'no'} "
                     f"| {g(ric)} | {g(lmi)} | {rel} | "
                     f"{lmi.get('time', float('nan')):.2f} | {'; '.join(note)} |")
    lines.append("")
    lines.append(f"{counts['problems']} problems run ({counts['skipped']} skipped); Riccati "
                 f"failed on {counts['ric_fail']}, LMI on {counts['lmi_fail']}; of the "
                 f"{counts['both']} solved by both, LMI within 0.1 % of (or below) Riccati on "
                 f"{counts['within']}.")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("npz_dir", type=Path)
    ap.add_argument("--max-states", type=int, default=30)
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--out-dir", type=Path, default=HERE / "results" / "problems")
    ap.add_argument("--redo", choices=METHODS, nargs="*", default=[],
                    help="recompute these methods on problems already done")
    ap.add_argument("--table", action="store_true", help="only print the table")
    args = ap.parse_args(argv)
    if args.table:
        print(table(args.out_dir))
        return 0
    files = sorted(args.npz_dir.glob("*.npz"))
    if not files:
        print(f"npz_dir: no .npz files in {args.npz_dir}", file=sys.stderr)
        return 2
    rev = revision()
    for f in files:
        if args.only and f.stem not in args.only:
            continue
        out = args.out_dir / f"{f.stem}.json"
        old = json.loads(out.read_text()) if out.exists() else None
        todo = list(METHODS) if old is None or "skipped" in old else \
            [m for m in METHODS if m in args.redo or m not in old]
        if not todo:
            continue
        try:
            b = bm.compleib_plant(f)
        except (ValueError, KeyError) as exc:
            write_json(out, {"problem": f.stem, "skipped": str(exc)})
            continue
        n = b.plant.n_states
        if n > args.max_states:
            write_json(out, {"problem": f.stem, "n": n,
                             "skipped": f"n = {n} > {args.max_states}"})
            continue
        row = old if old is not None and "skipped" not in old else \
            {"problem": f.stem, "n": n, "regular": b.regular, "source": b.source}
        strat = strategies()
        for m in todo:
            row[m] = run(b.plant, strat[m])
            row[m]["revision"] = rev
        gaps(row)
        write_json(out, row)
        print(json.dumps(_jsonable({k: row[k] for k in row if k != "source"}))[:300],
              flush=True)
    print(table(args.out_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
