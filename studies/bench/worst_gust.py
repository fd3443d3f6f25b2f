"""Benchmark: the 81-gust worst-case sweep of the UAV on the ROM and the full linear model,
batched against one gust at a time.

Case: the UAV at its ``[flight]`` condition (59 m/s, rho 0.0789 kg/m^3), full mesh
(``--quick``: the Patil wing at elements_scale 0.25), the design-point controller of the GLA
pipeline; 81 CS-25 gusts H = 9-107 m, t_before 0.5 s, t_after 4 s, dt 0.01 s.

Measured (BLAS threads 1; the machine is shared, so each time is the median of
``--repeats`` runs, all listed, with the load averages), per loop (open, closed):

* ``rom_batched``: :class:`casgla.sweep.gust_batch.RomLoop` (discretisation) and its
  peaks for the 81 gusts: the issue's target (< 5 s for the 80-gust ROM sweep);
* ``linear_batched``: :func:`casgla.sweep.gust_batch.linear_gust_peaks` (81 gusts, BDF2
  step 5 ms);
* ``rom_one_by_one``: :func:`casgla.gla.simulate_rom` for each gust (once), and the ratio.

Usage: ``python studies/bench/worst_gust.py [--quick] [--force] [--repeats N]``
-> ``studies/bench/results/worst_gust.json``.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from casgla.gla import simulate_rom  # noqa: E402
from casgla.gust import GustField, OneMinusCosine  # noqa: E402
from casgla.io import check_new, write_json  # noqa: E402
from casgla.sweep.gust_batch import GustFamily, OpenLoop, RomLoop, linear_gust_peaks  # noqa: E402
from casgla.sweep.worst_case import amplitude_rule, design_point  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "worst_gust.json"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    check_new([args.out], force=args.force)
    model, kw = ("patil_wing", {"elements_scale": 0.25, "n_structural": 3}) if args.quick \
        else ("uav", {})
    t0 = time.perf_counter()
    setup, d = design_point(model, **kw)
    build = time.perf_counter() - t0
    H = np.linspace(9.0, 107.0, 81)
    rule = amplitude_rule("cs25", rho=setup.eq.rho)
    x = np.asarray(setup.system.strip_le_x)
    fam = GustFamily(H, rule(H), setup.eq.speed, x)
    rec: dict = {"model": model, "n_gusts": int(H.size), "build": build, "loops": {},
                 "load_before": os.getloadavg()}
    for lp, ctrl, closed in (("open", OpenLoop(d.surface, d.measurement), False),
                             ("closed", d, True)):
        r: dict = {"rom_batched": [], "linear_batched": []}
        for _ in range(args.repeats):
            t1 = time.perf_counter()
            RomLoop(ctrl, setup.rom, dt=fam.dt, closed=closed).peaks(fam)
            r["rom_batched"].append(time.perf_counter() - t1)
            t1 = time.perf_counter()
            linear_gust_peaks(ctrl, setup.lin_rom, fam, closed=closed)
            r["linear_batched"].append(time.perf_counter() - t1)
        t1 = time.perf_counter()
        for j in range(H.size):
            g = GustField(OneMinusCosine(gradient=H[j], amplitude=fam.amplitudes[j]),
                          setup.eq.speed, x, t0=fam.t_before, x_ref=float(x.min()))
            simulate_rom(d, setup.rom, fam.grid(j), gust=g, closed=closed)
        r["rom_one_by_one"] = time.perf_counter() - t1
        for k in ("rom_batched", "linear_batched"):
            r[f"{k}_median"] = float(np.median(r[k]))
        r["one_by_one_over_batched"] = r["rom_one_by_one"] / r["rom_batched_median"]
        rec["loops"][lp] = r
        print(f"{lp}: ROM batched {r['rom_batched_median']:.3f} s (runs "
              f"{np.round(r['rom_batched'], 3).tolist()}), full linear batched "
              f"{r['linear_batched_median']:.3f} s, ROM one by one {r['rom_one_by_one']:.2f} s "
              f"(x{r['one_by_one_over_batched']:.1f})")
    rec["load_after"] = os.getloadavg()
    rec["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count(),
                      "python": platform.python_version()}
    write_json(args.out, rec, force=args.force)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
