"""H∞ synthesis by γ-iteration on the two Riccati equations, and a ``hinfsyn`` backend.

:class:`Riccati` is our own implementation of the general output-feedback solution of
Glover & Doyle (1988), in the form of Zhou, Doyle & Glover, *Robust and Optimal Control*
(1996), Ch. 17 (general D11 via the ``R``/``R̃`` matrices, central controller ``Q = 0``):

1. loop shifting removes ``D22`` (the controller is converted back at the end,
   ``K = K₀ (I + D22 K₀)⁻¹``, Safonov, Limebeer & Chiang 1989);
2. orthogonal changes of ``z`` and ``w`` and invertible changes of ``u`` and ``y``
   normalise ``D12 = [0; I]`` and ``D21 = [0, I]`` (these leave the norm unchanged);
3. for a trial γ: ``γ > max(σ̄[D1111, D1112], σ̄[D1111ᵀ, D1121ᵀ])``; the X∞ and Y∞
   Riccati equations have stabilising solutions ``X∞ ≥ 0``, ``Y∞ ≥ 0``; and the coupling
   ``ρ(X∞ Y∞) < γ²`` holds;
4. geometric bisection on γ to the relative tolerance ``rtol``; its feasible end ``γ_ub``
   is ``gamma_optimal``, and the central controller is built at
   ``γ_c = (1 + margin) γ_ub``, the reported γ (at ``γ_ub`` itself ``I - γ⁻²Y∞X∞`` is
   nearly singular).

Each Riccati equation is solved by ``scipy.linalg.solve_continuous_are`` (QZ on the
extended Hamiltonian pencil) and accepted only if the residual is small, the solution is
symmetric and positive semi-definite and the closed-loop matrix is stable.

The formulas need ``D12`` of full column rank, ``D21`` of full row rank and no
imaginary-axis zeros of ``(A, B2, C1, D12)`` and ``(A, B1, C2, D21)``. The state-feedback
case (``D21 = 0``, ``C2`` of full column rank, ``D11 = 0``) needs only X∞ and gives
``u = F2 C2⁺ y``. Any other singular problem is solved by **ε-continuation**: designs on
plants with ε-weighted sensor noise, control penalties, process noise or state penalties
(each relative to the plant's own gains), for ε = 1e-2, 1e-3, ... until the controller's
verified norm on the *given* plant stops improving; that verified norm is the reported γ.
``Riccati(regularise=ε)`` instead designs once on the plant regularised with that ε and
reports γ of that plant (the norm on the given plant is recorded; it can only be lower).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla

from casgla.control._threads import dense_threads
from casgla.control.norms import hinf_norm, lft_matrices, stability_threshold
from casgla.control.plant import (
    GeneralisedPlant,
    PlantBlocks,
    with_control_penalty,
    with_process_noise,
    with_sensor_noise,
    with_state_penalty,
)
from casgla.control.scaling import (
    balance_states,
    check_stabilisable,
    loop_stable,
    max_real_part,
    uncontrollable_modes,
)
from casgla.control.types import RawDesign, SynthesisError


def _rank(M: np.ndarray, rtol: float = 1e-10) -> int:
    if M.size == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > rtol * max(1.0, s[0])))


@dataclass(frozen=True)
class _Normalised:
    """Plant with D12 = [0; I], D21 = [0, I], D22 = 0 and the maps back."""

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    Ru: np.ndarray   # u = Ru ũ
    Ry: np.ndarray   # ỹ = Ry y
    D22: np.ndarray  # original D22 (loop shift)


def _normalise(b: PlantBlocks) -> _Normalised:
    nz, nu = b.D12.shape
    ny, nw = b.D21.shape
    U, s, Vt = np.linalg.svd(b.D12)             # D12 = U[:, :nu] diag(s) Vt
    Theta = np.hstack([U[:, nu:], U[:, :nu]])   # orthogonal, Thetaᵀ D12 Ru = [0; I]
    Ru = Vt.T @ np.diag(1.0 / s)
    U2, s2, V2t = np.linalg.svd(b.D21)          # D21 = U2 diag(s2) V2t[:ny]
    V2 = V2t.T
    Phi = np.hstack([V2[:, ny:], V2[:, :ny]])   # orthogonal, Ry D21 Phi = [0, I]
    Ry = np.diag(1.0 / s2) @ U2.T
    return _Normalised(b.A, b.B1 @ Phi, b.B2 @ Ru, Theta.T @ b.C1, Ry @ b.C2,
                       Theta.T @ b.D11 @ Phi, Ru, Ry, b.D22)


# --- one Riccati equation ----------------------------------------------------------------
def _care(a, b, q, r, s, what: str) -> tuple[np.ndarray | None, str]:
    """Stabilising solution of aᵀX + Xa - (Xb + s) r⁻¹ (bᵀX + sᵀ) + q = 0, or a reason.

    First from the ordered real Schur form of the 2n × 2n Hamiltonian (one small dense
    factorisation; a Hamiltonian with eigenvalues on the imaginary axis has no stabilising
    solution); if that solution fails the checks below, again by
    ``scipy.linalg.solve_continuous_are`` (QZ on the extended pencil, which does not
    invert ``r``). Accepted only with a small residual, stabilising and X ≥ 0.
    """
    n = a.shape[0]
    X, why = _care_schur(a, b, q, r, s, n)
    if X is not None:
        ok, why2 = _care_checks(a, b, q, r, s, X)
        if ok:
            return X, ""
    elif why.startswith("imaginary"):
        return None, f"{what}: no stabilising solution ({why})"
    try:
        X = sla.solve_continuous_are(a, b, q, r, s=s)
    except (np.linalg.LinAlgError, ValueError) as exc:
        return None, f"{what}: no stabilising solution ({exc})"
    if not np.all(np.isfinite(X)):
        return None, f"{what}: solution not finite"
    X = 0.5 * (X + X.T)
    ok, why = _care_checks(a, b, q, r, s, X)
    return (X, "") if ok else (None, f"{what}: {why}")


def _care_schur(a, b, q, r, s, n: int) -> tuple[np.ndarray | None, str]:
    """X = U₂ U₁⁻¹ from the stable invariant subspace of the Hamiltonian."""
    try:
        Ri = np.linalg.solve(r, np.hstack([b.T, s.T]))
    except np.linalg.LinAlgError:
        return None, "r singular"
    RiB, RiS = Ri[:, :n], Ri[:, n:]
    Ab = a - b @ RiS
    H = np.block([[Ab, -(b @ RiB)], [-(q - s @ RiS), -Ab.T]])
    if not np.all(np.isfinite(H)):
        return None, "Hamiltonian not finite"
    try:
        _, Z, sdim = sla.schur(H, output="real", sort="lhp", check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        return None, "Schur form failed"
    if sdim != n:
        return None, f"imaginary-axis eigenvalues of the Hamiltonian ({sdim} stable of {2 * n})"
    U1, U2 = Z[:n, :n], Z[n:, :n]
    try:
        X = np.linalg.solve(U1.T, U2.T).T
    except np.linalg.LinAlgError:
        return None, "stable subspace not complementary"
    if not np.all(np.isfinite(X)):
        return None, "solution not finite"
    return 0.5 * (X + X.T), ""


def _care_checks(a, b, q, r, s, X) -> tuple[bool, str]:
    """Residual within 1e-7 of the equation's scale, stabilising, X ≥ 0."""
    K = np.linalg.solve(r, b.T @ X + s.T)
    res = a.T @ X + X @ a - (X @ b + s) @ K + q
    # Frobenius norms (within √n of the 2-norms; an SVD per check cost more than the
    # Schur form itself)
    nx = max(1.0, np.linalg.norm(X))
    na = np.linalg.norm(a)
    scale = max(1.0, na * nx + np.linalg.norm(q) + np.linalg.norm(X @ b + s) * np.linalg.norm(K))
    rn = np.linalg.norm(res)
    if not np.isfinite(rn) or rn > 1e-7 * scale:
        return False, f"residual {rn:.2e} too large"
    if max_real_part(a - b @ K) >= -1e-10 * max(1.0, na):
        return False, "solution is not stabilising"
    lmin = float(np.min(np.linalg.eigvalsh(X))) if X.size else 0.0
    if lmin < -1e-8 * nx:
        return False, f"solution not positive semi-definite (min eig {lmin:.3e})"
    return True, ""


