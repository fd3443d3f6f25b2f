"""Study: the ROM-based H∞ GLA loop on the Patil wing (issue 4 item 5).

Parts (each writes one JSON into ``studies/wing_gla/results/``):

* ``rom_convergence``: ROM size m (n_structural = 1..8 oscillatory modes plus the
  reducer's gust and aerodynamic modes) vs eigenvalue error, tip FRF error (gust and flap
  inputs) against the full linear model, and 1-cos gust-response error vs full order;
* ``amplitude``: linear ROM, quadratic ROM and full nonlinear open-loop 1-cos responses
  for growing gust amplitude (where the linear ROM stops being adequate);
* ``kc_sweep``: K_c vs tip reduction and flap use (ROM and full linear closed loops);
* ``riccati_vs_lmi``: both designs on the same ROM: γ, closed-loop responses;
* ``speed``: ROM eigenvalues vs flight speed.

Usage: ``python studies/wing_gla/run.py [--quick] [--force]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

from casgla.aircraft import load_aircraft
from casgla.control import LMI, Riccati
from casgla.gla import design, metrics, simulate_linear, simulate_rom
from casgla.gla.nonlinear import NonlinearLoop
from casgla.gust import GustField, OneMinusCosine
from casgla.io import check_new, write_json
from casgla.linearise import linearise
from casgla.model import build_coupled
from casgla.rom import reduce
from casgla.system import build_system
from casgla.trim import static_equilibrium

OUT = Path(__file__).resolve().parent / "results"
PARTS = ("rom_convergence", "amplitude", "kc_sweep", "riccati_vs_lmi", "speed")


def _setup(scale: float, speed: float | None = None):
    ac = load_aircraft("patil_wing", elements_scale=scale)
    fc = ac.flight
    model = build_coupled(ac)
    U = fc.speed if speed is None else speed
    trim = static_equilibrium(model, speed=U, rho=fc.rho, aoa=fc.aoa, gravity=fc.gravity,
                              steps=2)
    return ac, model, trim, linearise(model, trim), U


def _gust(model, U, amplitude, duration=4.0, t0=0.5):
    g = OneMinusCosine.from_duration(duration=duration, speed=U, amplitude=amplitude)
    return GustField(g, U, model.strip_le_x, t0=t0, x_ref=float(np.min(model.strip_le_x)))


def _full_frf(lin, omega, b_of_s, row):
    E, A = lin.E.tocsc(), lin.A.tocsc()
    out = []
    for w in omega:
        s = 1j * w
        x = spla.spsolve((s * E - A).tocsc(), b_of_s(s))
        out.append(lin.C[row] @ x)
    return np.array(out)


def rom_convergence(quick: bool) -> dict:
    ac, model, trim, lin, U = _setup(0.5 if quick else 1.0)
    ns_list = (1, 2, 3, 5) if quick else (1, 2, 3, 4, 5, 6, 7, 8)
    f = _gust(model, U, 0.01 * U)
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    rom0 = reduce(lin, n_structural=1)
    d0 = design(rom0, surface=0, method=Riccati(regularise=1e-4))
    ref = simulate_linear(d0, lin, t, gust=f, closed=False, substeps=2).tip_z
    g = np.ones(lin.Bg.shape[1])
    bg = np.asarray(lin.Bg @ g).ravel()
    bc = [np.asarray(b[:, 0].toarray()).ravel() for b in (lin.Bc, lin.Bc1, lin.Bc2)]
    rows = []
    for ns in ns_list:
        t1 = time.perf_counter()
        rom = reduce(lin, n_structural=ns)
        build = time.perf_counter() - t1
        lam = np.asarray(rom.eigenvalues)
        top = float(np.max(np.abs(lam.imag))) if np.any(lam.imag) else 1.0
        omega = np.linspace(0.05, max(1.0, 1.1 * top), 50 if quick else 120)
        full_g = _full_frf(lin, omega, lambda s: bg, 0)
        full_c = _full_frf(lin, omega, lambda s: bc[0] + s * bc[1] + s * s * bc[2], 0)
        rg = rom.frf(omega, rom.gust_input())[:, 0]
        rc = rom.frf(omega, rom.flap_input(0))[:, 0]
        r = simulate_rom(d0, rom, t, gust=f, closed=False).tip_z
        rows.append({"n_structural": ns, "m": rom.m, "build_time": build,
                     "eigenvalue_error": float(rom.eigenvalue_error),
                     "eig_real": lam.real, "eig_imag": lam.imag,
                     "frf_gust_error": float(np.max(np.abs(rg - full_g))
                                             / np.max(np.abs(full_g))),
                     "frf_flap_error": float(np.max(np.abs(rc - full_c))
                                             / np.max(np.abs(full_c))),
                     "band": [float(omega[0]), float(omega[-1])],
                     "gust_response_error": float(np.max(np.abs(r - ref))
                                                  / np.max(np.abs(ref)))})
        print(f"  m = {rom.m}: gust FRF error {rows[-1]['frf_gust_error']:.3g}, response "
              f"error {rows[-1]['gust_response_error']:.3g}")
    return {"n_full": int(lin.n), "speed": U, "rows": rows}


def amplitude(quick: bool) -> dict:
    ac, model, trim, lin, U = _setup(0.5 if quick else 1.0)
    # ROMs with 3 and 5 oscillatory modes: the 5-mode set adds the third bending and the
    # first torsion mode, whose pair sums lie near truncated modes (recorded resonances)
    roms = {ns: reduce(lin, n_structural=ns, cubic=True, model=model) for ns in (3, 5)}
    fracs = ((0.005, 0.01, 0.02, 0.03, 0.05) if quick
             else (0.005, 0.01, 0.02, 0.03, 0.04, 0.05, 0.07, 0.1, 0.14))
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    span = float(np.ptp(ac.nodes[:, 1]))
    rows = []
    system = build_system(ac)
    eq = system.equilibrium(speed=U, rho=ac.flight.rho, aoa=ac.flight.aoa,
                            gravity=ac.flight.gravity)
    nl = NonlinearLoop(system, eq, order=0, measurement="tip_z", surface=0, rtol=1e-5,
                       atol=1e-6)
    for fr in fracs:
        f = _gust(model, U, fr * U)
        row = {"fraction": fr, "amplitude": fr * U}
        try:
            r_nl = nl.run(t, None, gust=f).tip_z
        except RuntimeError as exc:
            row["error"] = str(exc)[:200]
            rows.append(row)
            continue
        row["tip_peak_nonlinear"] = float(np.max(np.abs(r_nl)))
        row["tip_peak_over_span"] = row["tip_peak_nonlinear"] / span
        row["tip_nonlinear"] = r_nl.tolist()
        for ns, rom in roms.items():
            itip = list(rom.output_names).index("tip_z")
            for key, order in (("linear", {}), ("quadratic", {"quadratic": True}),
                               ("cubic", {"cubic": True})):
                name = f"{key}_{ns}"
                try:
                    sim = rom.simulate(t, gust=f, max_step=0.01, **order)
                    r = sim.y[:, itip]
                    row[f"error_{name}"] = float(np.max(np.abs(r - r_nl))
                                                 / np.max(np.abs(r_nl)))
                    row[f"tip_{name}"] = r.tolist()
                except Exception as exc:  # a diverging polynomial ROM is a result, recorded
                    row[f"error_{name}"] = None
                    row[f"failure_{name}"] = str(exc)[:200]
        rows.append(row)
        print(f"  {100 * fr:g} % of U: tip {row['tip_peak_over_span']:.3g} span; errors "
              + ", ".join(f"{k[6:]} {v:.3g}" for k, v in row.items()
                          if k.startswith("error_") and v is not None))
    return {"speed": U, "span": span, "t": t.tolist(),
            "roms": {str(ns): {"m": rom.m, "resonances": rom.selection.get("resonances")}
                     for ns, rom in roms.items()}, "rows": rows}


def kc_sweep(quick: bool) -> dict:
    ac, model, trim, lin, U = _setup(0.5 if quick else 1.0)
    rom = reduce(lin, n_structural=5)
    f = _gust(model, U, 0.01 * U)
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    kcs = (0.1, 1.0, 10.0) if quick else (0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0)
    rows = []
    for kc in kcs:
        d = design(rom, surface=0, Kc=kc, method=Riccati(regularise=1e-4))
        row = {"Kc": kc, "gamma": d.gamma}
        for name, fn in (("rom", simulate_rom), ("linear", simulate_linear)):
            o, c = fn(d, rom if name == "rom" else lin, t, gust=f, closed=False), \
                fn(d, rom if name == "rom" else lin, t, gust=f)
            m = metrics(o, c, gamma=d.gamma)
            row[name] = {"tip_peak_reduction": m.tip_peak_reduction,
                         "root_moment_peak_reduction": m.root_moment_peak_reduction,
                         "delta_max": m.delta_max, "delta_dot_max": m.delta_dot_max}
        rows.append(row)
        print(f"  Kc = {kc:g}: gamma {d.gamma:.4g}, tip reduction (full linear) "
              f"{row['linear']['tip_peak_reduction']:.3f}, max delta "
              f"{np.rad2deg(row['linear']['delta_max']):.3g} deg")
    return {"speed": U, "amplitude": 0.01 * U, "rows": rows}


def riccati_vs_lmi(quick: bool) -> dict:
    ac, model, trim, lin, U = _setup(0.5 if quick else 1.0)
    rom = reduce(lin, n_structural=5)
    f = _gust(model, U, 0.01 * U)
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    out = {"speed": U, "m": rom.m, "designs": {}}
    series = {}
    for name, strat in (("riccati", Riccati(regularise=1e-4)), ("lmi", LMI())):
        t1 = time.perf_counter()
        d = design(rom, surface=0, method=strat)
        wall = time.perf_counter() - t1
        o, c = simulate_linear(d, lin, t, gust=f, closed=False), simulate_linear(d, lin, t,
                                                                                 gust=f)
        m = metrics(o, c, gamma=d.gamma)
        series[name] = c
        out["designs"][name] = {"gamma_reported": d.controller.gamma_reported,
                                "gamma_verified": d.gamma, "design_time": wall,
                                "order": d.controller.order,
                                "tip_peak_reduction": m.tip_peak_reduction,
                                "delta_max": m.delta_max}
    a, b = series["riccati"], series["lmi"]
    out["tip_difference"] = float(np.max(np.abs(a.tip_z - b.tip_z)) / np.max(np.abs(b.tip_z)))
    out["delta_difference"] = float(np.max(np.abs(a.delta - b.delta))
                                    / np.max(np.abs(b.delta)))
    out["t"] = t
    out["tip_riccati"], out["tip_lmi"] = a.tip_z, b.tip_z
    out["delta_riccati"], out["delta_lmi"] = a.delta, b.delta
    print(f"  gamma riccati {out['designs']['riccati']['gamma_verified']:.5g}, lmi "
          f"{out['designs']['lmi']['gamma_verified']:.5g}; tip difference "
          f"{out['tip_difference']:.3g}")
    return out


def speed(quick: bool) -> dict:
    speeds = (14.0, 17.0, 20.0) if quick else (12.0, 14.0, 16.0, 18.0, 20.0, 22.0)
    rows = []
    for U in speeds:
        _, _, _, lin, _ = _setup(0.5 if quick else 1.0, speed=U)
        rom = reduce(lin, n_structural=5)
        lam = np.asarray(rom.eigenvalues)
        rows.append({"speed": U, "eig_real": lam.real, "eig_imag": lam.imag,
                     "kinds": [mi.kind for mi in rom.modes] if hasattr(rom, "modes") else []})
        print(f"  U = {U:g} m/s: max Re = {lam.real.max():.4g} 1/s")
    return {"rows": rows}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="coarse mesh, fewer points")
    ap.add_argument("--force", action="store_true", help="overwrite results/")
    ap.add_argument("--part", action="append", choices=PARTS, help="run only this part")
    args = ap.parse_args(argv)
    parts = args.part or list(PARTS)
    files = [OUT / f"{p}.json" for p in parts]
    check_new(files, force=args.force)
    for p, fp in zip(parts, files, strict=True):
        t0 = time.perf_counter()
        print(f"{p}:")
        data = globals()[p](args.quick)
        data["wall_time"] = time.perf_counter() - t0
        data["quick"] = args.quick
        write_json(fp, data, force=args.force)
        print(f"  wrote {fp} ({data['wall_time']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
