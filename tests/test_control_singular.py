"""Singular and degenerate H∞ problems: ε-continuation, optimality cross-check, reported
γ equal to the achieved norm, vanishing infima, and the stability margin."""

import os
import warnings
from pathlib import Path

import control as ct
import numpy as np
import pytest

from casgla.control import (
    LMI,
    Riccati,
    VerificationError,
    hinf_norm,
    plant_from_matrices,
    synthesise,
)
from casgla.control import benchmarks as bm
from casgla.control.synthesis import verify_design
from casgla.control.types import RawDesign

# The seeded family of singular plants (singular D12 and/or D21, lightly damped poles);
# one of each structure and order 3-5.
SINGULAR = [(st, seed, 3 + seed) for st in ("d21_zero", "d12_zero", "both_singular",
                                             "lightly_damped") for seed in range(2)]


def _lmi(P):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return synthesise(P, LMI())


def _check_reported(K):
    # the reported γ is the controller's own verified norm, both ways, within 1e-3
    assert np.all(K.closed_loop_poles.real < 0)
    assert abs(K.gamma_verified / K.gamma_reported - 1.0) < 1e-3


@pytest.mark.parametrize("structure, seed, n", SINGULAR)
def test_riccati_continuation_on_singular_plants(structure, seed, n):
    # Riccati() solves the singular problem by ε-continuation and reports the norm it
    # verified on the plant as given; within 0.5 % of the LMI optimum (issue tolerance;
    # measured 0.001-0.03 % on this family).
    P = bm.structured_plant(seed, n, structure)
    R = synthesise(P, Riccati())
    L = _lmi(P)
    _check_reported(R)
    _check_reported(L)
    assert R.diagnostics["regularisation"] and "continuation" in R.diagnostics
    assert "gamma_on_given_plant" not in R.diagnostics  # the claim is on the given plant
    assert abs(R.gamma_verified / L.gamma_optimal - 1.0) < 5e-3


@pytest.mark.parametrize("bench", [b for b in bm.benchmarks() if not b.regular and
                                   b.name != "COMPleib AC16"], ids=lambda b: b.name)
def test_riccati_continuation_on_singular_benchmarks(bench):
    R = synthesise(bench.plant, Riccati())
    L = _lmi(bench.plant)
    _check_reported(R)
    assert abs(R.gamma_verified / L.gamma_optimal - 1.0) < 5e-3


def test_noise_free_gla_plant_by_riccati():
    # the paper's plant: D21 = 0 and actuator integrators no gust drives (A4 at s = 0)
    P = bm.aeroelastic_modal_plant(0)
    R = synthesise(P, Riccati())
    _check_reported(R)
    kinds = " ".join(R.diagnostics["regularisation"])
    assert "sensor noise" in kinds and "process noise" in kinds
    L = _lmi(P)
    assert abs(R.gamma_verified / L.gamma_optimal - 1.0) < 5e-3


@pytest.mark.parametrize("bench", [b for b in bm.benchmarks() if b.name != "COMPleib AC16"],
                         ids=lambda b: b.name)
def test_lmi_optimum_cross_checked(bench):
    # The LMI reaches the optimum within 0.1 % of the second method's verified norm, or
    # says that it did not (diagnostics["optimal"] False, with the gap in the note).
    L = _lmi(bench.plant)
    _check_reported(L)
    cc = L.diagnostics["cross_check"]
    ref = cc["gamma_verified"]
    if L.diagnostics["optimal"]:
        assert L.gamma_optimal <= ref * (1.0 + 1e-3)
    else:
        assert "optimality_note" in L.diagnostics or L.diagnostics["pass1"]["inaccurate"]


@pytest.mark.parametrize("seed", range(2))
def test_vanishing_infimum_is_reported(seed):
    # every state actuated and measured, no control penalty: high gain drives the norm
    # to 0, so γ* = 0 is not attained; the method says so and reports its controller's
    # own verified norm
    P = bm.structured_plant(seed, 3 + seed, "infimum_zero")
    R = synthesise(P, Riccati())
    _check_reported(R)
    assert R.diagnostics["infimum_zero"] and R.gamma_optimal == 0.0
    assert "infimum" in R.diagnostics["infimum_note"]


