"""Static and aeroelastic equilibria: adaptive load stepping with the branch check, and
Newton run down to each residual row's own round-off floor."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from casgla.aircraft import load_aircraft
from casgla.beam import build_beam
from casgla.beam.static import (
    NodalLoads,
    StaticConvergenceError,
    branch_signature,
    rebase,
    solve_static,
    static_functions,
)


def cantilever(ne, *, EI=1.0, L=1.0, EA=1e7):
    """Straight cantilever along +x, clamped at the origin."""
    from casgla.aircraft import parse_aircraft

    return parse_aircraft({
        "name": "column", "boundary": {"type": "clamped", "node": [0, 0, 0]},
        "beams": [{"name": "b", "up": [0, 0, 1],
                   "segments": [{"start": [0, 0, 0], "end": [L, 0, 0], "elements": ne}],
                   "EA": EA, "GA2": EA, "GA3": EA, "GJ": EI, "EI2": EI, "EI3": 2 * EI,
                   "mass": 1.0, "I1": 1e-3, "I2": 1e-3, "I3": 1e-3}]})


@pytest.fixture(scope="module")
def patil_beam():
    ac = load_aircraft("patil_wing")
    return ac, build_beam(ac)


def test_large_tip_load_in_the_default_single_step_stays_on_the_stable_branch(patil_beam):
    # 1 kN down at the tip of the 16 m Patil wing (tip rotation 85 deg). One full Newton step
    # used to converge to a wing folded back over its root (tip 7.5 m up, rotation -179 deg,
    # an unstable equilibrium); 16 fixed steps give the stable branch. The adaptive default
    # must give the same equilibrium: both are converged (residual at round-off), so they
    # agree far below the 1e-6 m asked here.
    ac, bm = patil_beam
    tip = ac.tip_node()
    loads = NodalLoads.zeros(ac.n_nodes).add(tip, [0, 0, -1e3, 0, 0, 0])
    default = solve_static(bm, loads)
    ref = solve_static(bm, loads, steps=16)
    assert default.positions[tip, 2] - ac.nodes[tip, 2] == pytest.approx(-13.35, abs=5e-3)
    assert np.abs(default.positions - ref.positions).max() < 1e-6
    assert np.rad2deg(np.linalg.norm(default.rotations[tip])) == pytest.approx(84.7, abs=0.05)
    assert len(default.load_factors) > 1 and default.load_factors[-1] == 1.0
    # the stable equilibrium: its tangent stiffness (dead load: symmetric) is positive
    # definite
    fn = static_functions(bm)
    J = fn.jacobian(default.q, default.qr, bm.env(), loads.dead.ravel(), loads.follower.ravel())
    assert branch_signature(J) == ("pd", 1)


def test_compressed_column_stops_at_the_euler_load():
    # A perfectly straight cantilever under a compressive dead tip load of 2 P_cr: the
    # straight shape is an equilibrium at every load, but unstable beyond P_cr = pi^2 EI /
    # (4 L^2). The continuation must stop there (the tangent stiffness loses positive
    # definiteness), not report the straight column. 20 two-node elements: P_cr within
    # 0.1 % (h^2 convergence); the smallest step is 2 P_cr / 1024 = 0.2 % of P_cr.
    EI, L = 100.0, 1.0
    ac = cantilever(20, EI=EI, L=L)
    bm = build_beam(ac)
    p_cr = np.pi**2 * EI / (4 * L**2)
    below = NodalLoads.zeros(ac.n_nodes).add(ac.tip_node(), [-0.5 * p_cr, 0, 0, 0, 0, 0])
    res = solve_static(bm, below)
    assert np.abs(res.positions[:, 2]).max() < 1e-12  # straight and stable
    beyond = NodalLoads.zeros(ac.n_nodes).add(ac.tip_node(), [-2 * p_cr, 0, 0, 0, 0, 0])
    with pytest.raises(StaticConvergenceError, match="positive definiteness") as err:
        solve_static(bm, beyond)
    assert 2 * err.value.load_factor == pytest.approx(1.0, abs=5e-3)


def test_step_control_options_are_checked():
    bm = build_beam(cantilever(2))
    with pytest.raises(ValueError, match="max_rotation"):
        solve_static(bm, max_rotation=0.0)
    with pytest.raises(ValueError, match="max_halvings"):
        solve_static(bm, max_halvings=-1)


def _more_newton(f, q, qr, xa, u, p, env, beam, k):
    """``k`` further Newton steps on the aeroelastic equilibrium equations."""
    import scipy.sparse as sp

    n = q.size
    for _ in range(k):
        r, J = f(np.concatenate([q, xa]), u, p, qr, env)
        dy = spla.spsolve(sp.csc_matrix(J.sparse()), -np.asarray(r).ravel())
        q, qr = rebase(beam, q + dy[:n], qr)
        xa = xa + dy[n:]
    return q, qr


def test_aeroelastic_equilibrium_runs_newton_to_each_rows_round_off():
    # The GLA condition of the 48-element Patil wing (20 m/s, 1 deg, gravity). With one
    # round-off floor for every row (1e3 eps max|J| max|q| = 2.1e-2 N) Newton stopped at
    # 7.5e-4 N, and two more steps moved the tip by 32 um. Converged to each row's own
    # floor, more Newton steps move it only by round-off: 1e-7 m asked (300 times less).
    from casgla.model import build_coupled
    from casgla.trim import _CACHE, static_equilibrium

    ac = load_aircraft("patil_wing")
    m = build_coupled(ac)
    tr = static_equilibrium(m, speed=20.0, rho=0.0889, aoa=np.deg2rad(1.0), gravity=True,
                            steps=2)
    n = m.n_q
    env = m.beam.env(gravity=tr.gravity)
    q, qr = _more_newton(_CACHE[id(m.assembled)].f, tr.x[:n].copy(), tr.qr.copy(),
                         tr.x[2 * n:].copy(), tr.u, tr.params, env, m.beam, 2)
    tip = ac.tip_node()
    moved = m.beam.dofs.positions(q)[tip] - tr.positions[tip]
    assert np.abs(moved).max() < 1e-7
    assert tr.residual_norm < 1e-4  # the stiff axial rows' round-off is ~1e-5 N


def test_aeroelastic_continuation_converges_every_speed_step():
    # 25 m/s, 1 deg, 4 speed steps: every row of the returned equilibrium within its floor
    # (a convergence test that leaked from one continuation step into the next once
    # returned a tip 1 m short, 1.49 instead of 2.48 m)
    import scipy.sparse as sp

    from casgla.beam.static import row_floor
    from casgla.model import build_coupled
    from casgla.trim import _CACHE, static_equilibrium

    ac = load_aircraft("patil_wing")
    m = build_coupled(ac)
    tr = static_equilibrium(m, speed=25.0, rho=0.0889, aoa=np.deg2rad(1.0), steps=4)
    n = m.n_q
    r, J = _CACHE[id(m.assembled)].f(np.concatenate([tr.x[:n], tr.x[2 * n:]]), tr.u, tr.params,
                               tr.qr, m.beam.env(gravity=0.0))
    r = np.asarray(r).ravel()
    scale = 0.5 * 0.0889 * 25.0**2 * float(np.sum(ac.aero.chord * ac.lengths[ac.aero.element]))
    floor = row_floor(sp.csr_matrix(J.sparse())[:n], tr.x[:n])
    assert np.all(np.abs(r[:n]) <= np.maximum(1e-9 * scale, floor))
    # the same equilibrium by another path (7 speed steps): equal to the Newton tolerance
    # (residual 1e-9 of the load scale over the tip compliance, ~1e-6 m)
    tr7 = static_equilibrium(m, speed=25.0, rho=0.0889, aoa=np.deg2rad(1.0), steps=7)
    assert tr.tip_displacement(m)[2] > 2.0  # metres: the large-deflection branch
    np.testing.assert_allclose(tr.tip_displacement(m), tr7.tip_displacement(m), atol=1e-5)
