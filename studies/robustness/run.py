"""Study: envelope robustness of the design-point GLA controller (issue 14 part 3).

The controller designed on the ROM at the model's ``[flight]`` condition (the UAV: 59 m/s,
nominal mass; regularised Riccati, K_c = 1, as ``casgla gla``) is put unchanged in the loop
of the full linear model at off-design speeds (UAV 50, 59, 70 m/s) and mass cases at the
design speed (:func:`casgla.sweep.robustness.envelope`):

* ``payload_plus30kg``: 30 kg more in the nose payload bay (the payload lumped mass's node and
  offset; the trim and the centre of mass move forward);
* ``mass_x1.2``: every beam's mass and inertia per length x 1.2 (a uniform stand-in for
  fuel in the wings and fuselage: the model format has no fuel tanks).

At each point: closed-loop stability, γ (full loop, exact gust delays), disk margin at the
flap input, peaks of the full linear loop for 21 CS-25 1-cos gusts.

Usage: ``python studies/robustness/run.py [--quick] [--force] [--out DIR]`` writes
``results/summary.json``. ``--quick``: the coarse Patil wing at 17, 20, 23 m/s and a 10 %
heavier wing.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

from casgla.aircraft import load_aircraft
from casgla.io import study_main, write_json
from casgla.sweep.mass import AddedMass, MassCase
from casgla.sweep.robustness import envelope

HERE = Path(__file__).resolve().parent


def _uav_masses(elements_scale: float) -> list[MassCase]:
    ac = load_aircraft("uav", elements_scale=elements_scale)
    pay = next(m for m in ac.lumped if m.name == "payload")
    return [MassCase("payload_plus30kg", added=(AddedMass(node=int(pay.node), mass=30.0,
                                                      offset=tuple(pay.offset),
                                                      inertia=(1.5, 1.5, 1.5),
                                                      name="payload_extra"),)),
            MassCase("mass_x1.2", structural_scale=1.2)]


def run(quick: bool, out: Path) -> None:
    t0 = time.perf_counter()
    if quick:
        res = envelope("patil_wing", elements_scale=0.25, n_structural=3,
                       speeds=[17.0, 20.0, 23.0],
                       masses=[MassCase("mass_x1.1", structural_scale=1.1)])
    else:
        res = envelope("uav", speeds=[50.0, 59.0, 70.0], masses=_uav_masses(1.0))
    print(res.table())
    for w in res.warnings:
        print(f"WARNING: {w}")
    s = res.summary()
    s["wall_time"] = time.perf_counter() - t0
    s["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count()}
    write_json(out / "summary.json", s)
    print(f"wrote {out / 'summary.json'} ({s['wall_time']:.1f} s)")


def main(argv=None) -> int:
    return study_main(argv, description=__doc__.split("\n\n")[0],
                      quick_help="coarse Patil wing", default_out=HERE / "results", run=run)


if __name__ == "__main__":
    raise SystemExit(main())
