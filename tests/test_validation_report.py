"""The validation report keeps consistency checks apart from the literature and
closed-form references, and the GLA bounds are tight enough to catch a regression."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from casgla.validate import all_cases
from casgla.validation.report import KINDS, Case, record, run_cases, write_report

CONSISTENCY = {"flight.uav_trim", "aero.wagner_step", "aero.kussner_step",
               "gla.full_nonlinear", "rom.eigenvalues", "rom.frf", "hinf.riccati_vs_lmi",
               "hinf.verified_gamma", "flight.rigid_trim", "flight.uav_phugoid"}
LITERATURE = {"beam.mattiasson", "beam.frequencies", "wing.patil_flutter",
              "wing.patil_divergence", "gust.cs25"}


def test_every_case_says_what_its_reference_is():
    kinds = {c.name: c.kind for c in all_cases()}
    assert set(kinds.values()) <= set(KINDS)
    for name in CONSISTENCY & kinds.keys():
        assert kinds[name] == "consistency", name
    for name in LITERATURE & kinds.keys():
        assert kinds[name] == "literature", name


def test_report_lists_consistency_checks_apart(tmp_path):
    cases = [
        Case("a.paper", lambda q: [record("a.paper", "x", 1.0, 1.0, unit="-", tolerance=0.1,
                                          source="a paper")]),
        Case("b.self", lambda q: [record("b.self", "y", 2.0, 2.0, unit="-", tolerance=0.1,
                                         source="itself")], kind="consistency"),
        Case("c.mixed", lambda q: [record("c.mixed", "z", 3.0, 3.0, unit="-", tolerance=0.1,
                                          source="exact", kind="closed-form")],
             kind="consistency"),
    ]
    recs = run_cases(cases, quick=True, log=lambda s: None)
    assert [r.kind for r in recs] == ["literature", "consistency", "closed-form"]
    _, md = write_report(recs, tmp_path)
    text = md.read_text()
    refs, cons = text.split("## Consistency checks")
    assert "a.paper" in refs and "c.mixed" in refs and "b.self" not in refs
    assert "b.self" in cons and "a.paper" not in cons
    with pytest.raises(ValueError, match="kind"):
        Case("d", lambda q: [], kind="folklore")


def _fake_run(red_lmi, red_con):
    def m(red):
        return SimpleNamespace(tip_peak_reduction=red, tip_rms_reduction=red,
                               delta_max=0.5, delta_dot_max=0.5)

    mets = {}
    for g in ("one_minus_cosine", "von_karman"):
        mets[g, "nonlinear", "lmi"] = m(red_lmi)
        mets[g, "nonlinear", "constrained"] = m(red_con)
    return SimpleNamespace(metrics=mets, condition={"delta_max": 1.0, "rate_max": 1.0})


@pytest.mark.parametrize(("red_lmi", "red_con", "passed"), [
    (0.53, 0.14, True),    # the measured values
    (0.05, 0.14, False),   # the LMI design lost 90 % of its alleviation: passed [2 %, 100 %]
    (0.53, 0.03, False),   # the constrained one lost 80 %
    (0.40, 0.14, False),   # a quarter lost
])
def test_gla_bounds_catch_a_regression(monkeypatch, red_lmi, red_con, passed):
    import casgla.validation.gla as vg

    monkeypatch.setattr(vg, "run_gla", lambda case, log=None: _fake_run(red_lmi, red_con))
    recs = vg._full_nonlinear(True)
    assert all(r.passed for r in recs) is passed
