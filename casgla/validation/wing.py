"""Validation cases of the coupled clamped wing (REFERENCES.md section 2)."""

from __future__ import annotations

import numpy as np

from casgla.aircraft import load_aircraft
from casgla.flutter import flutter_sweep
from casgla.model import build_coupled
from casgla.validation.report import Case, Record, record

_RHO = 0.0889
_SRC = "Patil et al. 2001 / AeroBeams.jl (REFERENCES.md 2)"


def _num(x: float | None) -> float:
    """A crossing absent from the range fails its record (an infinite error)."""
    return float("inf") if x is None else x


def _sweep(quick: bool, speeds, profile_drag: bool = False):
    # the published linear analyses are of the unloaded wing: no profile-drag preload
    m = build_coupled(load_aircraft("patil_wing"), profile_drag=profile_drag)
    return flutter_sweep(m, speeds, rho=_RHO)


def _flutter(quick: bool) -> list[Record]:
    res = _sweep(quick, [32.0, 33.0] if quick else np.arange(30.0, 34.1, 1.0))
    # reference: the middle of the published range, tolerance covering it plus 2 % / 3 %
    return [
        record("wing.patil_flutter", "flutter speed", _num(res.flutter_speed), 32.395, unit="m/s",
               tolerance=0.0256, source=_SRC),
        record("wing.patil_flutter", "flutter frequency", _num(res.flutter_frequency), 22.435,
               unit="rad/s", tolerance=0.0379, source=_SRC),
    ]


def _divergence(quick: bool) -> list[Record]:
    res = _sweep(quick, np.arange(36.0, 38.1, 1.0 if quick else 0.5))
    return [record("wing.patil_divergence", "divergence speed (no drag preload)",
                   _num(res.divergence_speed), 37.2, unit="m/s", tolerance=0.02, source=_SRC)]


CASES = (Case("wing.patil_flutter", _flutter), Case("wing.patil_divergence", _divergence))
