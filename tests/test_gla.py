"""GLA loop: design on a reduced model, closed loops with the ROM, the full linear and the
full nonlinear wing (coarse 12-element Patil wing, 20 m/s, 1 deg, no gravity)."""

from __future__ import annotations

import warnings

import control as ct
import numpy as np
import pytest

from casgla.aircraft import load_aircraft
from casgla.control import LMI, Riccati, hinf_norm
from casgla.gla import (
    design,
    metrics,
    modal_model,
    rom_closed_loop,
    simulate_linear,
    simulate_rom,
)
from casgla.gla.nonlinear import NonlinearLoop
from casgla.gust import GustField, OneMinusCosine
from casgla.system import build_system

U = 20.0


@pytest.fixture(scope="module")
def wing():
    ac = load_aircraft("patil_wing", elements_scale=0.25)
    system = build_system(ac)
    eq = system.equilibrium(speed=U, rho=0.0889, aoa=np.deg2rad(1.0), gravity=0.0)
    lin = system.linearise(eq)
    rom = modal_model(lin, n_structural=4, n_gust=2)
    d = design(rom, surface="flap", surface_names=ac.aero.surface_names,
               method=Riccati(regularise=1e-4))
    return ac, system, eq, lin, rom, d


def _gust(system, amplitude, t0=0.2):
    g = OneMinusCosine.from_duration(duration=4.0, speed=U, amplitude=amplitude)
    return GustField(g, U, system.strip_le_x, t0=t0, x_ref=float(np.min(system.strip_le_x)))


def test_rom_closed_loop_norm_equals_verified_gamma(wing):
    _, _, _, _, rom, d = wing
    # verified γ within the verification tolerance of the reported one (docs/control.md 5)
    assert d.gamma <= d.controller.gamma_reported * (1 + 1e-3)
    # the same norm from our own interconnection: gust = uniform on the strips,
    # z = [tip_z; Kc u]; the Riccati design is verified on its regularised plant, so on
    # the given plant its norm can only be lower (a sub-block), and it is the recorded one
    loop = rom_closed_loop(d, rom)
    b = np.asarray(loop.B) @ d.gust_shape[:, None]
    names = list(loop.output_labels)
    c = np.vstack([np.asarray(loop.C)[names.index("tip_z")],
                   d.Kc * np.asarray(loop.C)[names.index("delta_ddot")]])
    nrm = hinf_norm(ct.ss(loop.A, b, c, np.zeros((2, 1)))).value
    given = d.controller.diagnostics["gamma_on_given_plant"]
    # both are bisection norms with a 1e-7 bracket: 1e-6 covers two of them
    assert nrm == pytest.approx(given, rel=1e-6)
    assert nrm <= d.gamma * (1 + 1e-6)


def test_lmi_design_norm_equals_gamma(wing):
    *_, lin, _, _ = wing
    rom = modal_model(lin, n_structural=2, n_gust=1)
    d = design(rom, surface=0, method=LMI())
    loop = rom_closed_loop(d, rom)
    b = np.asarray(loop.B) @ d.gust_shape[:, None]
    names = list(loop.output_labels)
    c = np.vstack([np.asarray(loop.C)[names.index("tip_z")],
                   np.asarray(loop.C)[names.index("delta_ddot")]])
    nrm = hinf_norm(ct.ss(loop.A, b, c, np.zeros((2, 1)))).value
    assert nrm == pytest.approx(d.gamma, rel=1e-6)


