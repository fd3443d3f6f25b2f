"""Study: the paper's experiment on the free-flying Global Hawk-like UAV (paper Sec. 4.1).

ROM-based H∞ GLA designed on the reduced model of the free-flight linearisation and
validated on the full nonlinear free-flying aircraft (IDAS), under the paper's 1-cos gust
(4 s, 14 % of U) and Von Kármán turbulence (L = 750 m). Parts (one JSON each in
``results/``, time histories in NPZ files beside them):

* ``paper``: the paper's formulation (flat design gust, K_c = 1): Riccati, LMI and the
  LMI with flap limits; closed loops on the ROM, the full linear and the full nonlinear
  aircraft; ROM-vs-nonlinear open-loop error and the drift at zero gust;
* ``weighted``: the same with the design gust shaped by the Von Kármán spectrum
  (``gust_weight="von_karman"``) at ``K_c = 0.03``;
* ``kc``: the K_c trade-off (tip reduction vs flap use vs rigid-body deviation) for both
  formulations, ROM and full linear at every K_c, full nonlinear at three;
* ``rigid``: the ``weighted`` formulation with the rigid-body pitch deviation added to the
  criterion, ``z = [tip; w_θ θ; K_c δ̈]``, ``w_θ`` = open-loop 1-cos tip peak / pitch
  peak on the ROM (each output counted relative to its own open-loop peak; not tuned);
* ``paper_rom``: the paper's ROM size (3 gust + 5 oscillatory modes, no rigid-body or lag
  modes) against the default selection (FRF errors and closed-loop figures).

Usage: ``python studies/uav_gla/run.py [--quick] [--force] [--part P ...] [--model M]
[--all-kc]``
(``--model vfa``: the same study on the very flexible flying wing, studies/vfa_gla).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from casgla.gla.pipeline import GLACase, run_gla, summary, table
from casgla.gla.tradeoff import kc_tradeoff
from casgla.io import check_new, write_json

PARTS = ("paper", "weighted", "rigid", "kc", "paper_rom")
KCS = (0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0)
KCS_NONLINEAR = (0.03, 1.0, 30.0)


def _case(model: str, quick: bool, **kw) -> GLACase:
    base = {"model": model, "elements_scale": 0.5 if quick else 1.0,
            "vk_duration": 15.0 if quick else 30.0, "amplitude_fraction": 0.14}
    base.update(kw)
    return GLACase(**base)


def _save_run(run, out: Path, name: str) -> dict:
    arrays = {f"{g}__{m}__{k}__{f}": v for (g, m, k), r in run.responses.items()
              for f, v in r.as_dict().items()}
    np.savez_compressed(out / f"{name}.npz", **arrays)
    data = summary(run)
    data["table"] = table(run, models=("rom", "linear", "nonlinear"))
    print(data["table"])
    for w in run.warnings:
        print(f"  warning: {w}")
    return data


def _checks(run) -> dict:
    """ROM vs full nonlinear open-loop tip under the 1-cos gust; drift at zero gust."""
    o_nl = run.responses["one_minus_cosine", "nonlinear", "open"]
    o_rom = run.responses["one_minus_cosine", "rom", "open"]
    o_lin = run.responses["one_minus_cosine", "linear", "open"]
    pk = float(np.max(np.abs(o_nl.tip_z)))
    return {"open_tip_peak_nonlinear": pk,
            "open_tip_peak_rom": float(np.max(np.abs(o_rom.tip_z))),
            "open_tip_peak_linear": float(np.max(np.abs(o_lin.tip_z))),
            "rom_vs_nonlinear_peak_error": float(abs(np.max(np.abs(o_rom.tip_z)) - pk) / pk),
            "rom_vs_nonlinear_history_error": float(np.max(np.abs(o_rom.tip_z - o_nl.tip_z))
                                                    / pk),
            "linear_vs_nonlinear_history_error": float(np.max(np.abs(o_lin.tip_z
                                                                     - o_nl.tip_z)) / pk)}


def _drift(model: str, quick: bool, response_peak: float) -> dict:
    """The nonlinear loop at zero gust from the trim, 10 s: its drift relative to the gust
    response (acceptance: below 1e-4)."""
    from casgla.aircraft import load_aircraft
    from casgla.gla.nonlinear import NonlinearLoop
    from casgla.system import build_system

    case = _case(model, quick)
    ac = load_aircraft(model, elements_scale=case.elements_scale)
    system = build_system(ac)
    eq = system.equilibrium(speed=ac.flight.speed, rho=ac.flight.rho)
    loop = NonlinearLoop(system, eq, order=0, measurement="tip_z",
                         surface=system.surface_names.index(ac.flight.gla_surface), gust=None,
                         rtol=case.rtol, atol=case.atol)
    r = loop.run(np.arange(0.0, 10.0 + 1e-9, 0.01), None)
    drift = float(np.max(np.abs(r.tip_z)))
    return {"zero_gust_tip_drift": drift, "relative_to_gust_response": drift / response_peak}


def paper(model: str, quick: bool, out: Path) -> dict:
    run = run_gla(_case(model, quick))
    data = _save_run(run, out, "paper")
    data["checks"] = _checks(run)
    data["checks"].update(_drift(model, quick, data["checks"]["open_tip_peak_nonlinear"]))
    print(f"  checks: {data['checks']}")
    return data


def weighted(model: str, quick: bool, out: Path) -> dict:
    # Riccati and LMI: the constrained LMI on this weighted plant had not finished after
    # 20 min (2 shared cores); the constrained variant is studied in part "paper" and in
    # studies/constrained_actuator
    run = run_gla(_case(model, quick, gust_weight="von_karman", Kc=0.03,
                        methods=("riccati", "lmi")))
    data = _save_run(run, out, "weighted")
    data["checks"] = _checks(run)
    return data


def rigid(model: str, quick: bool, out: Path) -> dict:
    import dataclasses

    from casgla.control import Riccati
    from casgla.gla.design import design
    from casgla.gla.linear import simulate_rom
    from casgla.gla.pipeline import RICCATI_EPS, prepare

    case = _case(model, quick, gust_weight="von_karman", Kc=0.03, methods=("riccati", "lmi"))
    setup = prepare(case, log=lambda *_: None)
    fld, tt, _ = setup.gusts["one_minus_cosine"]
    # the open loop does not depend on the controller: any design supplies the plumbing
    d0 = design(setup.rom, method=Riccati(regularise=RICCATI_EPS), **setup.design_options)
    o = simulate_rom(d0, setup.rom, tt, gust=fld, closed=False)
    w_pitch = float(np.max(np.abs(o.tip_z)) / np.max(np.abs(o.outputs["pitch"])))
    print(f"  pitch weight {w_pitch:.4g} m/rad (open-loop ROM tip / pitch peaks)")
    run = run_gla(dataclasses.replace(case, performance=("tip_z", "pitch"),
                                      performance_weights=(1.0, w_pitch)))
    data = _save_run(run, out, "rigid")
    data["pitch_weight"] = w_pitch
    data["checks"] = _checks(run)
    return data


def kc(model: str, quick: bool, out: Path, *, all_kc: bool = False) -> dict:
    few = quick and not all_kc
    kcs = (0.03, 0.3, 3.0, 30.0) if few else KCS
    res = {}
    for wgt in ("none", "von_karman"):
        tr = kc_tradeoff(_case(model, quick, gust_weight=wgt), kcs,
                         nonlinear_kcs=(kcs[0], kcs[-1]) if few else KCS_NONLINEAR)
        res[wgt] = tr.as_dict()
    return {"kcs": list(kcs), "tradeoffs": res}


def paper_rom(model: str, quick: bool, out: Path) -> dict:
    rows = {}
    for name, kw in (("default", {}),
                     ("paper_m8", {"n_structural": 5, "n_gust": 3, "n_aero": 0,
                                   "rigid_modes": False})):
        run = run_gla(_case(model, quick, methods=("riccati",), **kw), nonlinear=False)
        m1 = run.metrics["one_minus_cosine", "linear", "riccati"]
        rows[name] = {"m": run.rom_info["m"],
                      "frf_gust_error": run.rom_info["frf_tip_gust_max_rel_error"],
                      "frf_flap_error": run.rom_info["frf_tip_flap_max_rel_error"],
                      "modes": run.rom_info["modes"], "gamma": run.designs["riccati"].gamma,
                      "tip_peak_reduction_linear": m1.tip_peak_reduction,
                      "delta_max_linear": m1.delta_max}
        print(f"  {name}: m = {rows[name]['m']}, FRF errors gust "
              f"{rows[name]['frf_gust_error']:.3g}, flap {rows[name]['frf_flap_error']:.3g}")
    return rows


def main(argv: list[str] | None = None, *, default_model: str = "uav",
         results: Path | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="halved mesh, fewer K_c values")
    ap.add_argument("--force", action="store_true", help="overwrite results/")
    ap.add_argument("--part", action="append", choices=PARTS, help="run only this part")
    ap.add_argument("--model", default=default_model)
    ap.add_argument("--all-kc", action="store_true",
                    help="part kc: all 7 K_c values and 3 nonlinear ones also with --quick")
    args = ap.parse_args(argv)
    out = results or Path(__file__).resolve().parent / "results"
    parts = args.part or list(PARTS)
    files = [out / f"{p}.json" for p in parts]
    check_new(files, force=args.force)
    out.mkdir(parents=True, exist_ok=True)
    for p, fp in zip(parts, files, strict=True):
        t0 = time.perf_counter()
        print(f"{p}:")
        kw = {"all_kc": args.all_kc} if p == "kc" else {}
        data = globals()[p](args.model, args.quick, out, **kw)
        data = {"part": p, "model": args.model, "quick": args.quick, "result": data,
                "wall_time": time.perf_counter() - t0}
        write_json(fp, data, force=args.force)
        print(f"  wrote {fp} ({data['wall_time']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
