"""Geometrically-exact beam: invariants, exact derivatives, benchmarks, solver errors."""

import casadi as ca
import numpy as np
import pytest

from casgla.aircraft import load_aircraft, parse_aircraft
from casgla.beam import build_beam
from casgla.beam.dynamics import simulate_structure
from casgla.beam.element import element_functions
from casgla.beam.modal import modal_analysis, structural_matrices
from casgla.beam.static import (
    NodalLoads,
    StaticConvergenceError,
    solve_static,
)
from casgla.validation.beam import elastica_tip


def cantilever(ne, *, EI=1.0, L=1.0, EA=1e7, up=(0, 0, 1), direction=(1, 0, 0), mass=1.0,
               rot_inertia=1e-3, damping=None):
    end = (np.asarray(direction, float) * L).tolist()
    extra = {} if damping is None else {"damping_force": damping[0],
                                        "damping_moment": damping[1]}
    return parse_aircraft({
        "name": "cantilever", "boundary": {"type": "clamped", "node": [0, 0, 0]},
        "beams": [{"name": "b", "up": list(up),
                   "segments": [{"start": [0, 0, 0], "end": end, "elements": ne}],
                   "EA": EA, "GA2": EA, "GA3": EA, "GJ": EI, "EI2": EI, "EI3": 2 * EI,
                   "mass": mass, "cg_up": 0.01, "I1": rot_inertia, "I2": rot_inertia,
                   "I3": rot_inertia, **extra}]})


@pytest.fixture(scope="module")
def cant40():
    ac = cantilever(40)
    return ac, build_beam(ac)