def test_rom_loop_matches_python_control_interconnection(wing):
    _, model, _, _, rom, d = wing
    ns = rom.Bg.shape[1]
    s = d.surface
    B = np.hstack([rom.Bc[:, [s]], rom.Bc1[:, [s]], rom.Bc2[:, [s]], rom.Bg])
    plant = ct.ss(rom.A, B, rom.C, np.zeros((rom.C.shape[0], B.shape[1])),
                  inputs=["delta", "delta_dot", "delta_ddot"] + [f"w{i}" for i in range(ns)],
                  outputs=list(rom.output_names), name="rom")
    act = ct.ss([[0, 1], [0, 0]], [[0], [1]], np.eye(2), np.zeros((2, 1)),
                inputs=["delta_ddot"], outputs=["delta", "delta_dot"], name="act")
    K = d.controller.system
    Kn = ct.ss(K.A, K.B, K.C, K.D, inputs=["tip_z"], outputs=["delta_ddot"], name="K")
    sys = ct.interconnect([plant, act, Kn], inplist=[f"w{i}" for i in range(ns)],
                          outlist=["tip_z", "delta"])
    t = np.linspace(0.0, 6.0, 601)
    f = _gust(model, 0.1)
    w = f.velocity(t).T
    ref = ct.forced_response(sys, t, w)
    mine = simulate_rom(d, rom, t, gust=f)
    # both integrate the same LTI with a linearly interpolated input (matrix exponential):
    # only round-off separates them
    scale = np.max(np.abs(ref.outputs[0]))
    assert np.max(np.abs(mine.tip_z - ref.outputs[0])) < 1e-8 * scale
    assert np.max(np.abs(mine.delta - ref.outputs[1])) < 1e-8 * np.max(np.abs(ref.outputs[1]))


def test_full_linear_bdf2_converges_at_second_order(wing):
    _, model, _, lin, _, d = wing
    t = np.linspace(0.0, 3.0, 151)
    f = _gust(model, 0.1)
    tips = [simulate_linear(d, lin, t, gust=f, substeps=k).tip_z for k in (1, 2, 4, 8)]
    e = [np.max(np.abs(a - tips[-1])) for a in tips[:-1]]
    # Richardson: errors against the finest run fall by 4 per halving for order 2;
    # (e1 - e2)/(e2 - e3) is the clean ratio 2^p; 3 < ratio < 5 brackets p = 2
    ratio = (e[0] - e[1]) / (e[1] - e[2])
    assert 3.0 < ratio < 5.0


@pytest.fixture(scope="module")
def loop(wing):
    _, system, eq, _, _, d = wing
    t = np.arange(0.0, 6.0 + 1e-9, 0.01)
    f = _gust(system, 0.05)
    nl = NonlinearLoop(system, eq, order=d.controller.order, measurement="tip_z",
                       surface=d.surface, rtol=1e-6, atol=1e-8)
    return t, f, nl


def test_nonlinear_closed_loop_without_gust_stays_at_trim(wing, loop):
    _, _, _, _, _, d = wing
    t = np.linspace(0.0, 1.0, 11)
    _, _, nl = loop
    r, o = nl.run(t, d), nl.run(t, None)
    # the equilibrium is exact only to the round-off floor of its stiff axial/shear rows
    # (residual ~3e-4 N with EA = GA = 1e9 N): the open loop drifts by a few micrometres
    # in 1 s (measured 4e-6 m). With the controller it must not drift more, and the flap
    # stays at ~1e-7 rad (the response of a ~1e-2 m gust is 1e4 times larger)
    assert np.max(np.abs(o.tip_z)) < 1e-5
    # (the assembled residual is exact at the trim: both drift at round-off, ~1e-16 m)
    assert np.max(np.abs(r.tip_z)) <= max(np.max(np.abs(o.tip_z)) * 1.01, 1e-12)
    assert np.max(np.abs(r.delta)) < 1e-6
    assert np.max(np.abs(r.root_moment)) < 1e-2


