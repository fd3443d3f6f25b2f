"""Benchmark: strain-rate damping of the force strains (``damping_force``) and IDAS.

The shipped model files make the beams axially and in shear rigid by large stiffnesses
(EA, GA = 1e9 N) with small rotary inertias, which puts undamped modes near
``sqrt(GA / I)`` (3e6 rad/s). This benchmark runs the same cases undamped and with the
damping time ``beta_f`` on the force strains (ζ = β ω / 2: overdamped above 2 / β), in one
process, and reports the steps, Jacobian set-ups, wall time and the largest difference of
the tip history relative to its peak excursion:

* ``wing48``: the 48-element Patil wing, 1-cos gust (U 25 m/s, rho 0.0889, 2 deg, H 5 m,
  1.25 m/s, 3 s), :func:`casgla.simulate.simulate_wing` (rtol 1e-5, atol 1e-6);
* ``uav``: the free-flying UAV (halved mesh with ``--quick``), open loop, the paper's 1-cos
  (4 s, 14 % of U), 10 s (5 s quick), :class:`casgla.gla.nonlinear.NonlinearLoop`
  (rtol 1e-4, atol 1e-5); the same run undamped at rtol 1e-5 gives the difference the
  tolerance alone makes;
* ``stall``: the 12-element Patil wing of the tests (20 m/s, 1 deg, Riccati design, 1-cos
  of 5 cm/s over 4 s, 12 s), flap-angle limit at half the unlimited peak, with the observer
  anti-windup of :func:`casgla.control.observer_antiwindup` at weight 1 (its default), at
  1e3 and with its poles capped at ten times the controller's fastest (``max_pole``), for
  several damping times ``(beta_f, beta_m)``; IDAS is stopped after
  ``STALL_STEPS`` steps between two output times (a collapsed step size).

Usage: ``python studies/bench/damping.py [--quick] [--beta S] [--force]`` (writes
``studies/bench/results/damping.json``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "results" / "damping.json"
#: Step cap of the stall case (casgla.dae.MAX_STEPS_PER_OUTPUT for those runs only).
STALL_STEPS = 5000
#: (beta_f [s], beta_m [s], anti-windup weight, observer pole cap as a multiple of the
#: controller's fastest pole or None) of the stall case.
STALL_CASES = ((0.0, 0.0, 1.0, None), (1e-6, 0.0, 1.0, None), (1e-5, 0.0, 1.0, None),
               (0.0, 1e-5, 1.0, None), (1e-5, 1e-5, 1.0, None), (0.0, 0.0, 1e3, None),
               (0.0, 0.0, 1.0, 10.0))


def _damped(ac, beta: float, beta_m: float = 0.0):
    return dataclasses.replace(ac, damping=np.tile([beta, beta_m], (ac.n_elements, 1)))


def wing48(quick: bool, beta: float) -> dict:
    from casgla.aircraft import load_aircraft
    from casgla.gust import GustField, OneMinusCosine
    from casgla.model import build_coupled
    from casgla.simulate import simulate_wing
    from casgla.trim import static_equilibrium

    base = load_aircraft("patil_wing", elements_scale=0.5 if quick else 1.0)
    U, T = 25.0, 3.0
    t = np.arange(0.0, T + 1e-9, 0.01)
    out, tips = {}, {}
    for label, ac in (("undamped", base), ("damped", _damped(base, beta))):
        model = build_coupled(ac)
        tr = static_equilibrium(model, speed=U, rho=0.0889, aoa=np.deg2rad(2.0), steps=2)
        f = GustField(OneMinusCosine(gradient=5.0, amplitude=1.25), U, model.strip_le_x,
                      t0=0.2)
        w0 = time.perf_counter()
        r = simulate_wing(model, tr, t, gust=f, rtol=1e-5, atol=1e-6)
        w = time.perf_counter() - w0
        tips[label] = r.tip_z_increment
        out[label] = {"wall": w, "realtime": T / w, "steps": r.stats["nsteps"],
                      "jacobians": r.stats.get("nlinsetups")}
    ref = tips["undamped"]
    out["tip_difference"] = float(np.max(np.abs(tips["damped"] - ref)) / np.max(np.abs(ref)))
    out["n_elements"] = int(base.n_elements)
    return out


def uav(quick: bool, beta: float) -> dict:
    from casgla.aircraft import load_aircraft
    from casgla.gla.nonlinear import NonlinearLoop
    from casgla.gust import GustField, OneMinusCosine
    from casgla.system import build_system

    base = load_aircraft("uav", elements_scale=0.5 if quick else 1.0)
    T = 5.0 if quick else 10.0
    t = np.arange(0.0, T + 1e-9, 0.01)
    out, tips = {}, {}
    for label, ac, rtol in (("undamped", base, 1e-4), ("damped", _damped(base, beta), 1e-4),
                            ("undamped_rtol_1e-5", base, 1e-5)):
        system = build_system(ac)
        eq = system.equilibrium(speed=ac.flight.speed, rho=ac.flight.rho)
        U = eq.speed
        x = np.asarray(system.strip_le_x)
        f = GustField(OneMinusCosine.from_duration(duration=4.0, speed=U, amplitude=0.14 * U),
                      U, x, t0=0.5, x_ref=float(x.min()))
        isurf = system.surface_names.index(ac.flight.gla_surface)
        loop = NonlinearLoop(system, eq, order=0, measurement="tip_z", surface=isurf,
                             rtol=rtol, atol=0.1 * rtol, max_step=None)
        w0 = time.perf_counter()
        r = loop.run(t, None, gust=f)
        w = time.perf_counter() - w0
        tips[label] = np.asarray(r.tip_z)
        out[label] = {"wall": w, "realtime": T / w, "steps": r.stats["nsteps"],
                      "jacobians": r.stats["nlinsetups"]}
    ref = tips["undamped"] - tips["undamped"][0]
    out["tip_difference"] = float(np.max(np.abs(tips["damped"] - tips["undamped"]))
                                  / np.max(np.abs(ref)))
    out["tip_difference_rtol"] = float(np.max(np.abs(tips["undamped_rtol_1e-5"]
                                                     - tips["undamped"])) / np.max(np.abs(ref)))
    out["n_elements"] = int(base.n_elements)
    return out


def stall() -> list[dict]:
    import casgla.dae
    from casgla.aircraft import load_aircraft

    base = load_aircraft("patil_wing", elements_scale=0.25)
    cap = casgla.dae.MAX_STEPS_PER_OUTPUT
    # the cap is read when a loop's integrator is built: set for every run of this case
    # (the unlimited runs take < 100 steps per output interval)
    casgla.dae.MAX_STEPS_PER_OUTPUT = STALL_STEPS
    try:
        return [_stall_one(base, *c) for c in STALL_CASES]
    finally:
        casgla.dae.MAX_STEPS_PER_OUTPUT = cap


def _stall_one(base, beta_f: float, beta_m: float, weight: float, cap: float | None) -> dict:
    from casgla.control import Riccati, antiwindup_speeds, observer_antiwindup
    from casgla.gla import design, modal_model
    from casgla.gla.nonlinear import NonlinearLoop
    from casgla.gust import GustField, OneMinusCosine
    from casgla.system import build_system

    U = 20.0
    t = np.arange(0.0, 12.0 + 1e-9, 0.01)
    ac = _damped(base, beta_f, beta_m)
    system = build_system(ac)
    eq = system.equilibrium(speed=U, rho=0.0889, aoa=np.deg2rad(1.0), gravity=0.0)
    rom = modal_model(system.linearise(eq), n_structural=4, n_gust=2)
    d = design(rom, surface="flap", surface_names=ac.aero.surface_names,
               method=Riccati(regularise=1e-4))
    g = OneMinusCosine.from_duration(duration=4.0, speed=U, amplitude=0.05)
    f = GustField(g, U, system.strip_le_x, t0=0.2, x_ref=float(np.min(system.strip_le_x)))
    nl = NonlinearLoop(system, eq, order=d.controller.order, measurement="tip_z",
                       surface=d.surface, rtol=1e-6, atol=1e-8)
    dmax = 0.5 * np.max(np.abs(nl.run(t, d, gust=f, hinge=False).delta))
    K = d.controller.system
    own = antiwindup_speeds(K, np.zeros(K.nstates))[1]
    L = observer_antiwindup(K, weight=weight, max_pole=None if cap is None else cap * own)
    rec = {"beta_force": beta_f, "beta_moment": beta_m, "aw_weight": weight,
           "max_pole_over_controller": cap, "controller_fastest_pole": own,
           "aw_fastest_pole": antiwindup_speeds(K, L)[0]}
    w0 = time.perf_counter()
    try:
        r = nl.run(t, d, gust=f, delta_max=dmax, antiwindup=L, hinge=False)
        rec.update({"finished": True, "steps": r.stats["nsteps"],
                    "jacobians": r.stats["nlinsetups"],
                    "tip_peak": float(np.max(np.abs(r.tip_z)))})
    except RuntimeError as exc:
        msg = str(exc)
        at = msg.find("At t = ")
        rec.update({"finished": False, "error": msg[at:at + 20] if at >= 0 else msg[:200]})
    rec["wall"] = time.perf_counter() - w0
    print("stall:", rec, flush=True)
    return rec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--beta", type=float, default=1e-6,
                    help="damping time of the force strains [s] (default 1e-6)")
    ap.add_argument("--cases", nargs="+", choices=("wing48", "uav", "stall"),
                    default=("wing48", "uav", "stall"))
    ap.add_argument("--out", type=Path, default=OUT, help="results JSON")
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)
    if not (np.isfinite(a.beta) and a.beta > 0):
        ap.error(f"--beta: a damping time > 0 [s] is required, got {a.beta}")
    if a.out.exists() and not a.force:
        print(f"{a.out} exists; pass --force to replace it", file=sys.stderr)
        return 1
    res = {"quick": a.quick, "beta_force": a.beta, "load_average_start": os.getloadavg()[0]}
    for case in a.cases:
        res[case] = {"wing48": lambda: wing48(a.quick, a.beta),
                     "uav": lambda: uav(a.quick, a.beta), "stall": stall}[case]()
        print(f"{case}:", res[case], flush=True)
    res["load_average_end"] = os.getloadavg()[0]
    from casgla.io import write_json

    a.out.parent.mkdir(parents=True, exist_ok=True)
    write_json(a.out, res, force=True)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
