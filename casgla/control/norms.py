"""Closed loops and system norms, computed independently of any synthesis routine.

* :func:`closed_loop` — lower LFT ``F_l(P, K)`` connected by signal name.
* :func:`hinf_norm` — H∞ norm by the Hamiltonian iteration of Bruinsma & Steinbuch (1990)
  (a quadratically convergent refinement of Boyd, Balakrishnan & Kabamba 1989), with every
  imaginary-axis crossing checked by an SVD and the result cross-checked on a dense
  frequency grid with local refinement. Unstable systems give ``inf`` with a warning.
* :func:`energy_to_peak` — generalised H2 (L2 → L∞) gain per output from the
  controllability Gramian.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

from casgla.control.plant import GeneralisedPlant
from casgla.control.scaling import balance_states


@dataclass(frozen=True)
class NormResult:
    """H∞ norm of a stable system.

    Attributes
    ----------
    value : float
        ``||G||∞`` (inf when unstable) [-, unit of output per unit input].
    frequency : float
        Frequency of the peak [rad/s] (inf when the peak is the feedthrough ``D``).
    lower, upper : float
        Bracket from the Hamiltonian iteration (``lower`` is attained at ``frequency``).
    grid_value, grid_frequency : float
        Largest ``σ̄(G(jω))`` on the dense grid after local refinement, and where.
    iterations : int
        Hamiltonian eigenvalue problems solved.
    stable : bool
        Whether all poles are verifiably in the left half plane (:func:`is_stable`).
    restarted : bool
        The grid found a value above the Hamiltonian bracket (a missed crossing) and the
        iteration was restarted from it.
    """

    value: float
    frequency: float
    lower: float
    upper: float
    grid_value: float
    grid_frequency: float
    iterations: int
    stable: bool
    restarted: bool = False


def _ss(sys):
    if isinstance(sys, ct.StateSpace):
        return tuple(np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in sys)
    return A, B, C, D


def sigma_max(A, B, C, D, omegas) -> np.ndarray:
    """``σ̄(C (jωI - A)⁻¹ B + D)`` for each ω in ``omegas`` [rad/s] (inf where singular)."""
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    n = A.shape[0]
    out = np.empty(omegas.shape)
    if n == 0:
        out[:] = np.linalg.norm(D, 2) if D.size else 0.0
        return out
    # direct LU per frequency: an orthogonal (Hessenberg/Schur) reduction would mix the
    # fast and slow states of a stiff loop and lose the slow block's accuracy
    H, Bh, Ch = A, B, C
    eye = np.eye(n)
    chunk = max(1, int(2e6 // max(n * n, 1)))
    for s in range(0, len(omegas), chunk):
        w = omegas[s:s + chunk]
        M = 1j * w[:, None, None] * eye[None] - H[None]
        try:
            X = np.linalg.solve(M, np.broadcast_to(Bh, (len(w),) + Bh.shape))
        except np.linalg.LinAlgError:
            X = np.stack([_solve_or_inf(Mi, Bh) for Mi in M])
        G = Ch[None] @ X + D[None]
        with np.errstate(invalid="ignore"):
            vals = np.linalg.svd(np.nan_to_num(G, nan=np.inf), compute_uv=False)
        out[s:s + chunk] = np.where(np.all(np.isfinite(G), axis=(1, 2)),
                                    vals[:, 0] if vals.ndim == 2 else vals, np.inf)
    return out


def _solve_or_inf(M, B):
    try:
        return np.linalg.solve(M, B)
    except np.linalg.LinAlgError:
        return np.full(B.shape, np.inf + 0j)


def _hamiltonian(A, B, C, D, g):
    nb, nc = B.shape[1], C.shape[0]
    R = g * g * np.eye(nb) - D.T @ D
    S = g * g * np.eye(nc) - D @ D.T
    Ri = np.linalg.solve(R, np.eye(nb))
    Si = np.linalg.solve(S, np.eye(nc))
    F = A + B @ Ri @ D.T @ C
    # zeros of γ²I - G~G: w = R⁻¹(Bᵀp + DᵀCx); I + D R⁻¹ Dᵀ = γ² S⁻¹
    return np.block([[F, B @ Ri @ B.T], [-(g * g) * C.T @ Si @ C, -F.T]])


def _grid(A, lam):
    """Dense frequency grid spanning the modal frequencies with margins [rad/s]."""
    mags = np.abs(lam)
    mags = mags[mags > 0]
    if mags.size:
        lo, hi = mags.min() / 100.0, mags.max() * 100.0
    else:
        lo, hi = 1e-3, 1e3
    ndec = max(np.log10(hi / lo), 1.0)
    base = np.logspace(np.log10(lo), np.log10(hi), int(60 * ndec) + 1)
    extra = np.concatenate([np.abs(lam.imag), mags])
    return np.unique(np.concatenate([[0.0], base, extra[extra > 0]]))


def _refine(A, B, C, D, w0, grid):
    """Local maximisation of σ̄ on log ω around a grid point."""
    if w0 <= 0.0:
        return 0.0, float(sigma_max(A, B, C, D, [0.0])[0])
    i = int(np.searchsorted(grid, w0))
    lo = grid[max(i - 1, 1)] if i > 1 else w0 / 2.0
    hi = grid[min(i + 1, len(grid) - 1)]
    if hi <= lo:
        return w0, float(sigma_max(A, B, C, D, [w0])[0])
    res = minimize_scalar(lambda t: -sigma_max(A, B, C, D, [np.exp(t)])[0],
                          bounds=(np.log(lo), np.log(hi)), method="bounded",
                          options={"xatol": 1e-10})
    wr = float(np.exp(res.x))
    vr = float(sigma_max(A, B, C, D, [wr])[0])
    v0 = float(sigma_max(A, B, C, D, [w0])[0])
    return (wr, vr) if vr >= v0 else (w0, v0)


def is_stable(A: np.ndarray, *, margin: float = 1e-10, threshold: float | None = None
              ) -> bool:
    """Whether every eigenvalue of ``A`` is in the open left half plane, verifiably.

    ``Re λ < -max(margin·max(1, |λ|), threshold, 10 ε κ(λ) ||A||)``: besides the margin
    (``threshold``, e.g. :func:`stability_threshold` of the plant), a pole must lie left of
    the axis by more than its own rounding error, ``ε κ(λ) ||A||`` with ``κ(λ)`` the
    eigenvalue's condition number (a pole at -8e-9 rad/s in a loop with controller poles at
    1e7 rad/s cannot be told from one on the axis).
    """
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return True
    return bool(np.all(_stability_slack(A, margin, threshold) < 0.0))


def _stability_slack(A: np.ndarray, margin: float, threshold: float | None) -> np.ndarray:
    """``Re λ + bound`` per eigenvalue (negative = verifiably stable)."""
    lam, vl, vr = sla.eig(A, left=True, right=True)
    # κ(λ) = ||x|| ||y|| / |yᴴ x| (eig normalises both to unit length)
    dots = np.abs(np.sum(np.conj(vl) * vr, axis=0))
    kappa = np.where(dots > 0, 1.0 / np.maximum(dots, 1e-300), np.inf)
    scale = float(np.linalg.norm(A, 2))
    bound = np.maximum(margin * np.maximum(1.0, np.abs(lam)),
                       10.0 * np.finfo(float).eps * np.minimum(kappa, 1e16) * scale)
    if threshold is not None:
        bound = np.maximum(bound, threshold)
    return lam.real + bound


def stability_threshold(A_plant: np.ndarray, rtol: float = 1e-8) -> float:
    """Decay rate below which a closed-loop pole of this plant counts as unstable [1/s].

    ``rtol · ||A||`` of the (balanced) plant, i.e. relative to the plant's own fastest
    dynamics, but at most half the slowest decay rate of the plant's own stable poles (a
    controller cannot be blamed for those).
    """
    A = np.asarray(A_plant, dtype=float)
    if A.size == 0:
        return 0.0
    Ab, _, _, _ = balance_states(A, np.zeros((A.shape[0], 0)), np.zeros((0, A.shape[0])))
    thr = rtol * float(np.linalg.norm(Ab, 2))
    lam = np.linalg.eigvals(A)
    slow = -lam.real[lam.real < 0.0]
    if slow.size:
        thr = min(thr, 0.5 * float(slow.min()))
    return thr


def hinf_norm(sys, *, rtol: float = 1e-7, stability_margin: float = 1e-10,
              stability_threshold: float | None = None, max_iter: int = 100) -> NormResult:
    """H∞ norm of a continuous-time state-space system.

    Parameters
    ----------
    sys : control.StateSpace or tuple (A, B, C, D)
    rtol : float
        Relative width of the final bracket, ``(upper - lower) <= 2·rtol·lower``; in (0, 0.1].
    stability_margin : float
        Poles with ``Re λ >= -stability_margin·max(1, |λ|)`` count as unstable [-].
    stability_threshold : float, optional
        Also poles with ``Re λ >= -stability_threshold`` [1/s] (e.g.
        :func:`stability_threshold` of the open-loop plant); poles within their own
        rounding error of the axis always count as unstable (:func:`is_stable`).
    max_iter : int
        Cap on Hamiltonian iterations (each iteration is one 2n×2n eigenproblem).

    Returns
    -------
    NormResult
        ``value = max(lower, grid_value)``; inf (with a ``UserWarning``) if unstable.

    Raises
    ------
    ValueError
        If ``rtol`` is outside (0, 0.1] or the matrices are not finite.
    """
    if not (0.0 < rtol <= 0.1):
        raise ValueError(f"rtol [-]: must be in (0, 0.1], got {rtol}")
    A, B, C, D = _ss(sys)
    for m, nm in ((A, "A"), (B, "B"), (C, "C"), (D, "D")):
        if not np.all(np.isfinite(m)):
            raise ValueError(f"hinf_norm: {nm} contains NaN or inf")
    n = A.shape[0]
    dnorm = float(np.linalg.norm(D, 2)) if D.size else 0.0
    if B.shape[1] == 0 or C.shape[0] == 0:
        return NormResult(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, True)
    if n == 0:
        return NormResult(dnorm, np.inf, dnorm, dnorm, dnorm, np.inf, 0, True)
    lam = np.linalg.eigvals(A)
    if not is_stable(A, margin=stability_margin, threshold=stability_threshold):
        warnings.warn(f"hinf_norm: system is not stable (max Re λ = {lam.real.max():.3e} "
                      f"rad/s); returning inf", UserWarning, stacklevel=2)
        return NormResult(np.inf, np.nan, np.inf, np.inf, np.inf, np.nan, 0, False)
    A, B, C, _ = balance_states(A, B, C)

    # Hamiltonian iteration from the usual lower bound (D, DC gain, modal frequencies).
    w0 = np.concatenate([[0.0], np.abs(lam)])
    s0 = sigma_max(A, B, C, D, w0)
    k0 = int(np.argmax(s0))
    lower, wpk = float(s0[k0]), float(w0[k0])
    if dnorm > lower:
        lower, wpk = dnorm, np.inf
    lower, wpk, upper, iters = _bs_iteration(A, B, C, D, lower, wpk, rtol, max_iter)

    # Independent cross-check on a dense grid with local refinement.
    grid = _grid(A, lam)
    sg = sigma_max(A, B, C, D, grid)
    k = int(np.argmax(sg))
    gw, gv = _refine(A, B, C, D, grid[k], grid)
    restarted = False
    if gv > upper * (1.0 + 10.0 * rtol):
        # a crossing was missed (eigenvalue accuracy): restart from the grid value
        restarted = True
        lower, wpk, upper, it = _bs_iteration(A, B, C, D, gv, gw, rtol, max_iter)
        iters += it
    value = max(lower, gv)
    freq = wpk if lower >= gv else gw
    return NormResult(float(value), float(freq), float(lower), float(max(upper, value)),
                      float(gv), float(gw), iters, True, restarted)


def _bs_iteration(A, B, C, D, lower, wpk, rtol, max_iter):
    """Bruinsma–Steinbuch iteration from a valid lower bound; returns (lb, ω, ub, iters)."""
    n = A.shape[0]
    for it in range(1, max_iter + 1):
        g = (1.0 + 2.0 * rtol) * lower
        if g == 0.0:
            g = np.finfo(float).tiny ** 0.25
        H = _hamiltonian(A, B, C, D, g)
        ev = np.linalg.eigvals(H)
        scale = max(1.0, float(np.max(np.abs(ev))))
        tol = 1e-8 * scale
        cand = np.sort(np.abs(ev[(np.abs(ev.real) < tol)].imag))
        # keep only genuine crossings: γ must be a singular value of G(jω)
        omegas = []
        for w in np.unique(np.round(cand, 12)):
            Gw = _freqresp(A, B, C, D, w)
            if Gw is None:
                continue
            sv = np.linalg.svd(Gw, compute_uv=False)
            if np.min(np.abs(sv - g)) <= 1e-5 * g:
                omegas.append(w)
        if not omegas:
            return lower, wpk, g, it
        omegas = np.array(omegas)
        if len(omegas) == 1:
            mids = omegas
        else:
            mids = np.concatenate([omegas, 0.5 * (omegas[:-1] + omegas[1:]),
                                   np.sqrt(omegas[:-1] * np.maximum(omegas[1:], 1e-300))])
        vals = sigma_max(A, B, C, D, mids)
        j = int(np.argmax(vals))
        if vals[j] <= lower * (1.0 + 1e-14):
            # crossings found but no higher point: accept the bracket (numerical tie)
            return lower, wpk, g, it
        lower, wpk = float(vals[j]), float(mids[j])
    del n
    return lower, wpk, (1.0 + 2.0 * rtol) * lower, max_iter


def _freqresp(A, B, C, D, w):
    try:
        return C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D
    except np.linalg.LinAlgError:
        return None


def lft_matrices(b, Ak, Bk, Ck, Dk):
    """``(A, B, C, D)`` of the lower LFT of plant blocks ``b`` with ``u = K y``.

    Raises
    ------
    numpy.linalg.LinAlgError
        If ``I - D22 Dk`` is singular (the loop is not well posed).
    """
    ny, nu = b.D22.shape
    S = np.linalg.solve(np.eye(ny) - b.D22 @ Dk, np.eye(ny))
    Cku = np.linalg.solve(np.eye(nu) - Dk @ b.D22, Ck)
    A = np.block([[b.A + b.B2 @ Dk @ S @ b.C2, b.B2 @ Cku],
                  [Bk @ S @ b.C2, Ak + Bk @ S @ b.D22 @ Ck]])
    B = np.vstack([b.B1 + b.B2 @ Dk @ S @ b.D21, Bk @ S @ b.D21])
    C = np.hstack([b.C1 + b.D12 @ Dk @ S @ b.C2, b.D12 @ Cku])
    D = b.D11 + b.D12 @ Dk @ S @ b.D21
    return A, B, C, D


def closed_loop(plant: GeneralisedPlant, controller: ct.StateSpace, *,
                w=None, z=None) -> ct.StateSpace:
    """Lower LFT ``F_l(P, K)`` with ``u = K y``, connected by signal name.

    Parameters
    ----------
    plant : GeneralisedPlant
    controller : control.StateSpace
        Inputs named as ``plant.y`` (any order), outputs as ``plant.u``.
    w, z : sequence of str, optional
        Subsets of the exogenous inputs / performance outputs to keep.

    Returns
    -------
    control.StateSpace
        Closed loop with states ``[plant states, controller states]``, inputs ``w``,
        outputs ``z``.

    Raises
    ------
    ValueError
        If the controller's signal names do not match the plant's, or the loop is not
        well posed (``I - D22 Dk`` singular).
    """
    A, B1, B2, C1, C2, D11, D12, D21, D22 = plant.blocks(w=w, z=z)
    w = plant.w if w is None else tuple(w)
    z = plant.z if z is None else tuple(z)
    Ak, Bk, Ck, Dk = controller_matrices(plant, controller)
    ny, nu = len(plant.y), len(plant.u)
    M = np.eye(ny) - D22 @ Dk
    if np.linalg.cond(M) > 1e12:
        raise ValueError("closed_loop: I - D22 Dk is singular; the loop is not well posed")
    S = np.linalg.solve(M, np.eye(ny))
    Cku = np.linalg.solve(np.eye(nu) - Dk @ D22, Ck)  # (I - Dk D22)^-1 Ck
    Acl = np.block([[A + B2 @ Dk @ S @ C2, B2 @ Cku], [Bk @ S @ C2, Ak + Bk @ S @ D22 @ Ck]])
    Bcl = np.vstack([B1 + B2 @ Dk @ S @ D21, Bk @ S @ D21])
    Ccl = np.hstack([C1 + D12 @ Dk @ S @ C2, D12 @ Cku])
    Dcl = D11 + D12 @ Dk @ S @ D21
    states = list(plant.states) + [f"xk_{i}" for i in range(Ak.shape[0])]
    return ct.ss(Acl, Bcl, Ccl, Dcl, inputs=list(w), outputs=list(z), states=states,
                 name="F_l(P,K)")


def controller_matrices(plant: GeneralisedPlant, controller: ct.StateSpace):
    """Controller matrices reordered to the plant's ``y`` (inputs) and ``u`` (outputs)."""
    ins, outs = list(controller.input_labels), list(controller.output_labels)
    if sorted(ins) != sorted(plant.y):
        raise ValueError(f"controller inputs {ins} must be the plant measurements "
                         f"{list(plant.y)}")
    if sorted(outs) != sorted(plant.u):
        raise ValueError(f"controller outputs {outs} must be the plant control inputs "
                         f"{list(plant.u)}")
    iy = [ins.index(s) for s in plant.y]
    iu = [outs.index(s) for s in plant.u]
    A = np.asarray(controller.A, dtype=float)
    B = np.asarray(controller.B, dtype=float)[:, iy]
    C = np.asarray(controller.C, dtype=float)[iu, :]
    D = np.asarray(controller.D, dtype=float)[np.ix_(iu, iy)]
    return A, B.reshape(A.shape[0], len(iy)), C.reshape(len(iu), A.shape[0]), D


