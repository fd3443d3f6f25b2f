"""Flap magnitude/rate limits: multi-objective LMI, weighted design, saturating simulation."""

import warnings

import control as ct
import numpy as np
import pytest

from casgla.control import (
    LMI,
    ConstrainedLMI,
    Riccati,
    SynthesisError,
    WeightedLimits,
    closed_loop,
    one_minus_cosine,
    one_minus_cosine_energy,
    plant_from_matrices,
    simulate_saturated,
    synthesise,
    worst_case_peak,
    worst_peaks,
)
from casgla.control import benchmarks as bm

PEAK, DURATION, START = 1.0, 2.0, 0.5  # 1-cos gust: 1 m/s over 2 s
ENERGY = one_minus_cosine_energy(PEAK, DURATION)
GUST = {"w_g": one_minus_cosine(PEAK, DURATION, START)}
SIM = dict(t_final=8.0, rtol=1e-8, atol=1e-11)


@pytest.fixture(scope="module")
def designs():
    P = bm.aeroelastic_modal_plant(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        K0 = synthesise(P, LMI())
        lin0 = simulate_saturated(P, K0.system, GUST, **SIM)
        # limits: the unconstrained design's 1-cos peaks, the rate halved (binding)
        dmax, rmax = 1.5 * lin0.peak_delta, 0.5 * lin0.peak_rate
        K1 = synthesise(P, ConstrainedLMI(delta_max=dmax, rate_max=rmax, gust_energy=ENERGY))
    return P, K0, K1, lin0, dmax, rmax


def test_one_minus_cosine_energy():
    # ∫ w² dt = 3 U² T / 8 (closed form) against a fine trapezoid rule
    t = np.linspace(0.0, 3.0, 300001)
    w = np.array([GUST["w_g"](x) for x in t])
    assert abs(np.trapezoid(w * w, t) / ENERGY - 1.0) < 1e-8


def test_constrained_design_meets_limits(designs):
    P, K0, K1, lin0, dmax, rmax = designs
    rep = {r.state: r for r in K1.diagnostics["limits"]}
    # exact (Gramian) worst-case peaks over all gusts of energy E are within the limits
    assert rep["delta"].worst_peak <= dmax * (1 + 1e-3)
    assert rep["delta_dot"].worst_peak <= rmax * (1 + 1e-3)
    assert "delta_dot" in K1.diagnostics["active_limits"]
    peaks = worst_peaks(P, K1.system, ["delta", "delta_dot"], ["w_g"], ENERGY)
    np.testing.assert_allclose(peaks, [rep["delta"].worst_peak, rep["delta_dot"].worst_peak])
    # the limits cost performance: γ can only grow
    assert K1.gamma_optimal >= K0.gamma_optimal * (1 - 1e-4)
    assert abs(K1.gamma_verified / K1.gamma_reported - 1.0) < 2e-3


def test_saturating_simulation_never_exceeds_limits(designs):
    P, K0, K1, lin0, dmax, rmax = designs
    # unconstrained controller: its linear response breaks the rate limit, so the
    # saturating actuator must engage, and still holds the flap within both limits
    assert lin0.peak_rate > rmax
    sat0 = simulate_saturated(P, K0.system, GUST, delta_max=dmax, rate_max=rmax, **SIM)
    assert sat0.status == "ok" and sat0.n_events > 0
    assert sat0.peak_delta <= dmax * (1 + 1e-9) and sat0.peak_rate <= rmax * (1 + 1e-9)
    # constrained controller: the limits hold with the saturation never engaging
    sat1 = simulate_saturated(P, K1.system, GUST, delta_max=dmax, rate_max=rmax, **SIM)
    assert sat1.status == "ok" and sat1.n_events == 0
    assert sat1.peak_delta <= dmax and sat1.peak_rate <= rmax
    assert np.max(np.abs(sat1["z_tip"])) > 0.0


def test_unsaturated_simulation_matches_linear_response():
    # without limits the hybrid integrator is the plain closed loop F_l(P, K)
    P = bm.aeroelastic_modal_plant(1, n_modes=1, n_gust=1)
    K = ct.ss([[-2.0]], [[1.0]], [[-0.5]], [[-0.1]], inputs=["y_tip"], outputs=["delta_ddot"])
    sim = simulate_saturated(P, K, GUST, t_final=4.0, rtol=1e-10, atol=1e-12)
    L = closed_loop(P, K, z=["z_tip"])
    w = np.array([GUST["w_g"](x) for x in sim.t])
    ztip = np.ravel(ct.forced_response(L, sim.t, w).outputs)
    # lsim (matrix exponential, linear interpolation of w between 2001 samples) vs the
    # adaptive integrator: agreement to 1e-5 of the peak
    assert np.max(np.abs(sim["z_tip"] - ztip)) < 1e-5 * np.max(np.abs(ztip))


def test_infeasible_limits_raise():
    P = bm.aeroelastic_modal_plant(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        with pytest.raises(SynthesisError, match="constrained-lmi"):
            synthesise(P, ConstrainedLMI(delta_max=1e-6, rate_max=1e-6, gust_energy=ENERGY))


@pytest.mark.slow
def test_weighted_limits_meet_rate_limit(designs):
    P, K0, K1, lin0, dmax, rmax = designs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        K = synthesise(P, WeightedLimits(delta_max=None, rate_max=rmax, gust_energy=ENERGY,
                                         max_iter=6))
    (rep,) = K.diagnostics["limits"]
    assert rep.worst_peak <= rmax
    assert K.diagnostics["gamma_unweighted"] >= K0.gamma_optimal * (1 - 1e-4)


@pytest.mark.parametrize("kw, match", [
    ({"delta_max": -1.0, "rate_max": 1.0, "gust_energy": 1.0}, r"delta_max \[rad\]"),
    ({"delta_max": None, "rate_max": None, "gust_energy": 1.0}, "delta_max"),
    ({"delta_max": 1.0, "rate_max": 1.0, "gust_energy": 0.0}, "gust_energy"),
])
def test_bad_limits(kw, match):
    with pytest.raises(ValueError, match=match):
        ConstrainedLMI(**kw)


def test_simulation_bad_inputs():
    P = bm.aeroelastic_modal_plant(1, n_modes=1, n_gust=1)
    K = ct.ss([], [], [], [[0.0]], inputs=["y_tip"], outputs=["delta_ddot"])
    with pytest.raises(ValueError, match="not an exogenous input"):
        simulate_saturated(P, K, {"gust": GUST["w_g"]}, **SIM)
    with pytest.raises(ValueError, match=r"t_final \[s\]"):
        simulate_saturated(P, K, GUST, t_final=-1.0, rtol=1e-6, atol=1e-9)
    with pytest.raises(ValueError, match=r"duration \[s\]"):
        one_minus_cosine(1.0, 0.0)


# --- exact energy-to-peak gain -------------------------------------------------------------
def _first_order(a, k, d21=0.0):
    # x' = -a x + w + u, z = x, y = x + d21 n; static u = k y
    w = [[1.0, 0.0]] if d21 else [[1.0]]
    P = plant_from_matrices([[-a]], w, [[1.0]], [[1.0]], [[1.0]], None, [[0.0]],
                            [[0.0, d21]] if d21 else [[0.0]],
                            w=["w", "n"] if d21 else ["w"])
    K = ct.ss([], [], [], [[k]], inputs=list(P.y), outputs=list(P.u))
    return P, K


def test_worst_case_peak_closed_form():
    # x' = -(a - k) x + w, e = x + 2u = (1 + 2k) x: W = 1/(2(a - k)), so the worst peak over
    # ∫ w² ≤ E is |1 + 2k| sqrt(E / (2 (a - k))) (Gramian in closed form)
    a, k, E = 3.0, -0.5, 0.7
    P, K = _first_order(a, k)
    g = worst_case_peak(P, K, [1.0], [2.0], energy=E)
    assert g == pytest.approx(abs(1 + 2 * k) * np.sqrt(E / (2 * (a - k))), rel=1e-12)
    # the state-only helper agrees with the row form
    np.testing.assert_allclose(worst_peaks(P, K, ["x_0"], ["w"], E),
                               [np.sqrt(E / (2 * (a - k)))], rtol=1e-12)


def test_worst_case_peak_attained_by_reversed_impulse_response():
    # the bound is attained: w*(t) = Bᵀ e^{Aᵀ(T-t)} cᵀ, scaled to energy E, drives e(T) to
    # the bound as T → ∞ (here T = 12 time constants: e^{-24} of the Gramian is left out)
    P = bm.aeroelastic_modal_plant(1, n_modes=1, n_gust=1)
    K = synthesise(P, Riccati()).system
    c = np.zeros(P.n_states)
    c[P.state_index("delta_dot")] = 1.0
    E = 0.5
    g = worst_case_peak(P, K, c, energy=E, gusts=["w_g"])
    L = closed_loop(P, K, w=["w_g"], z=["z_tip"])
    A, B = np.asarray(L.A), np.asarray(L.B)
    ce = np.concatenate([c, np.zeros(A.shape[0] - P.n_states)])
    T = 12.0 / min(abs(np.linalg.eigvals(A).real))
    s_ = np.linspace(0.0, T, 20001)
    # v(s) = Bᵀ e^{Aᵀ s} cᵀ: the impulse response of the adjoint (exact at the samples)
    v = np.ravel(ct.impulse_response(ct.ss(A.T, ce[:, None], B.T, 0.0), s_).outputs)
    w = v[::-1]                                   # w(t) = v(T - t)
    w *= np.sqrt(E / np.trapezoid(w * w, s_))
    x = ct.forced_response(ct.ss(A, B, ce[None, :], 0.0), s_, w).outputs
    # linear interpolation of w between 20001 samples: O(dt²) of the peak
    assert abs(np.ravel(x)[-1]) == pytest.approx(g, rel=1e-3)


def test_worst_case_peak_feedthrough_and_errors():
    P, K = _first_order(1.0, 0.5, d21=0.1)
    # u = k (x + 0.1 n) puts n straight into e = u: an L2 input gives an unbounded peak
    assert worst_case_peak(P, K, [0.0], [1.0], energy=1.0) == np.inf
    assert np.isfinite(worst_case_peak(P, K, [1.0], None, energy=1.0))
    with pytest.raises(ValueError, match="energy"):
        worst_case_peak(P, K, [1.0], energy=0.0)
    with pytest.raises(ValueError, match="c: a finite row over the 1 plant states"):
        worst_case_peak(P, K, [1.0, 2.0], energy=1.0)
    with pytest.raises(ValueError, match="d: a finite row over the 1 control inputs"):
        worst_case_peak(P, K, [1.0], [1.0, 2.0], energy=1.0)


# --- constrained design: generic peak outputs and a grid of limits ------------------------
def _hinge_row(P):
    # a hinge-moment-like output: flap angle, rate and acceleration (the control input)
    # and the first modal displacement, in one row
    c = np.zeros(P.n_states)
    c[P.state_index("delta")] = 2.0
    c[P.state_index("delta_dot")] = 0.3
    c[0] = 0.5
    return c, np.array([0.02])


@pytest.mark.parametrize("noise", [None, 1e-2])
def test_peak_outputs_hook_bounds_a_hinge_moment(designs, noise):
    P0, K0 = designs[0], designs[1]
    P = P0 if noise is None else bm.aeroelastic_modal_plant(0, noise=noise)
    c, d = _hinge_row(P)
    gusts = None if noise is None else ("w_g", "n_y_tip")  # with noise: d D̂ D21 = 0 imposed
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        Ku = K0 if noise is None else synthesise(P, LMI())
        # with sensor noise the unconstrained controller feeds the noise through Dk into
        # δ̈ and so into the output (infinite peak); the state part sets the bound there
        free = worst_case_peak(P, Ku.system, c, None if noise else d, energy=ENERGY,
                               gusts=gusts)
        if noise:
            assert worst_case_peak(P, Ku.system, c, d, energy=ENERGY, gusts=gusts) == np.inf
        bound = 0.5 * free
        K = synthesise(P, ConstrainedLMI(delta_max=None, rate_max=None, gust_energy=ENERGY,
                                         gusts=gusts, peak_outputs={"hinge": (c, d, bound)}))
    (rep,) = K.diagnostics["limits"]
    assert rep.state == "hinge"
    peak = worst_case_peak(P, K.system, c, d, energy=ENERGY, gusts=gusts)
    assert peak == pytest.approx(rep.worst_peak, rel=1e-9)
    assert peak <= bound * (1 + 1e-3)          # the check's own tolerance
    assert rep.slack == pytest.approx(1.0 - peak / bound)
    assert K.gamma_optimal >= Ku.gamma_optimal * (1 - 1e-4)


def test_peak_outputs_bad_input():
    with pytest.raises(ValueError, match=r"peak_outputs\['h'\]"):
        ConstrainedLMI(delta_max=None, rate_max=None, gust_energy=1.0,
                       peak_outputs={"h": ([1.0], None)})
    with pytest.raises(ValueError, match=r"peak_outputs\['h'\] bound"):
        ConstrainedLMI(delta_max=None, rate_max=None, gust_energy=1.0,
                       peak_outputs={"h": ([1.0], None, -1.0)})
    P = bm.aeroelastic_modal_plant(0)
    with pytest.raises(ValueError, match=r"peak_outputs\['h'\] c"):
        ConstrainedLMI(delta_max=None, rate_max=None, gust_energy=1.0,
                       peak_outputs={"h": ([1.0], None, 1.0)}).design(P)


def _grid_designs(seed, factors):
    P = bm.aeroelastic_modal_plant(seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        K0 = synthesise(P, LMI())
        p0 = worst_peaks(P, K0.system, ["delta", "delta_dot"], ["w_g"], ENERGY)
        out = {}
        for fd, fr in factors:
            lim = (fd * p0[0], fr * p0[1])
            K = synthesise(P, ConstrainedLMI(delta_max=lim[0], rate_max=lim[1],
                                             gust_energy=ENERGY, gusts=("w_g",)))
            out[(fd, fr)] = (K, lim)
    return P, K0, out


def _check_grid(P, K0, out):
    for (fd, fr), (K, lim) in out.items():
        pk = worst_peaks(P, K.system, ["delta", "delta_dot"], ["w_g"], ENERGY)
        assert np.all(pk <= np.array(lim) * (1 + 1e-3)), (fd, fr, pk, lim)
        assert K.gamma_optimal >= K0.gamma_optimal * (1 - 1e-4)
        assert abs(K.gamma_verified / K.gamma_reported - 1.0) < 1e-3
        # limits at least as loose as a unconstrained design's own peaks cost nothing
        if fd >= 1.0 and fr >= 1.0:
            assert K.gamma_verified <= K0.gamma_verified * (1 + 1e-3)


def test_constrained_grid_around_the_unconstrained_peaks():
    # the failing cases: limits from 3x to 0.5x of the unconstrained worst peaks,
    # δ at or below the unconstrained peak; every one must give a verified design
    P, K0, out = _grid_designs(0, [(3.0, 3.0), (1.0, 1.0), (1.0, 0.5), (0.5, 0.5)])
    _check_grid(P, K0, out)


def test_observer_antiwindup_gain_and_saturated_loop(designs):
    from casgla.control import observer_antiwindup

    P, K0, K1, lin0, dmax, rmax = designs
    L = observer_antiwindup(K0.system)
    Ak, Ck = np.asarray(K0.system.A), np.asarray(K0.system.C)
    # while limited the controller runs on A_K - L C_K: stable by construction
    assert np.all(np.linalg.eigvals(Ak - np.outer(L, Ck)).real < 0)
    # without an engaged limit the anti-windup term is zero: the same response
    free = simulate_saturated(P, K0.system, GUST, antiwindup=L, **SIM)
    np.testing.assert_allclose(free.delta, lin0.delta, rtol=0, atol=1e-6 * lin0.peak_delta)
    sat = simulate_saturated(P, K0.system, GUST, delta_max=dmax, rate_max=rmax, antiwindup=L,
                             **SIM)
    assert sat.status == "ok" and sat.n_events > 0
    assert sat.peak_delta <= dmax * (1 + 1e-9) and sat.peak_rate <= rmax * (1 + 1e-9)
    with pytest.raises(ValueError, match="antiwindup"):
        simulate_saturated(P, K0.system, GUST, antiwindup=np.ones(2), **SIM)
    with pytest.raises(ValueError, match="weight"):
        observer_antiwindup(K0.system, weight=0.0)


def test_constrained_time_budget_stops_the_relaxation(designs):
    # the fixture's design needs a relaxation step (2 attempts); a budget spent by the
    # first attempt keeps its verified controller, which still meets both limits, and says
    # where it stopped
    P, _, K1, _, dmax, rmax = designs
    assert len(K1.diagnostics["relaxation"]) >= 2 and K1.diagnostics["budget_stop"] is None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        K = synthesise(P, ConstrainedLMI(delta_max=dmax, rate_max=rmax, gust_energy=ENERGY,
                                         time_budget=1e-6))
    d = K.diagnostics
    assert len(d["relaxation"]) == 1 and "time budget" in d["budget_stop"]
    assert all(r.worst_peak <= r.limit for r in d["limits"])
    with pytest.raises(ValueError, match=r"time_budget \[s\]"):
        ConstrainedLMI(delta_max=dmax, rate_max=rmax, gust_energy=ENERGY, time_budget=0.0)


def test_observer_antiwindup_pole_cap(designs):
    from casgla.control import observer_antiwindup

    _, K0, *_ = designs
    Ak, Ck = np.asarray(K0.system.A), np.asarray(K0.system.C)

    def fastest(L):
        return np.max(np.abs(np.linalg.eigvals(Ak - np.outer(L, Ck))))

    own = np.max(np.abs(np.linalg.eigvals(Ak)))
    free = fastest(observer_antiwindup(K0.system))
    assert free > 3 * own  # the default observer is well faster than the controller
    cap = 2 * own
    L = observer_antiwindup(K0.system, max_pole=cap)
    # within the cap, and at it to the bisection's resolution (1e-3 in log weight moves the
    # poles by well under 1 %): the gentlest observer that is not needlessly slow
    assert cap * 0.99 <= fastest(L) <= cap
    assert np.all(np.linalg.eigvals(Ak - np.outer(L, Ck)).real < 0)
    # a cap the observer already meets changes nothing
    np.testing.assert_array_equal(observer_antiwindup(K0.system, max_pole=2 * free),
                                  observer_antiwindup(K0.system))
    # below the controller's own fastest pole no gain can do it
    with pytest.raises(ValueError, match=r"max_pole \[1/s\]"):
        observer_antiwindup(K0.system, max_pole=0.5 * own)


@pytest.mark.parametrize("seed, factors", [(1, [(1.0, 0.5), (0.5, 0.5)]), (2, [(1.0, 0.5)])])
def test_constrained_designs_on_the_plants_that_used_to_fail(seed, factors):
    # plants 1 and 2 of the family: every reconstruction's loop had a pole at ≈ -1e-5 rad/s
    # (not verifiably stable) and no design was found (docs/control.md); with the coarse
    # first pass and the Cholesky-factor Gramian both give verified designs that meet the
    # exact limits
    P, K0, out = _grid_designs(seed, factors)
    _check_grid(P, K0, out)
