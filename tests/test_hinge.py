"""Flap hinge moments: the linearisation against central differences of the full model."""

from __future__ import annotations

import numpy as np
import pytest

from casgla.aircraft import load_aircraft
from casgla.hinge import hinge_moment_function, linear_hinge_moments
from casgla.system import build_system


@pytest.fixture(scope="module")
def wing():
    ac = load_aircraft("patil_wing", elements_scale=0.5)
    s = build_system(ac)
    fc = ac.flight
    # a loaded equilibrium (gravity, 1 deg): the hinge moment and its derivatives are
    # those of a deformed wing, not of the flat one
    eq = s.equilibrium(speed=fc.speed, rho=fc.rho, aoa=fc.aoa, gravity=fc.gravity)
    lin = s.linearise(eq)
    return s, eq, lin, linear_hinge_moments(s, eq, lin)


def _full(s, eq):
    """The full model's hinge moment H(x, u, w_g) with the consistent accelerations."""
    f = hinge_moment_function(s)
    asm = s.assembled

    def H(x, u, w):
        z = asm.consistent_z(x, u, w, eq.par)
        return float(np.asarray(f(x, z, u, w, eq.par)).ravel()[0])

    return H


def test_linear_hinge_moment_matches_central_differences(wing):
    s, eq, lin, lo = wing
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
    for j, D in enumerate((lo.Dc, lo.Dc1, lo.Dc2)):
        du = np.zeros(lay.n_u)
        du[j * lay.n_surfaces] = 1.0
        cases.append(("u", du, float(D[0, 0])))
    for kind, d, lin_v in cases:
        def at(sg, kind=kind, d=d):
            if kind == "x":
                return H(eq.x + sg * h * d, eq.u, w0)
            return H(eq.x, eq.u + sg * h * d, w0)

        fd = (at(1) - at(-1)) / (2 * h)
        assert lin_v != 0.0
        assert abs(fd - lin_v) <= 1e-6 * abs(lin_v), (kind, fd, lin_v)
    # the gust acts through the Kuessner states only (psi(0) = 0): no instantaneous
    # feedthrough, and the full model agrees
    assert np.all(lo.Dg == 0.0)
    dw = np.ones(lay.n_strips)
    assert H(eq.x, eq.u, w0 + h * dw) == pytest.approx(H(eq.x, eq.u, w0 - h * dw), abs=0.0,
                                                        rel=1e-12)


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