def _parrott_bound(P: _Normalised, nu: int, ny: int) -> float:
    """max(σ̄[D1111, D1112], σ̄[D1111ᵀ, D1121ᵀ]): no controller does better."""
    nz, nw = P.D11.shape
    top = P.D11[:nz - nu, :]          # [D1111, D1112]
    left = P.D11[:, :nw - ny]         # [D1111; D1121]
    nt = np.linalg.norm(top, 2) if top.size else 0.0
    nl = np.linalg.norm(left, 2) if left.size else 0.0
    return float(max(nt, nl))


def _feasible(P: _Normalised, g: float, nu: int, ny: int, *, full_info: bool = False,
              parrott: float | None = None):
    """Test γ; returns (ok, reason, data) with data = (X, Y, F, L) when ok."""
    nz, nw = P.D11.shape
    n = P.A.shape[0]
    lb = _parrott_bound(P, nu, ny) if parrott is None else parrott
    if g <= lb * (1.0 + 1e-12):
        return False, "γ below the feedthrough (Parrott) bound", None
    D12 = np.vstack([np.zeros((nz - nu, nu)), np.eye(nu)])
    D1 = np.hstack([P.D11, D12])
    B = np.hstack([P.B1, P.B2])
    R = D1.T @ D1
    R[:nw, :nw] -= g * g * np.eye(nw)
    X, why = _care(P.A, B, P.C1.T @ P.C1, R, P.C1.T @ D1, "X∞")
    if X is None:
        return False, why, None
    F = -np.linalg.solve(R, D1.T @ P.C1 + B.T @ X)
    if full_info:
        return True, "", (X, None, F, None)
    D21 = np.hstack([np.zeros((ny, nw - ny)), np.eye(ny)])
    Dc = np.vstack([P.D11, D21])
    C = np.vstack([P.C1, P.C2])
    Rt = Dc @ Dc.T
    Rt[:nz, :nz] -= g * g * np.eye(nz)
    Y, why = _care(P.A.T, C.T, P.B1 @ P.B1.T, Rt, P.B1 @ Dc.T, "Y∞")
    if Y is None:
        return False, why, None
    rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y)))) if n else 0.0
    if rho >= g * g * (1.0 - 1e-10):
        return False, f"coupling ρ(X∞Y∞) = {rho:.6g} ≥ γ² = {g * g:.6g}", None
    L = -np.linalg.solve(Rt.T, (P.B1 @ Dc.T + Y @ C.T).T).T
    return True, "", (X, Y, F, L)


