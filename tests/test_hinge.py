"""Flap hinge moments: the linearisation against central differences of the full model."""

from __future__ import annotations

import numpy as np
import pytest

from casgla.aircraft import load_aircraft
from casgla.hinge import hinge_moment_function, linear_hinge_moments
from casgla.system import build_system


def _build(model, scale):
    ac = load_aircraft(model, elements_scale=scale)
    s = build_system(ac)
    fc = ac.flight
    # loaded equilibria (clamped wing: gravity, 1 deg; free flight: level trim): the hinge
    # moment and its derivatives are those of a deformed wing, not of the flat one
    if s.family == "wing":
        eq = s.equilibrium(speed=fc.speed, rho=fc.rho, aoa=fc.aoa, gravity=fc.gravity)
    else:
        eq = s.equilibrium(speed=fc.speed, rho=fc.rho)
    lin = s.linearise(eq)
    return s, eq, lin, linear_hinge_moments(s, eq, lin)


@pytest.fixture(scope="module")
def wing():
    return _build("patil_wing", 0.5)


@pytest.fixture(scope="module", params=["wing", "flight"])
def family(request, wing):
    if request.param == "wing":
        return wing
    from casgla.aircraft import list_models

    if "uav" not in list_models():
        pytest.skip("models/uav.toml not installed")
    return _build("uav", 0.25)  # a coarse free-flying UAV: flap and elevator hinges


def _full(s, eq):
    """The full model's hinge moment H(x, u, w_g) with the consistent accelerations."""
    f = hinge_moment_function(s)
    asm = s.assembled

    def H(x, u, w):
        z = asm.consistent_z(x, u, w, eq.par)
        return np.asarray(f(x, z, u, w, eq.par)).ravel()

    return H


def test_linear_hinge_moment_matches_central_differences(family):
    s, eq, lin, lo = family
    H = _full(s, eq)
    lay = s.assembled.layout
    w0 = np.zeros(lay.n_strips)
    eps = np.finfo(float).eps
    # central differences: truncation ~ h^2 |H'''|/6, rounding ~ eps |H| / h; with unit
    # directions and inputs of order one the optimum is h ~ eps^(1/3) ~ 6e-6 (both errors
    # ~ eps^(2/3) ~ 4e-11 relative, far below the 1e-6 asked for)
    h = eps ** (1 / 3)
    rng = np.random.default_rng(1)
    cases = []
    for _ in range(3):
        d = rng.standard_normal(lay.n_x)
        d /= np.linalg.norm(d)
        cases.append(("x", d, float(lo.C[0] @ d)))
    for i in range(lay.n_surfaces):
        for j, D in enumerate((lo.Dc, lo.Dc1, lo.Dc2)):
            du = np.zeros(lay.n_u)
            du[j * lay.n_surfaces + i] = 1.0
            cases.append(("u", du, float(D[i, i]), i))
    cases = [c if len(c) == 4 else c + (0,) for c in cases]
    for kind, d, lin_v, i in cases:
        def at(sg, kind=kind, d=d, i=i):
            if kind == "x":
                return H(eq.x + sg * h * d, eq.u, w0)[i]
            return H(eq.x, eq.u + sg * h * d, w0)[i]

        fd = (at(1) - at(-1)) / (2 * h)
        assert lin_v != 0.0
        assert abs(fd - lin_v) <= 1e-6 * abs(lin_v), (kind, fd, lin_v)
    dw = np.ones(lay.n_strips)
    # both families: the lift is along the local wind (casgla.kernels)
    # lift along the local wind: a gust tilts it at once, the accelerations and with
    # them the apparent-mass hinge moment respond instantly (a small feedthrough).
    # Its central difference: rounding eps |H| / hg ~ 1e-12 against a value ~ 1e-5,
    # truncation ~ hg^2 relative; hg = 1e-4 m/s keeps both below 1e-6
    hg = 1e-4
    fd = (H(eq.x, eq.u, w0 + hg * dw) - H(eq.x, eq.u, w0 - hg * dw)) / (2 * hg)
    lin_g = lo.Dg @ dw
    assert np.all(np.abs(fd - lin_g) <= 1e-6 * np.abs(lin_g) + 1e-9 * np.abs(
        np.diag(lo.Dc)))
    # and small: below 1e-3 of the hinge moment of a flap deflection of the gust's
    # angle (1/U rad per m/s), the rule by which the design drops it
    assert np.all(np.abs(lo.Dg).sum(axis=1) * eq.speed < 1e-3 * np.abs(np.diag(lo.Dc)))


def test_hinge_moment_rows_project_and_evaluate(wing):
    s, eq, lin, lo = wing
    assert lo.names == ("hinge_moment_flap",)
    V = np.eye(lin.n)[:, :5]
    p = lo.project(V)
    assert p.C.shape == (1, 5)
    np.testing.assert_array_equal(p.C, lo.C[:, :5])
    v = lo.evaluate(np.zeros((2, lin.n)), [[1.0], [0.0]], [[0.0], [1.0]], [[0.0], [0.0]],
                    np.zeros((2, lin.Bg.shape[1])))
    np.testing.assert_allclose(v[:, 0], [lo.Dc[0, 0], lo.Dc1[0, 0]], rtol=1e-15)
    with pytest.raises(ValueError, match="unknown output"):
        lo.index("hinge_moment_aileron")
