"""Cubic NMOR terms: the second-order manifold and the cubic coefficients (casgla.rom)."""

from __future__ import annotations

import numpy as np
import pytest

from casgla.aircraft import load_aircraft
from casgla.gust import GustField, OneMinusCosine
from casgla.linearise import linearise
from casgla.model import build_coupled
from casgla.rom import ReducedModel, _second_derivatives, reduce
from casgla.trim import static_equilibrium


@pytest.fixture(scope="module")
def cubic():
    """The Patil wing at its GLA condition (20 m/s, 1 deg), 8 elements, 3 structural modes."""
    ac = load_aircraft("patil_wing", elements_scale=1 / 6)
    fc = ac.flight
    model = build_coupled(ac)
    trim = static_equilibrium(model, speed=fc.speed, rho=fc.rho, aoa=fc.aoa)
    lin = linearise(model, trim)
    return model, trim, lin, reduce(lin, n_structural=3, cubic=True, model=model)


def _invariance_residual(model, trim, lin, rom, eta, order: int) -> tuple[np.ndarray, ...]:
    """``G`` on the ROM's expansion ``x = x0 + V eta + 1/2 Theta(eta, eta)``, ``x' = dx/deta
    eta'``, with ``eta'`` the ROM's vector field truncated at ``order``: projected on the
    retained (``W^T``) and on the truncated modes (``P = I - E V W^T``)."""
    G = _second_derivatives(model, lin)[0]
    Th = rom.Theta
    z = np.zeros(model.n_strips)
    x = trim.x + rom.V @ eta + 0.5 * np.einsum("abn,a,b->n", Th, eta, eta)
    J = rom.V + np.einsum("abn,b->na", Th, eta)  # dx/deta
    ed = rom.A @ eta
    if order >= 2:
        ed = ed + np.einsum("kij,i,j->k", rom.D, eta, eta)
    if order >= 3:
        ed = ed + np.einsum("kabc,a,b,c->k", rom.D3, eta, eta, eta)
    g = np.asarray(G(x, J @ ed, z)).ravel()
    E = lin.E
    return rom.W.T @ g, g - E @ (rom.V @ (rom.W.T @ g))


def test_manifold_is_graph_style_and_symmetric(cubic):
    _, _, lin, rom = cubic
    Th = rom.Theta
    assert Th.shape == (rom.m, rom.m, lin.n)
    assert np.allclose(Th, Th.transpose(1, 0, 2), rtol=0, atol=1e-12 * np.abs(Th).max())
    # W^T E Theta = 0: eta stays the modal coordinate W^T E (x - x0)
    WE = (lin.E.T @ rom.W).T
    assert np.abs(np.einsum("kn,abn->kab", WE, Th)).max() <= 1e-9 * np.abs(Th).max()
    assert np.allclose(rom.C2, np.einsum("on,abn->oab", np.asarray(lin.C), Th))
    D3 = rom.D3
    # symmetrised by a sum of permutations: equal up to the round-off of that sum
    for p in ((0, 2, 1, 3), (0, 1, 3, 2), (0, 3, 2, 1)):
        assert np.allclose(D3, D3.transpose(p), rtol=0, atol=1e-10 * np.abs(D3).max())