def _central(P: _Normalised, g: float, data, nu: int, ny: int):
    """Central controller of the normalised plant (ZDG 1996, Ch. 17, general D11)."""
    X, Y, F, L = data
    nz, nw = P.D11.shape
    n = P.A.shape[0]
    D = P.D11
    D1111, D1112 = D[:nz - nu, :nw - ny], D[:nz - nu, nw - ny:]
    D1121, D1122 = D[nz - nu:, :nw - ny], D[nz - nu:, nw - ny:]
    g2 = g * g
    Ia = g2 * np.eye(nz - nu) - D1111 @ D1111.T
    Ib = g2 * np.eye(nw - ny) - D1111.T @ D1111
    D11h = -D1121 @ D1111.T @ np.linalg.solve(Ia, D1112) - D1122
    M12 = np.eye(nu) - D1121 @ np.linalg.solve(Ib, D1121.T)
    M21 = np.eye(ny) - D1112.T @ np.linalg.solve(Ia, D1112)
    D12h = np.linalg.cholesky(0.5 * (M12 + M12.T))
    D21h = np.linalg.cholesky(0.5 * (M21 + M21.T)).T
    F12 = F[nw - ny:nw, :]
    F2 = F[nw:, :]
    L12 = L[:, nz - nu:nz]
    L2 = L[:, nz:]
    Zi = np.eye(n) - (Y @ X) / g2
    B2h = np.linalg.solve(Zi, (P.B2 + L12) @ D12h)
    C2h = -D21h @ (P.C2 + F12)
    B1h = -np.linalg.solve(Zi, L2) + B2h @ np.linalg.solve(D12h, D11h)
    C1h = F2 + D11h @ np.linalg.solve(D21h, C2h)
    B = np.hstack([P.B1, P.B2])
    Ah = P.A + B @ F + B1h @ np.linalg.solve(D21h, C2h)
    cond_Z = float(np.linalg.cond(Zi)) if n else 1.0
    return Ah, B1h, C1h, D11h, cond_Z


def _unnormalise(P: _Normalised, Ak, Bk, Ck, Dk):
    """Undo the u/y scalings and the D22 loop shift."""
    Bk, Ck, Dk = Bk @ P.Ry, P.Ru @ Ck, P.Ru @ Dk @ P.Ry
    if np.any(P.D22 != 0.0):
        nu = Dk.shape[0]
        M = np.linalg.solve(np.eye(nu) + Dk @ P.D22, np.eye(nu))
        Ak = Ak - Bk @ P.D22 @ M @ Ck
        Bk = Bk @ (np.eye(P.D22.shape[0]) - P.D22 @ M @ Dk)
        Ck, Dk = M @ Ck, M @ Dk
    return Ak, Bk, Ck, Dk


# --- the strategy ------------------------------------------------------------------------
@dataclass(frozen=True)
class _Solved:
    """One γ-iteration on fixed plant blocks: controller, γ values and diagnostics."""

    K: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    gamma_c: float
    gamma_upper: float
    diagnostics: dict[str, Any]
    certificate: tuple[np.ndarray, np.ndarray] | None = None


