"""Issue 6 acceptance: Riccati vs LMI on seeded random plants and sourced benchmarks."""

import warnings

import numpy as np
import pytest

from casgla.control import LMI, Riccati, synthesise
from casgla.control import benchmarks as bm

# 24 seeded random plants, orders 3…8, with and without D11 (the study goes to 60).
RANDOM = [(seed, 3 + seed % 6) for seed in range(24)]


def _check(K):
    # stabilising, and the independently verified norm within 1e-3 of the claim
    assert np.all(K.closed_loop_poles.real < 0)
    assert abs(K.gamma_verified / K.gamma_reported - 1.0) < 1e-3


@pytest.mark.parametrize("seed, n", RANDOM)
def test_random_riccati_vs_lmi(seed, n):
    P = bm.random_plant(seed, n, nw=2 + seed % 2, nz=2 + seed % 2, d11=seed % 3 == 0)
    R = synthesise(P, Riccati())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # inaccurate solves are verified below
        L = synthesise(P, LMI())
    _check(R)
    _check(L)
    # issue 6: agree on the optimal γ within 0.5 %
    assert abs(L.gamma_optimal / R.gamma_optimal - 1.0) < 5e-3


@pytest.mark.parametrize("bench", [b for b in bm.benchmarks() if b.regular or
                                   b.name == "COMPleib AC16"], ids=lambda b: b.name)
def test_benchmarks_riccati_vs_lmi(bench):
    R = synthesise(bench.plant, Riccati())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        L = synthesise(bench.plant, LMI())
    _check(R)
    _check(L)
    assert abs(L.gamma_optimal / R.gamma_optimal - 1.0) < 5e-3


@pytest.mark.parametrize("bench", [b for b in bm.benchmarks() if not b.regular and
                                   b.name != "COMPleib AC16"], ids=lambda b: b.name)
def test_singular_benchmarks(bench):
    # D21 = 0: the LMI solves the exact problem; Riccati only with an explicit
    # regularisation, whose γ(ε) bounds the controller's norm on the given plant.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        L = synthesise(bench.plant, LMI())
    _check(L)
    R = synthesise(bench.plant, Riccati(regularise=1e-4))
    assert R.diagnostics["gamma_on_given_plant"] <= R.gamma_verified * (1 + 1e-9)
    # γ(ε) and the LMI's γ approach γ* from above; at ε = 1e-4 they agree within 0.5 %
    assert abs(L.gamma_optimal / R.gamma_optimal - 1.0) < 5e-3