@pytest.mark.parametrize("seed, n", [(0, 3), (1, 4), (2, 3)])
def test_lmi_vanishing_infimum(seed, n):
    # the reconstruction used to fail on two of these three (issue); now every one gives
    # a verified controller and the infimum-0 report
    P = bm.structured_plant(seed, n, "infimum_zero")
    L = _lmi(P)
    _check_reported(L)
    assert L.diagnostics["infimum_zero"] and L.gamma_optimal == 0.0


def _static_design(gain):
    P = plant_from_matrices([[1.0, 0.0], [0.0, -10.0]], [[1.0], [1.0]], [[1.0], [0.0]],
                            [[1.0, 1.0], [0.0, 0.0]], [[1.0, 0.0]], None, [[0.0], [1.0]],
                            [[0.1]])
    raw = RawDesign(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[gain]]),
                    1.0)
    return P, raw


def test_reported_gamma_above_achieved_is_rejected():
    # a claim 8.4x above what the controller achieves is as wrong as one below it
    P, raw = _static_design(-3.0)
    loop = verify_design(P, raw, method="toy", solve_time=0.0, verify_rtol=0.99)
    g = loop.gamma_verified
    bad = RawDesign(raw.Ak, raw.Bk, raw.Ck, raw.Dk, 8.4 * g)
    with pytest.raises(VerificationError, match="above the verified"):
        verify_design(P, bad, method="toy", solve_time=0.0)
    ok = RawDesign(raw.Ak, raw.Bk, raw.Ck, raw.Dk, g * (1 + 5e-4))
    assert verify_design(P, ok, method="toy", solve_time=0.0).gamma_verified == g


def test_pole_near_axis_is_not_stable():
    # u = -(1 + 8e-9) y moves the plant's pole at +1 rad/s to -8e-9 rad/s: far inside
    # the rounding error of a plant whose own scale is 10 rad/s (threshold 1e-8 · 10)
    P, raw = _static_design(-(1.0 + 8e-9))
    raw = RawDesign(raw.Ak, raw.Bk, raw.Ck, raw.Dk, 1e9)
    with pytest.raises(VerificationError, match="does not stabilise"):
        verify_design(P, raw, method="toy", solve_time=0.0)
    # and a pole at -8e-9 beside a controller pole at -1e8 is within its rounding error
    with pytest.warns(UserWarning, match="not stable"):
        r = hinf_norm((np.diag([-8e-9, -1e8]), np.ones((2, 1)), np.ones((1, 2)),
                       np.zeros((1, 1))))
    assert not r.stable
    # a slow but resolvable pole stays stable (stiff test of test_control_norms)
    assert hinf_norm((np.diag([-1e-3, -1e5]), np.ones((2, 1)), np.ones((1, 2)),
                      np.zeros((1, 1)))).stable


COMPLEIB = os.environ.get("CASGLA_COMPLEIB")


@pytest.mark.slow
@pytest.mark.skipif(not COMPLEIB, reason="set CASGLA_COMPLEIB to a directory of COMPleib "
                    ".npz files (studies/compleib/convert.py); COMPleib is not shipped")
def test_compleib_set():
    # every moderate problem: both methods verified, the LMI within 0.1 % of the best
    # verified norm or saying that it is not
    files = sorted(Path(COMPLEIB).glob("*.npz"))
    assert files
    for f in files:
        try:
            b = bm.compleib_plant(f)
        except ValueError:
            continue
        if b.plant.n_states > 12:
            continue
        try:
            R = synthesise(b.plant, Riccati())
        except ValueError:
            continue  # not stabilisable / detectable
        L = _lmi(b.plant)
        _check_reported(R)
        _check_reported(L)
        best = min(R.gamma_verified, L.gamma_verified)
        assert L.gamma_optimal <= best * (1 + 1e-3) or not L.diagnostics["optimal"], f.stem


def test_continuation_controller_is_a_plain_state_space():
    P = bm.structured_plant(0, 3, "d21_zero")
    K = synthesise(P, Riccati())
    assert isinstance(K.system, ct.StateSpace) and K.order == P.n_states
