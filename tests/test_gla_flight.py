"""The GLA loop of the free-flying aircraft on a coarse UAV (the code path of
``casgla gla uav`` and studies/uav_gla): trim, ROM with the rigid-body modes, a verified
design, closed loops on the ROM, the full linear and the full nonlinear aircraft."""

from __future__ import annotations

import numpy as np
import pytest

from casgla.gla.nonlinear import NonlinearLoop
from casgla.gla.pipeline import GLACase, evaluate, make_designs, prepare

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def uav_run():
    case = GLACase(model="uav", elements_scale=0.25, amplitude_fraction=0.14,
                   methods=("riccati",), vk_duration=5.0)
    setup = prepare(case, log=lambda *_: None)
    designs = make_designs(setup, log=lambda *_: None)
    responses, mets, warns = evaluate(setup, designs, gusts=("one_minus_cosine",),
                                      log=lambda *_: None)
    return setup, designs, responses, mets, warns


def test_rom_keeps_the_rigid_body_modes_and_matches_the_full_model(uav_run):
    setup, *_ = uav_run
    info = setup.rom_info
    labels = [m["label"] for m in info["rigid_modes"]]
    assert any("phugoid" in lab for lab in labels) and any("short" in lab for lab in labels)
    # every retained rigid-body eigenvalue is an eigenvalue of the ROM
    lam = info["eigenvalues_real"] + 1j * info["eigenvalues_imag"]
    for m in info["rigid_modes"]:
        v = complex(*m["eigenvalue"])
        assert np.min(np.abs(lam - v)) <= 1e-6 * max(1.0, abs(v))
    # the acceptance: ROM vs full tip FRF and the 1-cos peak within 5 %
    assert info["frf_tip_gust_max_rel_error"] < 0.05
    assert info["frf_tip_flap_max_rel_error"] < 0.05


def test_closed_loops_complete_stable_and_verified(uav_run):
    setup, designs, responses, mets, warns = uav_run
    d = designs["riccati"]
    assert d.gamma == pytest.approx(d.controller.gamma_verified)
    stab = setup.condition["closed_loop_stability"]["riccati"]
    assert stab["rom_max_real"] < 0 and stab["full_linear_unstable"] == []
    for model in ("rom", "linear", "nonlinear"):
        for k in ("open", "riccati"):
            r = responses["one_minus_cosine", model, k]
            assert np.all(np.isfinite(r.tip_z)) and r.t[-1] >= 10.0
    # ROM vs full nonlinear open-loop tip peak within 5 % (acceptance of the issue)
    pk = {m: np.abs(responses["one_minus_cosine", m, "open"].tip_z).max()
          for m in ("rom", "nonlinear")}
    assert abs(pk["rom"] - pk["nonlinear"]) <= 0.05 * pk["nonlinear"]
    # the rigid-body deviation is reported: altitude, pitch and load factor
    out = responses["one_minus_cosine", "nonlinear", "open"].outputs
    assert {"altitude", "pitch", "load_factor"} <= set(out)
    assert np.abs(out["altitude"]).max() > 0
    assert not any("GROWS" in w for w in warns)