@dataclass(frozen=True)
class Riccati:
    """γ-iteration on the X∞/Y∞ Riccati equations (see the module docstring).

    Parameters
    ----------
    rtol : float
        Relative tolerance of the bisection: stops when ``γ_ub / γ_lb - 1 <= rtol``;
        ``γ_ub`` is the reported ``gamma_optimal``. In (0, 0.1]. Default 1e-5.
    margin : float
        The central controller is built at ``γ_c = (1 + margin) γ_ub``, which is the
        reported γ of a regular problem: at γ* itself ``Z∞ = (I - γ⁻² Y∞X∞)⁻¹`` blows up
        and the controller gets poles near infinity. In [0, 0.01]. Default 2e-4, so the
        verified norm lies within ``margin + rtol`` of γ_c.
    gamma_max : float
        Largest γ tried before declaring the problem infeasible [-]. Default 1e8.
    regularise : float or None
        ``None`` (default): a singular problem (rank-deficient D12 or D21, imaginary-axis
        zeros) is solved by ε-continuation: designs on regularised plants for
        ``ε = eps_start, eps_start/10, ...`` down to ``eps_min``, each controller verified
        on the plant as given; the reported γ is the best verified norm on the given plant.
        A float ε: one design on the plant regularised with that ε; γ is then that of the
        regularised plant (the controller is verified on it, and its norm on the given
        plant is recorded).
    max_backoff : int
        Times γ is raised by ``10·rtol`` if the central controller at the bisection bound
        does not stabilise numerically.
    eps_start, eps_min : float
        Range of the continuation's relative regularisation levels (``eps_min < eps_start
        <= 1``). Defaults 1e-2 and 1e-9.
    continuation_rtol : float
        The continuation stops once a tenfold smaller ε improves the verified norm on the
        given plant by less than this relative amount; in (0, 0.1]. Default 1e-5.
    """

    rtol: float = 1e-5
    margin: float = 2e-4
    gamma_max: float = 1e8
    regularise: float | None = None
    max_backoff: int = 4
    eps_start: float = 1e-2
    eps_min: float = 1e-9
    continuation_rtol: float = 1e-5
    method: str = "riccati"

    def __post_init__(self):
        if not (0.0 < self.rtol <= 0.1):
            raise ValueError(f"rtol [-]: must be in (0, 0.1], got {self.rtol}")
        if not (0.0 <= self.margin <= 0.01):
            raise ValueError(f"margin [-]: must be in [0, 0.01], got {self.margin}")
        if not (self.gamma_max > 0 and np.isfinite(self.gamma_max)):
            raise ValueError(f"gamma_max [-]: must be finite and > 0, got {self.gamma_max}")
        if self.regularise is not None and not (0.0 < self.regularise < np.inf):
            raise ValueError(f"regularise [unit of y or z]: must be > 0, got {self.regularise}")
        if not (0.0 < self.eps_min < self.eps_start <= 1.0):
            raise ValueError(f"eps_start, eps_min [-]: need 0 < eps_min < eps_start <= 1, "
                             f"got {self.eps_start}, {self.eps_min}")
        if not (0.0 < self.continuation_rtol <= 0.1):
            raise ValueError(f"continuation_rtol [-]: must be in (0, 0.1], got "
                             f"{self.continuation_rtol}")

    def design(self, plant: GeneralisedPlant) -> RawDesign:
        """Run the γ-iteration on ``plant``; raises SynthesisError or ValueError."""
        with dense_threads(plant.n_states):
            return self._design_plant(plant)

    def _design_plant(self, plant: GeneralisedPlant) -> RawDesign:
        b0 = plant.blocks()
        check_stabilisable(b0)
        t0 = time.perf_counter()
        ny, nu = len(plant.y), len(plant.u)
        n = plant.n_states
        r12, r21 = _rank(b0.D12), _rank(b0.D21)
        state_feedback = bool(r21 < ny and np.all(b0.D21 == 0.0) and _rank(b0.C2) == n
                              and np.all(b0.D11 == 0.0) and r12 == nu
                              and np.all(b0.D22 == 0.0))
        need12, need21 = r12 < nu, r21 < ny and not state_feedback
        if self.regularise is not None:
            return self._fixed_regularisation(plant, b0, state_feedback, need12, need21,
                                              r12, r21)
        a3, a4 = ([], []) if (need12 or need21) else _jaxis_violations(b0, state_feedback)
        if not (need12 or need21 or a3 or a4):
            s = self._solve(b0, state_feedback)
            s.diagnostics["solve_time"] = time.perf_counter() - t0
            return RawDesign(*s.K, s.gamma_c, s.diagnostics, gamma_optimal=s.gamma_upper,
                             certificate=s.certificate)
        return self._continuation(b0, state_feedback, (r12, r21), t0)

    # -- singular problems: ε-continuation, verified on the given plant ---------------
    def _continuation(self, b0: PlantBlocks, state_feedback: bool, ranks, t0) -> RawDesign:
        nu, ny = b0.D12.shape[1], b0.D21.shape[0]
        Ab, Bb, Cb, tb = balance_states(b0.A, np.hstack([b0.B1, b0.B2]),
                                        np.vstack([b0.C1, b0.C2]))
        nw, nz = b0.B1.shape[1], b0.C1.shape[0]
        bb = PlantBlocks(Ab, Bb[:, :nw], Bb[:, nw:], Cb[:nz], Cb[nz:], b0.D11, b0.D12,
                         b0.D21, b0.D22)
        need12 = ranks[0] < nu
        need21 = ranks[1] < ny and not state_feedback
        # which regularisations the problem needs (decided once, at the largest ε)
        probe = _regularise(bb, self.eps_start, need12, need21, False, False)
        a3, a4 = _jaxis_violations(probe, state_feedback and not need21)
        kinds = ([f"rank D12 = {ranks[0]} < {nu}: control penalties"] if need12 else []) + \
            ([f"rank D21 = {ranks[1]} < {ny}: sensor noise"] if need21 else []) + \
            ([f"jω-axis zeros {_fmt(a3)} of (A, B2, C1, D12): state penalties"] if a3
             else []) + \
            ([f"jω-axis zeros {_fmt(a4)} of (A, B1, C2, D21): process noise"] if a4 else [])
        sf = state_feedback and not need21
        steps, best, prev, hi_prev = [], None, None, None
        eps = self.eps_start
        while eps >= self.eps_min * (1.0 - 1e-9):
            breg = _regularise(bb, eps, need12, need21, bool(a3), bool(a4))
            try:
                s = self._solve(breg, sf, start=hi_prev)
            except (SynthesisError, np.linalg.LinAlgError, ValueError) as exc:
                steps.append({"eps": eps, "error": str(exc)[:200]})
                break
            g_given = _given_norm(b0, s.K)  # as synthesise verifies: given coordinates
            steps.append({"eps": eps, "gamma_regularised": s.gamma_c,
                          "gamma_given": g_given, "riccati_tests": s.diagnostics[
                              "riccati_tests"], "cond_Z": s.diagnostics["cond_Z"]})
            hi_prev = s.gamma_upper
            if np.isfinite(g_given) and (best is None or g_given < best[0]):
                best = (g_given, s, eps)
            if _vanishing([st["gamma_given"] for st in steps
                           if np.isfinite(st.get("gamma_given", np.inf))]):
                break  # the infimum is 0; smaller ε only buys gain, not information
            if prev is not None and np.isfinite(g_given) and np.isfinite(prev) and \
                    prev - g_given <= self.continuation_rtol * prev:
                break
            prev = g_given
            eps /= 10.0
        if best is None:
            raise SynthesisError(
                "riccati: the ε-continuation found no controller that stabilises the given "
                f"plant ({'; '.join(kinds)}); use LMI()", {"continuation": steps})
        g, s, eps_best = best
        diag = dict(s.diagnostics)
        finite = [st["gamma_given"] for st in steps if np.isfinite(st.get("gamma_given",
                                                                           np.inf))]
        vanishing = _vanishing(finite)
        diag.update({"regularisation": kinds, "continuation": steps, "eps_used": eps_best,
                     "gamma_regularised": s.gamma_c, "infimum_zero": vanishing,
                     "solve_time": time.perf_counter() - t0})
        if vanishing:
            diag["infimum_note"] = (
                "the verified norm fell by at least 2x per decade of ε over three decades "
                f"(to ε = {steps[-1]['eps']:.0e}): the infimum of the given problem is 0 "
                "(not attained, higher gain does better); the reported γ is that of the "
                "controller returned")
        cert = None if s.certificate is None else _to_given(s.certificate, tb)
        return RawDesign(*s.K, float(g), diag, gamma_optimal=0.0 if vanishing else float(g),
                         certificate=cert)

    def _fixed_regularisation(self, plant, b0, state_feedback, need12, need21, r12, r21):
        t0 = time.perf_counter()
        fixes = []
        if need12:
            fixes.append(f"rank D12 = {r12} < {len(plant.u)}: regularised by control "
                         f"penalties")
            plant = with_control_penalty(plant, self.regularise)
        if need21:
            fixes.append(f"rank D21 = {r21} < {len(plant.y)}: regularised by sensor noise")
            plant = with_sensor_noise(plant, self.regularise)
        a3, a4 = _jaxis_violations(plant.blocks(), state_feedback and not need21)
        if a3:
            plant = with_state_penalty(plant, self.regularise)
            fixes.append(f"jω-axis zeros {_fmt(a3)} of (A, B2, C1, D12): state penalties")
        if a4:
            plant = with_process_noise(plant, self.regularise)
            fixes.append(f"jω-axis zeros {_fmt(a4)} of (A, B1, C2, D21): process noise")
        s = self._solve(plant.blocks(), state_feedback and not need21)
        diag = s.diagnostics
        diag["regularise"] = self.regularise if fixes else None
        diag["regularisation"] = fixes
        diag["solve_time"] = time.perf_counter() - t0
        return RawDesign(*s.K, s.gamma_c, diag, gamma_optimal=s.gamma_upper,
                         plant=plant if fixes else None)

    # -- one γ-iteration on fixed, regular blocks -------------------------------------
    def _solve(self, b0: PlantBlocks, state_feedback: bool, start: float | None = None
               ) -> _Solved:
        nu, ny = b0.D12.shape[1], b0.D21.shape[0]
        # state balancing: x = T xb (γ and the controller are unaffected)
        Bfull = np.hstack([b0.B1, b0.B2])
        Cfull = np.vstack([b0.C1, b0.C2])
        Ab, Bb, Cb, t = balance_states(b0.A, Bfull, Cfull)
        nw, nz = b0.B1.shape[1], b0.C1.shape[0]
        b = PlantBlocks(Ab, Bb[:, :nw], Bb[:, nw:], Cb[:nz], Cb[nz:], b0.D11, b0.D12,
                        b0.D21, b0.D22)
        P = _normalise_sf(b) if state_feedback else _normalise(b)
        lb = _parrott_bound(P, nu, ny) if not state_feedback else 0.0
        pb = _parrott_bound(P, nu, ny)
        test = (lambda g: _feasible(P, g, nu, ny, full_info=True, parrott=pb)) \
            if state_feedback else (lambda g: _feasible(P, g, nu, ny, parrott=pb))
        counter = [0]

        def probe(g):
            counter[0] += 1
            return test(g)

        lo, hi, hi_data, last_reason = self._bracket(probe, lb, start)
        # geometric bisection to the stated relative tolerance
        while hi / lo - 1.0 > self.rtol:
            mid = np.sqrt(hi * lo)
            ok, why, data = probe(mid)
            if ok:
                hi, hi_data = mid, data
            else:
                lo, last_reason = mid, why
        # the central controller is built at γ_c = (1 + margin) γ_ub (the reported γ),
        # raised by back-off steps if it does not stabilise numerically
        g_c, data, backoff = hi * (1.0 + self.margin), hi_data, 0
        if self.margin > 0:
            ok, why, data = probe(g_c)
            if not ok:  # cannot happen for a monotone test; keep the bisection bound
                g_c, data = hi, hi_data
        while True:
            if state_feedback:
                Ak, Bk, Ck, Dk, condz = _sf_controller(P, data, nu)
            else:
                Ak, Bk, Ck, Dk, condz = _central(P, g_c, data, nu, ny)
            Ak, Bk, Ck, Dk = _unnormalise(P, Ak, Bk, Ck, Dk)
            if loop_stable(b0, Ak, Bk, Ck, Dk) or backoff >= self.max_backoff:
                break
            backoff += 1
            g_c *= 1.0 + max(10.0 * self.rtol, self.margin)
            ok, why, data = probe(g_c)
            if not ok:
                raise SynthesisError(f"riccati: back-off γ = {g_c:.6g} infeasible ({why})")
        diag: dict[str, Any] = {
            "gamma_lower": float(lo), "gamma_upper": float(hi), "rtol": self.rtol,
            "riccati_tests": counter[0], "last_infeasible_reason": last_reason,
            "cond_Z": condz, "backoff_steps": backoff,
            "state_feedback": bool(state_feedback), "balancing": t.tolist(),
            "regularise": None, "regularisation": []}
        cert = None if state_feedback or data[1] is None else _to_given(data[:2], t)
        return _Solved((Ak, Bk, Ck, Dk), float(g_c), float(hi), diag, cert)

    def _bracket(self, probe, lb, start=None):
        """Find lo < hi with hi feasible and lo infeasible (or lo = the Parrott bound).

        ``start`` (a γ expected to be feasible, e.g. that of a more regularised plant)
        replaces the default first trial ``max(2 lb, 1)``.
        """
        floor = 1e-12
        g = max(2.0 * lb, 1.0) if start is None or not start > lb else float(start)
        step = 2.0 if start is None else 1.25
        ok, why, data = probe(g)
        if ok:
            hi, hi_data = g, data
            while True:
                g = hi / step
                step = min(step * 2.0, 16.0)
                if g <= lb:
                    return max(lb, hi * floor), hi, hi_data, "Parrott bound"
                if g < floor:
                    raise SynthesisError(
                        f"riccati: every γ down to {g:.1e} is feasible; the problem is "
                        f"degenerate (z can be made ≈ 0), scale it or use LMI()")
                ok, why, data = probe(g)
                if not ok:
                    return g, hi, hi_data, why
                hi, hi_data = g, data
        last = why
        while True:
            lo = g
            g *= 2.0
            if g > self.gamma_max:
                raise SynthesisError(
                    f"riccati: no γ ≤ {self.gamma_max:g} is feasible (last test: {last}); "
                    f"the plant may violate the imaginary-axis rank conditions (invariant "
                    f"zeros of (A, B2, C1, D12) or (A, B1, C2, D21) on the jω axis)",
                    {"gamma_max": self.gamma_max, "last_reason": last})
            ok, why, data = probe(g)
            if ok:
                return lo, g, data, last
            last = why


