"""Benchmark: an 80-case ROM sweep of the Patil wing, serial and on a local Dask cluster.

Case: the clamped Patil wing at its ``[flight]`` condition (20 m/s, rho 0.0889 kg/m^3,
root AoA 1 deg), full mesh (``--quick``: elements_scale 0.5); 16 gust gradients H from 9 to
107 m (the CS-25 range, geometric), 0.2 m/s, each open loop and closed loop with Riccati
designs at K_c = 1, 3, 10, 30 (5-mode ROM): 16 x 5 = 80 ROM cases, t_after 6 s, dt 0.01 s.

Measured in one run (BLAS threads 1 in every process; the machine is shared, so each time
is the median of ``--repeats`` runs, all listed, with the load averages):

* ``build``: the shared stages (model, trim, linearisation, ROM, 4 designs) in one
  process (:func:`casgla.sweep.runners.warm`);
* ``serial``: the 80 cases by :func:`casgla.sweep.run_case` in this process once the
  shared stages are built (no files written);
* ``dask``: the 80 cases by :meth:`SweepSession.run` on a LocalCluster of ``--workers``
  processes after :meth:`SweepSession.prepare` built the stages on every worker, into a new
  folder each repeat (one JSON + NPZ per case, index, table): the target of the sweep
  issue (< 5 s for 80 ROM cases once the shared stages are built);
* ``prepare``: the stage build on the workers, and ``cold``: a fresh cluster's whole
  sweep (cluster start, imports, stages and cases).

Usage: ``python studies/bench/sweep.py [--quick] [--force] [--repeats N] [--workers N]``
-> ``studies/bench/results/sweep.json``.
"""

from __future__ import annotations

import os

# one core per process: set before numpy/scipy/casadi load their BLAS
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from casgla.io import OutputExistsError, check_new, write_json  # noqa: E402
from casgla.sweep import SweepSession, SweepSpec, run_case  # noqa: E402
from casgla.sweep.runners import clear_cache, warm  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "sweep.json"
GRADIENTS = tuple(float(h) for h in np.geomspace(9.0, 107.0, 16))  # m
KC = (1.0, 3.0, 10.0, 30.0)


def spec(scale: float) -> SweepSpec:
    return SweepSpec(aircraft="patil_wing", elements_scale=scale, model="rom",
                     loop=("open", "closed"), gust_gradient=GRADIENTS, gust_amplitude=0.2,
                     Kc=KC, method="riccati", n_structural=5)


def _median(v: list[float]) -> float:
    return float(np.median(v))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="elements_scale 0.5")
    ap.add_argument("--force", action="store_true", help="overwrite the results file")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    try:
        check_new([args.out], force=args.force)
    except OutputExistsError as exc:
        print(exc, file=sys.stderr)
        return 1
    scale = 0.5 if args.quick else 1.0
    load_start = os.getloadavg()
    cases = spec(scale).cases()
    assert len(cases) == 80, len(cases)
    print(f"{len(cases)} ROM cases, Patil wing elements_scale {scale}", flush=True)

    t0 = time.perf_counter()
    warm(cases)
    build = time.perf_counter() - t0
    serial = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        peaks = [run_case(c).metrics.tip_peak for c in cases]
        serial.append(time.perf_counter() - t0)
    print(f"build {build:.2f} s; serial {serial}", flush=True)
    clear_cache()

    dask_t, prepare_t = [], []
    with tempfile.TemporaryDirectory() as tmp:
        with SweepSession(Path(tmp) / "warm", n_workers=args.workers, progress=False) as s:
            prepare_t.append(s.prepare(cases))
            for i in range(args.repeats):  # a new folder each repeat, the same workers
                t0 = time.perf_counter()
                with SweepSession(Path(tmp) / f"run{i}", scheduler=s.client,
                                  progress=False) as r:
                    res = r.run(cases)
                dask_t.append(time.perf_counter() - t0)
                assert res.complete
                got = [res.results[c.id].metrics.tip_peak for c in cases]
                assert np.allclose(got, peaks, rtol=1e-9, atol=0), "dask != serial"
        print(f"prepare {prepare_t}; dask {dask_t}", flush=True)
        t0 = time.perf_counter()
        with SweepSession(Path(tmp) / "cold", n_workers=args.workers, progress=False) as s:
            assert s.run(cases).complete
        cold = time.perf_counter() - t0
    print(f"cold {cold:.1f} s", flush=True)
    n = len(cases)
    rec = {
        "case": {"aircraft": "patil_wing", "elements_scale": scale, "n_cases": n,
                 "gust_gradients_m": GRADIENTS, "Kc": KC, "method": "riccati",
                 "n_structural": 5, "model": "rom"},
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(),
                    "workers": args.workers, "loadavg_start": load_start,
                    "loadavg_end": os.getloadavg()},
        "build_s": build,
        "serial_s": {"runs": serial, "median": _median(serial),
                     "per_case_ms": 1e3 * _median(serial) / n},
        "prepare_s": prepare_t[0],
        "dask_s": {"runs": dask_t, "median": _median(dask_t),
                   "per_case_ms": 1e3 * _median(dask_t) / n},
        "speedup_dask_over_serial": _median(serial) / _median(dask_t),
        "cold_s": cold,
        "target_s": 5.0, "meets_target": _median(dask_t) < 5.0,
    }
    write_json(args.out, rec, force=args.force)
    print(f"80 ROM cases: serial {_median(serial):.2f} s, dask ({args.workers} workers) "
          f"{_median(dask_t):.2f} s once the stages are built (target 5 s); wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
