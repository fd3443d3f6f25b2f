"""Benchmark: full-order real-time factors (simulated time / wall time) and build times.

Measured in one run, as ratios where there are alternatives:

* ``build``: model + integrator build of the Patil wing, the UAV and the VFA, the first time
  (an empty kernel cache: the per-entity kernels are generated and compiled) and cached,
  each in a fresh process;
* ``wing48``: the 48-element Patil wing under a 1-cos gust (U 25 m/s, rho 0.0889, 2 deg,
  H 5 m, 1.25 m/s, 3 s): the fast path (assembled residual with its compiled sparse
  Jacobian, :func:`casgla.simulate.simulate_wing`) against the symbolic path (IDAS
  differentiating the expanded DAE, :func:`casgla.dae.integrate_dae`, the previous
  implementation), same tolerances;
* ``uav``: the free-flying UAV, 10 s of the paper's 1-cos (4 s, 14 % of U): open loop and
  the closed loop with a Riccati design, and the ROM closed loop for the speed-up;
* ``vfa``: the flying wing (80 elements), 10 s open loop under the same relative gust.

Usage: ``python studies/bench/realtime.py [--quick] [--force]`` (writes
``studies/bench/results/realtime.json``; ``--quick``: halved meshes, shorter runs).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "results" / "realtime.json"

_BUILD = r"""
import json, sys, time
t0 = time.perf_counter()
from casgla.aircraft import load_aircraft
from casgla.system import build_system
from casgla.gla.nonlinear import NonlinearLoop
ac = load_aircraft(sys.argv[1], elements_scale=float(sys.argv[2]))
t1 = time.perf_counter()
s = build_system(ac)
t2 = time.perf_counter()
kw = {"aoa": ac.flight.aoa} if s.family == "wing" else {}
eq = s.equilibrium(speed=ac.flight.speed, rho=ac.flight.rho, **kw)
t3 = time.perf_counter()
loop = NonlinearLoop(s, eq, order=0, measurement="tip_z", surface=0, rtol=1e-5, atol=1e-6)
loop._idas.integrator([0.0, 0.1, 0.2])
t4 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "model": t2 - t1, "equilibrium": t3 - t2,
                  "integrator": t4 - t3, "model_and_integrator": (t2 - t1) + (t4 - t3),
                  "compiled": bool(s.assembled.compiled)}))
