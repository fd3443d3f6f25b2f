"""Study: Riccati (ε-continuation where singular) vs LMI on the COMPleib problems.

Reads the ``.npz`` files written by ``convert.py`` (COMPleib is not shipped with casgla),
keeps the continuous-time problems of moderate size (``n <= --max-states``, B1 and C1
given, a stabilisable and detectable plant), and for each: both designs, each verified
independently by ``synthesise`` (closed loop from the returned controller matrices, norm by
Hamiltonian bisection and a dense grid). The optimum estimate is the best verified norm of
the two methods; each method's gap to it is recorded, with every failure and its message.

Usage: ``python studies/compleib/run.py NPZ_DIR [--max-states 30] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from casgla.control import LMI, Riccati, SynthesisError, VerificationError, synthesise
from casgla.control import benchmarks as bm
from casgla.control.types import _jsonable

HERE = Path(__file__).resolve().parent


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
        rec.update(status="ok", gamma_reported=K.gamma_reported,
                   gamma_verified=K.gamma_verified, gamma_optimal=K.gamma_optimal,
                   order=K.order, infimum_zero=bool(K.diagnostics.get("infimum_zero")),
                   optimal=K.diagnostics.get("optimal"),
                   continuation=bool(K.diagnostics.get("continuation")))
    rec["time"] = time.perf_counter() - t0
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("npz_dir", type=Path)
    ap.add_argument("--max-states", type=int, default=30)
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "compleib.json")
    args = ap.parse_args(argv)
    rows = []
    for f in sorted(args.npz_dir.glob("*.npz")):
        if args.only and f.stem not in args.only:
            continue
        try:
            b = bm.compleib_plant(f)
        except (ValueError, KeyError) as exc:
            rows.append({"problem": f.stem, "skipped": str(exc)})
            continue
        n = b.plant.n_states
        if n > args.max_states:
            rows.append({"problem": f.stem, "n": n, "skipped": f"n = {n} > {args.max_states}"})
            continue
        row = {"problem": f.stem, "n": n, "regular": b.regular, "source": b.source,
               "riccati": run(b.plant, Riccati()),
               "lmi": run(b.plant, LMI(time_limit=300.0))}
        ok = [row[m]["gamma_verified"] for m in ("riccati", "lmi")
              if row[m]["status"] == "ok"]
        if ok:
            best = min(ok)
            row["gamma_best"] = best
            for m in ("riccati", "lmi"):
                if row[m]["status"] == "ok" and best > 0:
                    row[m]["gap_to_best"] = row[m]["gamma_verified"] / best - 1.0
        print(json.dumps(_jsonable({k: row[k] for k in row if k != "source"}))[:400],
              flush=True)
        rows.append(row)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(_jsonable({"rows": rows}), indent=1))
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
