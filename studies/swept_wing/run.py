"""Study: the swept, dihedral HALE wing (models/swept_hale.toml) and the effect of sweep.

1. Divergence speed vs sweep angle of the swept_hale family (its line turned in the wing
   plane from 20 deg forward to 5 deg back, the same section, no wash-out so the wing is
   undeformed at zero angle of attack): casgla's exact linear divergence
   (:func:`casgla.flutter.linear_divergence_speed`) against the independent Ritz-Galerkin
   model (:mod:`casgla.validation.galerkin`). Sweep-back raises it (bending relieves the
   outer wing), forward sweep lowers it.
2. The embedded wing's flutter sweep (zero angle of attack, no drag preload, and at the
   nominal 6 deg with gravity): flutter (a complex pair crosses the imaginary axis) and
   divergence (a real static eigenvalue crosses zero), each with its mode's character.
3. The nominal static equilibrium of the wing and of its mirror image (a left wing): the
   outputs in wing axes read the same.

Usage: ``python studies/swept_wing/run.py [--quick] [--force] [--out DIR]`` writes
``results/summary.json``; ``--quick`` uses a quarter of the elements and fewer points.
"""

from __future__ import annotations

import copy
import platform
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from casgla import outputs
from casgla.aircraft import model_path, parse_aircraft
from casgla.flutter import flutter_sweep, linear_divergence_speed
from casgla.io import study_main, write_json
from casgla.model import build_coupled
from casgla.trim import static_equilibrium
from casgla.validation.galerkin import divergence_speed

HERE = Path(__file__).resolve().parent
DOC = tomllib.loads(model_path("swept_hale").read_text())
L = 16.0  # reference-line length [m]


def variant(sweep_deg: float | None = None, *, mirror: bool = False,
            washout: bool = True) -> dict:
    """The swept_hale document with another sweep (same dihedral), mirrored or untwisted."""
    doc = copy.deepcopy(DOC)
    beam = doc["beams"][0]
    seg = beam["segments"][0]
    end = np.asarray(seg["end"], dtype=float)
    gam = np.arcsin(end[2] / np.linalg.norm(end))
    if sweep_deg is not None:
        lam = np.deg2rad(sweep_deg)
        end = L * np.array([np.sin(lam), np.cos(lam) * np.cos(gam), np.cos(lam) * np.sin(gam)])
    if mirror:
        end[1] = -end[1]
    seg["end"] = end.tolist()
    if not washout:
        beam["twist_deg"] = 0.0
    return doc


def galerkin(doc: dict, sweep_deg: float, rho: float) -> float | None:
    """The independent model of the same wing (properties linear in eta, as in the file)."""
    beam = doc["beams"][0]

    def lin(key, tab=beam):
        v = tab[key]["value"]
        return lambda x: v[0] + (v[1] - v[0]) * x

    c = lin("chord", beam["aero"])
    lam = np.deg2rad(sweep_deg)
    return divergence_speed(span=L, sweep=lam, EI=lin("EI2"), GJ=lin("GJ"),
                            chord_n=lambda x: c(x) * np.cos(lam),
                            a=beam["aero"]["elastic_axis"], cl_alpha=beam["aero"]["cl_alpha"],
                            rho=rho)


def run(quick: bool, out: Path) -> dict:
    scale = 0.25 if quick else 1.0
    fl = DOC["flight"]
    rho, U0, aoa0 = fl["rho"], fl["speed"], np.deg2rad(fl["aoa_deg"])
    t0 = time.perf_counter()
    sweeps = (-20.0, -10.0, 0.0, 2.0, 5.0) if quick else (-20.0, -15.0, -10.0, -5.0, 0.0,
                                                          1.0, 2.0, 3.0, 5.0)
    div = []
    for s in sweeps:
        doc = variant(s, washout=False)
        m = build_coupled(parse_aircraft(doc, elements_scale=scale), profile_drag=False)
        div.append({"sweep_deg": s, "casgla": linear_divergence_speed(m, rho=rho),
                    "galerkin": galerkin(doc, s, rho)})
        print(f"sweep {s:6.1f} deg: divergence {div[-1]['casgla']} m/s "
              f"(Galerkin {div[-1]['galerkin']})", flush=True)

    ac = parse_aircraft(DOC, elements_scale=scale)
    speeds = np.linspace(20.0, 60.0, 5 if quick else 9)
    sweeps_fl = {}
    for name, kw, drag in (("zero_aoa", {}, False),
                           ("nominal", {"aoa": aoa0, "gravity": True}, True)):
        res = flutter_sweep(build_coupled(ac, profile_drag=drag), speeds, rho=rho, **kw)
        sweeps_fl[name] = res.to_dict()
        print(f"{name}: flutter {res.flutter_speed} m/s, divergence {res.divergence_speed}",
              flush=True)

    static = {}
    for side, doc in (("right", DOC), ("left", variant(mirror=True))):
        a = parse_aircraft(doc, elements_scale=scale)
        m = build_coupled(a)
        tr = static_equilibrium(m, speed=U0, rho=rho, aoa=aoa0, gravity=True, steps=4)
        ax = outputs.wing_axes(a)
        eps = outputs.root_strains(m.beam, ax, tr.x[: m.n_q], tr.qr)
        static[side] = {"tip_displacement": tr.positions[ax.tip_node] - a.nodes[ax.tip_node],
                        "tip_twist_deg": float(np.rad2deg(outputs.tip_twist(ax, tr.rotations))),
                        "root_moment": float(outputs.root_moment(m.beam, ax, eps)[0]),
                        "residual_norm": tr.residual_norm}
    end = np.asarray(DOC["beams"][0]["segments"][0]["end"], dtype=float)
    summary = {"study": "swept_wing", "quick": quick, "elements_scale": scale, "rho": rho,
               "model_sweep_deg": float(np.rad2deg(np.arcsin(end[0] / np.linalg.norm(end)))),
               "nominal": {"speed": U0, "aoa_deg": fl["aoa_deg"]},
               "divergence_vs_sweep": div, "flutter_sweeps": sweeps_fl, "static": static,
               "wall_time": time.perf_counter() - t0, "python": platform.python_version()}
    write_json(out / "summary.json", summary)
    return summary


def main(argv: list[str] | None = None) -> int:
    return study_main(argv, description=__doc__.split("\n\n")[0],
                      quick_help="a quarter of the elements, fewer sweep angles and speeds",
                      default_out=HERE / "results", run=run)


if __name__ == "__main__":
    sys.exit(main())