def test_small_gust_nonlinear_matches_full_linear(wing, loop):
    _, _, _, lin, _, d = wing
    t, f, nl = loop
    from casgla.hinge import linear_hinge_moments

    hinge = linear_hinge_moments(nl.system, nl.eq, lin)
    r_nl = nl.run(t, d, gust=f)
    r_lin = simulate_linear(d, lin, t, gust=f, substeps=5, hinge=hinge)
    o_nl = nl.run(t, None, gust=f)
    o_lin = simulate_linear(d, lin, t, gust=f, closed=False, substeps=5, hinge=hinge)
    # a 0.05 m/s gust (0.25 % of U) moves the tip by a few cm: nonlinear terms are
    # ~1e-3 of the response; IDAS (rtol 1e-6) and BDF2 (h = 2 ms) add ~3e-3 (measured
    # 2e-3..4e-3 at 0.01 m/s, where nonlinearity is negligible). 2 % bounds both with margin
    for a, b in ((r_nl, r_lin), (o_nl, o_lin)):
        s = np.max(np.abs(b.tip_z))
        assert np.max(np.abs(a.tip_z - b.tip_z)) < 0.02 * s
    s = np.max(np.abs(r_lin.delta))
    assert np.max(np.abs(r_nl.delta - r_lin.delta)) < 0.02 * s
    # the hinge moment (strip sum with consistent accelerations) against its exact
    # linearisation along the same loops: the same 2 % budget
    for a, b in ((r_nl, r_lin), (o_nl, o_lin)):
        h_nl, h_lin = a.outputs["hinge_moment"], b.outputs["hinge_moment"]
        s = np.max(np.abs(h_lin))
        assert s > 0 and np.max(np.abs(h_nl - h_lin)) < 0.02 * s
    m = metrics(o_nl, r_nl, gamma=d.gamma)
    assert m.hinge_moment_max == pytest.approx(np.max(np.abs(r_nl.outputs["hinge_moment"])))
    assert m.tip_peak_reduction > 0.1  # the controller does alleviate


def test_nonlinear_hinge_moment_from_idas_accelerations(wing, loop):
    """The loop's hinge moments use IDAS's accelerations; recomputed with the consistent
    accelerations of each output state (one sparse solve per sample) they agree to the
    integration accuracy."""
    from casgla.hinge import hinge_moment_series

    _, _, _, _, _, d = wing
    t, f, nl = loop
    t = t[:201]
    r = nl.run(t, d, gust=f)
    p = nl._params(d, f, None, None, None, None)
    lay = nl.system.assembled.layout
    X0 = np.concatenate([nl.eq.x, np.zeros(2 + nl.order)])
    z0 = nl.system.assembled.consistent_z(nl.eq.x, nl.eq.u, np.zeros(lay.n_strips),
                                          nl.eq.par)
    res = nl._idas.run(t, X0, z0, p)
    uu, ww = nl._inputs.map(t.size)(t, res.x.T, np.repeat(p[:, None], t.size, axis=1))
    H = hinge_moment_series(nl.system, nl.eq.par, res.x[:, :lay.n_x], np.asarray(uu).T,
                            np.asarray(ww).T)[:, d.surface]
    h = r.outputs["hinge_moment"] + H[0]
    # IDAS solves the algebraic equation to its Newton tolerance at its steps and
    # interpolates between them; the accelerations enter the hinge moment through the
    # apparent mass only. The difference is integration error: measured on this wing
    # 1.4e-3 of the increment's peak at rtol 1e-5 and 2.3e-4 at rtol 1e-6 (it falls with
    # the tolerance). 1e-3 at rtol 1e-6 is a 4x margin, far below the 2 % budget above
    s = np.max(np.abs(H - H[0]))
    assert s > 0 and np.max(np.abs(h - H)) < 1e-3 * s
    with pytest.raises(ValueError, match="Z: need shape"):
        hinge_moment_series(nl.system, nl.eq.par, res.x[:2, :lay.n_x], np.asarray(uu).T[:2],
                            np.asarray(ww).T[:2], Z=np.zeros((2, 1)))


