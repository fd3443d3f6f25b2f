"""Bounded-real-lemma LMI synthesis: closed forms, singular problems, solver status."""

import cvxpy as cp
import numpy as np
import pytest

from casgla.control import LMI, Controller, SynthesisError, synthesise
from casgla.control import benchmarks as bm
from casgla.control.lmi import solve


@pytest.mark.parametrize("a", [-1.0, 0.0, 1.5])
def test_scalar_output_feedback_closed_form(a):
    # γ* = a + sqrt(a² + 2) (derivation in benchmarks.scalar_output_feedback).
    K = synthesise(bm.scalar_output_feedback(a), LMI())
    assert abs(K.gamma_optimal / bm.scalar_output_feedback_gamma(a) - 1.0) < 1e-4
    assert abs(K.gamma_verified / K.gamma_reported - 1.0) < 1e-3


def test_state_feedback_closed_form_with_singular_d21():
    # y = x, D21 = 0: singular for the output-feedback Riccati formulas, exact for the LMI.
    args = (-1.0, 1.0, 2.0, 3.0)
    K = synthesise(bm.scalar_state_feedback(*args), LMI())
    assert abs(K.gamma_optimal / bm.scalar_state_feedback_gamma(*args) - 1.0) < 1e-4


def test_parrott_closed_form():
    D11 = [[0.1, 1.2], [0.7, -0.4]]
    K = synthesise(bm.parrott_plant(D11), LMI())
    assert abs(K.gamma_optimal / bm.parrott_gamma(D11) - 1.0) < 1e-4


def test_noise_free_gla_plant_is_solved_exactly():
    # The paper's plant (D21 = 0, actuator integrators not driven by the gust) violates
    # the Riccati assumptions; the LMI needs none and its controller verifies.
    P = bm.aeroelastic_modal_plant(0)
    K = synthesise(P, LMI())
    assert np.all(K.closed_loop_poles.real < 0)
    assert abs(K.gamma_verified / K.gamma_reported - 1.0) < 1e-3
    assert K.inputs == ("y_tip",) and K.outputs == ("delta_ddot",)


def test_controller_save_load(tmp_path):
    K = synthesise(bm.scalar_output_feedback(0.5), LMI())
    K.save(tmp_path / "k")
    Q = Controller.load(tmp_path / "k")
    assert Q.gamma_reported == K.gamma_reported and Q.method == "lmi"
    np.testing.assert_array_equal(np.asarray(Q.system.A), np.asarray(K.system.A))
    assert Q.inputs == K.inputs


def test_infeasible_raises_and_inaccurate_warns():
    x = cp.Variable()
    prob = cp.Problem(cp.Minimize(x), [x >= 1, x <= 0])
    with pytest.raises(SynthesisError, match="infeasible"):
        solve(prob, [("CLARABEL", {})], False, "toy")

    class Inaccurate:
        status = cp.OPTIMAL_INACCURATE
        solver_stats = None

        def solve(self, **kw):
            pass

        def variables(self):
            return []

    with pytest.warns(UserWarning, match="optimal_inaccurate"):
        info = solve(Inaccurate(), [("CLARABEL", {})], False, "toy")
    assert info["status"] == cp.OPTIMAL_INACCURATE


@pytest.mark.parametrize("kw, match", [({"solver": "MOSEK"}, "solver"),
                                       ({"margin": 0.0}, "margin"), ({"kappa": 1.0}, "kappa")])
def test_bad_options(kw, match):
    with pytest.raises(ValueError, match=match):
        LMI(**kw)


def test_time_limit_covers_the_fallbacks():
    # one budget for the whole design: once it is spent, neither the direct programs nor
    # the change-of-variables fallback start another solve
    P = bm.random_plant(7010, 10, nw=2, nz=2)
    with pytest.raises(SynthesisError, match="time limit"):
        LMI(time_limit=1e-6).design(P)


def test_design_is_remembered_for_the_same_plant_and_options():
    """A GLA run designs the unconstrained LMI and then the constrained one, which starts
    from the same unconstrained design: it is solved once. Another plant or other options
    are solved again."""
    from casgla.control import lmi as lmi_mod

    P = bm.aeroelastic_modal_plant(0)
    lmi_mod._MEMO.clear()
    a = LMI().design(P)
    assert len(lmi_mod._MEMO) == 1
    assert LMI().design(P) is a
    b = LMI(margin=1e-3).design(P)
    assert b is not a and len(lmi_mod._MEMO) == 2
    P2 = bm.aeroelastic_modal_plant(1)
    assert LMI().design(P2) is not a
    for k in range(lmi_mod.MEMO_SIZE + 2):
        LMI(margin=1e-4 * (k + 2)).design(bm.scalar_output_feedback(0.1 * k))
    assert len(lmi_mod._MEMO) == lmi_mod.MEMO_SIZE
