"""The single entry point ``synthesise(plant, strategy)`` and the common verification."""

from __future__ import annotations

import time
import warnings
from typing import Any

import control as ct
import numpy as np

from casgla.control.norms import closed_loop, hinf_norm, stability_threshold
from casgla.control.plant import GeneralisedPlant
from casgla.control.types import (
    Controller,
    RawDesign,
    Strategy,
    SynthesisError,
    VerificationError,
    frozen_mapping,
)


def synthesise(plant: GeneralisedPlant, strategy: Strategy, *,
               verify_rtol: float = 1e-3) -> Controller:
    """Design an H∞ controller with ``strategy`` and verify it independently.

    Parameters
    ----------
    plant : GeneralisedPlant
        Generalised plant (signals partitioned by name).
    strategy : Riccati | Hinfsyn | LMI | ConstrainedLMI | WeightedLimits
        The synthesis method and its options.
    verify_rtol : float
        The recomputed closed-loop norm must equal the method's γ within this relative
        amount, both ways (a γ above what the controller achieves is as wrong as one below
        it); in [0, 1). Default 1e-3.

    Returns
    -------
    Controller
        With ``gamma_reported`` (the method's claim) and ``gamma_verified`` (closed-loop
        stability and H∞ norm recomputed by :func:`~casgla.control.norms.hinf_norm`).

    Raises
    ------
    ValueError
        Bad plant (not stabilisable / detectable, singular problem for the method, ...).
    SynthesisError
        The method failed (infeasible, solver error, timeout).
    VerificationError
        The returned controller does not stabilise the plant, or its closed-loop norm
        differs from the reported γ by more than ``verify_rtol``.
    """
    if not isinstance(plant, GeneralisedPlant):
        raise ValueError(f"plant: a GeneralisedPlant is required, got {type(plant).__name__}")
    if not hasattr(strategy, "design"):
        raise ValueError(f"strategy: expected Riccati(), Hinfsyn(), LMI(), ConstrainedLMI() "
                         f"or WeightedLimits(), got {strategy!r}")
    if not (0.0 <= verify_rtol < 1.0):
        raise ValueError(f"verify_rtol [-]: must be in [0, 1), got {verify_rtol}")
    t0 = time.perf_counter()
    raw = strategy.design(plant)
    solve_time = time.perf_counter() - t0
    return verify_design(plant, raw, method=strategy.method, solve_time=solve_time,
                         verify_rtol=verify_rtol)


def verify_design(plant: GeneralisedPlant, raw: RawDesign, *, method: str, solve_time: float,
                  verify_rtol: float = 1e-3) -> Controller:
    """Turn a :class:`RawDesign` into a verified :class:`Controller` (or raise)."""
    for m, nm in ((raw.Ak, "Ak"), (raw.Bk, "Bk"), (raw.Ck, "Ck"), (raw.Dk, "Dk")):
        if not np.all(np.isfinite(m)):
            raise SynthesisError(f"{method}: controller matrix {nm} is not finite",
                                 raw.diagnostics)
    if not np.isfinite(raw.gamma) or raw.gamma < 0:
        raise SynthesisError(f"{method}: reported γ = {raw.gamma} is not a finite bound",
                             raw.diagnostics)
    claim = raw.plant if raw.plant is not None else plant
    K = ct.ss(raw.Ak, raw.Bk, raw.Ck, raw.Dk, inputs=list(plant.y), outputs=list(plant.u),
              name="K")
    loop = closed_loop(claim, K, w=raw.w, z=raw.z)
    poles = np.linalg.eigvals(np.asarray(loop.A)) if loop.nstates else np.zeros(0)
    diag: dict[str, Any] = dict(raw.diagnostics)
    thr = stability_threshold(np.asarray(claim.system.A))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # unstable → inf, handled below
        norm = hinf_norm(loop, stability_threshold=thr)
    diag["stability_threshold"] = thr
    if not norm.stable:
        raise VerificationError(
            f"{method}: the controller does not stabilise the plant verifiably (max Re λ = "
            f"{poles.real.max():.3e} rad/s; a closed-loop pole must decay faster than "
            f"{thr:.3e} 1/s, 1e-8 of the plant's own scale, and lie left of the axis by "
            f"more than its rounding error)", method=method, gamma_reported=raw.gamma,
            gamma_verified=np.inf, system=K, diagnostics=diag)
    g = norm.value
    diag.update({"verify_rtol": verify_rtol, "norm_peak_frequency": norm.frequency,
                 "norm_grid_value": norm.grid_value, "norm_restarted": norm.restarted})
    if g > raw.gamma * (1.0 + verify_rtol) + 1e-300:
        raise VerificationError(
            f"{method}: verified closed-loop norm {g:.8g} exceeds the reported γ "
            f"{raw.gamma:.8g} by {(g / raw.gamma - 1.0) if raw.gamma else np.inf:.3e} "
            f"(> {verify_rtol:g})", method=method, gamma_reported=raw.gamma,
            gamma_verified=g, system=K, diagnostics=diag)
    if g < raw.gamma * (1.0 - verify_rtol):
        raise VerificationError(
            f"{method}: reported γ {raw.gamma:.8g} is {raw.gamma / g - 1.0 if g else np.inf:.3e} "
            f"above the verified closed-loop norm {g:.8g} of its own controller "
            f"(> {verify_rtol:g})", method=method, gamma_reported=raw.gamma,
            gamma_verified=g, system=K, diagnostics=diag)
    if raw.plant is not None:
        # the claim is on a modified plant: also record the norm on the plant as given
        w = None if raw.w is None else [s for s in raw.w if s in plant.w] or None
        z = None if raw.z is None else [s for s in raw.z if s in plant.z] or None
        own = closed_loop(plant, K, w=w, z=z)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            diag["gamma_on_given_plant"] = hinf_norm(own).value
    g_opt = raw.gamma if raw.gamma_optimal is None else raw.gamma_optimal
    return Controller(K, float(raw.gamma), float(g), float(g_opt), loop, poles,
                      float(solve_time), method, frozen_mapping(diag))