def test_loop_dae_jacobian_matches_central_differences(wing, loop):
    """IDAS differentiates the loop's DAE through its own Jacobian (the chain rule through
    the model's assembled one, casgla.dae.wrapped_dae): it must be the derivative of the
    residual, controller and actuator rows included."""
    import casadi as ca

    _, _, _, _, _, d = wing
    t, f, nl = loop
    e = nl._idas._expressions()
    xz = ca.vertcat(e["x"], e["z"])
    F = ca.vertcat(e["ode"], e["alg"])
    args = [e["t"], e["x"], e["z"], e["p"]]
    fun = ca.Function("F", args, [F])
    jac = ca.Function("J", args, [ca.jacobian(F, xz)])
    lay = nl.system.assembled.layout
    p = nl._params(d, f, None, None, None, None)
    rng = np.random.default_rng(3)
    nX = e["x"].numel()
    x = np.concatenate([nl.eq.x, np.zeros(nX - lay.n_x)]) + 1e-3 * rng.standard_normal(nX)
    z = 0.1 * rng.standard_normal(lay.n_z)
    J = np.asarray(jac(0.5, x, z, p).full())
    # central differences, h ~ eps^(1/3) relative to the unit direction: truncation and
    # rounding both ~1e-10 of the directional derivative (measured ~1e-8 on the UAV,
    # whose stiff rows reach 1e9); 1e-6 leaves two orders of margin and would catch any
    # missing block (a dropped controller or actuator column is O(1))
    h = np.finfo(float).eps ** (1 / 3)
    for _ in range(3):
        v = rng.standard_normal(nX + lay.n_z)
        v /= np.linalg.norm(v)
        dx, dz = v[:nX], v[nX:]
        fd = (np.asarray(fun(0.5, x + h * dx, z + h * dz, p)).ravel()
              - np.asarray(fun(0.5, x - h * dx, z - h * dz, p)).ravel()) / (2 * h)
        assert np.linalg.norm(J @ v - fd) <= 1e-6 * np.linalg.norm(fd)


def test_nonlinear_flap_limits_are_respected(wing, loop):
    _, _, _, _, _, d = wing
    t, f, nl = loop
    free = nl.run(t, d, gust=f)
    dmax = 0.5 * np.max(np.abs(free.delta))
    rmax = 0.5 * np.max(np.abs(free.delta_dot))
    lim = nl.run(t, d, gust=f, delta_max=dmax, rate_max=rmax)
    # the smooth limiter approaches a limit asymptotically: only the integration error
    # (rtol 1e-6) can cross it; 1e-3 relative is a wide margin
    assert np.max(np.abs(lim.delta)) <= dmax * (1 + 1e-3)
    assert np.max(np.abs(lim.delta_dot)) <= rmax * (1 + 1e-3)
    # and the limits were active: the unlimited loop needs twice the limit, and the
    # limiter (N = 8) lets the flap come close to it
    assert np.max(np.abs(lim.delta)) > 0.85 * dmax
    assert np.max(np.abs(lim.delta_dot)) > 0.85 * rmax


def test_limiter_releases_the_stop_when_the_command_reverses():
    """The limiter alone under a command that pushes the flap into its stop, then reverses.
    The old form scaled the rate state's derivative by the stop factor too: at the stop the
    rate froze with its outward sign and the flap never left, whatever the command."""
    import casadi as ca

    from casgla.gla.nonlinear import actuator

    dmax, u0, k_stop = 0.1, 1.0, 50.0
    x = ca.SX.sym("x", 2)
    t = ca.SX.sym("t")
    u = ca.if_else(t < 1.0, u0, -u0)
    d_rate, d_acc, _ = actuator(x[0], x[1], u, dmax, 1e30, k_stop)
    F = ca.integrator("act", "cvodes", {"x": x, "t": t, "ode": ca.vertcat(d_rate, d_acc)},
                      0.0, np.linspace(0.01, 2.5, 250).tolist(), {"abstol": 1e-10,
                                                                    "reltol": 1e-8})
    X = np.asarray(F(x0=[0.0, 0.0])["xf"])
    delta = X[0]
    tt = np.linspace(0.01, 2.5, 250)
    assert delta.max() <= dmax * (1 + 1e-6)  # never through the stop
    assert delta[tt < 1.0].max() > 0.9 * dmax  # pushed against it (free: 0.5 u0 = 0.5 rad)
    # after the reversal the flap comes off the stop like a free double integrator would
    # from rest there: delta = dmax - u0 (t - 1)^2 / 2 reaches 0 at t = 1.45 s
    assert delta[tt > 1.6].max() < 0.0
    assert X[1][tt > 1.2].max() < 0.0  # the rate reversed


