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

import dataclasses
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np

from casgla.control._multiobjective import multiobjective_program
from casgla.control._sdp import solve_clarabel
from casgla.control._threads import dense_threads
from casgla.control.lmi import (
    CERT_FLOOR,
    LMI,
    _self_check,
    contragredient,
    reconstruct,
    scale_plant,
    transform_states,
    unscale,
)
from casgla.control.norms import (
    closed_loop,
    controller_matrices,
    energy_to_peak,
    hinf_norm,
    lft_matrices,
)
from casgla.control.plant import GeneralisedPlant, plant_from_matrices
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
    """One peak limit after the design.

    Attributes
    ----------
    state : str
        Output limited: a plant state (``"delta"`` [rad], ``"delta_dot"`` [rad/s]) or the
        name of a ``peak_outputs`` entry.
    limit : float
        The limit [unit of the output].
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

    @property
    def slack(self) -> float:
        """``1 - worst_peak / limit``: the fraction of the limit left unused [-]."""
        return 1.0 - self.worst_peak / self.limit


def _parse_peak_outputs(peak_outputs) -> tuple | None:
    """``{name: (c, d, bound)}`` → ``((name, c, d, bound), ...)`` with checked bounds."""
    extra = []
    for name, spec in dict(peak_outputs or {}).items():
        try:
            c, d, bound = spec
        except (TypeError, ValueError):
            raise ValueError(f"peak_outputs[{name!r}]: expected (c row, d row or None, "
                             f"bound), got {spec!r}") from None
        bound = _positive(bound, f"peak_outputs[{name!r}] bound", "unit of the output")
        if bound is None:
            raise ValueError(f"peak_outputs[{name!r}]: a bound > 0 is required")
        extra.append((str(name), np.asarray(c, dtype=float).ravel(),
                      None if d is None else np.asarray(d, dtype=float).ravel(), bound))
    return tuple(extra) or None


def _peak_specs(plant, strategy) -> list:
    """[(name, c row, d row, limit)] of a strategy's limits over the plant's signals."""
    n, nu = plant.n_states, len(plant.u)
    out = []
    for st, lim in ((strategy.delta_state, strategy.delta_max),
                    (strategy.rate_state, strategy.rate_max)):
        if lim is not None:
            c = np.zeros(n)
            c[plant.state_index(st)] = 1.0
            out.append((st, c, np.zeros(nu), lim))
    for name, c, d, bound in strategy.peak_outputs or ():
        rows, drows = _rows(plant, c, d, f"peak_outputs[{name!r}] c",
                            f"peak_outputs[{name!r}] d")
        out.append((name, rows[0], drows[0], bound))
    return out


def _with_output_weights(plant: GeneralisedPlant, specs, weights) -> GeneralisedPlant:
    """Append performance outputs ``z_<name> = weight (c x + d u)``."""
    b = plant.blocks()
    C = np.array([wt * c for (_, c, _, _), wt in zip(specs, weights, strict=True)])
    D = np.array([wt * d for (_, _, d, _), wt in zip(specs, weights, strict=True)])
    k = len(specs)
    return plant_from_matrices(b.A, b.B1, b.B2, np.vstack([b.C1, C]), b.C2,
                               np.vstack([b.D11, np.zeros((k, len(plant.w)))]),
                               np.vstack([b.D12, D]), b.D21, b.D22, w=plant.w, u=plant.u,
                               z=plant.z + tuple(f"z_{s[0]}" for s in specs), y=plant.y,
                               states=plant.states)


def _gust_names(plant, gusts):
    if gusts is None:
        return plant.w
    gusts = tuple(gusts)
    for g in gusts:
        if g not in plant.w:
            raise ValueError(f"gusts: {g!r} is not an exogenous input of the plant {plant.w}")
    return gusts


def _peak_rows(b, K, rows: np.ndarray, drows: np.ndarray):
    """Closed-loop ``(A, B, C_e, D_e)`` from the gusts to ``e = rows x + drows u``."""
    Ak, Bk, Ck, Dk = K
    A, B, _, _ = lft_matrices(b, Ak, Bk, Ck, Dk)
    ny, nu = b.D22.shape
    S = np.linalg.solve(np.eye(ny) - b.D22 @ Dk, np.eye(ny))
    Cku = np.linalg.solve(np.eye(nu) - Dk @ b.D22, Ck)
    Ce = np.hstack([rows + drows @ Dk @ S @ b.C2, drows @ Cku])
    De = drows @ Dk @ S @ b.D21
    return A, B, Ce, De


def _exact_peaks(b, K, rows, drows, energy: float) -> np.ndarray:
    """Exact worst-case peaks ``sqrt(E (C_e W C_eᵀ)_ii)`` (inf with a feedthrough)."""
    A, B, Ce, De = _peak_rows(b, K, rows, drows)
    out = np.full(Ce.shape[0], np.inf)
    # a feedthrough at rounding level of its own product (d Dk D21 made zero by the
    # design, evaluated in floating point) is none
    Dk = K[3]
    tiny = 100 * np.finfo(float).eps * (np.linalg.norm(drows, axis=1) * np.linalg.norm(Dk)
                                        * np.linalg.norm(b.D21))
    ok = np.all(np.abs(De) <= tiny[:, None], axis=1)
    if np.any(ok):
        out[ok] = np.sqrt(energy) * energy_to_peak((A, B, Ce[ok], np.zeros((ok.sum(),
                                                                             B.shape[1]))))
    return out


def _no_feedthrough(K, drows, D21):
    """Project ``Dk`` so that ``d Dk D21 = 0`` holds to rounding (the LMI imposes it to
    the solver's tolerance only): ``Dk - P_d Dk P_21`` with the orthogonal projectors on
    the span of the rows ``d`` and on the range of ``D21``."""
    Ak, Bk, Ck, Dk = K
    d = drows[np.any(drows != 0.0, axis=1)]
    if not d.size or not np.any(D21):
        return K
    Pd = np.linalg.pinv(d) @ d
    P21 = D21 @ np.linalg.pinv(D21)
    return Ak, Bk, Ck, Dk - Pd @ Dk @ P21


def worst_case_peak(plant: GeneralisedPlant, controller: ct.StateSpace, c, d=None, *,
                    energy: float, gusts: Sequence[str] | None = None) -> float:
    """Exact worst-case peak of a closed-loop output over inputs of bounded energy.

    For the closed loop ``ξ' = A ξ + B w`` of ``plant`` and ``controller`` and the output
    ``e = c x + d u`` (``x`` the plant states, ``u`` its control inputs), the largest
    ``sup_t |e_i(t)|`` over all ``w`` with ``∫ Σ w² dt ≤ energy`` is
    ``sqrt(energy · max_i (C_e W C_eᵀ)_ii)``, ``W`` the controllability Gramian of the
    loop (Wilson 1989; attained by the time-reversed impulse response).

    Parameters
    ----------
    plant : GeneralisedPlant
    controller : control.StateSpace
        ``u = K y`` (inputs named as ``plant.y``, outputs as ``plant.u``).
    c : array_like, shape (n_states,) or (k, n_states)
        Output row(s) over the plant states [unit of e per unit of x].
    d : array_like, shape (n_u,) or (k, n_u), optional
        Output row(s) over the control inputs (default 0).
    energy : float
        Input energy bound ``E`` [unit of w² · s]; > 0.
    gusts : sequence of str, optional
        Exogenous inputs that carry the energy (default: all of ``plant.w``).

    Returns
    -------
    float
        Worst-case peak [unit of e]; inf if the loop has a feedthrough from ``w`` to ``e``.

    Raises
    ------
    ValueError
        Bad shapes, ``energy <= 0``, or a closed loop that is not stable.
    """
    energy = _positive(energy, "energy", "unit of w^2 s")
    if energy is None:
        raise ValueError("energy [unit of w^2 s]: required")
    gusts = _gust_names(plant, gusts)
    rows, drows = _rows(plant, c, d, "c", "d")
    sub = plant.select(w=gusts, z=plant.z[:1])
    K = controller_matrices(plant, controller)
    return float(np.max(_exact_peaks(sub.blocks(), K, rows, drows, energy)))


def _rows(plant, c, d, cname, dname):
    n, nu = plant.n_states, len(plant.u)
    rows = np.atleast_2d(np.asarray(c, dtype=float))
    if rows.shape[1] != n or not np.all(np.isfinite(rows)):
        raise ValueError(f"{cname}: a finite row over the {n} plant states is required, got "
                         f"shape {np.shape(c)}")
    drows = np.zeros((rows.shape[0], nu)) if d is None else \
        np.atleast_2d(np.asarray(d, dtype=float))
    if drows.shape != (rows.shape[0], nu) or not np.all(np.isfinite(drows)):
        raise ValueError(f"{dname}: a finite row over the {nu} control inputs {plant.u} is "
                         f"required, got shape {np.shape(d)}")
    return rows, drows


def worst_peaks(plant: GeneralisedPlant, controller: ct.StateSpace, states: Sequence[str],
                gusts: Sequence[str], energy: float) -> np.ndarray:
    """Exact worst-case peaks of plant states over gusts with ``∫ Σ w_g² dt ≤ energy``."""
    gusts = _gust_names(plant, gusts)
    rows = np.zeros((len(states), plant.n_states))
    for i, s in enumerate(states):
        rows[i, plant.state_index(s)] = 1.0
    sub = plant.select(w=gusts, z=plant.z[:1])
    K = controller_matrices(plant, controller)
    return _exact_peaks(sub.blocks(), K, rows, np.zeros((len(states), len(plant.u))),
                        energy)


#: CLARABEL iterations of the coarse pass that balances the first coordinates.
COARSE_ITERATIONS = 25
#: A relaxation step is kept up only while it lowers the verified γ by this much [-].
RELAX_GAIN = 1e-3


@dataclass(frozen=True)
class ConstrainedLMI:
    """Multi-objective LMI: min H∞(gust → performance) s.t. energy-to-peak output limits.

    The limits hold for every gust of energy ≤ ``gust_energy``: the flap angle and rate
    (``delta_max``, ``rate_max``, the common case) and any other closed-loop output
    ``e = c x + d u`` (``peak_outputs``, e.g. a hinge moment). The steps:

    1. the unconstrained ``LMI()`` design; if its exact worst-case peaks meet the limits
       it is the constrained optimum too and is returned;
    2. otherwise min γ of the multi-objective LMI (z scaled by the unconstrained γ, state
       coordinates balanced first by a short coarse solve, then by each solution's X, Y),
       solved by CLARABEL with CVXOPT and SCS as fallbacks;
    3. the controller at ``γ_c = (1 + margin) γ`` (margins up to 10 %), accepted once its
       loop is stable, within γ_c, and its exact (Gramian) peaks meet the limits;
    4. the common Lyapunov certificate is conservative (exact peaks below the certified
       bound): each active bound is relaxed by ``limit / exact peak`` and the design
       repeated (at most ``max_relax`` times, and only while each step lowers the
       verified γ by ``RELAX_GAIN``; an infeasible LMI is relaxed by 2× twice), the best
       verified controller that meets every limit exactly is kept.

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
    peak_outputs : mapping or None
        ``{name: (c, d, bound)}``: extra outputs ``e = c x + d u`` with ``|e(t)| ≤ bound``
        (``c`` a row over the plant states, ``d`` over the control inputs or None, bound
        > 0 in the unit of e). A ``d`` with ``d D̂ D21 ≠ 0`` is excluded by an equality
        (no feedthrough from the gust).
    solver, margin, kappa : see :class:`~casgla.control.lmi.LMI` (default κ = 1e8: the
        limits push the Lyapunov variables further out than the unconstrained problem).
    max_relax : int
        Relaxation steps of step 4 (0 keeps the certified bounds); >= 0. Default 3.
    decay_rate : float
        Every closed-loop pole is kept left of ``-decay_rate`` [1/s] (an LMI constraint on
        the common Lyapunov matrix); >= 0. Default 0 (none).
    time_budget : float or None
        Wall time [s] after which no further relaxation step (nor the weighted fallback) is
        started; > 0. The best verified design so far is returned (``diagnostics
        ["budget_stop"]`` says where the search stopped), or, with none, the SynthesisError
        says the budget ran out. None (default): no budget.
    """

    delta_max: float | None
    rate_max: float | None
    gust_energy: float
    gusts: tuple[str, ...] | None = None
    performance: tuple[str, ...] | None = None
    delta_state: str = "delta"
    rate_state: str = "delta_dot"
    peak_outputs: Any = None
    solver: str = "CLARABEL"
    margin: float = 2e-4
    kappa: float = 1e8
    max_relax: int = 3
    decay_rate: float = 0.0
    time_budget: float | None = None
    method: str = "constrained-lmi"
    _lmi: LMI = field(init=False, repr=False, compare=False)
    _alpha: list = field(default_factory=lambda: [0.0], init=False, repr=False,
                         compare=False)

    def __post_init__(self):
        object.__setattr__(self, "delta_max", _positive(self.delta_max, "delta_max", "rad"))
        object.__setattr__(self, "rate_max", _positive(self.rate_max, "rate_max", "rad/s"))
        e = _positive(self.gust_energy, "gust_energy", "(m/s)^2 s")
        if e is None:
            raise ValueError("gust_energy [(m/s)^2 s]: required")
        object.__setattr__(self, "gust_energy", e)
        extra = _parse_peak_outputs(self.peak_outputs) or ()
        object.__setattr__(self, "peak_outputs", tuple(extra) or None)
        if self.delta_max is None and self.rate_max is None and not extra:
            raise ValueError("limits: give delta_max [rad], rate_max [rad/s] and/or "
                             "peak_outputs")
        if not (np.isfinite(self.decay_rate) and self.decay_rate >= 0):
            raise ValueError(f"decay_rate [1/s]: must be finite and >= 0, got "
                             f"{self.decay_rate}")
        if not (isinstance(self.max_relax, int) and self.max_relax >= 0):
            raise ValueError(f"max_relax [-]: must be an integer >= 0, got {self.max_relax}")
        if self.time_budget is not None and not (np.isfinite(self.time_budget)
                                                 and self.time_budget > 0):
            raise ValueError(f"time_budget [s]: must be finite and > 0, got "
                             f"{self.time_budget!r}")
        object.__setattr__(self, "_lmi", LMI(solver=self.solver, fallback="CVXOPT",
                                             margin=self.margin, kappa=self.kappa))

    def _specs(self, plant):
        """[(name, c row, d row, limit)] over the plant's states and control inputs."""
        return _peak_specs(plant, self)

    def design(self, plant: GeneralisedPlant) -> RawDesign:
        """Solve the multi-objective design; raises SynthesisError (e.g. infeasible limits)."""
        with dense_threads(plant.n_states):
            return self._design(plant)

    def _design(self, plant: GeneralisedPlant) -> RawDesign:
        t0 = time.perf_counter()
        gusts = _gust_names(plant, self.gusts)
        perf = plant.z if self.performance is None else tuple(self.performance)
        specs = self._specs(plant)
        names = [s[0] for s in specs]
        lims = np.array([s[3] for s in specs])
        rows = np.array([s[1] for s in specs])
        drows = np.array([s[2] for s in specs])
        sub = plant.select(w=gusts, z=perf)
        b0 = sub.blocks()
        check_stabilisable(b0)
        E = self.gust_energy
        diag: dict[str, Any] = {"gusts": gusts, "performance": perf, "limits_spec": names}
        # 1. unconstrained optimum: the lower bound, the scale of z, and possibly the answer
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                raw0 = LMI(solver=self.solver, margin=self.margin).design(sub)
        except (SynthesisError, np.linalg.LinAlgError) as exc:
            raw0 = None
            diag["unconstrained"] = f"failed: {exc}"
        if raw0 is not None:
            K0 = (raw0.Ak, raw0.Bk, raw0.Ck, raw0.Dk)
            p0 = _exact_peaks(b0, K0, rows, drows, E)
            diag["unconstrained"] = {"gamma": raw0.gamma, "gamma_optimal": raw0.gamma_optimal,
                                     "worst_peaks": p0}
            if np.all(p0 <= lims):
                reports = [LimitReport(s, float(lim), float(p), bool(p >= 0.98 * lim))
                           for s, lim, p in zip(names, lims, p0, strict=True)]
                diag.update({"limits": reports, "active_limits": [r.state for r in reports
                                                                  if r.active],
                             "note": "the unconstrained optimum meets every limit",
                             "solve_time": time.perf_counter() - t0})
                return RawDesign(*K0, float(raw0.gamma), diag,
                                 gamma_optimal=raw0.gamma_optimal, w=gusts, z=perf)
        g0 = raw0.gamma if raw0 is not None and raw0.gamma > 0 else 1.0
        alpha = float(self.decay_rate)
        self._alpha[0] = alpha
        diag["decay_rate"] = alpha
        sc = scale_plant(b0, sz=g0)
        nu_ = lims / np.sqrt(E)
        # rows in the balanced, scaled coordinates (x = diag(t) x_b, u = su ũ)
        base = [(r * sc.t / v, dr * sc.su / v) for r, dr, v in zip(rows, drows, nu_,
                                                                 strict=True)]
        T = np.eye(sc.b.A.shape[0])
        cert = getattr(raw0, "certificate", None) if raw0 is not None else None
        if cert is not None:
            # coordinates balancing the Riccati certificate of the unconstrained problem
            # (as the unconstrained LMI does), floored against near-singular X∞, Y∞
            try:
                Xb = cert[0] * np.outer(sc.t, sc.t)
                Yb = cert[1] / np.outer(sc.t, sc.t)
                Xb = Xb + CERT_FLOOR * np.linalg.norm(Xb, 2) * np.eye(len(Xb))
                Yb = Yb + CERT_FLOOR * np.linalg.norm(Yb, 2) * np.eye(len(Yb))
                T = contragredient(Xb, Yb)
            except np.linalg.LinAlgError:
                T = np.eye(sc.b.A.shape[0])
        best, log, history = None, [], []
        relax = np.ones(len(specs))
        good = None        # largest relaxation known to give a controller within the limits
        over = None        # smallest relaxation known to be infeasible or over the limits
        balanced = False
        budget_stop = None

        def over_budget() -> bool:
            return (self.time_budget is not None
                    and time.perf_counter() - t0 > self.time_budget)

        for it in range(self.max_relax + 3):
            if it > 0 and over_budget():
                budget_stop = (f"time budget {self.time_budget:g} s spent after {it} "
                               f"attempt(s) ({time.perf_counter() - t0:.1f} s)")
                break
            res = self._attempt(sc, T, base, relax, b0, rows, drows, lims, log,
                                first=not balanced)
            history.append({"relax": relax.tolist(), **{k: v for k, v in res.items()
                                                        if k in ("status", "gamma",
                                                                 "gamma_lmi", "peaks")}})
            st = res["status"]
            if st == "ok" and not np.all(np.isfinite(res["peaks"])):
                st = "failed"   # a feedthrough: no finite peak to scale the bounds by
            if st == "ok":
                T = res["T"]
                balanced = True
                p = res["peaks"]
                if np.all(p <= lims * (1.0 + 1e-3)):
                    gain = best is None or res["gamma"] < best["gamma"] * (1.0 - RELAX_GAIN)
                    if best is None or res["gamma"] < best["gamma"]:
                        best = dict(res, relax=relax.copy())
                    good = relax.copy()
                    if it >= self.max_relax or not gain:
                        # a looser certificate that no longer lowers γ: the relaxation
                        # has converged
                        break
                    # relax the bounds the certificate holds tightly but the exact peak
                    # does not reach (the common Lyapunov matrix is conservative)
                    active = np.asarray(res["bound_use"]) >= 0.98
                    gain = np.where(active, lims / np.maximum(p, 1e-300), 1.0)
                    nxt = relax * np.maximum(gain, 1.0)
                    if over is not None:
                        nxt = np.minimum(nxt, np.sqrt(good * over))
                    if np.all(nxt <= relax * 1.01):
                        break
                    relax = nxt
                    continue
            # infeasible, numerically failed or over the limits
            over = relax.copy()
            # infeasible, or over the limits: between the last good relaxation and this one
            if good is not None:
                relax = np.sqrt(good * over)
                if np.all(relax <= good * 1.01):
                    break
            elif st == "ok":
                relax = relax * np.minimum(0.99 * lims / np.maximum(res["peaks"], 1e-300), 1.0)
            elif it < 2:
                relax = relax * 2.0  # the certificate is conservative: a looser one may do
            else:
                break
        diag.update({"relaxation": history, "log": log, "budget_stop": budget_stop})
        if budget_stop is None and over_budget():
            budget_stop = (f"time budget {self.time_budget:g} s spent "
                           f"({time.perf_counter() - t0:.1f} s): no weighted fallback")
            diag["budget_stop"] = budget_stop
        if best is None and budget_stop is None and any(h["status"] == "failed"
                                                        for h in history):
            # numerical failures (not a certified infeasibility): the weighted route
            fb = self._weighted_fallback(plant, sub, b0, gusts, perf, specs, rows, drows,
                                         lims, diag, t0)
            if fb is not None:
                return fb
        if best is None:
            why = (f"the {budget_stop}" if budget_stop is not None else
                   "the limits are infeasible, or too tight for the common Lyapunov "
                   "certificate; see docs/control.md, 'Constrained design'")
            raise SynthesisError(
                "constrained-lmi: no verified controller meets the limits "
                f"{dict(zip(names, lims.tolist(), strict=True))} ({why}): {log[-3:]}", diag)
        p = best["peaks"]
        reports = [LimitReport(s, float(lim), float(pk), bool(pk >= 0.98 * lim or u >= 0.98))
                   for s, lim, pk, u in zip(names, lims, p, best["bound_use"], strict=True)]
        diag.update({"limits": reports, "active_limits": [r.state for r in reports
                                                          if r.active],
                     "bound_relaxation": best["relax"].tolist(),
                     "cond_I_minus_XY": best["cond"], "margin_used": best["margin"],
                     "min_gamma": best["info"], "reconstruction": best["info_c"],
                     "gamma_certified": best["gamma_certified"],
                     "solve_time": time.perf_counter() - t0})
        # the controller's own norm (verified again by synthesise) is reported; the LMI
        # optimum of the relaxed program bounds nothing for the original limits, so the
        # optimum estimate is the best verified norm (≥ the unconstrained optimum)
        g_opt = best["gamma"]
        if raw0 is not None:
            g_opt = max(min(best["gamma_lmi"], best["gamma"]), raw0.gamma_optimal) \
                if np.all(best["relax"] == 1.0) else best["gamma"]
        return RawDesign(*best["K"], float(best["gamma"]), diag, gamma_optimal=float(g_opt),
                         w=gusts, z=perf)

    def _weighted_fallback(self, plant, sub, b0, gusts, perf, specs, rows, drows, lims,
                           diag, t0):
        """When no multi-objective design meets the limits: scaled weights in z (the
        regular ``LMI()`` route for each weight), the controller verified on the gust →
        performance channels like any other."""
        wl = WeightedLimits(delta_max=self.delta_max, rate_max=self.rate_max,
                            gust_energy=self.gust_energy, gusts=gusts,
                            delta_state=self.delta_state, rate_state=self.rate_state,
                            peak_outputs={s[0]: (s[1], s[2], s[3]) for s in
                                          (self.peak_outputs or ())} or None,
                            base=LMI(solver=self.solver, margin=self.margin), max_iter=4,
                            rho_min=1e-2, rho_max=1e3)
        try:
            raw = wl.design(plant.select(w=gusts))
        except (SynthesisError, np.linalg.LinAlgError, ValueError) as exc:
            diag["weighted_fallback"] = f"failed: {str(exc)[:300]}"
            return None
        K = (raw.Ak, raw.Bk, raw.Ck, raw.Dk)
        ok, why, g_a = _self_check(b0, *K, np.inf)
        peaks = _exact_peaks(b0, K, rows, drows, self.gust_energy) if ok else None
        if not ok or not np.all(peaks <= lims * (1.0 + 1e-3)):
            diag["weighted_fallback"] = f"rejected: {why or 'peaks above the limits'}"
            return None
        reports = [LimitReport(s, float(lim), float(p), bool(p >= 0.98 * lim))
                   for s, lim, p in zip([s[0] for s in specs], lims, peaks, strict=True)]
        diag.update({"formulation": "weighted-limits (fallback)", "limits": reports,
                     "active_limits": [r.state for r in reports if r.active],
                     "weighted_fallback": {"rho": raw.diagnostics.get("rho"),
                                           "bisection": raw.diagnostics.get("bisection")},
                     "solve_time": time.perf_counter() - t0})
        return RawDesign(*K, float(g_a), diag, gamma_optimal=float(g_a), w=gusts, z=perf)

    def _attempt(self, sc, T, base, relax, b0, rows, drows, lims, log, *, first=True):
        """One design with the LMI bounds ``ν_i relax_i``: min γ in the coordinates ``T``
        and in those balancing its solution (the better kept), then the reconstruction.

        ``first``: ``T`` is not yet balanced by a solution of this program (a coarse pass
        balances it first); otherwise a second min-γ pass is run only if the first one
        was inaccurate."""
        def rows_in(TT):
            return [(c @ TT / r, d / r) for (c, d), r in zip(base, relax, strict=True)]

        passes = []
        TT = T
        coarse_done = not first
        k = 0
        while k < 2:
            if k == 1 and not first and passes and not passes[0][0]:
                break  # coordinates from the previous design, an accurate pass: enough
            scT = transform_states(sc, TT)
            try:
                # the first pass of a first attempt tries CLARABEL alone: where it fails
                # numerically (the 25-state UAV plant in the certificate's coordinates;
                # CVXOPT then needs its 100 iterations, 69 s), a short coarse CLARABEL
                # run re-balances the coordinates and the pass is repeated in them
                only = k == 0 and not coarse_done
                g, X, Y, info = self._min_gamma(scT, rows_in(TT), single=only)
            except (SynthesisError, np.linalg.LinAlgError) as exc:
                log.append(f"min γ pass {k + 1} (relax {np.round(relax, 4).tolist()}): {exc}")
                if k == 0 and "infeasible" in str(exc):
                    return {"status": "infeasible"}
                if k == 0 and not coarse_done:
                    coarse_done = True
                    Tb = self._coarse_coordinates(scT, rows_in(TT), log)
                    if Tb is not None:
                        TT = TT @ Tb
                    continue
                break
            passes.append((bool(info.get("inaccurate")), g, scT, TT, info, X, Y))
            k += 1
            try:
                TT = TT @ contragredient(X, Y)
            except np.linalg.LinAlgError:
                break
        if not passes:
            return {"status": "failed"}
        passes.sort(key=lambda p: (p[0], p[1]))
        factor = sc.gamma_factor
        for margin in (self.margin, 2e-3, 1e-2, 3e-2, 0.1):
            for _, g, scT, TT, info, X, Y in passes:
                g_c = (1.0 + margin) * g
                # reconstruct in the coordinates balancing this solution
                try:
                    T2 = contragredient(X, Y)
                    scX, TX = transform_states(scT, T2), TT @ T2
                except np.linalg.LinAlgError:
                    scX, TX = scT, TT
                # X, Y of the reconstruction bounded near the scale of the min-γ
                # solution (in these coordinates): a loose bound lets the interior point
                # drift to huge X, Y and an ill-conditioned I - XY
                Ti = np.linalg.inv(T2) if scX is not scT else np.eye(len(X))
                scale = max(np.linalg.norm(T2.T @ X @ T2 if scX is not scT else X, 2),
                            np.linalg.norm(Ti @ Y @ Ti.T, 2), 1.0)
                try:
                    vals, info_c = self._interior(scX, rows_in(TX), g_c,
                                                  min(10.0 * scale, self.kappa))
                    Ak, Bk, Ck, Dk, cond = reconstruct(scX.b, *vals)
                    K = _no_feedthrough(unscale(scX, Ak, Bk, Ck, Dk), drows, b0.D21)
                except (SynthesisError, np.linalg.LinAlgError) as exc:
                    log.append(f"γ {g * factor:.6g}, margin {margin:g}: {exc}")
                    continue
                ok, why, g_a = _self_check(b0, *K, g_c * factor)
                if not ok:
                    log.append(f"γ {g * factor:.6g}, margin {margin:g}: {why}")
                    continue
                peaks = _exact_peaks(b0, K, rows, drows, self.gust_energy)
                return {"status": "ok", "gamma": float(g_a), "gamma_lmi": float(g * factor),
                        "gamma_certified": float(g_c * factor), "K": K, "peaks": peaks,
                        "bound_use": info["bound_use"], "T": TX, "cond": cond,
                        "margin": margin, "info": info, "info_c": info_c}
        return {"status": "failed"}

    def _coarse_coordinates(self, sc, rws, log) -> np.ndarray | None:
        """Coordinates balancing a short (``COARSE_ITERATIONS``) CLARABEL solve of min γ, or
        None if it gives no positive definite X, Y."""
        prog, c, v = multiobjective_program(sc.b, rws, mu=None, bound=self.kappa,
                                            eps=self._lmi.eps, alpha=self._alpha[0])
        try:
            sol = solve_clarabel(prog, c, max_iter=COARSE_ITERATIONS, tol=1e-6)
        except Exception as exc:  # a solver crash: the accurate passes go on without it
            log.append(f"coarse pass: {type(exc).__name__}: {exc}")
            return None
        if not np.all(np.isfinite(sol.x)):
            log.append(f"coarse pass: {sol.status}, no finite point")
            return None
        X, Y = v[0].value(sol.x), v[1].value(sol.x)
        try:
            return contragredient(0.5 * (X + X.T), 0.5 * (Y + Y.T))
        except np.linalg.LinAlgError:
            log.append(f"coarse pass: {sol.status}, X or Y not positive definite")
            return None

    def _min_gamma(self, sc, rws, *, single: bool = False):
        """min γ; ``single``: CLARABEL alone (no fallback solvers)."""
        prog, c, v = multiobjective_program(sc.b, rws, mu=None, bound=self.kappa,
                                            eps=self._lmi.eps, alpha=self._alpha[0])
        lmi = dataclasses.replace(self._lmi, fallback=None) if single else self._lmi
        x, info = lmi._run(prog, c, "constrained-lmi (min γ)")
        mu = float(x[v[6].offset])
        if not (np.isfinite(mu) and mu > 0):
            raise SynthesisError(f"constrained-lmi (min γ): γ² = {mu} is not a bound", info)
        X, Y = v[0].value(x), v[1].value(x)
        X, Y = 0.5 * (X + X.T), 0.5 * (Y + Y.T)
        info["gamma_scaled"] = float(np.sqrt(mu))
        info["bound_use"] = [float(cc @ Y @ cc) if not np.any(dd) else float("nan")
                             for cc, dd in rws]
        if any(np.isnan(info["bound_use"])):
            # an output with d ≠ 0: its use is recomputed from the full 𝒞_i below
            Ch = v[4].value(x)
            Dh = v[5].value(x)
            use = []
            for cc, dd in rws:
                Ci = np.concatenate([cc @ Y + dd @ Ch, cc + dd @ Dh @ sc.b.C2])
                M = np.block([[Y, np.eye(len(cc))], [np.eye(len(cc)), X]])
                use.append(float(Ci @ np.linalg.solve(M, Ci)))
            info["bound_use"] = use
        return float(np.sqrt(mu)), X, Y, info

    def _interior(self, sc, rws, g_c, bound):
        prog, c, v = multiobjective_program(sc.b, rws, mu=g_c * g_c, bound=bound,
                                            eps=self._lmi.eps, alpha=self._alpha[0])
        x, info = self._lmi._run(prog, c, "constrained-lmi (reconstruction)", final=True)
        info["t"] = float(x[v[6].offset])
        if not info["t"] > 0 and info["solver"] == "CLARABEL":
            # as in LMI: CLARABEL can stop at a wrong point of this program (t < 0 where
            # CVXOPT finds t > 0)
            try:
                x2, info2 = self._lmi._run(prog, c, "constrained-lmi (reconstruction)",
                                           final=True, solver="CVXOPT")
            except SynthesisError:
                pass
            else:
                info2["t"] = float(x2[v[6].offset])
                if info2["t"] > info["t"]:
                    x, info = x2, info2
        if not info["t"] > 0:
            raise SynthesisError(f"constrained-lmi (reconstruction): no interior point "
                                 f"(t = {info['t']:.3e})", info)
        X, Y = v[0].value(x), v[1].value(x)
        return (0.5 * (X + X.T), 0.5 * (Y + Y.T)) + tuple(w.value(x) for w in v[2:6]), info


@dataclass(frozen=True)
class WeightedLimits:
    """Peak limits by scaled weights in z (bisection on the weight scale ρ).

    Appends ``z_<name> = ρ e / ν`` for each limited output ``e`` (``δ``, ``δ̇`` and any
    ``peak_outputs``; ``ν = limit / sqrt(E)``) and keeps the smallest ρ whose design meets
    the exact worst-case peak limits. The reported γ is that of the weighted plant (on
    which the controller is verified); the diagnostics give γ on the original channels.

    Parameters
    ----------
    delta_max, rate_max, gust_energy, gusts, delta_state, rate_state, peak_outputs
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
    peak_outputs: Any = None
    method: str = "weighted-limits"

    def __post_init__(self):
        object.__setattr__(self, "delta_max", _positive(self.delta_max, "delta_max", "rad"))
        object.__setattr__(self, "rate_max", _positive(self.rate_max, "rate_max", "rad/s"))
        e = _positive(self.gust_energy, "gust_energy", "(m/s)^2 s")
        if e is None:
            raise ValueError("gust_energy [(m/s)^2 s]: required")
        object.__setattr__(self, "gust_energy", e)
        extra = _parse_peak_outputs(self.peak_outputs)
        object.__setattr__(self, "peak_outputs", extra)
        if self.delta_max is None and self.rate_max is None and not extra:
            raise ValueError("limits: give delta_max [rad], rate_max [rad/s] and/or "
                             "peak_outputs")
        if not (0 < self.rho_min < self.rho_max):
            raise ValueError(f"rho_min, rho_max [-]: need 0 < rho_min < rho_max, got "
                             f"{self.rho_min}, {self.rho_max}")
        if self.base is None:
            object.__setattr__(self, "base", LMI())

    def _try(self, plant, rho, specs, gusts):
        wts = [rho * np.sqrt(self.gust_energy) / lim for *_, lim in specs]
        Pw = _with_output_weights(plant, specs, wts)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            raw = self.base.design(Pw)
        K = (raw.Ak, raw.Bk, raw.Ck, raw.Dk)
        if not loop_stable(plant.blocks(), *K):
            return False, None, Pw, raw
        sub = plant.select(w=gusts, z=plant.z[:1])
        peaks = _exact_peaks(sub.blocks(), K, np.array([sp[1] for sp in specs]),
                             np.array([sp[2] for sp in specs]), self.gust_energy)
        ok = all(pk <= sp[3] for pk, sp in zip(peaks, specs, strict=True))
        return ok, peaks, Pw, raw

    def design(self, plant: GeneralisedPlant) -> RawDesign:
        """Find the smallest ρ meeting the limits; raises SynthesisError if none up to
        ``rho_max`` does."""
        t0 = time.perf_counter()
        specs = _peak_specs(plant, self)
        gusts = _gust_names(plant, self.gusts)
        log = []
        # scan ρ upwards in factors of 2 (the peaks are not monotone in ρ: a heavy H∞
        # weight on δ flattens its frequency response but not its energy-to-peak gain, so
        # the first ρ that meets the limits brackets the bisection), then bisect
        lo, hi, best, rho, last = None, None, None, self.rho_min, None
        while rho <= self.rho_max * (1 + 1e-12):
            try:
                ok, peaks, Pw, raw = self._try(plant, rho, specs, gusts)
            except (SynthesisError, np.linalg.LinAlgError) as exc:
                ok, peaks = False, f"design failed: {str(exc)[:120]}"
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
                try:
                    ok, peaks, Pw_m, raw_m = self._try(plant, mid, specs, gusts)
                except (SynthesisError, np.linalg.LinAlgError):
                    ok = False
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
        reports = [LimitReport(sp[0], sp[3], float(pk), bool(pk >= 0.98 * sp[3]))
                   for sp, pk in zip(specs, peaks, strict=True)]
        diag = dict(raw.diagnostics)
        diag.update({"rho": float(rho), "bisection": log, "limits": reports,
                     "active_limits": [r.state for r in reports if r.active],
                     "gamma_unweighted": float(g_orig), "base": self.base.method,
                     "solve_time": time.perf_counter() - t0})
        claim = raw.plant if raw.plant is not None else Pw
        return RawDesign(raw.Ak, raw.Bk, raw.Ck, raw.Dk, raw.gamma, diag,
                         gamma_optimal=raw.gamma_optimal, plant=claim)
