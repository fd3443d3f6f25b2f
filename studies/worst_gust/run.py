"""Study: worst-case 1-cos gust over the CS-25 gradients H = 9-107 m (issue 14 part 2).

For each model, open loop and the design-point controller's closed loop
(:func:`casgla.sweep.worst_gust`): the ROM sweep over the H grid (all gusts in one batched
simulation), the full linear sweep (one BDF2 ramp response and convolution), the ROM's
maximum refined between its grid neighbours, and the ROM's worst ``--confirm`` gradients of
each metric (tip deflection, root bending moment) confirmed on the full nonlinear model
(IDAS), with the grid neighbours of the nonlinear maximum added until it is bracketed.
CS-25 amplitude (F_g = 1, the density's ISA altitude; above 18 288 m the reference
velocity of 18 288 m).

Usage: ``python studies/worst_gust/run.py [--models uav vfa] [--n-uav 81] [--n-vfa 41]
[--confirm 5] [--no-nonlinear] [--quick] [--force] [--out DIR]`` writes
``results/<model>.json`` (:meth:`WorstGustResult.summary`) and ``results/summary.json``
(machine, timings). ``--quick``: the coarse Patil wing, 21 gradients, 2 confirmations.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from casgla.io import prepare_output, write_json
from casgla.sweep.worst_case import worst_gust

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", nargs="+", default=["uav"])
    ap.add_argument("--n-uav", type=int, default=81, help="gradients for the UAV (>= 80)")
    ap.add_argument("--n-vfa", type=int, default=41, help="gradients for the VFA (>= 37)")
    ap.add_argument("--confirm", type=int, default=5)
    ap.add_argument("--max-extra", type=int, default=4)
    ap.add_argument("--no-nonlinear", action="store_true")
    ap.add_argument("--quick", action="store_true", help="coarse Patil wing, 21 gradients")
    ap.add_argument("--force", action="store_true", help="replace an existing results/")
    ap.add_argument("--out", type=Path, default=HERE / "results")
    args = ap.parse_args(argv)
    try:
        prepare_output(args.out, args.force)
    except FileExistsError as err:
        print(err, file=sys.stderr)
        return 1
    runs = {}
    if args.quick:
        plan = [("patil_wing", {"elements_scale": 0.25, "n_structural": 3,
                                "gradients": np.linspace(9.0, 107.0, 21), "confirm": 2,
                                "max_extra": 2})]
    else:
        n = {"uav": args.n_uav, "vfa": args.n_vfa}
        plan = [(m, {"gradients": np.linspace(9.0, 107.0, n.get(m, 41)),
                     "confirm": args.confirm, "max_extra": args.max_extra})
                for m in args.models]
    for model, kw in plan:
        t0 = time.perf_counter()
        res = worst_gust(model, nonlinear=not args.no_nonlinear, **kw)
        wall = time.perf_counter() - t0
        s = res.summary()
        s["wall_time"] = wall
        write_json(args.out / f"{model}.json", s)
        runs[model] = {"wall_time": wall, "timings": dict(res.timings),
                       "warnings": list(res.warnings)}
        print(f"{model}: {wall:.1f} s; timings {dict(res.timings)}")
        for w in res.worst:
            print(f"  {w.loop:6s} {w.metric:11s} ROM H = {w.rom_gradient:6.2f} m "
                  f"({w.rom_peak:.4g} {w.unit}); linear H = {w.linear_gradient} "
                  f"({w.linear_peak}); nonlinear H = {w.nonlinear_gradient} "
                  f"({w.nonlinear_peak}, bracketed {w.nonlinear_bracketed})")
        for msg in res.warnings:
            print(f"  WARNING: {msg}")
    write_json(args.out / "summary.json", {
        "runs": runs, "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                                  "python": platform.python_version()}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