def _windup_run(L, t_rev=2.0, t_end=6.0):
    """An integrating controller ``x_K' = y + L (a φ_a - u)``, ``u = x_K``, under a drive
    ``y = 1`` that pushes the flap into its stop and reverses at ``t_rev``."""
    import casadi as ca

    from casgla.gla.nonlinear import actuator

    dmax = 0.1
    x = ca.SX.sym("x", 3)
    t = ca.SX.sym("t")
    y = ca.if_else(t < t_rev, 1.0, -1.0)
    d_rate, d_acc, _, passed = actuator(x[0], x[1], x[2], dmax, 1e30, 50.0, passed=True)
    tt = np.linspace(0.01, t_end, 600)
    F = ca.integrator("aw", "cvodes", {"x": x, "t": t, "ode": ca.vertcat(
        d_rate, d_acc, y + L * (passed - x[2]))}, 0.0, tt.tolist(),
        {"abstol": 1e-10, "reltol": 1e-8})
    return tt, np.asarray(F(x0=[0.0, 0.0, 0.0])["xf"]), dmax


def test_antiwindup_stops_the_controller_integrating_at_the_stop():
    """The observer anti-windup of the nonlinear loop on the limiter alone: at the stop the
    limiter passes (almost) nothing, so the controller state settles at u = 1/L instead of
    growing like t, and the flap leaves the stop as soon as the drive reverses. Free double
    integrator from rest at the stop: without anti-windup u = 4 - t turns inwards at 4 s
    and the flap reaches 0.5 δ_max at 4 + 0.3^(1/3) = 4.67 s; with it u' = -1 - L u at the
    stop turns u inwards at 2 + ln 2 / L = 2.07 s and the flap is there at 2.74 s."""
    L = 10.0
    tt, plain, dmax = _windup_run(0.0)
    _, aw, _ = _windup_run(L)
    for X in (plain, aw):
        assert X[0].max() <= dmax * (1 + 1e-6)
    before = (tt > 1.5) & (tt < 2.0)
    assert np.allclose(plain[2][before], tt[before], rtol=1e-6)  # winds up
    # with anti-windup the controller holds u = 1/(L (1 - φ_a)), φ_a = 1 - (δ/δ_max)^8 the
    # part the limiter still passes (the flap creeps into its stop: 0.98 δ_max here): a
    # quasi-steady state as the push ends (x_K' ~ 5e-3 1/s against terms of 1): 1 %
    end = (tt > 1.9) & (tt < 2.0)
    assert np.allclose(aw[2][end], 1.0 / (L * (aw[0][end] / dmax) ** 8), rtol=1e-2)
    assert aw[2][before].max() < 0.15 < 1.5 < plain[2][before].min()

    def leaves(X):
        return tt[np.flatnonzero((tt > 2.0) & (X[0] < 0.5 * dmax))[0]]

    # 0.05 s: the output grid (0.01 s) and the flap starting just inside its stop
    assert leaves(aw) == pytest.approx(2.0 + np.log(2.0) / L + 0.3 ** (1 / 3), abs=0.05)
    assert leaves(plain) == pytest.approx(4.0 + 0.3 ** (1 / 3), abs=0.05)


