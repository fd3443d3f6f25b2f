"""Validation of the H∞ synthesis library (issue 6 acceptance).

* ``hinf.riccati_vs_lmi`` — our Riccati γ-iteration and the LMI agree on the optimal γ
  within 0.5 % on seeded random plants and the regular COMPleib problems.
* ``hinf.closed_form`` — γ* of problems solved on paper (scalar output feedback,
  scalar state feedback, Parrott's feedthrough bound) to 1e-4.
* ``hinf.verified_gamma`` — every controller's closed-loop norm, recomputed by
  :func:`casgla.control.norms.hinf_norm`, is within 1e-3 of the γ it reports.
"""

from __future__ import annotations

import warnings

from casgla.control import LMI, Riccati, synthesise
from casgla.control import benchmarks as bm
from casgla.validation import Case, Record, record

_SRC_RAND = "seeded random plants (casgla.control.benchmarks.random_plant)"
_SRC_COMP = "COMPleib, Leibfritz 2004"


def _random(quick: bool):
    n = 6 if quick else 20
    return [(f"random seed {s} (n = {3 + s % 6})",
             bm.random_plant(s, 3 + s % 6, nw=2 + s % 2, nz=2 + s % 2, d11=s % 3 == 0))
            for s in range(n)]


def _regular_benchmarks():
    return [(b.name, b.plant) for b in bm.benchmarks() if b.regular or b.name.endswith("AC16")]


def _lmi(P):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # inaccurate solves are verified
        return synthesise(P, LMI())


def riccati_vs_lmi(quick: bool) -> list[Record]:
    """LMI γ_opt against Riccati γ_opt, tolerance 0.5 % (issue 6)."""
    out = []
    for name, P in _random(quick) + _regular_benchmarks():
        R = synthesise(P, Riccati())
        L = _lmi(P)
        src = _SRC_COMP if name.startswith("COMPleib") else _SRC_RAND
        out.append(record("hinf.riccati_vs_lmi", f"γ_opt LMI vs Riccati, {name}",
                          L.gamma_optimal, R.gamma_optimal, unit="-", tolerance=5e-3,
                          source=src))
    return out


def closed_form(quick: bool) -> list[Record]:
    """γ* of paper-derived problems, both methods, tolerance 1e-4."""
    cases = [(f"scalar output feedback a = {a:g}", bm.scalar_output_feedback(a),
              bm.scalar_output_feedback_gamma(a)) for a in ((-1.0, 0.0, 2.0) if quick
                                                             else (-2.0, -1.0, 0.0, 0.5, 2.0))]
    args = (-1.0, 1.0, 2.0, 3.0)
    cases.append(("scalar state feedback", bm.scalar_state_feedback(*args),
                  bm.scalar_state_feedback_gamma(*args)))
    D11 = [[0.1, 1.2], [0.7, -0.4]]
    cases.append(("Parrott feedthrough bound", bm.parrott_plant(D11), bm.parrott_gamma(D11)))
    out = []
    for name, P, ref in cases:
        for method, K in (("Riccati", synthesise(P, Riccati())), ("LMI", _lmi(P))):
            out.append(record("hinf.closed_form", f"γ* {method}, {name}", K.gamma_optimal, ref,
                              unit="-", tolerance=1e-4,
                              source="derived in casgla.control.benchmarks"))
    return out


def verified_gamma(quick: bool) -> list[Record]:
    """Verified closed-loop norm against the reported γ, tolerance 1e-3."""
    plants = _random(True)[:3 if quick else 6] + _regular_benchmarks()
    plants.append(("aeroelastic-like GLA plant (D21 = 0, LMI only)",
                   bm.aeroelastic_modal_plant(0)))
    out = []
    for name, P in plants:
        methods = [("LMI", _lmi(P))]
        if not name.startswith("aeroelastic"):
            methods.insert(0, ("Riccati", synthesise(P, Riccati())))
        for method, K in methods:
            out.append(record("hinf.verified_gamma", f"verified ||F_l(P,K)||∞, {method}, "
                              f"{name}", K.gamma_verified, K.gamma_reported, unit="-",
                              tolerance=1e-3, source="casgla.control.norms.hinf_norm"))
    return out


# Riccati against LMI and the verified norm against the reported one: two methods of the
# code agreeing (consistency); the closed forms are derived independently
CASES = (Case("hinf.riccati_vs_lmi", riccati_vs_lmi, kind="consistency"),
         Case("hinf.closed_form", closed_form, kind="closed-form"),
         Case("hinf.verified_gamma", verified_gamma, kind="consistency"))
