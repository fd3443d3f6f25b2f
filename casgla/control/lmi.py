"""H∞ output-feedback synthesis by linear matrix inequalities.

Default (``LMI(formulation="elimination")``): the γ search uses the LMIs of Gahinet &
Apkarian (1994) with the controller eliminated (variables ``R, S`` and γ only, see
:mod:`casgla.control._elimination`), the controller is then reconstructed from the
change-of-variables LMI of Scherer, Gahinet & Chilali (1997) at ``γ_c = (1 + margin) γ_opt``::

    [[𝒜 + 𝒜ᵀ, ℬ, 𝒞ᵀ], [ℬᵀ, -γI, 𝒟ᵀ], [𝒞, 𝒟, -γI]] < 0,     [[Y, I], [I, X]] > 0,
    𝒜 = [[A Y + B2 Ĉ, A + B2 D̂ C2], [Â, X A + B̂ C2]],   ℬ = [[B1 + B2 D̂ D21], [X B1 + B̂ D21]],
    𝒞 = [C1 Y + D12 Ĉ, C1 + D12 D̂ C2],                     𝒟 = D11 + D12 D̂ D21,

with the most interior ``X - Y⁻¹`` (max t, ``X - Y⁻¹ ≥ tI``), so that ``U Vᵀ = I - X Y`` is
well conditioned. Neither needs a rank condition on D12 or D21. Both programs are built as
sparse cone programs and solved by CLARABEL; if that fails outright the design falls back
to the change-of-variables formulation through cvxpy (``solver="CVXOPT"`` or ``"SCS"``
select another solver for the direct programs). Steps:

1. the Riccati route (ε-continuation where singular) gives a verified γ: it scales ``z``
   by ``1/γ_ric`` (so the scaled optimum is ≈ 1) and is the cross-check of step 3;
2. loop shifting for D22; diagonal state balancing; u and y rescaled to unit-norm columns
   of ``[B2; D12]`` and rows of ``[C2, D21]``;
3. min γ; while it is not within 0.1 % of the cross-check, up to three more passes in the
   coordinates that balance the previous certificate (``TᵀST = T⁻¹RT⁻ᵀ``), then the
   change-of-variables formulation (cvxpy); ``diagnostics["optimal"]`` says whether the
   optimum was confirmed (a ``UserWarning`` if not);
4. reconstruction, self-check (stable loop, norm ≤ γ_c (1 + 1e-4)), retried at 10× and 100×
   the margin; the reported γ is the controller's own verified norm;
5. a vanishing infimum (the cross-check finds γ(ε) → 0) is reported: ``gamma_optimal = 0``,
   ``diagnostics["infimum_zero"]``.

``LMI(formulation="sgc")`` is the earlier method (cvxpy): two passes of the change of
variables for min γ, the same reconstruction.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
import numpy as np

from casgla.control._elimination import elimination_program, sgc_interior_program
from casgla.control._sdp import INACCURATE, SOLVED, solve_clarabel, solve_cvxopt, solve_scs
from casgla.control._threads import dense_threads
from casgla.control.norms import hinf_norm, lft_matrices, stability_threshold
from casgla.control.plant import GeneralisedPlant, PlantBlocks
from casgla.control.scaling import balance_states, check_stabilisable, loop_stable
from casgla.control.types import RawDesign, SynthesisError

_SOLVERS = ("CLARABEL", "CVXOPT", "SCS")
CERT_FLOOR = 1e-3


@dataclass(frozen=True)
class Scaled:
    """A plant after balancing and signal scaling, and the maps back.

    ``u = su ũ``, ``ỹ = y / sy`` (elementwise), ``z̃ = z / sz``, ``w = w̃ / sw`` (scalars),
    so ``γ̃ = γ / (sz sw)``.
    """

    b: PlantBlocks
    su: np.ndarray
    sy: np.ndarray
    sz: float
    sw: float
    t: np.ndarray
    D22: np.ndarray

    @property
    def gamma_factor(self) -> float:
        """γ = gamma_factor · γ̃."""
        return self.sz * self.sw


def scale_plant(b0: PlantBlocks, sz: float = 1.0, sw: float = 1.0) -> Scaled:
    """Balance states, normalise u and y, scale z by 1/sz and w by 1/sw; drop D22.

    The elimination design passes ``sz`` = the cross-check's γ; the ``"sgc"`` formulation
    and the constrained design leave z unscaled (``sz = 1``).

    Scaling z by ``1/sz`` and w by ``1/sw`` maps γ to ``γ/(sz sw)`` and the LMI variables
    to ``X·sw/sz`` and ``Y·sz/sw``.
    """
    nw, nz = b0.B1.shape[1], b0.C1.shape[0]
    Ab, Bb, Cb, t = balance_states(b0.A, np.hstack([b0.B1, b0.B2]),
                                   np.vstack([b0.C1, b0.C2]))
    B1, B2, C1, C2 = Bb[:, :nw] / sw, Bb[:, nw:], Cb[:nz] / sz, Cb[nz:]
    D11, D12, D21 = b0.D11 / (sz * sw), b0.D12 / sz, b0.D21 / sw
    cu = np.sqrt(np.sum(B2 ** 2, axis=0) + np.sum(D12 ** 2, axis=0))
    su = np.where(cu > 0, 1.0 / np.where(cu > 0, cu, 1.0), 1.0)
    ry = np.sqrt(np.sum(C2 ** 2, axis=1) + np.sum(D21 ** 2, axis=1))
    sy = np.where(ry > 0, ry, 1.0)
    b = PlantBlocks(Ab, B1, B2 * su, C1, C2 / sy[:, None], D11, D12 * su,
                    D21 / sy[:, None], np.zeros_like(b0.D22))
    return Scaled(b, su, sy, float(sz), float(sw), t, b0.D22)


def contragredient(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """T with ``Tᵀ X T = T⁻¹ Y T⁻ᵀ = Σ`` diagonal (X, Y symmetric positive definite)."""
    def factor(M):
        w, V = np.linalg.eigh(0.5 * (M + M.T))
        w = np.maximum(w, 1e-10 * max(w.max(), 1e-300))
        return V * np.sqrt(w)

    Lx, Ly = factor(X), factor(Y)
    _, S, Vt = np.linalg.svd(Lx.T @ Ly)
    return Ly @ Vt.T @ np.diag(S ** -0.5)


def transform_states(sc: Scaled, T: np.ndarray) -> Scaled:
    """The scaled plant in coordinates ``x = T x̃`` (γ and the controller are unchanged)."""
    b = sc.b
    Ti = np.linalg.inv(T)
    nb = PlantBlocks(Ti @ b.A @ T, Ti @ b.B1, Ti @ b.B2, b.C1 @ T, b.C2 @ T, b.D11, b.D12,
                     b.D21, b.D22)
    return Scaled(nb, sc.su, sc.sy, sc.sz, sc.sw, sc.t, sc.D22)


def brl_lmi(b: PlantBlocks, X, Y, Ah, Bh, Ch, Dh, gamma, *, squared: bool = False):
    """The SGC bounded-real LMI matrix (a symmetric cvxpy expression).

    ``squared=False``: diagonal blocks ``(-γ I, -γ I)``; ``squared=True``: ``(-I, -γ I)``
    with ``gamma`` standing for γ² (the form whose leading block is the energy-to-peak
    Lyapunov inequality, used by the multi-objective design).
    """
    A, B1, B2, C1, C2, D11, D12, D21, _ = b
    nw, nz = B1.shape[1], C1.shape[0]
    M11 = A @ Y + Y @ A.T + B2 @ Ch + Ch.T @ B2.T
    M21 = Ah + (A + B2 @ Dh @ C2).T
    M22 = X @ A + A.T @ X + Bh @ C2 + C2.T @ Bh.T
    M31 = (B1 + B2 @ Dh @ D21).T
    M32 = (X @ B1 + Bh @ D21).T
    M41 = C1 @ Y + D12 @ Ch
    M42 = C1 + D12 @ Dh @ C2
    M43 = D11 + D12 @ Dh @ D21
    Iw, Iz = np.eye(nw), np.eye(nz)
    M = cp.bmat([[M11, M21.T, M31.T, M41.T],
                 [M21, M22, M32.T, M42.T],
                 [M31, M32, -(1.0 if squared else gamma) * Iw, M43.T],
                 [M41, M42, M43, -gamma * Iz]])
    return 0.5 * (M + M.T)


def lmi_variables(n: int, nu: int, ny: int):
    """X, Y (symmetric n×n), Â (n×n), B̂ (n×ny), Ĉ (nu×n), D̂ (nu×ny)."""
    return (cp.Variable((n, n), symmetric=True), cp.Variable((n, n), symmetric=True),
            cp.Variable((n, n)), cp.Variable((n, ny)), cp.Variable((nu, n)),
            cp.Variable((nu, ny)))


def coupling(X, Y, t=0.0):
    """``[[Y, I], [I, X - t I]]`` (≥ 0 ⇔ X - Y⁻¹ ≥ t I for Y > 0)."""
    n = X.shape[0]
    M = cp.bmat([[Y, np.eye(n)], [np.eye(n), X - t * np.eye(n)]])
    return 0.5 * (M + M.T)


def solve(problem: cp.Problem, attempts, accept_inaccurate: bool, what: str,
          deadline: float | None = None) -> dict[str, Any]:
    """Solve ``problem`` with the first of ``attempts`` [(solver, options), ...] that works.

    An ``optimal`` status is accepted at once; ``optimal_inaccurate`` is accepted at once
    if ``accept_inaccurate``, otherwise kept while the remaining attempts with the same
    solver are tried and, if nothing better comes, returned with a warning; the next
    solver is tried only if the previous one failed outright; ``infeasible`` raises
    :class:`SynthesisError`. ``deadline`` (a ``time.perf_counter()`` value) caps the
    solvers' own time limits; past it the solve raises.
    """
    tried, fallback = [], None
    for s, opts in attempts:
        if fallback is not None and s != fallback[0]["solver"]:
            break  # another solver is only a fallback for a failed solve, not a slower retry
        if deadline is not None:
            left = deadline - time.perf_counter()
            if left <= 0.0:
                tried.append((s, "time limit reached before the solve"))
                break
            opts = dict(opts)
            opts["time_limit" if s == "CLARABEL" else "time_limit_secs"] = left
        try:
            problem.solve(solver=s, **opts)
        except cp.error.SolverError as exc:
            tried.append((s, f"solver error: {exc}"))
            continue
        st = problem.status
        tried.append((s, st))
        stats = problem.solver_stats
        info = {"solver": s, "status": st, "tried": list(tried),
                "solve_time": getattr(stats, "solve_time", None),
                "iterations": getattr(stats, "num_iters", None)}
        if st == cp.OPTIMAL or (st == cp.OPTIMAL_INACCURATE and accept_inaccurate):
            return info
        if st == cp.OPTIMAL_INACCURATE and fallback is None:
            fallback = (info, {v: v.value for v in problem.variables()})
        if st == cp.INFEASIBLE:
            raise SynthesisError(f"{what}: LMI infeasible ({s}: {st})", {"tried": tried})
    if fallback is not None:
        info, values = fallback
        for v, val in values.items():
            v.value = val
        info["tried"] = tried
        warnings.warn(f"{what}: {info['solver']} returned optimal_inaccurate; the result is "
                      f"verified on the closed loop", UserWarning, stacklevel=3)
        return info
    raise SynthesisError(f"{what}: no solver succeeded: {tried}", {"tried": tried})


def reconstruct(b: PlantBlocks, X, Y, Ah, Bh, Ch, Dh):
    """Controller from the SGC variables; ``U Vᵀ = I - X Y`` split by an SVD."""
    A, B1, B2, C1, C2, *_ = b
    n = A.shape[0]
    Us, s, Vst = np.linalg.svd(np.eye(n) - X @ Y)
    if s.size and s[-1] <= 1e-14 * max(1.0, s[0]):
        raise SynthesisError("lmi: I - XY is singular; cannot reconstruct the controller",
                             {"sigma_min(I-XY)": float(s[-1])})
    r = np.sqrt(s)
    U = Us * r
    V = Vst.T * r
    Dk = Dh
    Ck = np.linalg.solve(V, (Ch - Dk @ C2 @ Y).T).T
    Bk = np.linalg.solve(U, Bh - X @ B2 @ Dk)
    T = Ah - X @ A @ Y - Bh @ C2 @ Y - X @ B2 @ Ch + X @ B2 @ Dk @ C2 @ Y
    Ak = np.linalg.solve(V, np.linalg.solve(U, T).T).T
    cond = float(s[0] / s[-1]) if s.size else 1.0
    return Ak, Bk, Ck, Dk, cond


def unscale(sc: Scaled, Ak, Bk, Ck, Dk):
    """Controller for the original signals (u = su ũ, ỹ = y/sy) and the original D22."""
    Bk = Bk / sc.sy[None, :]
    Ck = sc.su[:, None] * Ck
    Dk = sc.su[:, None] * Dk / sc.sy[None, :]
    if np.any(sc.D22 != 0.0):
        nu = Dk.shape[0]
        M = np.linalg.solve(np.eye(nu) + Dk @ sc.D22, np.eye(nu))
        Ak = Ak - Bk @ sc.D22 @ M @ Ck
        Bk = Bk @ (np.eye(sc.D22.shape[0]) - sc.D22 @ M @ Dk)
        Ck, Dk = M @ Ck, M @ Dk
    return Ak, Bk, Ck, Dk


#: Designs remembered by :meth:`LMI.design` (same plant and options, bit for bit).
MEMO_SIZE = 4
_MEMO: dict[str, tuple[RawDesign, list]] = {}


def _memo_key(strategy, plant: GeneralisedPlant) -> str:
    import dataclasses
    import hashlib

    h = hashlib.sha256()
    sys_ = plant.system
    for m in (sys_.A, sys_.B, sys_.C, sys_.D):
        a = np.ascontiguousarray(np.asarray(m, dtype=float))
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    h.update(repr((plant.w, plant.u, plant.z, plant.y, tuple(sys_.state_labels))).encode())
    h.update(repr([(f.name, getattr(strategy, f.name)) for f in dataclasses.fields(strategy)
                   if f.compare]).encode())
    return h.hexdigest()


@dataclass(frozen=True)
class LMI:
    """Bounded-real-lemma H∞ synthesis (see the module docstring).

    Parameters
    ----------
    solver : str
        SDP solver, ``"CLARABEL"`` (default), ``"CVXOPT"`` or ``"SCS"`` (the ``"sgc"``
        formulation: CLARABEL or SCS through cvxpy).
    fallback : str or None
        Solver tried if the first fails outright (then SCS with a small budget); default
        ``None``: a failed direct program falls back to the ``"sgc"`` formulation.
    margin : float
        Controller built at ``(1 + margin) γ_opt`` (the reported γ); in [1e-6, 0.01].
        Default 2e-4. If the reconstruction is numerically poor (``X - Y⁻¹`` not
        positive definite or the loop not stable) it is retried with 10× and 100× the
        margin (at most 0.05), recorded in the diagnostics.
    kappa : float
        Bound ``X, Y ≤ κ I`` in the γ minimisation (balanced coordinates); it keeps
        singular problems bounded (γ then approaches the infimum from above); > 1.
        Default 1e6. The reconstruction step uses ``10 max(||X||, ||Y||)``.
    eps : float
        Strictness margin of the LMIs in scaled coordinates; >= 0. Default 1e-9.
    time_limit : float or None
        Wall-time budget of the whole design [s] (passed to the solvers as their time
        limits); exceeding it raises :class:`SynthesisError`. Default: none.
    formulation : str
        ``"elimination"`` (default, see the module docstring) or ``"sgc"``.
    cross_check : bool
        Run the Riccati route first (scale estimate, optimality cross-check, vanishing
        infimum); default True.
    """

    solver: str = "CLARABEL"
    fallback: str | None = None
    margin: float = 2e-4
    kappa: float = 1e6
    eps: float = 1e-9
    time_limit: float | None = None
    formulation: str = "elimination"
    cross_check: bool = True
    method: str = "lmi"
    # deadline of the design in progress (one cell, set by design())
    _deadline: list = field(default_factory=lambda: [None], init=False, repr=False,
                            compare=False)

    def __post_init__(self):
        for s in (self.solver, self.fallback):
            if s is not None and s not in _SOLVERS:
                raise ValueError(f"solver: must be one of {_SOLVERS}, got {s!r}")
        if not (1e-6 <= self.margin <= 0.01):
            raise ValueError(f"margin [-]: must be in [1e-6, 0.01], got {self.margin}")
        if not (self.kappa > 1.0):
            raise ValueError(f"kappa [-]: must be > 1, got {self.kappa}")
        if not (self.eps >= 0.0):
            raise ValueError(f"eps [-]: must be >= 0, got {self.eps}")
        if self.time_limit is not None and not (self.time_limit > 0):
            raise ValueError(f"time_limit [s]: must be > 0, got {self.time_limit}")
        if self.formulation not in ("elimination", "sgc"):
            raise ValueError(f"formulation: must be 'elimination' or 'sgc', got "
                             f"{self.formulation!r}")

    def _attempts(self, *, final: bool = False):
        # A smaller static regularisation than CLARABEL's default (1e-8) keeps digits on
        # problems whose optimum needs large X or Y; the defaults and SCS are fallbacks.
        # For the reconstruction (final=True) an inaccurate CLARABEL answer is kept
        # (the controller is checked), SCS is only tried if CLARABEL fails outright.
        clar = [("CLARABEL", {"static_regularization_constant": 1e-10, "max_iter": 400}),
                ("CLARABEL", {"max_iter": 400})]
        # SCS (first order) is a fallback for a failed CLARABEL solve; its answer only has
        # to be good enough to balance the coordinates or to be verified, so its budget
        # is kept small
        scs = [("SCS", {"eps": 1e-7, "max_iters": 5000})]
        first = clar if self.solver == "CLARABEL" else scs
        second = [] if self.fallback is None or self.fallback == self.solver else \
            (clar if self.fallback == "CLARABEL" else scs)
        return first + second, final

    def design(self, plant: GeneralisedPlant) -> RawDesign:
        """Solve the LMI synthesis for ``plant``; raises SynthesisError / ValueError.

        The result is remembered for the same plant (bit for bit) and options (the last
        ``MEMO_SIZE``; a GLA run designs the unconstrained LMI, then the constrained one
        starts from it), its warnings repeated."""
        key = _memo_key(self, plant)
        hit = _MEMO.get(key)
        if hit is not None:
            raw, caught = hit
            for w in caught:
                warnings.warn(w.message, w.category, stacklevel=2)
            return raw
        # one deadline for the whole design, fallbacks included
        self._deadline[0] = None if self.time_limit is None else \
            time.perf_counter() + self.time_limit
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with dense_threads(plant.n_states):
                if self.formulation == "sgc":
                    raw = self._design_sgc(plant)
                else:
                    raw = self._design_elimination(plant)
        for w in caught:
            warnings.warn(w.message, w.category, stacklevel=2)
        _MEMO[key] = (raw, list(caught))
        while len(_MEMO) > MEMO_SIZE:
            _MEMO.pop(next(iter(_MEMO)))
        return raw

    # -- elimination (default) --------------------------------------------------------
    def _run(self, prog, c, what: str, *, final: bool = False, solver: str | None = None
             ) -> tuple[np.ndarray, dict]:
        """Solve a direct program with the solver, then the fallback; raise on failure."""
        first = self.solver if solver is None else solver
        order = [first] + ([self.fallback] if self.fallback not in (None, first) else [])
        if "SCS" not in order and self.fallback is not None:
            order.append("SCS")  # first order: the last resort, with a small budget
        tried, kept = [], None
        for s in order:
            left = None
            if self._deadline[0] is not None:
                left = self._deadline[0] - time.perf_counter()
                if left <= 0:
                    tried.append((s, "time limit reached before the solve"))
                    break
            try:
                if s == "CLARABEL":
                    sol = solve_clarabel(prog, c, time_limit=left)
                elif s == "CVXOPT":
                    sol = solve_cvxopt(prog, c, time_limit=left)
                else:
                    sol = solve_scs(prog, c, time_limit=left, max_iters=3000)
            except Exception as exc:  # a solver crash is a failed attempt, not a result
                tried.append((s, f"solver error: {type(exc).__name__}: {exc}"))
                continue
            tried.append((s, sol.status))
            info = {"solver": s, "status": sol.status, "tried": list(tried),
                    "solve_time": sol.solve_time, "iterations": sol.iterations}
            if sol.status in SOLVED:
                return sol.x, info
            if sol.status in INACCURATE and np.all(np.isfinite(sol.x)) and kept is None:
                kept = (sol.x, info)
            if "Infeasible" in sol.status or "infeasible" in sol.status:
                raise SynthesisError(f"{what}: LMI infeasible ({s}: {sol.status})",
                                     {"tried": tried})
            if sol.status in INACCURATE and np.all(np.isfinite(sol.x)) and s != "SCS":
                # reduced accuracy (CLARABEL's AlmostSolved): kept, since every result is
                # checked (γ against the cross-check, the controller on its closed loop);
                # the slower fallback is only for a solve that failed outright
                info["inaccurate"] = True
                return sol.x, info
        if kept is not None:
            x, info = kept
            info["tried"] = tried
            info["inaccurate"] = True
            return x, info
        raise SynthesisError(f"{what}: no solver succeeded: {tried}", {"tried": tried})

    def _first_pass(self, sc: Scaled, cert, diag):
        """min γ in the coordinates balancing the Riccati certificate (with the solver,
        then, after a failed CLARABEL solve, with CVXOPT), else in the balanced ones (the
        same way); returns the pass's coordinates.

        The eliminated variables at the optimum are ``R ∝ X∞⁻¹``, ``S ∝ Y∞⁻¹``: the
        coordinates with ``TᵀX∞T = T⁻¹Y∞T⁻ᵀ`` diagonal balance them before the first
        solve, which is what the later passes otherwise do from a previous certificate.
        """
        tries = []
        if cert is not None:
            try:
                X, Y = cert
                Xb = X * np.outer(sc.t, sc.t)          # x = diag(t) x_b
                Yb = Y / np.outer(sc.t, sc.t)
                # floor the spectra: a (nearly) singular X∞ or Y∞ (modes that z does not
                # see or w does not excite) would give arbitrarily stretched coordinates
                Xb = Xb + CERT_FLOOR * np.linalg.norm(Xb, 2) * np.eye(len(Xb))
                Yb = Yb + CERT_FLOOR * np.linalg.norm(Yb, 2) * np.eye(len(Yb))
                if np.all(np.isfinite(Xb)) and np.all(np.isfinite(Yb)):
                    tries.append(("riccati", transform_states(sc, contragredient(Xb, Yb))))
            except np.linalg.LinAlgError:
                pass
        tries.append(("balanced", sc))
        errors = []
        # each coordinate choice with the solver, then with CVXOPT, before the next choice:
        # where CLARABEL fails numerically in the certificate's coordinates it tends to fail
        # in the balanced ones too (the UAV ROM: 6 s and 7 s lost before CVXOPT solved in
        # the certificate's coordinates in 3.6 s)
        solvers = (None,) if self.solver == "CVXOPT" or self.fallback == "CVXOPT" \
            else (None, "CVXOPT")
        for label, s in tries:
            for solver in solvers:
                try:
                    g, R, S, info = self._elim_min(s, solver=solver)
                except SynthesisError as exc:
                    if "infeasible" in str(exc):
                        raise
                    errors.append(f"{label} ({solver or self.solver}): {exc}")
                    continue
                info["coordinates"] = label
                if errors:
                    info["failed_first"] = errors
                return s, g, R, S, info
        raise SynthesisError(f"lmi (min γ): {'; '.join(errors)[-400:]}", {"tried": errors})

    def _elim_min(self, sc: Scaled, solver: str | None = None):
        prog, c, R, S, g = elimination_program(sc.b, gamma=None, kappa=self.kappa,
                                               eps=self.eps, interior=False)
        x, info = self._run(prog, c, "lmi (min γ)", solver=solver)
        gs = float(x[g.offset])
        info["gamma_scaled"] = gs
        Rv, Sv = R.value(x), S.value(x)
        info["kappa_active"] = bool(max(np.linalg.eigvalsh(Rv)[-1], np.linalg.eigvalsh(Sv)[-1])
                                    >= 0.99 * self.kappa)
        return gs, Rv, Sv, info

    def _elim_controller(self, sc: Scaled, g_c: float, bound: float):
        """Controller variables at γ_c: the SGC LMI's most interior ``X - Y⁻¹``."""
        prog, c, v = sgc_interior_program(sc.b, g_c, bound, self.eps)
        x, info = self._run(prog, c, "lmi (reconstruction)", final=True)
        info["t"] = float(x[v[6].offset])
        if not info["t"] > 0 and info["solver"] == "CLARABEL":
            # CLARABEL can stop at a wrong point of this program when the certificate
            # spans many decades (it reports Solved with t < 0 where CVXOPT finds t > 0)
            try:
                x2, info2 = self._run(prog, c, "lmi (reconstruction)", final=True,
                                      solver="CVXOPT")
            except SynthesisError:
                pass
            else:
                info2["t"] = float(x2[v[6].offset])
                info2["clarabel_t"] = info["t"]
                if info2["t"] > info["t"]:
                    x, info = x2, info2
        if not info["t"] > 0:
            raise SynthesisError(f"lmi (reconstruction): no interior point at γ_c "
                                 f"(t = {info['t']:.3e})", info)
        X_, Y_ = v[0].value(x), v[1].value(x)
        return (0.5 * (X_ + X_.T), 0.5 * (Y_ + Y_.T)) + tuple(w.value(x) for w in v[2:6]), \
            info

    def _design_elimination(self, plant: GeneralisedPlant) -> RawDesign:
        b0 = plant.blocks()
        check_stabilisable(b0)
        t0 = time.perf_counter()
        diag: dict[str, Any] = {"formulation": "elimination"}
        ric = _riccati_cross_check(plant, b0) if self.cross_check else None
        cert = None
        if ric is not None:
            cert = ric.pop("certificate", None)
            diag["cross_check"] = dict(ric)
        # z scaled by the Riccati estimate so that the scaled optimum is O(1)
        sz = ric["gamma_verified"] if ric is not None and ric.get("gamma_verified", 0) > 0 \
            and np.isfinite(ric["gamma_verified"]) else 1.0
        sc1 = sc_bal = scale_plant(b0, sz=sz)
        factor = sc1.gamma_factor
        try:
            sc1, g1, R1, S1, info1 = self._first_pass(sc1, cert, diag)
        except SynthesisError as exc:
            # the direct program failed numerically: the change-of-variables formulation
            # (cvxpy) is the fallback, with the same cross-check
            return self._sgc_fallback(plant, ric, f"failed: {exc}", t0)
        diag["pass1"] = info1
        passes = [(bool(info1.get("inaccurate")), g1, 1, sc1, R1, S1)]
        ref = ric.get("gamma_verified") if ric is not None else None
        if ric is not None and ric.get("infimum_zero"):
            ref = None  # an upper bound that only says "smaller is possible"
        # further passes, each in the coordinates balancing the previous certificate
        # (TᵀST = T⁻¹RT⁻ᵀ diagonal), while the optimum is not confirmed to 0.1 %
        sc, Rp, Sp = sc1, R1, S1
        for k in range(2, 5):
            best = min(p[1] for p in passes)
            if ref is not None and np.isfinite(ref) and best * factor <= ref * (1 + 1e-3):
                break  # confirmed by the cross-check (an inaccurate pass included: the
                #        controller is verified against the same reference below)
            if (ref is None or not np.isfinite(ref)) and k > 2:
                break
            try:
                sc = transform_states(sc, contragredient(Sp, Rp))
                gk, Rp, Sp, infok = self._elim_min(sc)
            except (SynthesisError, np.linalg.LinAlgError) as exc:
                diag[f"pass{k}"] = f"failed: {exc}"
                break
            diag[f"pass{k}"] = infok
            passes.append((bool(infok.get("inaccurate")), gk, k, sc, Rp, Sp))
        passes.sort(key=lambda p: (p[0], p[1]))
        g_s = passes[0][1]
        g_opt = g_s * factor
        margin, log, done = self.margin, [], None
        # a vanishing infimum (κ bound active, or the cross-check says so): the controller
        # may be built well above the κ-limited γ, any γ > 0 being feasible
        vanishing = bool(passes[0][1] is not None and (
            diag["pass1"].get("kappa_active") or (ric is not None and ric.get("infimum_zero"))))
        margins = [margin, min(10.0 * margin, 0.05), min(100.0 * margin, 0.05)]
        if vanishing:
            # in the scaled units 1 is the cross-check's verified γ (or the plant's own
            # scale): aim at that, then at 2x and 10x it
            margins += [max(k / max(g_s, 1e-300) - 1.0, margin) for k in (1.0, 2.0, 10.0)]
        def attempt(cands, g_s):
            for margin in margins:
                g_c = (1.0 + margin) * g_s
                for _, _, k, sc, Rs, Ss in cands:
                    try:
                        # coordinates balancing this pass's own certificate (TᵀST =
                        # T⁻¹RT⁻ᵀ): X and Y of the reconstruction are then of one scale,
                        # which the interior-point solver needs to get t right
                        Tb = contragredient(Ss, Rs)
                        sc = transform_states(sc, Tb)
                        Ti = np.linalg.inv(Tb)
                        Rs, Ss = Ti @ Rs @ Ti.T, Tb.T @ Ss @ Tb
                    except np.linalg.LinAlgError:
                        pass
                    bound = 10.0 * max(np.linalg.norm(Rs, 2), np.linalg.norm(Ss, 2), 1.0)
                    try:
                        vars_, info_c = self._elim_controller(sc, g_c, bound)
                        Ak, Bk, Ck, Dk, cond = reconstruct(sc.b, *vars_)
                        K = unscale(sc, Ak, Bk, Ck, Dk)
                    except (SynthesisError, np.linalg.LinAlgError) as exc:
                        log.append(f"pass {k}, margin {margin:g}: {exc}")
                        continue
                    ok, why, g_a = _self_check(b0, *K, g_c * factor)
                    if ok:
                        return k, info_c, cond, g_a, K, margin, g_c
                    log.append(f"pass {k}, margin {margin:g}: t = {info_c['t']:.3e}, {why}")
            return None

        done = attempt(passes, g_s)
        if done is None and diag["pass1"].get("coordinates") == "riccati":
            # the certificate's coordinates can mislead the solver (an optimum below the
            # true one, no interior point above it): one more pass in plain coordinates
            try:
                gb, Rb, Sb, infob = self._elim_min(sc_bal)
                diag["pass_balanced"] = infob
                bal = [(bool(infob.get("inaccurate")), gb, "balanced", sc_bal, Rb, Sb)]
                done = attempt(bal, gb)
                if done is not None:
                    passes, g_s = bal, gb
                    g_opt = gb * factor
            except (SynthesisError, np.linalg.LinAlgError) as exc:
                diag["pass_balanced"] = f"failed: {exc}"
        if done is None:
            diag["reconstruction_log"] = log
            try:
                return self._sgc_fallback(plant, ric, {"reconstruction_log": log[-6:]}, t0)
            except (SynthesisError, np.linalg.LinAlgError) as exc:
                log.append(f"sgc fallback: {exc}")
            note = ""
            if ric is not None and ric.get("infimum_zero"):
                diag["infimum_zero"] = True
                note = (f" — {ric.get('infimum_note')}; the Riccati route's controller "
                        f"(verified γ = {ric.get('gamma_verified'):.4g}) is the usable design")
            raise SynthesisError(f"lmi: controller reconstruction failed{note}: {log[-3:]}",
                                 diag)
        k, info_c, cond, g_a, (Ak, Bk, Ck, Dk), margin, g_c = done
        diag.update({"reconstruction": info_c, "reconstruction_log": log,
                     "reconstruction_pass": k, "cond_I_minus_XY": cond, "margin_used": margin,
                     "gamma_certified": g_c * factor, "gamma_lmi_optimum": g_opt})
        # γ_opt from the SDP bounds γ* from above only up to the solver's accuracy; the
        # controller's verified norm is an upper bound too, the best of them is reported
        gamma_opt = min(g_opt, g_a)
        diag["optimal"] = True
        if ref is not None and np.isfinite(ref) and gamma_opt > ref * (1.0 + 1e-3):
            diag["optimal"] = False
            msg = (f"lmi: the LMI optimum {gamma_opt:.6g} is {gamma_opt / ref - 1:.2%} above "
                   f"the Riccati route's verified {ref:.6g}: not optimal to 0.1 %")
            diag["optimality_note"] = msg
        if passes[0][0] and (ref is None or not np.isfinite(ref)):
            # an inaccurate solve confirms nothing by itself (with the cross-check, its γ
            # and its controller's verified norm are compared with the Riccati route's)
            diag["optimal"] = False
        if ref is not None and np.isfinite(ref) and g_a > ref * (1.0 + 1e-3):
            # the optimum may be confirmed while the controller built near it is not
            # (reconstruction at a larger margin): say so
            diag["optimal"] = False
            diag["optimality_note"] = (
                f"lmi: the controller's verified norm {g_a:.6g} is {g_a / ref - 1:.2%} above "
                f"the Riccati route's verified {ref:.6g} (LMI optimum {gamma_opt:.6g}, "
                f"reconstructed at margin {margin:g}): not optimal to 0.1 %")
        if ric is not None and ric.get("infimum_zero"):
            diag["infimum_zero"] = True
            diag["infimum_note"] = ric.get("infimum_note")
            gamma_opt = 0.0
            diag["optimal"] = True  # nothing attains the infimum; γ is the controller's
        if not diag["optimal"] and ref is not None:
            # the elimination did not confirm the optimum: the change-of-variables
            # formulation (more variables, other conditioning) is tried, the better kept
            try:
                alt = self._design_sgc(plant)
            except (SynthesisError, np.linalg.LinAlgError) as exc:
                diag["sgc_fallback"] = f"failed: {exc}"
            else:
                diag["sgc_fallback"] = {"gamma_optimal": alt.gamma_optimal,
                                        "gamma": alt.gamma}
                if alt.gamma < g_a:
                    d2 = dict(alt.diagnostics)
                    d2.update({"formulation": "sgc (fallback)", "cross_check": dict(ric),
                               "elimination": {k: diag.get(k) for k in ("pass1", "pass2")},
                               "optimal": bool(alt.gamma <= ref * (1 + 1e-3))})
                    if not d2["optimal"]:
                        d2["optimality_note"] = (
                            f"lmi (sgc fallback): the controller's verified norm "
                            f"{alt.gamma:.6g} is {alt.gamma / ref - 1:.2%} above the Riccati "
                            f"route's verified {ref:.6g}: not optimal to 0.1 %")
                    d2["solve_time"] = time.perf_counter() - t0
                    if not d2["optimal"]:
                        warnings.warn(d2["optimality_note"], UserWarning, stacklevel=3)
                    return RawDesign(alt.Ak, alt.Bk, alt.Ck, alt.Dk, alt.gamma, d2,
                                     gamma_optimal=alt.gamma_optimal)
        diag["solve_time"] = time.perf_counter() - t0
        if not diag["optimal"]:
            warnings.warn(diag.get("optimality_note") or "lmi: inaccurate solve, the optimum "
                          "is not confirmed", UserWarning, stacklevel=3)
        return RawDesign(Ak, Bk, Ck, Dk, float(g_a), diag, gamma_optimal=float(gamma_opt),
                         certificate=cert)

    def _sgc_fallback(self, plant, ric, why, t0) -> RawDesign:
        """The change-of-variables design when the elimination route failed (``why``)."""
        alt = self._design_sgc(plant)
        d2 = dict(alt.diagnostics)
        d2.update({"formulation": "sgc (fallback)", "elimination": why,
                   "cross_check": dict(ric) if ric is not None else None})
        ref = ric.get("gamma_verified") if ric is not None else None
        if ric is not None and ric.get("infimum_zero"):
            d2.update({"infimum_zero": True, "infimum_note": ric.get("infimum_note"),
                       "optimal": True})
            d2["solve_time"] = time.perf_counter() - t0
            return RawDesign(alt.Ak, alt.Bk, alt.Ck, alt.Dk, alt.gamma, d2, gamma_optimal=0.0)
        # judged, as for the elimination, by the controller's own verified norm
        d2["optimal"] = bool(ref is None or not np.isfinite(ref) or
                             alt.gamma <= ref * (1 + 1e-3))
        if not d2["optimal"]:
            d2["optimality_note"] = (f"lmi (sgc fallback): the controller's verified norm "
                                     f"{alt.gamma:.6g} is {alt.gamma / ref - 1:.2%} above the "
                                     f"Riccati route's verified {ref:.6g} (LMI optimum "
                                     f"{alt.gamma_optimal:.6g}): not optimal to 0.1 %")
            warnings.warn(d2["optimality_note"], UserWarning, stacklevel=4)
        d2["solve_time"] = time.perf_counter() - t0
        return RawDesign(alt.Ak, alt.Bk, alt.Ck, alt.Dk, alt.gamma, d2,
                         gamma_optimal=alt.gamma_optimal)

    # -- change of variables of Scherer, Gahinet & Chilali (cvxpy), kept for comparison --
    def _design_sgc(self, plant: GeneralisedPlant) -> RawDesign:
        b0 = plant.blocks()
        check_stabilisable(b0)
        t0 = time.perf_counter()
        diag: dict[str, Any] = {}
        # pass 1 on the balanced plant; pass 2 in the state coordinates that balance its
        # X and Y (contragredient transform, TᵀXT = T⁻¹YT⁻ᵀ diagonal), which often gains
        # digits; γ is coordinate-free, so the best certified pass gives γ_opt
        sc1 = scale_plant(b0)
        g1, (X1, Y1), info1 = self._min_gamma(sc1, self.kappa)
        diag["pass1"] = info1
        passes = [(info1["status"] != cp.OPTIMAL, g1, 1, sc1, X1, Y1)]
        try:
            sc2 = transform_states(sc1, contragredient(X1, Y1))
            g2, (X2, Y2), info2 = self._min_gamma(sc2, self.kappa)
            diag["pass2"] = info2
            passes.append((info2["status"] != cp.OPTIMAL, g2, 2, sc2, X2, Y2))
        except (SynthesisError, np.linalg.LinAlgError) as exc:
            diag["pass2"] = f"failed: {exc}"
        passes.sort(key=lambda p: (p[0], p[1]))
        g_s = passes[0][1]
        factor = sc1.gamma_factor
        g_opt = g_s * factor
        # controller at γ_c = (1 + margin) γ_opt, reconstructed in the coordinates of each
        # pass in turn, accepted once its closed loop is stable and within γ_c
        margin, log = self.margin, []
        for _ in range(3):
            g_c = (1.0 + margin) * g_s
            for _, _, k, sc, Xs, Ys in passes:
                bound = 10.0 * max(np.linalg.norm(Xs, 2), np.linalg.norm(Ys, 2), 1.0)
                try:
                    vars_, info_c = self._interior(sc, g_c, bound)
                    Ak, Bk, Ck, Dk, cond = reconstruct(sc.b, *vars_)
                    Ak, Bk, Ck, Dk = unscale(sc, Ak, Bk, Ck, Dk)
                except (SynthesisError, np.linalg.LinAlgError) as exc:
                    log.append(f"pass {k}, margin {margin:g}: {exc}")
                    continue
                ok, why, g_a = _self_check(b0, Ak, Bk, Ck, Dk, g_c * factor)
                if ok:
                    break
                log.append(f"pass {k}, margin {margin:g}: t = {info_c['t']:.3e}, {why}")
            else:
                margin = min(10.0 * margin, 0.05)
                continue
            break
        else:
            diag["reconstruction_log"] = log
            raise SynthesisError(f"lmi: controller reconstruction failed: {log[-3:]}", diag)
        diag.update({"reconstruction": info_c, "reconstruction_log": log,
                     "reconstruction_pass": k, "cond_I_minus_XY": cond, "margin_used": margin,
                     "solve_time": time.perf_counter() - t0})
        diag["gamma_certified"] = float(g_c * factor)
        return RawDesign(Ak, Bk, Ck, Dk, float(g_a), diag,
                         gamma_optimal=float(min(g_opt, g_a)))

    def _min_gamma(self, sc: Scaled, kappa: float):
        b = sc.b
        n, nu, ny = b.A.shape[0], b.B2.shape[1], b.C2.shape[0]
        X, Y, Ah, Bh, Ch, Dh = lmi_variables(n, nu, ny)
        g = cp.Variable(nonneg=True)
        M = brl_lmi(b, X, Y, Ah, Bh, Ch, Dh, g)
        cons = [M << -self.eps * np.eye(M.shape[0]),
                coupling(X, Y) >> self.eps * np.eye(2 * n),
                X << kappa * np.eye(n), Y << kappa * np.eye(n)]
        prob = cp.Problem(cp.Minimize(g), cons)
        info = solve(prob, *self._attempts(), "lmi (min γ)", self._deadline[0])
        info["gamma_scaled"] = float(g.value)
        return float(g.value), (np.asarray(X.value), np.asarray(Y.value)), info

    def _interior(self, sc: Scaled, g_c: float, bound: float):
        b = sc.b
        n, nu, ny = b.A.shape[0], b.B2.shape[1], b.C2.shape[0]
        X, Y, Ah, Bh, Ch, Dh = lmi_variables(n, nu, ny)
        t = cp.Variable()
        M = brl_lmi(b, X, Y, Ah, Bh, Ch, Dh, g_c)
        cons = [M << -self.eps * np.eye(M.shape[0]), coupling(X, Y, t) >> 0,
                X << bound * np.eye(n), Y << bound * np.eye(n)]
        prob = cp.Problem(cp.Maximize(t), cons)
        info = solve(prob, *self._attempts(final=True), "lmi (reconstruction)",
                     self._deadline[0])
        info["t"] = float(t.value)
        info["bound"] = bound
        vals = tuple(np.asarray(v.value, dtype=float) for v in (X, Y, Ah, Bh, Ch, Dh))
        X_, Y_ = 0.5 * (vals[0] + vals[0].T), 0.5 * (vals[1] + vals[1].T)
        return (X_, Y_) + vals[2:], info