def test_nonlinear_antiwindup_is_inert_without_limits(wing, loop):
    """With no limit the limiter passes the command unchanged (a φ_a = u exactly), so the
    anti-windup term is zero: the response is the plain loop's (1e-9 of the peak is far
    below the integration tolerance, rtol 1e-6, that any real effect would exceed)."""
    from casgla.control import observer_antiwindup

    _, _, _, _, _, d = wing
    t, f, nl = loop
    L = observer_antiwindup(d.controller.system, weight=1e3)
    a = nl.run(t, d, gust=f, hinge=False)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        b = nl.run(t, d, gust=f, hinge=False, antiwindup=L)
    # an observer about as fast as the controller is not warned about ...
    assert not [w for w in seen if "antiwindup" in str(w.message)]
    peak = np.max(np.abs(a.tip_z))
    assert np.max(np.abs(a.tip_z - b.tip_z)) <= 1e-9 * peak
    # ... the default one, ~100 times faster than the controller, is
    with pytest.warns(UserWarning, match="max_pole"):
        nl.run(t[:6], d, gust=f, hinge=False,
               antiwindup=observer_antiwindup(d.controller.system))
    with pytest.raises(ValueError, match="antiwindup"):
        nl.run(t, d, gust=f, antiwindup=L[:-1])
    with pytest.raises(ValueError, match="antiwindup"):
        nl.run(t, None, gust=f, antiwindup=L)


def test_flap_leaves_its_limit_and_the_loop_returns_to_trim(wing, loop):
    """The issue's case: limits at half the unconstrained peaks, 12 s. With the old limiter
    the flap sat at -delta_max from 3.5 s to the end and the tip drifted to -5.3 cm. Now the
    flap leaves the stop and the loop comes back to the equilibrium (measured: tip 6 % of
    its peak and flap 7 % of its limit at 12 s, still decaying with the controller's slowest
    pole, -0.26 1/s)."""
    _, _, _, _, _, d = wing
    _, f, nl = loop
    t = np.arange(0.0, 12.0 + 1e-9, 0.01)
    free = nl.run(t, d, gust=f)
    dmax = 0.5 * np.max(np.abs(free.delta))
    rmax = 0.5 * np.max(np.abs(free.delta_dot))
    lim = nl.run(t, d, gust=f, delta_max=dmax, rate_max=rmax)
    at_limit = np.abs(lim.delta) > 0.8 * dmax
    assert at_limit.any()
    last = lim.t[np.flatnonzero(at_limit)[-1]]
    assert last < 6.0  # no visit of the stop after the gust (it ends at 4.2 s)
    assert (np.sign(lim.delta[lim.t > last]) != np.sign(lim.delta[at_limit][-1])).any()
    peak = np.max(np.abs(lim.tip_z))
    assert np.abs(lim.tip_z[-1]) < 0.15 * peak
    assert np.abs(lim.delta[-1]) < 0.2 * dmax
    assert np.all(np.abs(np.diff(np.abs(lim.tip_z[lim.t > 9.0]))) < 1e-3 * peak)  # settling


def test_limited_nonlinear_loop_matches_the_saturating_linear_loop(wing):
    """The nonlinear loop with a magnitude limit against the linear closed loop with a hard
    limit (casgla.control.simulate_saturated, exact event location), on an accurate ROM
    (tip within 0.5 % of the nonlinear model unlimited). The smooth limiter differs from the
    hard one within ~30 % below the limit (N = 8): 15 % of the tip peak and 20 % of the limit
    bound the difference (measured 6 % and 10 %)."""
    from casgla.control.simulate import simulate_saturated
    from casgla.gla.pipeline import rom_for

    ac, system, eq, lin, _, _ = wing
    rom, _, _ = rom_for(system, eq, lin)
    d = design(rom, surface="flap", surface_names=ac.aero.surface_names,
               method=Riccati(regularise=1e-4))
    f = _gust(system, 0.05)
    nl = NonlinearLoop(system, eq, order=d.controller.order, measurement="tip_z",
                       surface=d.surface, rtol=1e-6, atol=1e-8)
    t = np.arange(0.0, 8.0 + 1e-9, 0.01)
    free = nl.run(t, d, gust=f)
    assert np.max(np.abs(simulate_rom(d, rom, t, gust=f).tip_z - free.tip_z)) < 0.01 * \
        np.max(np.abs(free.tip_z))
    dmax = 0.5 * np.max(np.abs(free.delta))
    lim = nl.run(t, d, gust=f, delta_max=dmax)
    wt = f.velocity(t)[:, 0]  # every strip of the unswept wing meets the gust at once
    sat = simulate_saturated(d.plant, d.controller.system,
                             {"w_g": lambda tt: float(np.interp(tt, t, wt))},
                             t_final=float(t[-1]), rtol=1e-8, atol=1e-10, delta_max=dmax,
                             n_samples=t.size)
    tip_sat = sat[d.measurement_name]
    peak = np.max(np.abs(tip_sat))
    assert np.max(np.abs(lim.tip_z - tip_sat)) < 0.15 * peak
    assert np.max(np.abs(lim.delta - sat.delta)) < 0.2 * dmax


