"""H∞ design with flap magnitude and rate limits, ``|δ| ≤ δ_max`` and ``|δ̇| ≤ δ̇_max``.

Two strategies, both for gusts of bounded energy ``∫ w_g² dt ≤ E``:

* :class:`ConstrainedLMI` — multi-objective LMI (Scherer, Gahinet & Chilali 1997): minimise
  the H∞ norm from the gust inputs to the performance outputs subject to energy-to-peak
  (generalised H2) bounds ``sup_t |δ(t)| ≤ δ_max`` and ``sup_t |δ̇(t)| ≤ δ̇_max`` for every
  gust with energy ≤ E, with one common Lyapunov variable. For a closed loop
  ``x' = A x + B w``, ``e = cᵀ x`` the worst peak over ``||w||₂² ≤ E`` is
  ``sqrt(E cᵀ W c)`` (W the controllability Gramian), and ``cᵀ P⁻¹ c < ν²`` with
  ``AᵀP + PA + PBBᵀP < 0`` bounds it. With the bounded-real LMI in its γ² form, whose
  leading block is that Lyapunov inequality for the gust input, the limits add only ::

      [[Y, I, Y c], [I, X, c], [cᵀY, cᵀ, ν²]] ≥ 0      (⇔ cᵀ Y c ≤ ν²,  Y = (P⁻¹)₁₁)

  with ``ν = δ_max / sqrt(E)`` (and ``δ̇_max / sqrt(E)``). The common Lyapunov variable
  makes the design conservative; the limits reported are recomputed exactly (Gramian).
* :class:`WeightedLimits` — the limits by scaled weights in ``z``: outputs
  ``ρ δ / ν_δ`` and ``ρ δ̇ / ν_δ̇`` are appended and the smallest ρ (bisection on log ρ)
  whose design meets both exact energy-to-peak limits is kept.

Both report, per limit, the guaranteed worst-case peak and whether the limit is active.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control as ct
import cvxpy as cp
import numpy as np

from casgla.control.lmi import (
    LMI,
    brl_lmi,
    contragredient,
    coupling,
    lmi_variables,
    reconstruct,
    scale_plant,
    solve,
    transform_states,
    unscale,
)
from casgla.control.norms import closed_loop, energy_to_peak, hinf_norm
from casgla.control.plant import GeneralisedPlant, with_state_weights
from casgla.control.scaling import check_stabilisable, loop_stable
from casgla.control.types import RawDesign, SynthesisError


def _positive(x, name, unit):
    if x is None:
        return None
    x = float(x)
    if not np.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} [{unit}]: must be finite and > 0, got {x}")
    return x


@dataclass(frozen=True)
class LimitReport:
    """One flap limit after the design.

    Attributes
    ----------
    state : str
        Plant state limited (``"delta"`` [rad] or ``"delta_dot"`` [rad/s]).
    limit : float
        The limit [rad or rad/s].
    worst_peak : float
        Exact worst-case peak over all gusts of energy ≤ E: ``sqrt(E cᵀ W c)``.
    active : bool
        Whether the limit shapes the design: the worst peak is within 2 % of the limit,
        or (LMI) the design's bound ``cᵀ Y c`` uses at least 98 % of ``ν²``; the
        common-Lyapunov bound is conservative, so an active limit can have a lower
        exact peak.
    """

    state: str
    limit: float
    worst_peak: float
    active: bool


def _limits(delta_max, rate_max, delta_state, rate_state):
    out = []
    if delta_max is not None:
        out.append((delta_state, delta_max))
    if rate_max is not None:
        out.append((rate_state, rate_max))
    if not out:
        raise ValueError("limits: give delta_max [rad] and/or rate_max [rad/s]")
    return out


def _gust_names(plant, gusts):
    if gusts is None:
        return plant.w
    gusts = tuple(gusts)
    for g in gusts:
        if g not in plant.w:
            raise ValueError(f"gusts: {g!r} is not an exogenous input of the plant {plant.w}")
    return gusts


def worst_peaks(plant: GeneralisedPlant, controller: ct.StateSpace, states: Sequence[str],
                gusts: Sequence[str], energy: float) -> np.ndarray:
    """Exact worst-case peaks of plant states over gusts with ``∫ Σ w_g² dt ≤ energy``."""
    loop = closed_loop(plant, controller, w=gusts, z=plant.z[:1])
    A, B = np.asarray(loop.A), np.asarray(loop.B)
    C = np.zeros((len(states), A.shape[0]))
    for i, s in enumerate(states):
        C[i, plant.state_index(s)] = 1.0
    return np.sqrt(energy) * energy_to_peak((A, B, C, np.zeros((len(states), B.shape[1]))))


@dataclass(frozen=True)
class ConstrainedLMI:
    """Multi-objective LMI: min H∞(gust → performance) s.t. flap energy-to-peak limits.

    Parameters
    ----------
    delta_max : float or None
        Flap-angle limit [rad]; > 0.
    rate_max : float or None
        Flap-rate limit [rad/s]; > 0.
    gust_energy : float
        Gust energy bound ``E = ∫ Σ w_g² dt`` [(m/s)² s]; > 0. For a 1-cos gust of peak
        ``U`` and duration ``T``, ``E = 3 U² T / 8``.
    gusts : sequence of str or None
        Exogenous inputs that carry the gust (default: all of ``w``).
    performance : sequence of str or None
        Performance outputs of the H∞ objective (default: all of ``z``, i.e. the paper's
        ``[C_z x; K_c u]``).
    delta_state, rate_state : str
        Names of the actuator states (as built by :func:`~casgla.control.plant.gla_plant`).
    solver, margin, kappa : see :class:`~casgla.control.lmi.LMI` (default κ = 1e8: the
        limits push the Lyapunov variables further out than the unconstrained problem).
    """

    delta_max: float | None
    rate_max: float | None
    gust_energy: float
    gusts: tuple[str, ...] | None = None
    performance: tuple[str, ...] | None = None
    delta_state: str = "delta"
    rate_state: str = "delta_dot"
    solver: str = "CLARABEL"
    margin: float = 2e-4
    kappa: float = 1e8
    method: str = "constrained-lmi"
    _lmi: LMI = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "delta_max", _positive(self.delta_max, "delta_max", "rad"))
        object.__setattr__(self, "rate_max", _positive(self.rate_max, "rate_max", "rad/s"))
        e = _positive(self.gust_energy, "gust_energy", "(m/s)^2 s")
        if e is None:
            raise ValueError("gust_energy [(m/s)^2 s]: required")
        object.__setattr__(self, "gust_energy", e)
        _limits(self.delta_max, self.rate_max, self.delta_state, self.rate_state)
        # SCS is a fallback only if asked for: on these problems it is slow and rarely
        # better than an inaccurate CLARABEL answer (which is verified anyway)
        object.__setattr__(self, "_lmi", LMI(solver=self.solver, fallback=None,
                                             margin=self.margin, kappa=self.kappa))

    def design(self, plant: GeneralisedPlant) -> RawDesign:
        """Solve the multi-objective LMI; raises SynthesisError (e.g. infeasible limits)."""
        t0 = time.perf_counter()
        gusts = _gust_names(plant, self.gusts)
        perf = plant.z if self.performance is None else tuple(self.performance)
        limits = _limits(self.delta_max, self.rate_max, self.delta_state, self.rate_state)
        names = [s for s, _ in limits]
        idx = [plant.state_index(s) for s in names]
        sub = plant.select(w=gusts, z=perf)
        b0 = sub.blocks()
        check_stabilisable(b0)
        nu_ = [lim / np.sqrt(self.gust_energy) for _, lim in limits]
        diag: dict[str, Any] = {}
        sc0 = scale_plant(b0)
        # The unconstrained optimum γ₀ sets the w scaling (γ̃ ≈ 1 balances the -I and -γ²I
        # blocks of the γ²-form BRL) and, through its X, Y, the state coordinates.
        try:
            g0, (Xa, Ya), _ = self._lmi._min_gamma(sc0, self.kappa)
        except (SynthesisError, np.linalg.LinAlgError) as exc:
            diag["unconstrained_pass"] = f"failed: {exc}"
            g0, Xa, Ya = 1.0, None, None
        sw = g0 if g0 > 0 else 1.0
        sc1 = scale_plant(b0, 1.0, sw)
        nu_ = [v / sw for v in nu_]  # energy-to-peak gains scale with the input
        E = np.eye(plant.n_states)[idx] * sc1.t  # rows picking δ, δ̇ in balanced states
        diag.update({"limits_nu": nu_, "gusts": gusts, "performance": perf,
                     "gamma_unconstrained": g0, "w_scale": sw})
        # Coordinates: balanced by the unconstrained optimum's X, Y (contragredient
        # transform; plain balancing if that fails), then re-balanced by the constrained
        # solution; each solution is a candidate, the best verified one is kept.
        coords = [(sc1, np.eye(sc1.b.A.shape[0]))]
        if Xa is not None:
            try:
                T = contragredient(Xa * sw, Ya / sw)
                coords = [(transform_states(sc1, T), T)]
            except np.linalg.LinAlgError:
                pass
        cands, log = [], []
        for sc, T in coords:
            for refine in (False, True):
                try:
                    g, sol, info = self._solve(sc, list(E @ T), nu_, None)
                except (SynthesisError, np.linalg.LinAlgError) as exc:
                    log.append(f"min γ: {exc}")
                    break
                cands.append((info["status"] != cp.OPTIMAL, g, sc, T, info))
                if refine:
                    break
                T2 = contragredient(sol[0], sol[1])
                sc, T = transform_states(sc, T2), T @ T2
        if not cands:
            raise SynthesisError(
                f"constrained-lmi: no solve succeeded ({log[-1]}); the limits are infeasible or "
                f"need a flap loop so slow that the common Lyapunov certificate is too badly "
                f"conditioned for the solver (see docs/control.md, 'Constrained design')", diag)
        cands.sort(key=lambda c: (c[0], c[1]))
        margin = self.margin
        done = None
        for _ in range(3):
            for _, g, sc, T, info in cands:
                g_c = (1.0 + margin) * g
                try:
                    _, sol, info_c = self._solve(sc, list(E @ T), nu_, g_c)
                    Ak, Bk, Ck, Dk, cond = reconstruct(sc.b, *sol)
                    Ak, Bk, Ck, Dk = unscale(sc, Ak, Bk, Ck, Dk)
                except (SynthesisError, np.linalg.LinAlgError) as exc:
                    log.append(f"γ {g * sc.gamma_factor:.6g}, margin {margin:g}: {exc}")
                    continue
                ok, why, peaks, g_a = self._check(plant, sub, b0, (Ak, Bk, Ck, Dk), names,
                                                  gusts, g_c * sc.gamma_factor)
                if ok:
                    done = (g, g_c, sc, info, info_c, cond, peaks, g_a)
                    break
                log.append(f"γ {g * sc.gamma_factor:.6g}, margin {margin:g}: {why}")
            if done:
                break
            margin = min(10.0 * margin, 0.05)
        if done is None:
            diag["log"] = log
            raise SynthesisError(f"constrained-lmi: no verified controller (limits too tight "
                                 f"or numerically infeasible): {log[-3:]}", diag)
        g, g_c, sc, info, info_c, cond, peaks, g_a = done
        duals = info.get("duals", [0.0] * len(limits))
        use = info.get("bound_use", [0.0] * len(limits))
        reports = [LimitReport(s, lim, float(pk), bool(pk >= 0.98 * lim or u >= 0.98))
                   for (s, lim), pk, u in zip(limits, peaks, use, strict=True)]
        diag.update({"limit_duals": duals, "limits": reports,
                     "active_limits": [r.state for r in reports if r.active],
                     "cond_I_minus_XY": cond, "margin_used": margin, "min_gamma": info,
                     "reconstruction": info_c, "log": log,
                     "solve_time": time.perf_counter() - t0})
        # the certificate bounds the norm at γ_c; the controller's own norm (verified again
        # by synthesise) is reported, and it bounds the constrained optimum from above too
        diag["gamma_certified"] = float(g_c * sc.gamma_factor)
        return RawDesign(Ak, Bk, Ck, Dk, float(g_a), diag,
                         gamma_optimal=float(min(g * sc.gamma_factor, g_a)), w=gusts, z=perf)

    def _check(self, plant, sub, b0, K, names, gusts, gamma):
        """Stable, H∞ within γ (1 + 1e-4) and exact worst peaks within the limits?"""
        Ak, Bk, Ck, Dk = K
        if not loop_stable(b0, Ak, Bk, Ck, Dk):
            return False, "loop not stable", None, np.inf
        Ks = ct.ss(Ak, Bk, Ck, Dk, inputs=list(plant.y), outputs=list(plant.u))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            g = hinf_norm(closed_loop(sub, Ks), rtol=1e-7).value
        if g > gamma * (1.0 + 1e-4):
            return False, f"norm {g:.8g} > γ_c {gamma:.8g}", None, g
        peaks = worst_peaks(plant, Ks, names, gusts, self.gust_energy)
        lims = [self.delta_max if s == self.delta_state else self.rate_max for s in names]
        bad = [(s, float(p), lim) for s, p, lim in zip(names, peaks, lims, strict=True)
               if p > lim * (1.0 + 1e-3)]
        if bad:
            return False, f"worst-case peaks above limits {bad}", None, g
        return True, "", peaks, g

    def _solve(self, sc, c_rows, nu_, g_fixed):
        """min γ (g_fixed None) or max interior margin at γ = g_fixed, with the limits.

        The BRL is used in its γ² form ``[[𝒜+𝒜ᵀ, ℬ, 𝒞ᵀ], [ℬᵀ, -I, 𝒟ᵀ], [𝒞, 𝒟, -γ²I]]``:
        its leading principal block ``[[𝒜+𝒜ᵀ, ℬ], [ℬᵀ, -I]] < 0`` is the energy-to-peak
        Lyapunov inequality for the same (gust) input, so only the output bounds
        ``cᵀ Y c ≤ ν²`` are added.
        """
        b = sc.b
        n, nu, ny = b.A.shape[0], b.B2.shape[1], b.C2.shape[0]
        X, Y, Ah, Bh, Ch, Dh = lmi_variables(n, nu, ny)
        mu = cp.Variable(nonneg=True) if g_fixed is None else g_fixed ** 2
        t = cp.Variable() if g_fixed is not None else 0.0
        eps = self._lmi.eps
        M = brl_lmi(b, X, Y, Ah, Bh, Ch, Dh, mu, squared=True)
        cons = [M << -eps * np.eye(M.shape[0]), coupling(X, Y, t) >> eps * np.eye(2 * n),
                X << self.kappa * np.eye(n), Y << self.kappa * np.eye(n)]
        # energy-to-peak output bounds cᵀ Y c ≤ ν², written (c/ν)ᵀ Y (c/ν) ≤ 1: given
        # [[Y, I], [I, X]] > 0 this is the Schur complement of [[Y, I, Yc], [I, X, c],
        # [cᵀY, cᵀ, ν²]] ≥ 0, and it is linear in Y
        peak_cons = [(c / v) @ Y @ (c / v) <= 1.0 for c, v in zip(c_rows, nu_, strict=True)]
        cons += peak_cons
        obj = cp.Minimize(mu) if g_fixed is None else cp.Maximize(t)
        prob = cp.Problem(obj, cons)
        attempts, _ = self._lmi._attempts(final=g_fixed is not None)
        what = "constrained-lmi (min γ)" if g_fixed is None else "constrained-lmi (interior)"
        info = solve(prob, attempts, g_fixed is not None, what)
        info["duals"] = [float(np.abs(pc.dual_value)) if pc.dual_value is not None
                         else 0.0 for pc in peak_cons]
        info["bound_use"] = [float((c / v) @ Y.value @ (c / v))
                             for c, v in zip(c_rows, nu_, strict=True)]
        gv = float(np.sqrt(mu.value)) if g_fixed is None else float(g_fixed)
        vals = tuple(np.asarray(v.value, dtype=float) for v in (X, Y, Ah, Bh, Ch, Dh))
        X_, Y_ = 0.5 * (vals[0] + vals[0].T), 0.5 * (vals[1] + vals[1].T)
        if g_fixed is not None:
            info["t"] = float(t.value)
        return gv, (X_, Y_) + vals[2:], info


@dataclass(frozen=True)
class WeightedLimits:
    """Flap limits by scaled weights in z (bisection on the weight scale ρ).

    Appends ``z_delta = ρ δ / ν_δ`` and ``z_delta_dot = ρ δ̇ / ν_δ̇`` (``ν = limit /
    sqrt(E)``) and keeps the smallest ρ whose design meets the exact worst-case peak
    limits. The reported γ is that of the weighted plant (on which the controller is
    verified); the diagnostics give γ on the original channels.

    Parameters
    ----------
    delta_max, rate_max, gust_energy, gusts, delta_state, rate_state
        As for :class:`ConstrainedLMI`.
    base : strategy
        Synthesis used for each ρ (default ``LMI()``; ``Riccati(regularise=...)`` works
        for the GLA plant).
    rho_min, rho_max : float
        Search interval of ρ [-]: scanned upwards in factors of 2, then ``max_iter``
        bisection steps on log ρ between the last failing and the first passing ρ.
    """

    delta_max: float | None
    rate_max: float | None
    gust_energy: float
    gusts: tuple[str, ...] | None = None
    delta_state: str = "delta"
    rate_state: str = "delta_dot"
    base: Any = None
    rho_min: float = 1e-3
    rho_max: float = 1e4
    max_iter: int = 6
    method: str = "weighted-limits"

    def __post_init__(self):
        object.__setattr__(self, "delta_max", _positive(self.delta_max, "delta_max", "rad"))
        object.__setattr__(self, "rate_max", _positive(self.rate_max, "rate_max", "rad/s"))
        e = _positive(self.gust_energy, "gust_energy", "(m/s)^2 s")
        if e is None:
            raise ValueError("gust_energy [(m/s)^2 s]: required")
        object.__setattr__(self, "gust_energy", e)
        _limits(self.delta_max, self.rate_max, self.delta_state, self.rate_state)
        if not (0 < self.rho_min < self.rho_max):
            raise ValueError(f"rho_min, rho_max [-]: need 0 < rho_min < rho_max, got "
                             f"{self.rho_min}, {self.rho_max}")
        if self.base is None:
            object.__setattr__(self, "base", LMI())

    def _try(self, plant, rho, limits, gusts):
        wts = {s: rho * np.sqrt(self.gust_energy) / lim for s, lim in limits}
        Pw = with_state_weights(plant, wts)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            raw = self.base.design(Pw)
        K = ct.ss(raw.Ak, raw.Bk, raw.Ck, raw.Dk, inputs=list(plant.y), outputs=list(plant.u))
        if not loop_stable(plant.blocks(), raw.Ak, raw.Bk, raw.Ck, raw.Dk):
            return False, None, Pw, raw
        peaks = worst_peaks(plant, K, [s for s, _ in limits], gusts, self.gust_energy)
        ok = all(pk <= lim for pk, (_, lim) in zip(peaks, limits, strict=True))
        return ok, peaks, Pw, raw

    def design(self, plant: GeneralisedPlant) -> RawDesign:
        """Find the smallest ρ meeting the limits; raises SynthesisError if none up to
        ``rho_max`` does."""
        t0 = time.perf_counter()
        limits = _limits(self.delta_max, self.rate_max, self.delta_state, self.rate_state)
        gusts = _gust_names(plant, self.gusts)
        for s, _ in limits:
            plant.state_index(s)
        log = []
        # scan ρ upwards in factors of 2 (the peaks are not monotone in ρ: a heavy H∞
        # weight on δ flattens its frequency response but not its energy-to-peak gain, so
        # the first ρ that meets the limits brackets the bisection), then bisect
        lo, hi, best, rho = None, None, None, self.rho_min
        while rho <= self.rho_max * (1 + 1e-12):
            ok, peaks, Pw, raw = self._try(plant, rho, limits, gusts)
            log.append((float(rho), ok))
            if ok:
                hi, best = rho, (peaks, Pw, raw)
                break
            lo, last = rho, peaks
            rho *= 2.0
        if best is None:
            raise SynthesisError(f"weighted-limits: limits not met for ρ up to "
                                 f"{self.rho_max:g} (last peaks {last})", {"log": log})
        if lo is not None:
            for _ in range(self.max_iter):
                mid = np.sqrt(lo * hi)
                ok, peaks, Pw_m, raw_m = self._try(plant, mid, limits, gusts)
                log.append((float(mid), ok))
                if ok:
                    hi, best = mid, (peaks, Pw_m, raw_m)
                else:
                    lo = mid
        rho = hi
        peaks, Pw, raw = best
        K = ct.ss(raw.Ak, raw.Bk, raw.Ck, raw.Dk, inputs=list(plant.y), outputs=list(plant.u))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            g_orig = hinf_norm(closed_loop(plant, K, w=gusts)).value
        reports = [LimitReport(s, lim, float(pk), bool(pk >= 0.98 * lim))
                   for (s, lim), pk in zip(limits, peaks, strict=True)]
        diag = dict(raw.diagnostics)
        diag.update({"rho": float(rho), "bisection": log, "limits": reports,
                     "active_limits": [r.state for r in reports if r.active],
                     "gamma_unweighted": float(g_orig), "base": self.base.method,
                     "solve_time": time.perf_counter() - t0})
        claim = raw.plant if raw.plant is not None else Pw
        return RawDesign(raw.Ak, raw.Bk, raw.Ck, raw.Dk, raw.gamma, diag,
                         gamma_optimal=raw.gamma_optimal, plant=claim)
