"""Free-flying flexible aircraft: conservation, rigid-limit trim and modes, signs, Jacobians."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from casgla.flight import ThrustPoint, build_free_flight, stiffened
from casgla.flight.kinematics import quat_from_pitch, rotmat
from casgla.flight.modes import flight_modes, linearise_flight
from casgla.flight.trim import FlightTrimError, trim_flight
from casgla.validation.flight import (
    TEST_RHO,
    TEST_SPEED,
    flight_test_aircraft,
    momentum_case,
    rigid_trim_reference,
)


@pytest.fixture(scope="module")
def rigid():
    ac = stiffened(flight_test_aircraft(), 1e4)
    m = build_free_flight(ac, thrust=(ThrustPoint("engine", ac.root_node),))
    return ac, m, trim_flight(m, speed=TEST_SPEED, rho=TEST_RHO, trim_surface="elevator")


@pytest.fixture(scope="module")
def flexible():
    ac = flight_test_aircraft()
    m = build_free_flight(ac, thrust=(ThrustPoint("engine", ac.root_node),))
    return ac, m, trim_flight(m, speed=TEST_SPEED, rho=TEST_RHO, trim_surface="elevator")


@pytest.mark.slow
def test_free_free_conserves_momentum_energy_and_quaternion_norm():
    sim, m, st, d = momentum_case(20.0)
    # the structure flexes: strain energy changes by orders of magnitude above the drift
    U = [float(m.energy(x, st.qr, st.params)[1]) for x in sim.x]
    assert np.ptp(U) > 1e-3 * max(U)
    # acceptance (issue 5): momenta 1e-8 relative, energy 1e-4, quaternion norm 1e-9;
    # IDAS (BDF, rtol 1e-8) conserves them up to its tolerance, not exactly
    assert d["P"] < 1e-8
    assert d["H"] < 1e-8
    assert d["E"] < 1e-4
    assert d["quat"] < 1e-9


def test_rigid_trim_matches_closed_form(rigid):
    ac, m, tr = rigid
    th, de, T = rigid_trim_reference(ac, speed=TEST_SPEED, rho=TEST_RHO,
                                     thrust_node=ac.root_node, trim_surface="elevator")
    # 1 % (issue 5); the stiffened aircraft deflects ~1e-6 m, so the match is far closer
    assert tr.aoa == pytest.approx(th, rel=1e-2)
    assert tr.controls["elevator"] == pytest.approx(de, rel=1e-2)
    assert tr.thrust == pytest.approx(T, rel=1e-2)
    assert tr.residual_norm < 1e-6 * m.mass * 9.80665
    # lift = weight to first order: the body-z aero force balances m g cos(theta)
    z = np.zeros(m.n_z)
    Fa = np.asarray(m.loads(tr.x, z, tr.u, np.zeros(m.n_strips), tr.params, tr.qr)[0]).ravel()
    assert Fa[2] == pytest.approx(m.mass * tr.gravity * np.cos(tr.aoa), rel=1e-9)


def test_phugoid_period_and_short_period(rigid):
    _, m, tr = rigid
    fm = flight_modes(m, tr, max_frequency=60.0)
    k = fm.find("phugoid")
    lanchester = np.sqrt(2) * np.pi * tr.speed / tr.gravity
    # 10 % (issue 5): Lanchester neglects drag and the pitch-damping coupling
    assert fm.period[k] == pytest.approx(lanchester, rel=0.10)
    sp_ = fm.find("short period")
    assert fm.eigenvalues[sp_].real < 0
    assert fm.frequency[sp_] > 5 * fm.frequency[k]
    assert "Dutch roll" in fm.labels
    assert "quaternion norm" in fm.labels


def test_flexible_trim_deflects_and_has_elastic_modes(flexible, rigid):
    _, m, tr = flexible
    assert tr.tip_deflection > 1e-3  # lift bends the wing up
    assert tr.tip_deflection > 100 * abs(rigid[2].tip_deflection)
    fm = flight_modes(m, tr, max_frequency=80.0)
    assert any(lab.startswith("bending-out") for lab in fm.labels)
    assert fm.find("phugoid") >= 0
    # the gust modes are the Kuessner filter eigenvalues: the diagonal of A at the gust
    # states (each strip's -eps U_t / b, U_t its local chordwise speed)
    from casgla.rom import _filter_states

    filt = np.sort(fm.linear.A.diagonal()[_filter_states(fm.linear)])
    gust = [lam for lam, lab in zip(fm.eigenvalues, fm.labels, strict=True)
            if lab.startswith("Kuessner")]
    assert gust
    for lam in gust:
        assert np.min(np.abs(filt - lam)) <= 1e-8 * abs(lam)


def test_symmetric_flight_has_no_lateral_states_or_forces(flexible):
    ac, m, tr = flexible
    s = m.slices()
    assert tr.lateral_residual < 1e-8 * m.mass * tr.gravity
    assert np.allclose(tr.x[s["v"]][1], 0) and np.allclose(tr.x[s["w"]], 0)
    # mirrored nodes deflect alike: y-coordinates antisymmetric, z symmetric
    pos = tr.positions
    for i in range(ac.n_nodes):
        j = int(np.argmin(np.linalg.norm(ac.nodes - ac.nodes[i] * [1, -1, 1], axis=1)))
        assert np.allclose(pos[j], pos[i] * [1, -1, 1], atol=1e-10)
    Fa, Ma, _, _ = (np.asarray(v).ravel() for v in m.loads(tr.x, np.zeros(m.n_z), tr.u,
                                                           np.zeros(m.n_strips), tr.params,
                                                           tr.qr))
    assert abs(Fa[1]) < 1e-9 * Fa[2] and abs(Ma[0]) < 1e-9 * Fa[2] and abs(Ma[2]) < 1e-9 * Fa[2]


def _momentum_rates(m, tr, du):
    """Inertial dP/dt, dH/dt at the trim state with inputs ``tr.u + du``.

    A flexible structure first accelerates only the mass near a sudden load, so signs are
    checked on the rates of the total momenta (the resultant force and moment)."""
    u = tr.u + du
    z = m.consistent_z(tr.x, u, np.zeros(m.n_strips), tr.params, tr.qr)
    xs = ca.SX.sym("x", m.n_x)
    P, H = m.momentum(xs, tr.qr)
    ode, _ = m.dae(tr.x, z, u, np.zeros(m.n_strips), tr.params, tr.qr)
    f = ca.Function("r", [xs], [ca.jtimes(ca.vertcat(P, H), xs, ode)])
    r = np.asarray(f(tr.x)).ravel()
    return r[:3], r[3:]


def test_control_and_thrust_signs(rigid):
    _, m, tr = rigid
    dP0, dH0 = _momentum_rates(m, tr, 0.0)
    W = m.mass * tr.gravity
    # trimmed: forces and moments balance up to the trim tolerance (1e-9 of the weight)
    assert np.abs(dP0).max() < 1e-6 * W and np.abs(dH0).max() < 1e-6 * W
    du = np.zeros(m.n_u)
    du[0] = -0.02  # elevator trailing edge up: tail download, nose-up moment (+y)
    _, dH = _momentum_rates(m, tr, du)
    assert dH[1] - dH0[1] > 0
    du = np.zeros(m.n_u)
    du[-1] = 10.0  # 10 N more thrust along the body's forward axis (-x body)
    dP, _ = _momentum_rates(m, tr, du)
    fwd = rotmat(tr.x[m.slices()["quat"]]) @ [-1.0, 0.0, 0.0]
    # Newton: the momentum rate changes by the added force, plus the apparent-mass reaction
    # of the air to the sudden acceleration (pi rho b^2 per span, ~1e-4 of it here)
    assert np.allclose(dP - dP0, 10.0 * fwd, atol=1e-3 * 10.0)
    assert (dP - dP0)[0] < 0  # forward is -x inertial


def test_gravity_in_body_axes():
    ac = flight_test_aircraft(aero=False)
    m = build_free_flight(ac)
    th = 0.3
    x = m.x0(quat=quat_from_pitch(th))
    p = m.params(speed=1.0, rho=0.0, gravity=True)
    z = m.consistent_z(x, np.zeros(m.n_u), np.zeros(0), p, m.beam.identity_ref())
    g_body = rotmat(quat_from_pitch(th)).T @ [0, 0, -9.80665]
    # free fall: the whole aircraft accelerates with g, no rotation, no deformation
    assert np.allclose(z[m.n_q:m.n_q + 3], g_body, atol=1e-9)
    assert np.abs(z[m.n_q + 3:]).max() < 1e-9
    assert np.abs(z[:m.n_q]).max() < 1e-9


def test_dae_jacobian_matches_finite_differences(flexible):
    _, m, tr = flexible
    rng = np.random.default_rng(3)
    x = tr.x + 1e-3 * rng.standard_normal(m.n_x)
    z = 1e-2 * rng.standard_normal(m.n_z)
    u = tr.u + 1e-3 * rng.standard_normal(m.n_u)
    wg = 0.1 * rng.standard_normal(m.n_strips)
    xs, zs = ca.SX.sym("x", m.n_x), ca.SX.sym("z", m.n_z)
    ode, alg = m.dae(xs, zs, u, wg, tr.params, tr.qr)
    res = ca.vertcat(ode, alg)
    J = ca.Function("J", [xs, zs], [ca.jacobian(res, ca.vertcat(xs, zs))])
    F = ca.Function("F", [xs, zs], [res])
    Jn = np.asarray(J(x, z))
    d = rng.standard_normal(m.n_x + m.n_z)
    h = 1e-6
    fd = (np.asarray(F(x + h * d[:m.n_x], z + h * d[m.n_x:]))
          - np.asarray(F(x - h * d[:m.n_x], z - h * d[m.n_x:]))).ravel() / (2 * h)
    # central differences: O(h^2) truncation plus round-off of the stiff (EA) rows
    assert np.allclose(Jn @ d, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_linear_model_fields(flexible):
    _, m, tr = flexible
    lin = linearise_flight(m, tr)
    assert lin.E.shape == lin.A.shape == (m.n_x, m.n_x)
    assert lin.Bc.shape == (m.n_x, m.n_surfaces) and lin.Bg.shape == (m.n_x, m.n_strips)
    assert lin.C.shape == (len(lin.output_names), m.n_x)


def test_trim_tangent_matches_finite_differences(flexible):
    """The continuation tangent d(AoA, delta)/d load equals central differences of trims at
    load factors 1 +- h (h = 1e-3: the O(h^2) error is ~1e-6 relative on this aircraft,
    whose AoA is close to linear in the load; the trims are solved to 1e-9 W)."""
    _, m, tr = flexible
    tr2 = trim_flight(m, speed=TEST_SPEED, rho=TEST_RHO, trim_surface="elevator", steps=2)
    assert [row[0] for row in tr2.continuation] == [0.5, 1.0]
    lam, th, de, dth, dde = tr2.continuation[-1]
    assert (th, de) == pytest.approx((tr2.aoa, tr2.controls["elevator"]), rel=1e-12)
    h, g = 1e-3, tr2.gravity
    tp, tm = (trim_flight(m, speed=TEST_SPEED, rho=TEST_RHO, trim_surface="elevator",
                          gravity=g * (1 + s), start=tr2) for s in (h, -h))
    assert dth == pytest.approx((tp.aoa - tm.aoa) / (2 * h), rel=1e-4)
    assert dde == pytest.approx((tp.controls["elevator"] - tm.controls["elevator"]) / (2 * h),
                                rel=1e-4)


def _vfa_with_pod_at(tmp_path, x_pod: float):
    from casgla.aircraft import load_aircraft, model_path

    text = model_path("vfa").read_text()
    old = "offset = [-0.80, 0.0, -0.3]"
    assert old in text
    path = tmp_path / "vfa_pod.toml"
    path.write_text(text.replace(old, f"offset = [{x_pod}, 0.0, -0.3]"))
    return load_aircraft(path, elements_scale=0.25)


def test_flap_trim_fold_of_the_flying_wing_is_diagnosed(tmp_path):
    """VFA with the pod 0.93 m ahead (its first version): the flap trim branch folds at 96 %
    of the weight at 20 m/s (10 elements per wing; the branch parameterised by the AoA
    peaks there, models/vfa.toml). The trim raises, flags the fold and reports a growing
    AoA tangent; with the pod at 0.80 m (the model) the same trim converges."""
    m = build_free_flight(_vfa_with_pod_at(tmp_path, -0.93))
    with pytest.raises(FlightTrimError, match="suspected fold") as err:
        trim_flight(m, speed=20.0, rho=0.0889, steps=8, max_halvings=3)
    e = err.value
    assert e.fold_suspected and 0.9 < e.load_factor < 0.97
    loads = [row[0] for row in e.continuation]
    assert loads == sorted(loads) and loads[-1] == pytest.approx(e.load_factor)
    assert abs(e.continuation[-1][3]) > 3 * abs(e.continuation[0][3])
    tr = trim_flight(build_free_flight(_vfa_with_pod_at(tmp_path, -0.80)), speed=20.0,
                     rho=0.0889, steps=8, max_halvings=3)
    assert not _fold_grew(tr.continuation)
    assert 0.05 < tr.tip_deflection / 16.0 < 0.2  # large static deflection (issue 5)


def _fold_grew(path):
    from casgla.flight.trim import _fold_suspected

    return _fold_suspected(list(path))


def test_failed_trim_raises_with_diagnostics(rigid):
    _, m, _ = rigid
    with pytest.raises(FlightTrimError, match="did not converge") as err:
        trim_flight(m, speed=TEST_SPEED, rho=TEST_RHO, max_iter=1, max_halvings=0)
    assert len(err.value.history) >= 1 and np.isfinite(err.value.aoa)
    with pytest.raises(ValueError, match="speed"):
        trim_flight(m, speed=-1.0, rho=TEST_RHO)
    with pytest.raises(ValueError, match="trim_surface"):
        trim_flight(m, speed=TEST_SPEED, rho=TEST_RHO, trim_surface="rudder")


@pytest.mark.slow
def test_gust_simulation_lifts_the_aircraft_and_reaches_the_tail_later(flexible):
    from casgla.flight.simulate import simulate_flight
    from casgla.gust import GustField, OneMinusCosine

    _, m, tr = flexible
    x_le = m.strip_le_x
    g = GustField(OneMinusCosine(gradient=5.0, amplitude=1.0), TEST_SPEED, x_le, t0=0.05,
                  x_ref=float(x_le.min()))
    sim = simulate_flight(m, tr, np.linspace(0.0, 0.3, 31), gust=g, rtol=1e-5, atol=1e-7)
    s = m.slices()
    vz = sim.x[:, s["v"].start + 2]
    # an up-gust accelerates the aircraft upwards (body z velocity rises) and bends the
    # wing up beyond its trim deflection
    assert vz.max() - vz[0] > 0.05
    assert sim.tip_z.max() > tr.tip_deflection + 1e-4
    # the tail strips (x = 3 m) meet the gust (x - x_wing) / U later than the wing
    wing, tail = int(np.argmin(x_le)), int(np.argmax(x_le))
    k_w = np.argmax(sim.gust[:, wing] > 0.05)
    k_t = np.argmax(sim.gust[:, tail] > 0.05)
    assert k_t > k_w
    assert np.abs(sim.quat_norm - 1).max() < 1e-6


def test_linearisation_blocks_equal_symbolic_jacobians(flexible):
    _, m, tr = flexible
    x, z = ca.SX.sym("x", m.n_x), ca.SX.sym("z", m.n_z)
    u, wg = ca.SX.sym("u", m.n_u), ca.SX.sym("wg", m.n_strips)
    ode, alg = m.dae(x, z, u, wg, tr.params, tr.qr)
    f = ca.Function("f", [x, z, u, wg], [ca.jacobian(ca.vertcat(ode, alg),
                                                     ca.vertcat(x, z, u, wg))])
    want = np.asarray(ca.DM(f(tr.x, np.zeros(m.n_z), tr.u, np.zeros(m.n_strips))))
    got = m.assembled.jacobian_csc(tr.x, np.zeros(m.n_z), tr.u, np.zeros(m.n_strips),
                                   m.par(tr.params, tr.qr)).toarray()
    # the assembled kernel Jacobians are exact AD too: equal up to round-off of the stiff
    # rows (|J| ~ 1e10 on the structural rows; compiled C sums in another order)
    assert np.abs(got - want).max() <= 1e-13 * max(1.0, np.abs(want).max())


# ------------------------------------------------- independent rigid longitudinal model
def test_rigid_reference_trim_and_lanchester_limit(rigid):
    from casgla.validation.flight import rigid_longitudinal_reference

    ac, _, tr = rigid
    rl = rigid_longitudinal_reference(ac, speed=TEST_SPEED, rho=TEST_RHO,
                                      trim_surface="elevator", thrust_node=ac.root_node)
    # its trim is the closed-form one, to the root-finding tolerance
    assert (rl.theta, rl.delta, rl.thrust) == pytest.approx(tuple(rigid_trim_reference(
        ac, speed=TEST_SPEED, rho=TEST_RHO, thrust_node=ac.root_node,
        trim_surface="elevator")), rel=1e-10)
    d = rl.derivatives
    g, U = tr.gravity, TEST_SPEED
    # lift = weight in level flight: Z_u = -2 g / U up to the body-axis drag/lift tilt
    # terms of order alpha * C_D / C_L (~1 % here)
    assert d["Z_u"] == pytest.approx(-2 * g / U, rel=0.02)
    # without pitch damping the quasi-static phugoid is Lanchester's, to the same 2 %
    lan = rl.lanchester_period
    assert 2 * np.pi / rl.quasi_static_phugoid(pitch_damping=False).imag == pytest.approx(
        lan, rel=0.02)


def test_test_aircraft_modes_match_the_independent_rigid_model(rigid):
    from casgla.validation.flight import rigid_longitudinal_reference

    ac, m, tr = rigid
    fm = flight_modes(m, tr, max_frequency=60.0)
    rl = rigid_longitudinal_reference(ac, speed=TEST_SPEED, rho=TEST_RHO,
                                      trim_surface="elevator", thrust_node=ac.root_node)
    ph, sp_ = fm.eigenvalues[fm.find("phugoid")], fm.eigenvalues[fm.find("short period")]
    # the same physics (rigid body, strips with Wagner lag and apparent mass): equal to the
    # residual flexibility of the x1e4 structure and the reference's finite differences;
    # 1e-4 of |lambda| (observed ~1e-6)
    assert abs(ph - rl.unsteady_phugoid) <= 1e-4 * abs(ph)
    assert abs(sp_ - rl.unsteady_short_period) <= 1e-4 * abs(sp_)
    # the quasi-steady 4-state model has the same phugoid (k = omega b / U ~ 2e-3) to 0.1 %;
    # its short period is 30 % better damped (no Wagner lag at k ~ 0.1)
    assert abs(rl.phugoid - rl.unsteady_phugoid) <= 1e-3 * abs(ph)
    assert -rl.short_period.real > 1.2 * -rl.unsteady_short_period.real


@pytest.fixture(scope="module")
def uav_rigid():
    from casgla.aircraft import list_models, load_aircraft

    if "uav" not in list_models():
        pytest.skip("models/uav.toml not installed")
    # 5 wing elements: the rigid aircraft does not depend on the mesh and the test is fast
    ac = stiffened(load_aircraft("uav", elements_scale=0.25), 1e4)
    m = build_free_flight(ac)
    tr = trim_flight(m, speed=59.0, rho=0.0789, steps=4)
    return ac, m, tr, flight_modes(m, tr, max_frequency=30.0)


@pytest.mark.slow
def test_uav_phugoid_is_the_rigid_models_not_lanchesters(uav_rigid):
    from casgla.validation.flight import rigid_longitudinal_reference

    ac, _, tr, fm = uav_rigid
    rl = rigid_longitudinal_reference(ac, speed=59.0, rho=0.0789, trim_surface="elevator")
    ph, sp_ = fm.eigenvalues[fm.find("phugoid")], fm.eigenvalues[fm.find("short period")]
    # acceptance (issue 5): short period present and stable
    assert sp_.real < 0 and sp_.imag > 5 * ph.imag
    # casgla = the independent rigid model (same physics; 1e-4 of |lambda|, observed 1e-5)
    assert abs(ph - rl.unsteady_phugoid) <= 1e-4 * abs(ph)
    assert abs(sp_ - rl.unsteady_short_period) <= 1e-4 * abs(sp_)
    # ... and 25 % longer than Lanchester: the pitch damping. The quasi-static phugoid with
    # the pitch damping reproduces the 4-state period (1 %), without it Lanchester's (2 %);
    # the speed derivative of the pitching moment M_u changes it by < 1 %
    T = 2 * np.pi / ph.imag
    assert T > 1.2 * rl.lanchester_period
    with_q = 2 * np.pi / rl.quasi_static_phugoid().imag
    without_q = 2 * np.pi / rl.quasi_static_phugoid(pitch_damping=False).imag
    assert with_q == pytest.approx(2 * np.pi / rl.phugoid.imag, rel=0.01)
    assert without_q == pytest.approx(rl.lanchester_period, rel=0.02)
    no_mu = 2 * np.pi / rl.quasi_static_phugoid(speed_moment=False).imag
    assert no_mu == pytest.approx(with_q, rel=0.01)


@pytest.mark.slow
def test_flexible_uav_short_period_is_present_stable_and_pitches():
    from casgla.aircraft import list_models, load_aircraft

    if "uav" not in list_models():
        pytest.skip("models/uav.toml not installed")
    ac = load_aircraft("uav", elements_scale=0.25)
    m = build_free_flight(ac)
    tr = trim_flight(m, speed=59.0, rho=0.0789, steps=4)
    # the whole spectrum to 400 rad/s: elastic modes shaking the body frame at 60-365 rad/s
    # carry as much pitch content as the bending-coupled short period (a 288 rad/s mode was
    # labelled short period); the short period is a quasi-steady flight mode
    fm = flight_modes(m, tr, max_frequency=400.0)
    k = fm.find("short period")
    lam = fm.eigenvalues[k]
    assert lam.real < 0 and lam.imag > 0
    assert lam.imag * np.mean(ac.aero.chord) / (2 * 59.0) < 0.1
    # it couples with the wing bending (elastic part dominates) but its rigid part is the
    # angle of attack and pitch: body-z velocity far above the speed change
    s = m.slices()
    v = fm.vectors[:, k]
    dv = v[s["v"]]
    assert abs(dv[2]) > 10 * abs(dv[0])
    assert fm.rigid_share[k] < 0.5
    # no other mode is the short period, and the phugoid is the speed oscillation
    assert fm.labels.count("short period") == 1
    kp = fm.find("phugoid")
    vp = fm.vectors[:, kp][s["v"]]
    assert abs(vp[0]) > 10 * abs(vp[2])


def test_wind_axis_lift_trims_on_the_profile_drag(rigid):
    ac, m, tr = rigid
    assert m.lift_axis == "wind"  # the default
    mn = build_free_flight(ac, thrust=(ThrustPoint("engine", ac.root_node),),
                           lift_axis="normal")
    tn = trim_flight(mn, speed=TEST_SPEED, rho=TEST_RHO, trim_surface="elevator")
    th, de, T = rigid_trim_reference(ac, speed=TEST_SPEED, rho=TEST_RHO,
                                     thrust_node=ac.root_node, trim_surface="elevator",
                                     lift_axis="wind")
    # the independent strip sums with the same lift axis (1 %, issue 5)
    assert (tr.aoa, tr.controls["elevator"], tr.thrust) == pytest.approx((th, de, T), rel=1e-2)
    # drag balance in closed form: thrust = profile drag q sum(c L0 cd0), each strip at
    # Ut = U cos(alpha); the thrust line tilts by alpha from the flight path: 2 % covers
    # these O(alpha^2) = 0.8 % terms
    st = ac.aero
    q = 0.5 * TEST_RHO * TEST_SPEED**2
    D0 = q * float(np.sum(st.chord * ac.lengths[st.element] * st.cd0))
    assert tr.thrust == pytest.approx(D0, rel=0.02)
    # lift along the chord normal: its tilt L sin(alpha) ~ W tan(alpha) is drag as well
    tn_ref = rigid_trim_reference(ac, speed=TEST_SPEED, rho=TEST_RHO, thrust_node=ac.root_node,
                                  trim_surface="elevator", lift_axis="normal")
    assert (tn.aoa, tn.controls["elevator"], tn.thrust) == pytest.approx(tn_ref, rel=1e-2)
    W = m.mass * tr.gravity
    assert tn.thrust - tr.thrust == pytest.approx(W * np.tan(tr.aoa), rel=0.02)
    with pytest.raises(ValueError, match="lift_axis"):
        build_free_flight(ac, lift_axis="body")


def test_very_flexible_wing_phugoid_is_labelled():
    """VFA (10 elements per wing) at 20 m/s: its phugoid bends the wing through the cycle
    (elastic part dominant, rigid share ~0.35) and is still the slowest longitudinal
    speed-exchanging oscillation. Its period lies between Lanchester's (constant AoA) and
    1.3 times it (the pitch-damping coupling lengthens it: +23 % on the UAV)."""
    from casgla.aircraft import load_aircraft

    ac = load_aircraft("vfa", elements_scale=0.25)
    m = build_free_flight(ac)
    tr = trim_flight(m, speed=20.0, rho=0.0889, steps=8)
    fm = flight_modes(m, tr, max_frequency=20.0)
    assert fm.labels.count("phugoid") == 1 and fm.labels.count("short period") == 1
    k = fm.find("phugoid")
    s = m.slices()
    dv = fm.vectors[:, k][s["v"]]
    fwd = -np.array([np.cos(tr.aoa), 0.0, np.sin(tr.aoa)])
    down = np.array([np.sin(tr.aoa), 0.0, -np.cos(tr.aoa)])
    assert abs(dv @ fwd) > 5 * abs(dv @ down)
    assert fm.rigid_share[k] < 0.5
    T = 2 * np.pi / fm.eigenvalues[k].imag
    lanchester = np.sqrt(2) * np.pi * 20.0 / tr.gravity
    assert lanchester < T < 1.3 * lanchester
    assert "Dutch roll" in fm.labels and "spiral" in fm.labels
