"""Benchmark: H∞ synthesis times — Riccati, LMI per solver, the GLA LMI design on the
16-state wing ROM plant — as ratios against a baseline implementation measured in the same run.

* ``riccati``: ``Riccati()`` on seeded random regular plants of 4…60 states
  (``casgla.control.benchmarks.random_plant``; 2 gusts, 1 control, 2 performance outputs,
  1 measurement), design only (the common verification excluded), best of 3;
* ``lmi``: ``LMI(solver=s)`` for each installed solver on the same plants up to 16 states
  (the default also on the singular structured family);
* ``gla_rom``: ``LMI()`` and ``Riccati()`` on the Patil wing's GLA plant
  (``studies/bench/data/gla_rom_plant.npz``, made by ``make_gla_rom_fixture.py``);
* ``baseline``: the same calls on the ``casgla/control`` package of the git revision
  ``--baseline`` (default: the revision before these changes, ``284b1cc``), extracted to a
  temporary directory and imported under another name; skipped if git or the revision is
  not available.

Every design is also verified (``synthesise``) once and its verified γ recorded, so a fast
but wrong result shows. Usage: ``python studies/bench/hinf.py [--quick] [--force]`` →
``studies/bench/results/hinf.json``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from casgla.control import LMI, Riccati, plant_from_matrices, synthesise
from casgla.control import benchmarks as bm
from casgla.control.types import _jsonable

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "hinf.json"
FIXTURE = HERE / "data" / "gla_rom_plant.npz"
REPO = HERE.parent.parent


def timed(make, plant, repeats: int):
    """Best-of-``repeats`` design time [s], or the failure message.

    Returns ``(wall, err)`` and records the CPU time of the same best run in
    ``timed.cpu`` (on a shared machine the CPU time is the better measure of the work).
    """
    best, err, cpu = None, None, None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                make().design(plant)
        except Exception as exc:  # a failure is a result of the benchmark
            err = f"{type(exc).__name__}: {str(exc)[:200]}"
            break
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        if best is None or dt < best:
            best, cpu = dt, dc
    timed.cpu = cpu
    return best, err


def verified(make, plant, synth, pkg=None):
    if pkg is not None:  # the baseline package's own plant type
        names = {k: getattr(plant, k) for k in ("w", "u", "z", "y", "states")}
        plant = pkg.plant_from_matrices(*plant.blocks(), **names)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            return float(synth(plant, make()).gamma_verified)
    except Exception as exc:
        return f"{type(exc).__name__}: {str(exc)[:120]}"


def baseline_package(rev: str):
    """``casgla/control`` at ``rev`` imported as ``_hinf_baseline`` (or None)."""
    try:
        names = subprocess.run(["git", "-C", str(REPO), "ls-tree", "--name-only", rev,
                                "casgla/control/"], capture_output=True, text=True,
                               check=True).stdout.split()
    except (subprocess.CalledProcessError, FileNotFoundError):
        return None
    tmp = Path(tempfile.mkdtemp()) / "_hinf_baseline"
    tmp.mkdir()
    for nm in names:
        if not nm.endswith(".py"):
            continue
        src = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:{nm}"],
                             capture_output=True, text=True, check=True).stdout
        src = re.sub(r"\bcasgla\.control\b", "_hinf_baseline", src)
        (tmp / Path(nm).name).write_text(src)
    sys.path.insert(0, str(tmp.parent))
    return importlib.import_module("_hinf_baseline")


def gla_rom_plant():
    d = np.load(FIXTURE)
    names = {k: [str(s) for s in d[k]] for k in ("w", "u", "z", "y", "states")}
    return plant_from_matrices(d["A"], d["B1"], d["B2"], d["C1"], d["C2"], d["D11"],
                               d["D12"], d["D21"], d["D22"], **names), str(d["source"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--force", action="store_true", help="overwrite an existing result")
    ap.add_argument("--baseline", default="284b1cc")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    if args.out.exists() and not args.force:
        print(f"{args.out} exists; use --force to overwrite", file=sys.stderr)
        return 2
    base = baseline_package(args.baseline)
    solvers = ["CLARABEL", "CVXOPT", "SCS"]
    orders = [4, 10, 16] if args.quick else [4, 8, 10, 12, 16, 24, 32, 45, 60]
    lmi_orders = {n for n in orders if n <= 16}
    rows = []
    for n in orders:
        P = bm.random_plant(7000 + n, n, nw=2, nz=2)
        reps = 3 if n <= 16 else 1
        row = {"n": n}
        row["riccati"], row["riccati_error"] = timed(Riccati, P, reps)
        row["riccati_cpu"] = timed.cpu
        if base is not None:
            row["riccati_baseline"], _ = timed(base.Riccati, P, reps)
            row["riccati_baseline_cpu"] = timed.cpu
            if row["riccati"] and row["riccati_baseline"]:
                row["riccati_speedup"] = row["riccati_baseline"] / row["riccati"]
        if n in lmi_orders:
            for s in solvers:
                row[f"lmi_{s}"], row[f"lmi_{s}_error"] = timed(
                    lambda s=s: LMI(solver=s, fallback=None, time_limit=120.0), P, 1)
            row["lmi_default"], _ = timed(lambda: LMI(time_limit=300.0), P, 1)
            row["lmi_default_cpu"] = timed.cpu
            row["lmi_gamma_verified"] = verified(LMI, P, synthesise)
            row["riccati_gamma_verified"] = verified(Riccati, P, synthesise)
            if base is not None:
                row["lmi_baseline"], _ = timed(lambda: base.LMI(time_limit=300.0), P, 1)
                row["lmi_baseline_cpu"] = timed.cpu
                row["lmi_baseline_gamma_verified"] = verified(base.LMI, P, base.synthesise, base)
                if row["lmi_default"] and row["lmi_baseline"]:
                    row["lmi_speedup"] = row["lmi_baseline"] / row["lmi_default"]
        print({k: v for k, v in row.items() if not k.endswith("_error") or v}, flush=True)
        rows.append(row)
    gla = None
    if FIXTURE.exists():
        P, src = gla_rom_plant()
        gla = {"source": src, "n": P.n_states}
        gla["lmi"], gla["lmi_error"] = timed(LMI, P, 1)
        gla["lmi_cpu"] = timed.cpu
        gla["lmi_gamma_verified"] = verified(LMI, P, synthesise)
        gla["riccati"], gla["riccati_error"] = timed(Riccati, P, 3)
        gla["riccati_cpu"] = timed.cpu
        gla["riccati_gamma_verified"] = verified(Riccati, P, synthesise)
        for s in solvers:
            gla[f"lmi_{s}"], gla[f"lmi_{s}_error"] = timed(
                lambda s=s: LMI(solver=s, fallback=None, time_limit=120.0), P, 1)
        if base is not None:
            gla["lmi_baseline"], gla["lmi_baseline_error"] = timed(
                lambda: base.LMI(time_limit=600.0), P, 1)
            gla["lmi_baseline_cpu"] = timed.cpu
            gla["lmi_baseline_gamma_verified"] = verified(base.LMI, P, base.synthesise, base)
            if gla["lmi"] and gla["lmi_baseline"]:
                gla["lmi_speedup"] = gla["lmi_baseline"] / gla["lmi"]
        print(gla, flush=True)
    out = {"meta": {"quick": args.quick, "python": platform.python_version(),
                    "machine": platform.machine(), "baseline": args.baseline if base else None,
                    "note": "design time only [s]; best of 3 for n <= 16 (Riccati); *_cpu: "
                    "process CPU time of the same run [s]",
                    "load_average": list(os.getloadavg())},
           "rows": rows, "gla_rom": gla}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(_jsonable(out), indent=1))
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
