"""H∞ synthesis for gust load alleviation (paper Sec. 3), usable on any real linear model.

Entry point::

    from casgla.control import gla_plant, synthesise, Riccati, LMI
    P = gla_plant(A, Bc, Bc1, Bc2, Bg, C_meas, C_perf, Kc=1.0)
    K = synthesise(P, LMI(solver="CLARABEL"))      # exact, D21 = 0 allowed
    K.gamma_reported, K.gamma_verified

Every controller's γ is recomputed from its closed loop (:mod:`casgla.control.norms`).
"""

from casgla.control.constrained import (
    ConstrainedLMI,
    LimitReport,
    WeightedLimits,
    worst_case_peak,
    worst_peaks,
)
from casgla.control.lmi import LMI
from casgla.control.norms import closed_loop, energy_to_peak, hinf_norm, is_stable
from casgla.control.plant import (
    GeneralisedPlant,
    generalised_plant,
    gla_plant,
    plant_from_matrices,
    with_control_penalty,
    with_process_noise,
    with_sensor_noise,
    with_state_penalty,
    with_state_weights,
)
from casgla.control.riccati import Hinfsyn, Riccati
from casgla.control.simulate import (
    SaturatedSimulation,
    antiwindup_speeds,
    observer_antiwindup,
    one_minus_cosine,
    one_minus_cosine_energy,
    simulate_saturated,
)
from casgla.control.synthesis import synthesise
from casgla.control.types import Controller, SynthesisError, VerificationError

__all__ = [
    "LMI", "ConstrainedLMI", "LimitReport", "WeightedLimits", "worst_case_peak",
    "worst_peaks",
    "SaturatedSimulation", "one_minus_cosine", "one_minus_cosine_energy", "simulate_saturated",
    "antiwindup_speeds",
    "observer_antiwindup",
    "Controller", "GeneralisedPlant", "Hinfsyn", "Riccati", "SynthesisError",
    "VerificationError", "closed_loop", "energy_to_peak", "generalised_plant", "gla_plant",
    "hinf_norm", "is_stable", "plant_from_matrices", "synthesise", "with_control_penalty",
    "with_process_noise", "with_sensor_noise", "with_state_penalty", "with_state_weights",
]
