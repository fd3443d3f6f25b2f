"""One lift direction for both model families, and the dead tip load of the clamped-wing
equilibrium (the deflection of the flutter-vs-tip-displacement case of Patil et al. 2001)."""

import inspect

import numpy as np
import pytest

from casgla.aircraft import load_aircraft, parse_aircraft
from casgla.beam.static import NodalLoads, solve_static
from casgla.flight.model import build_free_flight
from casgla.linearise import linearise
from casgla.model import build_coupled
from casgla.simulate import simulate_wing
from casgla.trim import static_equilibrium

RHO = 0.0889  # kg/m^3, Patil wing at 20 km (REFERENCES.md section 2)


def stiff_wing(lift_axis):
    s = 1e11  # rigid: the sections keep the root incidence
    return build_coupled(parse_aircraft({
        "name": "stiff", "boundary": {"type": "clamped", "node": [0, 0, 0]},
        "beams": [{"name": "w", "up": [0, 0, 1],
                   "segments": [{"start": [0, 0, 0], "end": [0, 4, 0], "elements": 4}],
                   "EA": s, "GA2": s, "GA3": s, "GJ": s, "EI2": s, "EI3": s, "mass": 1.0,
                   "I1": 0.01, "I2": 0.01, "I3": 0.01,
                   "aero": {"chord": 0.8, "elastic_axis": -0.2, "cl_alpha": 5.5, "cm0": 0.0,
                            "cd0": 0.0}}]}), lift_axis=lift_axis)


def test_both_families_have_one_default_lift_axis():
    coupled = inspect.signature(build_coupled).parameters["lift_axis"].default
    free = inspect.signature(build_free_flight).parameters["lift_axis"].default
    assert coupled == free == "wind"
    m = build_coupled(load_aircraft("patil_wing", elements_scale=4 / 48))
    assert m.lift_axis == m.assembled.lift_axis == "wind"
    with pytest.raises(ValueError, match="lift_axis"):
        build_coupled(load_aircraft("patil_wing", elements_scale=4 / 48), lift_axis="body")


@pytest.mark.parametrize("axis", ["wind", "normal"])
def test_steady_lift_direction(axis):
    # A rigid wing at 4 deg without profile drag: the wind axis puts the whole force normal
    # to the free stream U (cos a, 0, sin a) (the Kutta-Joukowski force: leading-edge
    # suction tilts it forward, F_x / F_z = -tan a), the chord-normal axis along body z
    # (F_x = 0). The strip forces are read off the residual at the undeformed structure
    # (elastic forces zero) with the aerodynamic states of the equilibrium; exact up to the
    # residual elastic twist (~1e-9 rad) and round-off.
    m = stiff_wing(axis)
    a = np.deg2rad(4.0)
    tr = static_equilibrium(m, speed=30.0, rho=1.2, aoa=a)
    asm, n = m.assembled, m.n_q
    x = tr.x.copy()
    x[:n] = m.beam.q0()
    par = m.par(tr.params, m.beam.identity_ref(), 0.0)
    _, alg = asm.residual(x, np.zeros(n), tr.u, np.zeros(m.n_strips), par)
    f = -np.asarray(alg).ravel().reshape(-1, 6)[:, :3].sum(axis=0)  # aero force on the nodes
    assert f[2] > 0
    expected = -np.tan(a) if axis == "wind" else 0.0
    assert f[0] / f[2] == pytest.approx(expected, abs=1e-7)
    assert abs(f[1]) <= 1e-7 * f[2]


@pytest.fixture(scope="module")
def small():
    return load_aircraft("patil_wing", elements_scale=6 / 48)


def test_dead_tip_force_equilibrium_is_the_structural_one(small):
    # zero root AoA, no drag: the deflected wing meets the air edge-on (no lift), so the
    # aeroelastic equilibrium under a dead tip force is the bare structure's; both solvers
    # converge to ~1e-9 of the load, which bounds the position difference far below 1e-7 m
    m = build_coupled(small, profile_drag=False)
    tip = small.tip_node()
    forces = np.zeros((small.n_nodes, 3))
    forces[tip, 2] = 30.0
    tr = static_equilibrium(m, speed=25.0, rho=RHO, forces=forces, steps=2)
    st = solve_static(m.beam, NodalLoads.zeros(small.n_nodes).add(tip, [0, 0, 30.0, 0, 0, 0]),
                      steps=2)
    assert tr.tip_displacement(m)[2] > 1.5  # a large deflection: 10 % of the span
    np.testing.assert_allclose(tr.positions, st.positions, atol=1e-7)
    np.testing.assert_array_equal(tr.forces, forces)
    # no lift: the aerodynamic states [m] are round-off of the sections' tilt (~1e-13)
    assert np.abs(tr.x[2 * m.n_q:]).max() < 1e-10
    with pytest.raises(ValueError, match="forces"):
        static_equilibrium(m, speed=25.0, rho=RHO, forces=np.zeros(3))
    with pytest.raises(ValueError, match="applied nodal forces"):
        simulate_wing(m, tr, np.array([0.0, 0.1]), rtol=1e-5, atol=1e-6)


def test_lift_axes_agree_about_an_edge_on_equilibrium(small):
    # Without drag, about the tip-load equilibrium at zero AoA the circulatory lift is zero
    # and the local wind is along the chord: the wind axis equals the chord normal there, so
    # both axes have the same Jacobian (the flutter curve of the tip-load case does not
    # depend on the lift axis). With drag the wind axis turns the drag with the wind, which
    # adds a term D dalpha normal to the chord: the Jacobians differ.
    forces = np.zeros((small.n_nodes, 3))
    forces[small.tip_node(), 2] = 30.0
    jac = {}
    for drag in (False, True):
        for axis in ("wind", "normal"):
            m = build_coupled(small, profile_drag=drag, lift_axis=axis)
            tr = static_equilibrium(m, speed=25.0, rho=RHO, forces=forces, steps=2)
            lin = linearise(m, tr)
            jac[drag, axis] = (lin.A.toarray(), lin.E.toarray())
    for k in range(2):
        a, b = jac[False, "wind"][k], jac[False, "normal"][k]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(a).max())
    a, b = jac[True, "wind"][0], jac[True, "normal"][0]
    assert np.abs(a - b).max() > 1e-6 * np.abs(a).max()