def test_expansion_is_invariant_to_third_order(cubic):
    """The cubic coefficients are the third-order Taylor coefficients of the exact model on
    the ROM's expansion, and the manifold removes the second-order residual of the
    truncated modes."""
    model, trim, lin, rom = cubic
    rng = np.random.default_rng(1)
    d = rng.standard_normal(rom.m)
    d /= np.abs(rom.V @ d).max()  # unit largest displacement / rotation component

    def odd(h, order):  # the odd part removes the (large) fourth-order residual
        rp = _invariance_residual(model, trim, lin, rom, h * d, order)[0]
        rm = _invariance_residual(model, trim, lin, rom, -h * d, order)[0]
        return (rp - rm) / (2 * h**3)

    # h: the Richardson-extrapolated truncation is O(h^4) and the round-off of the odd
    # difference (G's noise, ~2e-6 N on the stiff rows, over 2 h^3) falls as h^-3; at
    # h = 0.04 both are below 1e-3 of |D3(d, d, d)| for any direction (measured 0.8-3.4e-4
    # over four seeds), at h = 0.01 the round-off reaches 5e-3 on some directions
    h = 0.04
    c3 = np.einsum("kabc,a,b,c->k", rom.D3, d, d, d)
    # without D3 the residual's third-order coefficient is -D3(d, d, d); Richardson on
    # h, h/2 removes the O(h^2) truncation
    fd = (4 * odd(h / 2, 2) - odd(h, 2)) / 3
    assert np.abs(fd + c3).max() <= 1e-3 * np.abs(c3).max()
    # with D3 the odd residual is fifth order: halving h divides it by 4 (measured 4.0)
    r = odd(h, 3), odd(h / 2, 3)
    assert 3.0 < np.abs(r[0]).max() / np.abs(r[1]).max() < 5.0
    # truncated modes: third-order residual with the manifold (ratio 8 on halving h;
    # measured 8.0), second order (ratio 4) without it
    p = [np.abs(_invariance_residual(model, trim, lin, rom, s * d, 3)[1]).max()
         for s in (h, h / 2)]
    assert 6.5 < p[0] / p[1] < 10.0


def test_cubic_simulation_paths_agree_and_reload(cubic, tmp_path):
    model, _, _, rom = cubic
    t = np.linspace(0.0, 3.0, 151)
    gf = GustField(OneMinusCosine.from_duration(duration=1.0, speed=20.0, amplitude=0.4),
                   20.0, model.strip_le_x, t0=0.2)
    a = rom.simulate(t, gust=gf, cubic=True)  # CasADi graph (distinct monomials)
    b = rom.simulate(t, gust=gf.velocity, cubic=True)  # NumPy right-hand side
    # both integrate to rtol 1e-8: agreement far below the ROM's own error
    assert np.abs(a.y - b.y).max() <= 1e-5 * np.abs(a.y).max()
    assert a.cubic and a.quadratic
    assert np.allclose(a.y, rom.outputs(a.eta, second_order=True))
    back = ReducedModel.load(rom.save(tmp_path / "cubic_rom"))
    assert np.array_equal(back.D3, rom.D3) and np.array_equal(back.C2, rom.C2)


def test_cubic_requests_need_the_terms(cubic):
    model, _, lin, _ = cubic
    rom = reduce(lin, n_structural=2)
    with pytest.raises(ValueError, match="cubic"):
        rom.rhs(np.zeros(rom.m), cubic=True)
    with pytest.raises(ValueError, match="second_order"):
        rom.outputs(np.zeros(rom.m), second_order=True)
    with pytest.raises(ValueError, match="model"):
        reduce(lin, n_structural=2, cubic=True)



def test_recorded_resonances_match_the_dense_spectrum(cubic):
    import scipy.linalg as sla

    from casgla.rom import _filter_states

    _, _, lin, rom = cubic
    res = rom.selection["resonances"]
    assert res and all(a["relative_distance"] <= b["relative_distance"]
                       for a, b in zip(res, res[1:], strict=False))
    mu = sla.eig(lin.A.toarray(), lin.E.toarray(), right=False)
    mu = mu[np.isfinite(mu)]
    excluded = np.concatenate([np.linalg.eigvals(rom.A),
                               lin.A.diagonal()[_filter_states(lin)]])
    trunc = np.array([m for m in mu if np.min(np.abs(excluded - m)) > 1e-6 * max(abs(m), 1)])
    for r in res:
        s = complex(*r["pair_sum"])
        # ARPACK's nearest truncated eigenvalue is the dense spectrum's (QZ round-off)
        best = trunc[np.argmin(np.abs(trunc - s))]
        assert abs(complex(*r["nearest_truncated"]) - best) <= 1e-6 * max(abs(best), 1.0)