@pytest.mark.parametrize("k", [1, 2, 5, 10])
def test_mattiasson_elastica(cant40, k):
    # Mattiasson (1981) tip values (REFERENCES.md section 1); the tolerance 0.5 % is the
    # acceptance for <= 40 elements (two-node elements converge as h^2; measured ~0.06 %).
    ac, bm = cant40
    loads = NodalLoads.zeros(ac.n_nodes).add(ac.tip_node(), [0, 0, k, 0, 0, 0])
    res = solve_static(bm, loads, steps=max(1, k // 2))
    tip = res.positions[ac.tip_node()]
    ref = elastica_tip(k)
    assert 1 - tip[0] == pytest.approx(ref[0], rel=5e-3)
    assert tip[2] == pytest.approx(ref[1], rel=5e-3)
    assert np.linalg.norm(res.rotations[ac.tip_node()]) == pytest.approx(ref[2], rel=5e-3)


def test_elastica_reference_matches_published_table():
    # The BVP reference reproduces Mattiasson's table to its 5 digits (REFERENCES.md), except
    # the k = 10 rotation printed there as 1.45802: the elastica gives 1.43029.
    table = {1: (0.05643, 0.30172, 0.46135), 2: (0.16064, 0.49346, 0.78175),
             5: (0.38763, 0.71379, 1.21537), 10: (0.55500, 0.81061, None)}
    for k, vals in table.items():
        ref = elastica_tip(k)
        for v, r in zip(vals, ref, strict=True):
            if v is not None:
                assert r == pytest.approx(v, abs=1e-5)
    assert elastica_tip(10)[2] == pytest.approx(1.43029, abs=1e-5)


def test_rollup_full_circle(cant40):
    # A tip follower moment 2 pi EI / L bends the beam into a closed circle: exact for the
    # objective strain measure (constant curvature per element), tolerance 1e-3 L.
    ac, bm = cant40
    loads = NodalLoads.zeros(ac.n_nodes).add(ac.tip_node(), [0, 0, 0, 0, -2 * np.pi, 0],
                                             follower=True)
    res = solve_static(bm, loads, steps=4)
    assert np.linalg.norm(res.positions[ac.tip_node()]) < 1e-3
    # the nodes form a regular polygon: equidistant from their centroid
    pts = res.positions[:-1]
    d = np.linalg.norm(pts - pts.mean(axis=0), axis=1)
    assert np.allclose(d, d[0], rtol=1e-6)


def test_patil_wing_frequencies():
    # REFERENCES.md section 2 (exact for the uncoupled sections); acceptance 0.5 %.
    bm = build_beam(load_aircraft("patil_wing"))
    m = modal_analysis(bm, n_modes=5)
    ref = np.array([2.243, 14.056, 31.046, 31.718, 39.356])
    np.testing.assert_allclose(m.omega, ref, rtol=5e-3)
    assert m.labels == ("bending-out 1", "bending-out 2", "torsion 1", "bending-in 1",
                        "bending-out 3")


def _random_state(bm, rng, scale=0.2):
    q = bm.q0() + scale * rng.standard_normal(bm.n)
    return q


def _quat(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def _rotmat(qq):
    w, x, y, z = qq
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_strain_energy_invariant_under_rigid_rotation():
    # Rotate a deformed configuration as a whole (positions and nodal triads, root included
    # through a free-free model): the strain energy must not change (objectivity).
    ac = cantilever(6)
    bm = build_beam(ac)
    rng = np.random.default_rng(1)
    q = _random_state(bm, rng, 0.3)
    qr = bm.identity_ref()
    env = bm.env()
    U0 = float(bm.energy(q, np.zeros(bm.n), qr, env)[1])
    Qq = _quat([0.3, -1.0, 0.5], 1.1)
    Rm = _rotmat(Qq)
    # rotate about the root node (fixed at the origin): x -> R x, Lambda -> R Lambda, which
    # in the re-based parametrisation is q_ref -> Q (x) q_ref of every node
    full = bm.dofs.full(q).reshape(-1, 6)
    from casgla.beam.static import _qexp, _qmul
    qr2 = np.zeros((ac.n_nodes, 4))
    for i in range(ac.n_nodes):
        qr2[i] = _qmul(Qq, _qexp(full[i, 3:]))
    full2 = np.zeros_like(full)
    full2[:, :3] = full[:, :3] @ Rm.T
    q2 = bm.dofs.P.T @ full2.ravel()
    # the root node's triad is clamped to the identity, so compare on a model whose root
    # rotation enters only through qr: rotate the root's reference too
    U1 = float(bm.energy(q2, np.zeros(bm.n), qr2.ravel(), env)[1])
    assert U0 > 1e-3
    assert U1 == pytest.approx(U0, rel=1e-10)


def test_stiffness_symmetric_and_banded_at_undeformed():
    ac = cantilever(10)
    bm = build_beam(ac)
    K, M = structural_matrices(bm)
    Kd = K.toarray()
    assert np.abs(Kd - Kd.T).max() <= 1e-12 * np.abs(Kd).max()
    Md = M.toarray()
    assert np.abs(Md - Md.T).max() <= 1e-12 * np.abs(Md).max()
    assert np.all(np.linalg.eigvalsh(Md) > 0)
    # regression of the sparsity pattern: a chain of two-node elements with node-major DOF
    # ordering couples DOFs of neighbouring nodes only (bandwidth 11)
    rows, cols = K.nonzero()
    assert np.abs(rows - cols).max() <= 11
    # block-tridiagonal over the free nodes: every diagonal and neighbour block is coupled,
    # nothing else
    blocks = {(r // 6, c // 6) for r, c in zip(rows, cols, strict=True)}
    ne = ac.n_elements
    expected = {(i, j) for i in range(ne) for j in range(ne) if abs(i - j) <= 1}
    assert blocks == expected


def test_jacobian_matches_central_differences():
    ac = cantilever(5)
    bm = build_beam(ac)
    rng = np.random.default_rng(2)
    n = bm.n
    q, qd, qdd = _random_state(bm, rng), rng.standard_normal(n), rng.standard_normal(n)
    qr = bm.identity_ref()
    env = bm.env(gravity=True)
    fd = np.zeros(6 * ac.n_nodes)
    fd[-6:] = [0.3, -0.2, 1.0, 0.1, 0.0, -0.1]
    ff = np.roll(fd, -3)
    x = ca.MX.sym("x", 3 * n)
    r = bm.residual(x[:n], x[n:2 * n], x[2 * n:], qr, env, fd, ff)
    F = ca.Function("F", [x], [r, ca.jacobian(r, x)])
    x0 = np.concatenate([q, qd, qdd])
    J = np.asarray(F(x0)[1])
    h = 1e-6
    Jfd = np.column_stack([
        (np.asarray(F(x0 + h * e)[0]) - np.asarray(F(x0 - h * e)[0])).ravel() / (2 * h)
        for e in np.eye(3 * n)])
    # central differences have O(h^2) truncation and O(eps/h) round-off: 1e-6 relative to
    # the Jacobian's scale is well above both for h = 1e-6
    assert np.abs(J - Jfd).max() <= 1e-6 * np.abs(J).max()


def _damping_matrices(bm):
    """Tangent stiffness K and damping C = dr/dqd at the undeformed state (no loads)."""
    n = bm.n
    q, qd = ca.MX.sym("q", n), ca.MX.sym("qd", n)
    z = np.zeros(n)
    r = bm.residual(q, qd, z, bm.identity_ref(), bm.env(), np.zeros(6 * bm.aircraft.n_nodes),
                    np.zeros(6 * bm.aircraft.n_nodes))
    K, C = ca.Function("KC", [q, qd], [ca.jacobian(r, q), ca.jacobian(r, qd)])(bm.q0(), z)
    return np.asarray(K), np.asarray(C)


def test_strain_rate_damping_power_balance():
    # Lagrange's equations with a Rayleigh dissipation function D: the residual's power is
    # qd . r = dE/dt + 2 D (E = T + U + V, a clamped beam in a fixed frame). An algebraic
    # identity of the exact derivatives: it holds to round-off (1e-10 of the terms' scale).
    ac = cantilever(5, damping=(1e-3, 2e-3))
    bm = build_beam(ac)
    rng = np.random.default_rng(7)
    n = bm.n
    q, qd, qdd = _random_state(bm, rng), rng.standard_normal(n), rng.standard_normal(n)
    qr, env = bm.identity_ref(), bm.env(gravity=True)
    zero = np.zeros(6 * ac.n_nodes)
    r = np.asarray(bm.residual(q, qd, qdd, qr, env, zero, zero)).ravel()
    qs, qds = ca.MX.sym("q", n), ca.MX.sym("qd", n)
    E = ca.sum1(ca.vertcat(*bm.energy(qs, qds, qr, env)))
    dE = ca.Function("dE", [qs, qds], [ca.gradient(E, qs), ca.gradient(E, qds)])
    gq, gqd = (np.asarray(v).ravel() for v in dE(q, qd))
    D = float(bm.dissipation(q, qd, qr))
    assert D > 0
    terms = np.abs(np.concatenate([qd * r, qd * gq, qdd * gqd, [2 * D]]))
    assert abs(qd @ r - (gq @ qd + gqd @ qdd + 2 * D)) <= 1e-10 * terms.sum()
    # a rigid translation of a deformed element strains nothing: no dissipation
    e = 2
    qe = np.asarray(bm.dofs.P @ q + bm.dofs.q_fixed).ravel()[bm.element_dofs()[:, e]]
    qde = np.tile(np.r_[0.3, -1.0, 0.7, 0.0, 0.0, 0.0], 2)
    Fd = element_functions()["dissipation"]
    assert float(Fd(qe, rng.standard_normal(12), np.tile([1.0, 0, 0, 0], 2),
                    bm.props[:, e])) > 0
    assert float(Fd(qe, qde, np.tile([1.0, 0, 0, 0], 2), bm.props[:, e])) <= 1e-14 * D


def test_strain_rate_damping_is_stiffness_proportional():
    # With one damping time beta on all strains, the damping matrix at the unstressed state
    # is beta times the stiffness (D = L0/2 beta eps_dot^T C eps_dot, U = L0/2 eps^T C eps):
    # equal to round-off. Each mode then has the damping ratio beta omega / 2.
    beta = 1e-3
    K, C = _damping_matrices(build_beam(cantilever(10, damping=(beta, beta))))
    assert np.abs(C - beta * K).max() <= 1e-12 * beta * np.abs(K).max()
    K0, C0 = _damping_matrices(build_beam(cantilever(10)))
    assert np.abs(C0).max() == 0.0 and np.array_equal(K0, K)
    # force strains only: the bending modes of a slender beam barely strain axially or in
    # shear, so their damping ratios are a small fraction of beta omega / 2 (the shear
    # strain of bending is ~ EI / (GA h^2) = 1e-5 of the curvature term here)
    bm = build_beam(cantilever(10, damping=(beta, 0.0)))
    Kf, Cf = _damping_matrices(bm)
    M = structural_matrices(bm)[1].toarray()
    lam = np.linalg.eigvals(np.block([[np.zeros_like(M), np.eye(len(M))],
                                      [-np.linalg.solve(M, Kf), -np.linalg.solve(M, Cf)]]))
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))][:3]
    omega, zeta = np.abs(lam), -lam.real / np.abs(lam)
    assert np.all(zeta < 1e-3 * beta * omega / 2)
    # ... while the stiff modes carried by the force strains are damped: the fastest one
    # at least critically for this beta
    lam_all = np.linalg.eigvals(np.block([[np.zeros_like(M), np.eye(len(M))],
                                          [-np.linalg.solve(M, Kf), -np.linalg.solve(M, Cf)]]))
    fast = lam_all[np.argmax(np.abs(lam_all))]
    assert abs(fast.imag) <= 1e-9 * abs(fast)


def test_damping_times_are_checked():
    with pytest.raises(ValueError, match=r"damping_force: must be >= 0 \[s\], got -1"):
        cantilever(3, damping=(-1.0, 0.0))


@pytest.mark.slow
def test_free_vibration_conserves_energy():
    # Undamped, unforced: the Lagrangian equations conserve energy exactly; IDAS (BDF2,
    # rtol 1e-6) must keep the drift below 1e-3 over 10 periods of the first mode. The
    # motion starts from a large first-mode velocity (tip excursion ~ 0.4 L: nonlinear).
    ac = cantilever(4, EA=1e4, mass=1.0, rot_inertia=1e-2)
    bm = build_beam(ac)
    m = modal_analysis(bm, n_modes=3)
    qd0 = m.shapes[:, 0] * 0.1 * m.omega[0] + m.shapes[:, 1] * 0.02 * m.omega[1]
    T1 = 2 * np.pi / m.omega[0]
    h = simulate_structure(bm, np.linspace(0, 10 * T1, 201), bm.q0(), qd0, rtol=1e-6,
                           atol=1e-8)
    E = h.total_energy
    assert np.ptp(h.q[:, -4]) > 0.2  # it really moves
    assert np.abs(E - E[0]).max() / E[0] < 1e-3


def test_gravity_sags_a_clamped_beam_downwards():
    ac = cantilever(10, EI=100.0)
    bm = build_beam(ac)
    res = solve_static(bm, gravity=True)
    # linear estimate w = q L^4 / (8 EI) with q = m g (small deflection)
    assert res.positions[ac.tip_node(), 2] == pytest.approx(-9.80665 / 800, rel=2e-2)


def test_static_errors():
    ac = cantilever(4)
    bm = build_beam(ac)
    with pytest.raises(ValueError, match="steps"):
        solve_static(bm, steps=0)
    with pytest.raises(ValueError, match="load"):
        NodalLoads.zeros(ac.n_nodes).add(1, [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match="node"):
        NodalLoads.zeros(ac.n_nodes).add(99, [0, 0, 1, 0, 0, 0])
    big = NodalLoads.zeros(ac.n_nodes).add(ac.tip_node(), [0, 0, 50, 0, 0, 0])
    with pytest.raises(StaticConvergenceError, match="load factor 0 to 1 failed") as err:
        # one attempt (no halving of the step): the error carries its residual history, at
        # most max_iter iterations (fewer when the residual explodes: Newton diverged)
        solve_static(bm, big, max_iter=2, max_halvings=0)
    assert 1 <= len(err.value.history) <= 2 and err.value.load_factor == 0.0
    with pytest.raises(ValueError, match="n_modes"):
        modal_analysis(bm, n_modes=0)
