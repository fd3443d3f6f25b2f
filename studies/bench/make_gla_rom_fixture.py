"""Write the GLA generalised plant of the Patil wing's default ROM as a small fixture.

The wing_gla study's pipeline up to the design plant (``casgla.gla.pipeline.run_gla``):
``load_aircraft("patil_wing")``, ``build_coupled``, ``static_equilibrium`` at the model's
default condition (2 load steps), ``linearise``, ``casgla.rom.reduce(n_structural=5)``, and
the plant that ``casgla.gla.design.design`` builds for its default surface, tip measurement
and performance, Kc = 1 (the noise-free, singular problem). The nine blocks and the signal
names go to ``studies/bench/data/gla_rom_plant.npz`` (a few kB), read by
``studies/bench/hinf.py`` so that the benchmark needs no CasADi model.

Usage: ``python studies/bench/make_gla_rom_fixture.py [--force]`` (about a minute).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "data" / "gla_rom_plant.npz"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--force", action="store_true")
    args = ap.parse_args(argv)
    if OUT.exists() and not args.force:
        print(f"{OUT} exists; use --force to overwrite", file=sys.stderr)
        return 2
    from casgla.aircraft import load_aircraft
    from casgla.control import Riccati
    from casgla.gla.design import design
    from casgla.gla.pipeline import GLACase, _condition, build_rom
    from casgla.linearise import linearise
    from casgla.model import build_coupled
    from casgla.trim import static_equilibrium

    case = GLACase()
    ac = load_aircraft(case.model, elements_scale=case.elements_scale)
    cond = _condition(case, ac)
    model = build_coupled(ac)
    trim = static_equilibrium(model, speed=cond["speed"], rho=cond["rho"], aoa=cond["aoa"],
                              gravity=cond["gravity"], steps=2)
    lin = linearise(model, trim)
    rom, reducer = build_rom(lin, n_structural=case.n_structural, n_gust=case.n_gust,
                             model=model)
    d = design(rom, surface=cond["surface"], Kc=case.Kc, method=Riccati(regularise=1e-4),
               surface_names=ac.aero.surface_names)
    P = d.plant
    b = P.blocks()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    tmp = OUT.with_suffix(".tmp.npz")
    np.savez(tmp, A=b.A, B1=b.B1, B2=b.B2, C1=b.C1, C2=b.C2, D11=b.D11, D12=b.D12,
             D21=b.D21, D22=b.D22, w=np.array(P.w), u=np.array(P.u), z=np.array(P.z),
             y=np.array(P.y), states=np.array(P.states),
             source=np.array(f"patil_wing, {ac.n_elements} elements, U = {cond['speed']} "
                             f"m/s, ROM {reducer} (n_structural = {case.n_structural}), "
                             f"surface {cond['surface']}, Kc = {case.Kc}; made by "
                             f"studies/bench/make_gla_rom_fixture.py"))
    tmp.replace(OUT)
    print(f"wrote {OUT}: {P.n_states} states, w = {P.w}, y = {P.y}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