def _self_check(b: PlantBlocks, Ak, Bk, Ck, Dk, gamma: float) -> tuple[bool, str, float]:
    """Stable loop with ``||F_l||∞ <= γ (1 + 1e-4)``? Returns (ok, why, norm)."""
    if not loop_stable(b, Ak, Bk, Ck, Dk):
        return False, "loop not stable", np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        r = hinf_norm(lft_matrices(b, Ak, Bk, Ck, Dk), rtol=1e-7,
                      stability_threshold=stability_threshold(b.A))
    if not r.stable:
        return False, "loop not verifiably stable", np.inf
    g = r.value
    if g > gamma * (1.0 + 1e-4):
        return False, f"norm {g:.8g} > γ_c {gamma:.8g}", g
    return True, "", g


def _riccati_cross_check(plant: GeneralisedPlant, b: PlantBlocks) -> dict[str, Any] | None:
    """The Riccati route's verified norm on ``plant`` (ε-continuation if singular)."""
    from casgla.control.riccati import Riccati

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            raw = Riccati().design(plant)
    except (SynthesisError, ValueError, np.linalg.LinAlgError) as exc:
        return {"method": "riccati", "error": str(exc)[:300],
                "time": time.perf_counter() - t0}
    K = (raw.Ak, raw.Bk, raw.Ck, raw.Dk)
    g = np.inf
    if loop_stable(b, *K):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            g = float(hinf_norm(lft_matrices(b, *K), rtol=1e-7).value)
    out = {"method": "riccati", "gamma_verified": g, "time": time.perf_counter() - t0,
           "certificate": raw.certificate,
           "continuation": "continuation" in raw.diagnostics,
           "infimum_zero": bool(raw.diagnostics.get("infimum_zero", False))}
    if raw.diagnostics.get("infimum_note"):
        out["infimum_note"] = raw.diagnostics["infimum_note"]
    if "continuation" not in raw.diagnostics:
        out["gamma_lower"] = raw.diagnostics.get("gamma_lower")
    return out