def _to_given(XY, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """X∞, Y∞ of balanced coordinates ``x = diag(t) x_b`` in the coordinates x."""
    X, Y = XY
    return X / np.outer(t, t), Y * np.outer(t, t)


def _regularise(b: PlantBlocks, eps: float, d12: bool, d21: bool, a3: bool, a4: bool
                ) -> PlantBlocks:
    """Blocks with ε-weighted extra channels, each relative to the plant's own gains.

    ``d12``: control penalties ``ε s_j u_j`` appended to z, ``s_j`` the typical gain of
    ``u_j`` into z (``max(|D12_j|, |C1| |B2_j| / |A|)``); ``d21``: sensor noise ``ε s_i n_i``
    in each measurement, ``s_i = max(|D21_i|, |C2_i| |B1| / |A|)``; ``a3``: state penalties
    ``ε |C1| x``; ``a4``: process noise ``ε |B1| d`` on every (balanced) state.
    """
    A, B1, B2, C1, C2, D11, D12, D21, D22 = b
    n = A.shape[0]
    na = max(np.linalg.norm(A, 2), np.finfo(float).tiny)
    nb1 = np.linalg.norm(B1, 2) if B1.size else 0.0
    nc1 = np.linalg.norm(C1, 2) if C1.size else 0.0
    nb1 = nb1 if nb1 > 0 else 1.0
    nc1 = nc1 if nc1 > 0 else 1.0
    if d12:
        s = np.maximum(np.linalg.norm(D12, axis=0), nc1 * np.linalg.norm(B2, axis=0) / na)
        s = np.where(s > 0, s, 1.0)
        nu = B2.shape[1]
        C1 = np.vstack([C1, np.zeros((nu, n))])
        D11 = np.vstack([D11, np.zeros((nu, D11.shape[1]))])
        D12 = np.vstack([D12, eps * np.diag(s)])
    if a3:
        C1 = np.vstack([C1, eps * nc1 * np.eye(n)])
        D11 = np.vstack([D11, np.zeros((n, D11.shape[1]))])
        D12 = np.vstack([D12, np.zeros((n, D12.shape[1]))])
    if d21:
        s = np.maximum(np.linalg.norm(D21, axis=1), np.linalg.norm(C2, axis=1) * nb1 / na)
        s = np.where(s > 0, s, 1.0)
        ny = C2.shape[0]
        B1 = np.hstack([B1, np.zeros((n, ny))])
        D11 = np.hstack([D11, np.zeros((D11.shape[0], ny))])
        D21 = np.hstack([D21, eps * np.diag(s)])
    if a4:
        B1 = np.hstack([B1, eps * nb1 * np.eye(n)])
        D11 = np.hstack([D11, np.zeros((D11.shape[0], n))])
        D21 = np.hstack([D21, np.zeros((D21.shape[0], n))])
    return PlantBlocks(A, B1, B2, C1, C2, D11, D12, D21, D22)


def _given_norm(b: PlantBlocks, K) -> float:
    """Closed-loop H∞ norm of the controller on the given blocks (inf if unstable)."""
    if not loop_stable(b, *K):
        return np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        r = hinf_norm(lft_matrices(b, *K), rtol=1e-7,
                      stability_threshold=stability_threshold(b.A))
    return float(r.value) if r.stable else np.inf


def _vanishing(gammas: list[float]) -> bool:
    """Whether the continuation's verified norms keep falling towards 0.

    The regular part of a singular problem gives γ(ε) → γ* > 0 (the steps shrink); a
    vanishing infimum gives γ(ε) ∝ ε^p. Taken as vanishing when each of the last three
    decades of ε at least halved the norm.
    """
    if len(gammas) < 4:
        return False
    g = np.asarray(gammas[-4:])
    return bool(np.all(g[1:] <= 0.5 * g[:-1]))


def _fmt(modes) -> str:
    return ", ".join(f"{complex(m).real:.3g}{complex(m).imag:+.3g}j" for m in modes)


def _jaxis_violations(b: PlantBlocks, state_feedback: bool):
    """Imaginary-axis zeros of (A, B2, C1, D12) and (A, B1, C2, D21) (assumptions A3, A4).

    After the normalisation ``D12 = [0; I]`` the zeros of the first are the unobservable
    modes of ``(C11, A - B2 C12)``; after ``D21 = [0, I]`` those of the second are the
    uncontrollable modes of ``(A - B12 C2, B11)``.
    """
    nz, nu = b.D12.shape
    P = _normalise_sf(b) if state_feedback else _normalise(b)
    C11, C12 = P.C1[:nz - nu], P.C1[nz - nu:]
    a3 = uncontrollable_modes((P.A - P.B2 @ C12).T, C11.T, region="imaginary")
    if state_feedback:
        return a3, []
    ny, nw = b.D21.shape
    B11, B12 = P.B1[:, :nw - ny], P.B1[:, nw - ny:]
    a4 = uncontrollable_modes(P.A - B12 @ P.C2, B11, region="imaginary")
    return a3, a4


def _normalise_sf(b: PlantBlocks) -> _Normalised:
    """State-feedback case: normalise D12 only; y = C2 x gives x = C2⁺ y exactly."""
    nz, nu = b.D12.shape
    U, s, Vt = np.linalg.svd(b.D12)
    Theta = np.hstack([U[:, nu:], U[:, :nu]])
    Ru = Vt.T @ np.diag(1.0 / s)
    Ry = np.linalg.pinv(b.C2)            # "x̃ = Ry y"
    return _Normalised(b.A, b.B1, b.B2 @ Ru, Theta.T @ b.C1, np.eye(b.A.shape[0]),
                       Theta.T @ b.D11, Ru, Ry, b.D22)


def _sf_controller(P: _Normalised, data, nu: int):
    """Static state feedback ``ũ = F2 x``; in measurement coordinates via Ry = C2⁺."""
    X, _, F, _ = data
    nw = P.B1.shape[1]
    F2 = F[nw:, :]
    n = P.A.shape[0]
    return np.zeros((0, 0)), np.zeros((0, n)), np.zeros((nu, 0)), F2, 1.0


# --- python-control hinfsyn, under a time limit ------------------------------------------
@dataclass(frozen=True)
class Hinfsyn:
    """python-control ``hinfsyn`` (SLICOT SB10AD) as a backend, run under a time limit.

    It is a comparison, not the source of truth: its γ is verified like any other, and a
    controller that does not meet it raises :class:`~casgla.control.types.VerificationError`.

    Parameters
    ----------
    timeout : float
        Wall-time limit [s] for the child process (``hinfsyn`` can hang on singular
        plants); > 0. Default 60 s.
    """

    timeout: float = 60.0
    method: str = "hinfsyn"

    def __post_init__(self):
        if not (self.timeout > 0):
            raise ValueError(f"timeout [s]: must be > 0, got {self.timeout}")

    def design(self, plant: GeneralisedPlant) -> RawDesign:
        """Call hinfsyn on the plant ordered [w, u] → [z, y]; raises SynthesisError."""
        b = plant.blocks()
        A = b.A
        B = np.hstack([b.B1, b.B2])
        C = np.vstack([b.C1, b.C2])
        D = np.block([[b.D11, b.D12], [b.D21, b.D22]])
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
            np.savez(src, A=A, B=B, C=C, D=D, nmeas=len(plant.y), ncon=len(plant.u))
            try:
                subprocess.run([sys.executable, "-m", "casgla.control._hinfsyn_worker",
                                str(src), str(dst)], timeout=self.timeout, check=True,
                               capture_output=True)
            except subprocess.TimeoutExpired as exc:
                raise SynthesisError(f"hinfsyn: no result within {self.timeout:g} s (killed)",
                                     {"timeout": self.timeout}) from exc
            except subprocess.CalledProcessError as exc:
                raise SynthesisError(f"hinfsyn: worker crashed (exit {exc.returncode}): "
                                     f"{exc.stderr.decode(errors='replace')[-500:]}") from exc
            dt = time.perf_counter() - t0
            if not dst.exists():
                raise SynthesisError("hinfsyn: worker wrote no result")
            out = dict(np.load(dst))
        if str(out["status"]) != "ok":
            raise SynthesisError(f"hinfsyn: {out['message']}", {"elapsed": dt})
        Ak, Bk, Ck, Dk = out["Ak"], out["Bk"], out["Ck"], out["Dk"]
        gam, rcond = float(out["gamma"]), out["rcond"].tolist()
        if not np.isfinite(gam):
            raise SynthesisError(f"hinfsyn: returned γ = {gam}", {"elapsed": dt})
        diag = {"rcond": rcond, "solve_time": dt, "note": "γ as reported by SB10AD; the "
                "time includes starting the worker process"}
        return RawDesign(np.atleast_2d(Ak).reshape(Ak.shape[0], Ak.shape[0]),
                         Bk.reshape(Ak.shape[0], -1), Ck.reshape(-1, Ak.shape[0]),
                         np.atleast_2d(Dk), gam, diag)