@pytest.mark.parametrize("kw, match", [
    ({"Kc": 0.0}, "Kc"), ({"Kc": -1.0}, "Kc"), ({"Kc": float("nan")}, "Kc"),
    ({"surface": "aileron"}, "surface"), ({"surface": 3}, "surface"),
    ({"measurement": "tip_x"}, "measurement"), ({"performance": ("nope",)}, "performance"),
    ({"gust_shape": np.ones(2)}, "gust_shape"),
])
def test_bad_input_raises_value_error(wing, kw, match):
    ac, _, _, _, rom, _ = wing
    args = {"surface": "flap", "surface_names": ac.aero.surface_names,
            "method": Riccati(regularise=1e-4)} | kw
    with pytest.raises(ValueError, match=match):
        design(rom, **args)


def test_surface_by_name_needs_names(wing):
    *_, rom, _ = wing
    with pytest.raises(ValueError, match="surface"):
        design(rom, surface="flap")


def test_design_save_load_round_trip(wing, tmp_path):
    *_, rom, d = wing
    d.save(tmp_path / "d")
    e = type(d).load(tmp_path / "d")
    assert e.gamma == d.gamma and e.Kc == d.Kc and e.method == d.method
    assert e.surface == d.surface and e.measurement == d.measurement
    for a, b in zip(e.matrices(), d.matrices(), strict=True):
        assert np.array_equal(a, b)
    t = np.linspace(0.0, 2.0, 101)
    assert np.array_equal(simulate_rom(e, rom, t, gust=None).tip_z,
                          simulate_rom(d, rom, t, gust=None).tip_z)


def test_hinge_limit_bad_input_and_rom_hinge_output(wing):
    from casgla.control import ConstrainedLMI
    from casgla.gla.design import hinge_plant_row
    from casgla.hinge import linear_hinge_moments

    ac, system, eq, lin, rom, d = wing
    h = linear_hinge_moments(system, eq, lin).project(rom.V)
    base = {"surface": "flap", "surface_names": ac.aero.surface_names}
    cons = ConstrainedLMI(delta_max=0.1, rate_max=1.0, gust_energy=1.0)
    with pytest.raises(ValueError, match="hinge_max"):
        design(rom, **base, method=cons, hinge=h, hinge_max=-1.0)
    with pytest.raises(ValueError, match="hinge"):
        design(rom, **base, method=cons, hinge_max=1.0)
    with pytest.raises(ValueError, match="limit strategy"):
        design(rom, **base, method=Riccati(regularise=1e-4), hinge=h, hinge_max=1.0)
    # the hinge row of the design plant reproduces the ROM loop's hinge output
    c, dd = hinge_plant_row(d.plant, h, d.surface, speed=eq.speed)
    assert c.shape == (d.plant.n_states,) and dd.shape == (1,)
    t = np.linspace(0.0, 3.0, 301)
    r = simulate_rom(d, rom, t, gust=_gust(system, 0.05), hinge=h)
    assert np.max(np.abs(r.outputs["hinge_moment"])) > 0