def energy_to_peak(sys) -> np.ndarray:
    """Generalised H2 (energy-to-peak) gain of each output of a stable strictly proper system.

    For ``x' = A x + B w``, ``e = C x``: ``sup_{||w||₂ ≤ 1} sup_t |e_i(t)| =
    sqrt((C W C^T)_ii)`` with ``W`` the controllability Gramian (``A W + W A^T + B B^T = 0``).

    Returns
    -------
    numpy.ndarray, shape (n_outputs,)
        Gains [unit of e per unit of sqrt(∫ w² dt)].

    Raises
    ------
    ValueError
        If the system is unstable or has a feedthrough (infinite gain).
    """
    A, B, C, D = _ss(sys)
    if D.size and np.any(D != 0.0):
        raise ValueError("energy_to_peak: the system has a feedthrough D ≠ 0 (infinite gain)")
    if not is_stable(A):
        raise ValueError("energy_to_peak: the system is unstable (infinite gain)")
    n, m = A.shape[0], B.shape[1]
    if n == 0 or m == 0:
        return np.zeros(C.shape[0])
    # W = Uᵀ U from its Cholesky factor (Hammarling's method, SLICOT SB03OD): C W Cᵀ is a
    # sum of squares, accurate also when a slow closed-loop mode makes W huge along a
    # direction nearly orthogonal to C. The plain Bartels–Stewart W can lose the whole
    # diagonal to cancellation there (measured: -6.6e-7 for +6.0e-7 on the UAV's
    # constrained loop, whose slowest pole is at -2.4e-4 1/s).
    try:
        import slycot

        Bp = np.zeros((max(n, m), n))
        Bp[:m] = B.T
        # copies: SB03OD overwrites its A (Schur form) and B arguments in place
        U, scale, _ = slycot.sb03od(n, m, np.array(A.T, order="F"), np.zeros((n, n)),
                                    np.array(Bp, order="F"), "C")
        g2 = np.sum((np.asarray(U)[:n, :n] @ C.T) ** 2, axis=0) / scale**2
    except (ImportError, ValueError, ArithmeticError, RuntimeError) as exc:
        g2 = _energy_to_peak_balanced(A, B, C, exc)
    if not np.all(np.isfinite(g2)):
        raise ValueError("energy_to_peak: the Gramian is not finite")
    return np.sqrt(g2)


def _energy_to_peak_balanced(A, B, C, why) -> np.ndarray:
    """``diag(C W Cᵀ)`` by Bartels–Stewart after diagonal balancing of ``A`` (without
    SLICOT); a negative value beyond its rounding error raises."""
    _, (sc, _) = sla.matrix_balance(A, permute=False, separate=True)
    Ab = A / sc[:, None] * sc[None, :]
    Bb, Cb = B / sc[:, None], C * sc[None, :]
    W = sla.solve_continuous_lyapunov(Ab, -Bb @ Bb.T)
    W = 0.5 * (W + W.T)
    g2 = np.diag(Cb @ W @ Cb.T)
    tol = 1e3 * np.finfo(float).eps * np.linalg.norm(W, 2) * np.sum(Cb**2, axis=1)
    if np.any(g2 < -tol):
        raise ValueError(f"energy_to_peak: the Gramian lost its accuracy (negative output "
                         f"variance {g2.min():.3e}; SLICOT SB03OD unavailable: {why})")
    return np.maximum(g2, 0.0)