def test_zero_gust_drift_and_flap_limits_in_the_nonlinear_loop(uav_run):
    setup, designs, responses, *_ = uav_run
    d = designs["riccati"]
    f1, t, _ = setup.gusts["one_minus_cosine"]
    loop = NonlinearLoop(setup.system, setup.eq, order=d.controller.order,
                         measurement=d.measurement, surface=d.surface, gust=None,
                         rtol=setup.case.rtol, atol=setup.case.atol)
    r0 = loop.run(np.arange(0.0, 5.0 + 1e-9, 0.01), d)
    peak = np.abs(responses["one_minus_cosine", "nonlinear", "open"].tip_z).max()
    assert np.abs(r0.tip_z).max() < 1e-4 * peak  # trim drift at zero gust
    # a magnitude limit at half the unlimited loop's peak, then a rate limit at half its
    # peak: never exceeded, and the flap leaves the stop as the command reverses (a latched
    # flap would sit at it until the end). The smooth stop is approached, not reached: "at
    # the stop" is beyond 80 % of it. (With the magnitude limit this unconstrained
    # controller does not come back to trim: the saturated loop keeps oscillating between
    # the stops, the wind-up an anti-windup compensator or a constrained design removes.)
    free = responses["one_minus_cosine", "nonlinear", "riccati"]
    nl = setup.loops[next(iter(setup.loops))]
    for name, lim in (("delta", 0.5 * np.abs(free.delta).max()),
                      ("delta_dot", 0.5 * np.abs(free.delta_dot).max())):
        kw = {"delta_max": lim, "rate_max": None} if name == "delta" else \
            {"delta_max": None, "rate_max": lim}
        r = nl.run(t, d, gust=f1, **kw)
        v = getattr(r, name)
        assert np.abs(v).max() <= lim * (1 + 1e-3)
        at = np.flatnonzero(np.abs(v) >= 0.8 * lim)
        assert at.size
        first = at[0]
        assert (np.sign(v[first:]) != np.sign(v[first])).any()  # left the first stop
        assert not (np.abs(v[-len(v) // 4:]) >= 0.8 * lim).all()  # not held at a stop


def test_rigid_body_penalty_in_the_criterion(uav_run):
    """Regulated outputs with weights (``GLACase.performance``): a zero weight leaves the
    optimum unchanged, a positive one cannot lower it (an output added to z), and the
    weights are kept with the design."""
    from casgla.control import Riccati
    from casgla.gla.design import design
    from casgla.system import output_names

    setup, designs, *_ = uav_run
    # the names the CLI checks before any work are those the built model has
    assert tuple(setup.system.outputs(setup.eq)) == output_names("flight")
    opts = {k: v for k, v in setup.design_options.items()
            if k not in ("performance", "performance_weights")}
    m = Riccati()
    g_tip = design(setup.rom, method=m, **opts).gamma
    zero = design(setup.rom, method=m, performance=("tip_z", "pitch"),
                  performance_weights=(1.0, 0.0), **opts)
    both = design(setup.rom, method=m, performance=("tip_z", "pitch"),
                  performance_weights=(1.0, 2.0), **opts)
    # the verified norms of two near-optimal controllers of the same problem agree within
    # the γ-iteration's stated accuracy (1e-3 relative)
    assert zero.gamma == pytest.approx(g_tip, rel=2e-3)
    assert both.gamma >= g_tip * (1 - 2e-3)
    assert both.performance == ("tip_z", "pitch") and both.performance_weights == (1.0, 2.0)
    assert both.plant.z[:2] == ("z_tip_z", "z_pitch")
    with pytest.raises(ValueError, match="performance_weights"):
        design(setup.rom, method=m, performance=("tip_z", "pitch"),
               performance_weights=(1.0,), **opts)
    with pytest.raises(ValueError, match="performance"):
        GLACase(model="uav", performance=())
    with pytest.raises(ValueError, match="performance_weights"):
        GLACase(model="uav", performance=("tip_z",), performance_weights=(-1.0,))


def test_fixed_eps_riccati_is_compared_with_the_lmi_optimum(uav_run):
    """The fixed-ε Riccati design is optimal for the regularised plant; the loop records
    how far its norm on the design plant is above the LMI optimum and warns beyond 0.5 %."""
    setup, *_ = uav_run
    n_warn = len(setup.warnings)
    make_designs(setup, ("riccati", "lmi"), log=lambda *_: None)
    gap = setup.condition["riccati_vs_lmi"]
    assert np.isfinite(gap) and gap > -1e-3  # the LMI is the optimum (to its accuracy)
    warned = any(w.startswith("riccati: its controller's norm") for w in
                 setup.warnings[n_warn:])
    assert warned == (gap > 5e-3)
    with pytest.raises(ValueError, match="riccati_eps"):
        GLACase(model="uav", riccati_eps=0.0)


def test_a_failed_simulation_is_reported_and_the_others_kept(uav_run, monkeypatch):
    """An integrator failure in one closed loop (a diverging loop) loses that simulation
    only: it is named in the warnings and in condition["failed_simulations"] (the CLI
    exits 1); a Ctrl-C that surfaces as such a failure still stops the run."""
    from casgla import _interrupt

    setup, designs, *_ = uav_run
    real = NonlinearLoop.run

    def failing(self, t, design, **kw):
        if design is not None:
            raise RuntimeError("IDAS failed (gla_loop): IDA_CONV_FAIL (injected)")
        return real(self, t, design, **kw)

    monkeypatch.setattr(NonlinearLoop, "run", failing)
    responses, mets, warns = evaluate(setup, designs, gusts=("one_minus_cosine",),
                                      models=("rom", "nonlinear"), log=lambda *_: None)
    key = "one_minus_cosine/nonlinear/riccati"
    assert key in setup.condition["failed_simulations"]
    assert any("riccati: the simulation FAILED" in w for w in warns)
    assert ("one_minus_cosine", "nonlinear", "open") in responses
    assert ("one_minus_cosine", "nonlinear", "riccati") not in responses
    assert ("one_minus_cosine", "rom", "riccati") in mets
    _interrupt.FIRED.set()
    try:
        with pytest.raises(KeyboardInterrupt):
            evaluate(setup, designs, gusts=("one_minus_cosine",), models=("nonlinear",),
                     log=lambda *_: None)
    finally:
        _interrupt.FIRED.clear()
