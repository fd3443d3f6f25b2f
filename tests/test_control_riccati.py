"""Riccati γ-iteration and the hinfsyn backend: closed forms, singular cases, errors."""

import numpy as np
import pytest

from casgla.control import (
    LMI,
    Hinfsyn,
    Riccati,
    SynthesisError,
    VerificationError,
    plant_from_matrices,
    synthesise,
)
from casgla.control import benchmarks as bm


@pytest.mark.parametrize("a", [-2.0, -0.5, 0.0, 0.5, 2.0])
def test_scalar_output_feedback_closed_form(a):
    # γ* = a + sqrt(a² + 2), derived in benchmarks.scalar_output_feedback; the bisection
    # stops at rtol = 1e-5, so 1e-4 is met with margin.
    K = synthesise(bm.scalar_output_feedback(a), Riccati())
    ref = bm.scalar_output_feedback_gamma(a)
    assert abs(K.gamma_optimal / ref - 1.0) < 1e-4
    assert K.gamma_verified >= ref * (1 - 1e-6)  # no controller beats γ*
    assert abs(K.gamma_verified / K.gamma_reported - 1.0) < 1e-3


@pytest.mark.parametrize("a, b1, b2, c", [(-1.0, 1.0, 2.0, 3.0), (-0.2, 2.0, 0.5, 1.0)])
def test_state_feedback_closed_form(a, b1, b2, c):
    # γ* = |b1 c| / sqrt(a² + b2² c²) (static state feedback, derived in benchmarks);
    # y = x with D21 = 0 takes the state-feedback branch, whose controller is static.
    K = synthesise(bm.scalar_state_feedback(a, b1, b2, c), Riccati())
    ref = bm.scalar_state_feedback_gamma(a, b1, b2, c)
    assert K.diagnostics["state_feedback"]
    assert K.order == 0
    assert abs(K.gamma_optimal / ref - 1.0) < 1e-4


@pytest.mark.parametrize("D11", [[[0.5, 0.3], [0.4, 0.9]], [[0.1, 1.2], [0.7, -0.4]],
                                 [[1.5, 0.2], [0.3, 2.0]]])
def test_parrott_general_d11(D11):
    # γ* = max(σ̄[d11 d12], σ̄[d11; d21]) (Parrott): exercises the general-D11 formulas.
    K = synthesise(bm.parrott_plant(D11), Riccati())
    ref = bm.parrott_gamma(D11)
    assert abs(K.gamma_optimal / ref - 1.0) < 1e-4
    assert K.gamma_verified <= K.gamma_reported * (1 + 1e-3)


def test_d22_loop_shift_keeps_gamma():
    # Loop shifting maps controllers one-to-one, so γ* does not depend on D22; the
    # controller is verified on the plant with D22 ≠ 0.
    P0 = bm.random_plant(3, 4)
    b = P0.blocks()
    P = plant_from_matrices(*b[:8], [[0.7]])
    K0 = synthesise(P0, Riccati())
    K = synthesise(P, Riccati())
    assert abs(K.gamma_optimal / K0.gamma_optimal - 1.0) < 2e-5
    L = synthesise(P, LMI())
    assert abs(L.gamma_optimal / K0.gamma_optimal - 1.0) < 5e-3


def test_singular_d21_by_continuation():
    # paper default D21 = 0: no error any more, ε-continuation verified on the given plant
    P = bm.aeroelastic_modal_plant(0)
    K = synthesise(P, Riccati())
    assert any("rank D21 = 0" in s for s in K.diagnostics["regularisation"])
    assert abs(K.gamma_verified / K.gamma_reported - 1.0) < 1e-3


def test_actuator_integrators_violate_jw_condition():
    # With sensor noise D21 is regular, but no gust drives the double integrator: the
    # (A, B1, C2, D21) zeros at s = 0 make the Y∞ equation singular; the continuation
    # adds process noise and says why.
    P = bm.aeroelastic_modal_plant(0, noise=1e-3)
    K = synthesise(P, Riccati())
    assert any("jω-axis zeros 0" in s and "process noise" in s
               for s in K.diagnostics["regularisation"])


def test_regularised_riccati_is_verified_on_both_plants():
    P = bm.aeroelastic_modal_plant(0)
    K = synthesise(P, Riccati(regularise=1e-3))
    assert K.diagnostics["regularisation"]
    # the given plant's loop is a sub-block of the regularised one: its norm is lower
    assert K.diagnostics["gamma_on_given_plant"] <= K.gamma_verified * (1 + 1e-9)
    L = synthesise(P, LMI())
    # ε = 1e-3 leaves γ(ε) within 0.5 % of the exact LMI optimum on this plant
    assert abs(K.gamma_optimal / L.gamma_optimal - 1.0) < 5e-3


def test_unstabilisable_and_undetectable():
    # mode +1 not reachable from u / not seen by y
    A = np.diag([1.0, -1.0])
    kw = dict(D12=[[0.0], [1.0]], D21=[[0.0, 1.0]])
    P = plant_from_matrices(A, np.ones((2, 2)), [[0.0], [1.0]], np.eye(2), [[1.0, 1.0]], None,
                            **kw)
    with pytest.raises(ValueError, match="not stabilisable"):
        synthesise(P, Riccati())
    with pytest.raises(ValueError, match="not stabilisable"):
        synthesise(P, LMI())
    P = plant_from_matrices(A, np.ones((2, 2)), [[1.0], [1.0]], np.eye(2), [[0.0, 1.0]], None,
                            **kw)
    with pytest.raises(ValueError, match="not detectable"):
        synthesise(P, Riccati())


@pytest.mark.parametrize("kw, match", [({"rtol": 0.0}, "rtol"), ({"margin": 0.5}, "margin"),
                                       ({"regularise": -1.0}, "regularise")])
def test_bad_options(kw, match):
    with pytest.raises(ValueError, match=match):
        Riccati(**kw)


def test_hinfsyn_backend_is_verified():
    # hinfsyn's γ is only a claim: either its controller verifies, or synthesise raises.
    P = bm.scalar_output_feedback(0.0)
    try:
        K = synthesise(P, Hinfsyn(timeout=60.0))
    except VerificationError as exc:
        assert exc.gamma_verified > exc.gamma_reported
    else:
        assert K.gamma_verified <= K.gamma_reported * (1 + 1e-3)
        assert K.gamma_reported >= bm.scalar_output_feedback_gamma(0.0) * (1 - 1e-6)


def test_hinfsyn_timeout():
    with pytest.raises(SynthesisError, match="no result within"):
        synthesise(bm.random_plant(0, 4), Hinfsyn(timeout=1e-3))
