"""Validation of the ROM-based H∞ GLA loop on the full nonlinear wing (issue 4, paper
Secs. 3-4).

``gla.full_nonlinear``: controllers designed on the reduced model of the Patil wing at its
``[flight]`` condition must reduce the peak tip deflection of the full nonlinear model
under a 1-cos gust and the RMS under Von Kármán turbulence; the flap of the constrained
design must stay within its limits. These are inequalities: each is recorded as a value
with a reference and a relative tolerance that together span the admissible interval
(stated in the quantity's name).

There is no published reference for this wing: the lower bounds are 85 % of the values
measured on this code (:data:`MEASURED`), so that a regression that loses a sixth of the
alleviation fails, while the mesh (the full mode's 48 elements change the full-linear
K_c = 1 reduction by 1.1 points: studies/wing_gla/README.md), the machine and the LMI
solver's inaccuracy (γ varies by 1.5 % between runs) stay inside. The case is reported as
a consistency check.
"""

from __future__ import annotations

from casgla.gla.pipeline import GLACase, run_gla
from casgla.validation.report import Case, Record, record

_SRC = ("regression bound: 85 % of the reduction measured on this code (no published "
        "reference for this wing; the paper's UAV: -23.15 % peak, -10.26 % RMS)")
_SRC_LIMIT = "the constrained design's own flap limits"

#: Reductions measured by ``python -m casgla.validate --quick --case gla`` (24 elements,
#: 1-cos peak 1 % of U, 15 s of turbulence): (design, gust) -> 1 - closed/open [-].
MEASURED = {("lmi", "one_minus_cosine"): 0.5276, ("lmi", "von_karman"): 0.5666,
            ("constrained", "one_minus_cosine"): 0.1344,
            ("constrained", "von_karman"): 0.1512}
#: Smallest reduction accepted, as a fraction of the measured one.
REGRESSION_MARGIN = 0.85


def _interval(case: str, quantity: str, value: float, lo: float, hi: float,
              unit: str, source: str = _SRC) -> Record:
    """A record that passes iff ``lo <= value <= hi``."""
    mid = 0.5 * (lo + hi)
    return record(case, f"{quantity} (required in [{lo:.3g}, {hi:.3g}])", value, mid,
                  unit=unit, tolerance=(hi - lo) / (2 * abs(mid)), source=source)


def _full_nonlinear(quick: bool) -> list[Record]:
    name = "gla.full_nonlinear"
    # quick: halved mesh, 1 % of U (the paper's 14 % is outside the clamped wing's range:
    # +8 deg angle of attack at a 1 deg trim), 15 s of turbulence
    case = GLACase(methods=("lmi", "constrained"), elements_scale=0.5 if quick else 1.0,
                   amplitude_fraction=0.01, vk_duration=15.0 if quick else 30.0)
    run = run_gla(case, log=lambda s: None)
    out = []
    for meth in ("lmi", "constrained"):
        m1 = run.metrics["one_minus_cosine", "nonlinear", meth]
        mv = run.metrics["von_karman", "nonlinear", meth]
        lo1 = REGRESSION_MARGIN * MEASURED[meth, "one_minus_cosine"]
        lov = REGRESSION_MARGIN * MEASURED[meth, "von_karman"]
        out.append(_interval(name, f"{meth}: 1-cos peak tip reduction, nonlinear",
                             m1.tip_peak_reduction, lo1, 1.0, "-"))
        out.append(_interval(name, f"{meth}: Von Karman RMS tip reduction, nonlinear",
                             mv.tip_rms_reduction, lov, 1.0, "-"))
    dmax, rmax = run.condition["delta_max"], run.condition["rate_max"]
    for g in ("one_minus_cosine", "von_karman"):
        m = run.metrics[g, "nonlinear", "constrained"]
        out.append(_interval(name, f"constrained: max|delta| / delta_max, {g}, nonlinear",
                             m.delta_max / dmax, 0.0, 1.0, "-", _SRC_LIMIT))
        out.append(_interval(name, f"constrained: max|delta_dot| / rate_max, {g}, nonlinear",
                             m.delta_dot_max / rmax, 0.0, 1.0, "-", _SRC_LIMIT))
    return out


CASES = (Case("gla.full_nonlinear", _full_nonlinear, kind="consistency"),)
