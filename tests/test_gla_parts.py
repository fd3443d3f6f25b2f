"""GLA building blocks with closed-form answers: metrics, the dense modal model."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl

from casgla.aircraft import load_aircraft
from casgla.gla import GLAResponse, metrics, modal_model
from casgla.linearise import linearise
from casgla.model import build_coupled
from casgla.trim import static_equilibrium


def _resp(t, tip, delta, closed):
    z = np.zeros_like(t)
    return GLAResponse(t, tip, 2 * tip, delta, np.gradient(delta, t), z, z, "rom", closed, 0.0)


def test_metrics_closed_form():
    t = np.linspace(0.0, 1.0, 2001)
    s = np.sin(2 * np.pi * t)
    m = metrics(_resp(t, s, 0 * t, False), _resp(t, 0.25 * s, -0.1 * s, True), gamma=1.5)
    assert m.tip_peak_reduction == pytest.approx(0.75, rel=1e-12)
    # RMS of a full sine period is 1/sqrt(2); the trapezoid rule is exact to ~1e-7 here
    assert m.tip_rms_open == pytest.approx(2 ** -0.5, rel=1e-6)
    assert m.tip_rms_reduction == pytest.approx(0.75, rel=1e-9)
    assert m.root_moment_peak_reduction == pytest.approx(0.75, rel=1e-12)
    assert m.delta_max == pytest.approx(0.1, rel=1e-6)
    assert m.delta_extreme < 0  # the largest flap excursion is downward here
    assert m.gamma == 1.5


def test_metrics_reject_mismatched_grids_and_nan():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match="time grid"):
        metrics(_resp(t, t, t, False), _resp(t[:-1], t[:-1], t[:-1], True), gamma=1.0)
    with pytest.raises(ValueError, match="tip_z"):
        _resp(t, np.full_like(t, np.nan), t, True)


def test_modal_model_keeps_the_selected_eigenvalues():
    ac = load_aircraft("patil_wing", elements_scale=0.25)
    model = build_coupled(ac)
    trim = static_equilibrium(model, speed=20.0, rho=0.0889, aoa=np.deg2rad(1.0), gravity=0.0,
                              steps=2)
    lin = linearise(model, trim)
    rom = modal_model(lin, n_structural=3, n_gust=2)
    lam = np.sort_complex(np.linalg.eigvals(rom.A))
    # the real form is block diagonal in the eigenvalues: equal to round-off
    assert np.allclose(lam, np.sort_complex(rom.eigenvalues), rtol=1e-12, atol=1e-12)
    E, A = lin.E.toarray(), lin.A.toarray()
    n = A.shape[0]
    eps = np.finfo(float).eps
    nA, nE = np.linalg.norm(A, 2), np.linalg.norm(E, 2)  # |A| ~ 3e9 (stiff axial rows)
    # the basis spans an invariant subspace: A V = E V A_r up to the backward error of a
    # backward-stable QZ, |(dA, dE)| <= n eps |(A, E)| (a machine-independent bound)
    V = rom.V
    res = np.linalg.norm(A @ V - E @ V @ rom.A, 2)
    assert res <= n * eps * (nA + nE * np.linalg.norm(rom.A, 2)) * np.linalg.norm(V, 2)
    # each kept eigenvalue is one of the full pencil: a second QZ agrees within the forward
    # error bound kappa(lambda) n eps (|A| + |lambda| |E|), kappa = |x| |y| / |y^H E x|;
    # with |A| ~ 3e9 that bound is ~1e-6 absolute, not a fixed relative 1e-8
    full, vl, vr = sl.eig(A, E, left=True, right=True)
    for ev in rom.eigenvalues:
        k = int(np.argmin(np.abs(full - ev)))
        x, y = vr[:, k], vl[:, k]
        kappa = np.linalg.norm(x) * np.linalg.norm(y) / abs(y.conj() @ E @ x)
        assert abs(full[k] - ev) <= kappa * n * eps * (nA + abs(ev) * nE)


def test_design_gust_delays_are_relative_and_grouped_by_band():
    """The design gust's Padé delays: a delay common to every strip is dropped (it leaves
    every |G(jω)| unchanged), strips whose delays span less than GROUP_PHASE/ω_max share a
    group, and the later group's Padé delay is relative to the first group's mean."""
    from casgla.gla.design import GROUP_PHASE, gust_model

    rng = np.random.default_rng(3)
    Bg = rng.standard_normal((5, 6))
    shape = np.ones(6)
    # all strips 40 ms late: one group, no filter at all
    Bgg, F, rec = gust_model(Bg, shape, delays=np.full(6, 0.04), omega_max=30.0)
    assert F is None and Bgg.shape == (5, 1)
    np.testing.assert_allclose(Bgg[:, 0], Bg.sum(axis=1), rtol=1e-14)
    # a wing (spread 6 ms < 0.25/30 s) and a tail 0.13 s behind
    tau = np.array([0.0, 0.003, 0.006, 0.133, 0.134, 0.135])
    assert 0.006 < GROUP_PHASE / 30.0
    Bgg, F, rec = gust_model(Bg, shape, delays=tau, omega_max=30.0)
    assert rec["group_sizes"] == [3, 3]
    assert rec["delays_s"][0] == 0.0
    assert rec["delays_s"][1] == pytest.approx(0.134 - 0.003, rel=1e-12)
    # the filter: unit gain to the first group, the tail's Padé delay to the second (all-
    # pass, phase -2 atan((x/2) / (1 - x^2/12)) at x = ω T = 1)
    T = rec["delays_s"][1]
    w = 1.0 / T
    H = np.asarray(F(1j * w)).ravel()
    assert abs(H[0] - 1.0) < 1e-12 and abs(abs(H[1]) - 1.0) < 1e-12
    assert np.angle(H[1]) == pytest.approx(-2 * np.arctan(0.5 / (1 - 1 / 12)), abs=1e-12)
    # at a higher band the wing splits into groups of its own
    _, _, rec2 = gust_model(Bg, shape, delays=tau, omega_max=200.0)
    assert len(rec2["group_sizes"]) > 2