"""


def _build_times(model: str, scale: float) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, CASGLA_CACHE=cache)
        out = {}
        for label in ("first", "cached"):
            p = subprocess.run([sys.executable, "-c", _BUILD, model, str(scale)], env=env,
                               capture_output=True, text=True, check=True)
            out[label] = json.loads(p.stdout.strip().splitlines()[-1])
    return out


def _gust(system, U, amplitude, *, gradient=None, duration=None, t0=0.5):
    from casgla.gust import GustField, OneMinusCosine

    g = (OneMinusCosine(gradient=gradient, amplitude=amplitude) if gradient is not None
         else OneMinusCosine.from_duration(duration=duration, speed=U, amplitude=amplitude))
    x = np.asarray(system.strip_le_x)
    return GustField(g, U, x, t0=t0, x_ref=float(x.min()))


def wing48(quick: bool) -> dict:
    import casadi as ca

    from casgla.aircraft import load_aircraft
    from casgla.dae import integrate_dae
    from casgla.model import build_coupled
    from casgla.simulate import simulate_wing
    from casgla.trim import static_equilibrium

    ac = load_aircraft("patil_wing", elements_scale=0.5 if quick else 1.0)
    model = build_coupled(ac)
    U, T = 25.0, 3.0
    tr = static_equilibrium(model, speed=U, rho=0.0889, aoa=np.deg2rad(2.0), steps=2)
    from casgla.gust import GustField, OneMinusCosine

    f = GustField(OneMinusCosine(gradient=5.0, amplitude=1.25), U, model.strip_le_x, t0=0.2)
    t = np.arange(0.0, T + 1e-9, 0.01)
    tol = {"rtol": 1e-5, "atol": 1e-6}
    w0 = time.perf_counter()
    fast = simulate_wing(model, tr, t, gust=f, **tol)
    w_fast = time.perf_counter() - w0
    # the symbolic path: IDAS on the expanded SX DAE, its Jacobian from the expression graph
    ts, x, z = ca.SX.sym("t"), ca.SX.sym("x", model.n_x), ca.SX.sym("z", model.n_q)
    ode, alg = model.dae(x, z, ca.DM(tr.u), f.as_function()(ts), tr.params, tr.qr,
                         model.beam.env(gravity=tr.gravity))
    z0 = model.assembled.consistent_z(tr.x, tr.u, np.zeros(model.n_strips),
                                      model.par(tr.params, tr.qr, tr.gravity))
    w0 = time.perf_counter()
    ref = integrate_dae(x, z, ca.SX.sym("p", 0), ode, alg, t, tr.x, z0, np.zeros(0), t=ts,
                        max_step=0.05, **tol)
    w_sym = time.perf_counter() - w0
    k = model.beam.dofs.node_slice(ac.tip_node()).start + 2
    tip_ref = ref.x[:, k] - tr.x[k]
    diff = float(np.max(np.abs(fast.tip_z_increment - tip_ref)) / np.max(np.abs(tip_ref)))
    return {"n_elements": int(ac.n_elements), "n_x": int(model.n_x), "simulated": T,
            "wall_fast": w_fast, "realtime_fast": T / w_fast, "steps_fast": fast.stats["nsteps"],
            "wall_symbolic": w_sym, "realtime_symbolic": T / w_sym,
            "steps_symbolic": ref.stats["nsteps"], "speedup": w_sym / w_fast,
            "tip_difference": diff}


def _flight_case(model: str, quick: bool, T: float, closed: bool) -> dict:
    from casgla.aircraft import load_aircraft
    from casgla.control import Riccati
    from casgla.gla import design, simulate_rom
    from casgla.gla.nonlinear import NonlinearLoop
    from casgla.gla.pipeline import RICCATI_EPS, rom_for
    from casgla.system import build_system

    ac = load_aircraft(model, elements_scale=0.5 if quick else 1.0)
    system = build_system(ac)
    eq = system.equilibrium(speed=ac.flight.speed, rho=ac.flight.rho)
    U = eq.speed
    f = _gust(system, U, 0.14 * U, duration=4.0)
    t = np.arange(0.0, T + 1e-9, 0.01)
    isurf = system.surface_names.index(ac.flight.gla_surface)
    out = {"n_elements": int(ac.n_elements), "n_x": int(system.assembled.layout.n_x),
           "simulated": T}
    for rtol, atol in ((1e-5, 1e-6), (1e-4, 1e-5)):
        loop = NonlinearLoop(system, eq, order=0, measurement="tip_z", surface=isurf,
                             rtol=rtol, atol=atol, max_step=None)
        w0 = time.perf_counter()
        r = loop.run(t, None, gust=f)
        w = time.perf_counter() - w0
        out[f"open_rtol_{rtol:g}"] = {"wall": w, "realtime": T / w,
                                      "steps": r.stats["nsteps"],
                                      "jacobians": r.stats["nlinsetups"],
                                      "tip_peak": float(np.max(np.abs(r.tip_z)))}
    a, b = out["open_rtol_1e-05"], out["open_rtol_0.0001"]
    out["tip_peak_difference_between_tolerances"] = abs(a["tip_peak"] - b["tip_peak"]) / \
        a["tip_peak"]
    if closed:
        x = np.asarray(system.strip_le_x)
        rom, _, _ = rom_for(system, eq, system.linearise(eq))
        d = design(rom, surface=ac.flight.gla_surface, surface_names=system.surface_names,
                   method=Riccati(regularise=RICCATI_EPS), gust_delays=(x - x.min()) / U,
                   speed=U)
        loop = NonlinearLoop(system, eq, order=d.controller.order, measurement="tip_z",
                             surface=isurf, rtol=1e-4, atol=1e-5, max_step=None)
        w0 = time.perf_counter()
        r = loop.run(t, d, gust=f)
        w = time.perf_counter() - w0
        w1 = time.perf_counter()
        simulate_rom(d, rom, t, gust=f)
        wr = time.perf_counter() - w1
        out["closed_rtol_0.0001"] = {"wall": w, "realtime": T / w, "steps": r.stats["nsteps"],
                                     "jacobians": r.stats["nlinsetups"],
                                     "controller_order": d.controller.order}
        out["rom_closed"] = {"wall": wr, "realtime": T / wr, "m": rom.m,
                             "speedup_over_nonlinear": w / wr}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--force", action="store_true")
    args = ap.parse_args(argv)
    if OUT.exists() and not args.force:
        print(f"{OUT} exists; pass --force to replace it", file=sys.stderr)
        return 1
    q = args.quick
    res = {"quick": q, "load_average_start": os.getloadavg()[0]}
    res["build"] = {m: _build_times(m, 0.5 if q else 1.0) for m in ("patil_wing", "uav",
                                                                     "vfa")}
    print("build:", json.dumps(res["build"], indent=1))
    res["wing48"] = wing48(q)
    print("wing48:", res["wing48"])
    res["uav"] = _flight_case("uav", q, 5.0 if q else 10.0, closed=True)
    print("uav:", res["uav"])
    res["vfa"] = _flight_case("vfa", q, 5.0 if q else 10.0, closed=False)
    print("vfa:", res["vfa"])
    res["load_average_end"] = os.getloadavg()[0]
    OUT.parent.mkdir(parents=True, exist_ok=True)
    from casgla.io import write_json

    write_json(OUT, res, force=True)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
