"""H∞ LMI synthesis with the controller eliminated (Gahinet & Apkarian 1994).

For the plant ``(A, B1, B2, C1, C2, D11, D12, D21)`` with ``D22 = 0``, a full-order
controller with ``||F_l(P, K)||∞ < γ`` exists iff there are symmetric ``R, S`` with ::

    W_Rᵀ [[A R + R Aᵀ, R C1ᵀ, B1], [C1 R, -γI, D11], [B1ᵀ, D11ᵀ, -γI]] W_R < 0,
    W_Sᵀ [[Aᵀ S + S A, S B1, C1ᵀ], [B1ᵀ S, -γI, D11ᵀ], [C1, D11, -γI]] W_S < 0,
    [[R, I], [I, S]] ≥ 0,

``W_R = diag(N_R, I)``, ``N_R`` a basis of the null space of ``[B2ᵀ, D12ᵀ]`` and
``W_S = diag(N_S, I)``, ``N_S`` one of ``[C2, D21]``. The γ search has ``n(n + 1) + 1``
variables instead of the ``2n² + n(n_u + n_y + 1) + n_u n_y + 1`` of the change of variables
of Scherer, Gahinet & Chilali (1997). The controller is then found from the latter's LMI
with ``X = S`` and ``Y = R`` fixed (linear in ``Â, B̂, Ĉ, D̂`` only; feasible at the same γ
by the projection lemma), and ``A_K, B_K, C_K, D_K`` from :func:`casgla.control.lmi.reconstruct`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from casgla.control._sdp import Program, Var
from casgla.control.plant import PlantBlocks


def null_basis(M: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the null space of ``M`` (columns; may be empty)."""
    if M.shape[0] == 0:
        return np.eye(M.shape[1])
    return sla.null_space(M, rcond=1e-12 * max(1.0, np.abs(M).max()) / max(M.shape))


def _projected_r(prog: Program, e, b: PlantBlocks, R: Var, g, NR: np.ndarray) -> None:
    """Add ``W_Rᵀ M_R(R, γ) W_R`` to the expression ``e`` (``g`` a Var or a float)."""
    A, B1, _, C1, _, D11, *_ = b
    n, nw, nz = A.shape[0], B1.shape[1], C1.shape[0]
    k = NR.shape[1]
    m = k + nw
    Tx = np.hstack([NR[:n], np.zeros((n, nw))])
    Tz = np.hstack([NR[n:], np.zeros((nz, nw))])
    Tw = np.hstack([np.zeros((nw, k)), np.eye(nw)])
    e.term(2.0 * Tx.T @ A, R, Tx)
    e.term(2.0 * Tz.T @ C1, R, Tx)
    e.const(2.0 * (Tx.T @ B1 @ Tw + Tz.T @ D11 @ Tw))
    Q = -(Tz.T @ Tz + Tw.T @ Tw)
    if isinstance(g, Var):
        e.scaled(g, Q)
    else:
        e.const(float(g) * Q)
    assert e.m == m


def _projected_s(prog: Program, e, b: PlantBlocks, S: Var, g, NS: np.ndarray) -> None:
    A, B1, _, C1, _, D11, *_ = b
    n, nw, nz = A.shape[0], B1.shape[1], C1.shape[0]
    k = NS.shape[1]
    Tx = np.hstack([NS[:n], np.zeros((n, nz))])
    Tw = np.hstack([NS[n:], np.zeros((nw, nz))])
    Tz = np.hstack([np.zeros((nz, k)), np.eye(nz)])
    e.term(2.0 * Tx.T, S, A @ Tx)
    e.term(2.0 * Tx.T, S, B1 @ Tw)
    e.const(2.0 * (Tz.T @ C1 @ Tx + Tz.T @ D11 @ Tw))
    Q = -(Tw.T @ Tw + Tz.T @ Tz)
    if isinstance(g, Var):
        e.scaled(g, Q)
    else:
        e.const(float(g) * Q)


def elimination_program(b: PlantBlocks, *, gamma: float | None, kappa: float, eps: float,
                        interior: bool):
    """The program: min γ (``gamma=None``), or at ``gamma`` the most interior point
    (max t with every LMI satisfied with margin t, ``t ≤ 1``).

    Returns ``(prog, c, R, S, g_or_t)`` with ``c`` the objective (minimised).
    """
    A, B1, B2, C1, C2, D11, D12, D21, _ = b
    n, nw, nz = A.shape[0], B1.shape[1], C1.shape[0]
    NR = null_basis(np.hstack([B2.T, D12.T]))
    NS = null_basis(np.hstack([C2, D21]))
    prog = Program()
    R = prog.var(n, sym=True)
    S = prog.var(n, sym=True)
    g = prog.var(1) if gamma is None else None
    t = prog.var(1) if interior else None
    gam = g if gamma is None else gamma
    I = np.eye(n)
    # interior: the same margin t in all three LMIs (γ fixed), so that the controller
    # LMI built from (R, S) is strictly feasible with a margin of the same order
    e1 = prog.expr(NR.shape[1] + nw)
    _projected_r(prog, e1, b, R, gam, NR)
    e1.const(eps * np.eye(e1.m))
    if t is not None:
        e1.scaled(t, np.eye(e1.m))
    prog.add(e1, "<=")
    e2 = prog.expr(NS.shape[1] + nz)
    _projected_s(prog, e2, b, S, gam, NS)
    e2.const(eps * np.eye(e2.m))
    if t is not None:
        e2.scaled(t, np.eye(e2.m))
    prog.add(e2, "<=")
    # [[R, I], [I, S]] ≥ (eps + t) I
    E1 = np.vstack([I, np.zeros((n, n))])
    E2 = np.vstack([np.zeros((n, n)), I])
    c3 = prog.expr(2 * n)
    c3.term(E1, R, E1.T).term(E2, S, E2.T)
    c3.const(E1 @ E2.T + E2 @ E1.T - eps * np.eye(2 * n))
    if t is not None:
        c3.scaled(t, -np.eye(2 * n))
    prog.add(c3, ">=")
    for V in (R, S):   # V ≤ κ I
        ek = prog.expr(n)
        ek.term(I, V, I).const(-kappa * I)
        prog.add(ek, "<=")
    c = np.zeros(prog.n)
    if gamma is None:
        c[g.offset] = 1.0
        return prog, c, R, S, g
    if t is not None:
        c[t.offset] = -1.0
        ek = prog.expr(1)   # t ≤ 1 keeps the objective bounded
        ek.scaled(t, np.eye(1)).const(-np.eye(1))
        prog.add(ek, "<=")
    return prog, c, R, S, t


def controller_program(b: PlantBlocks, X: np.ndarray, Y: np.ndarray, gamma: float,
                       bound: float):
    """SGC LMI in ``Â, B̂, Ĉ, D̂`` with ``X, Y`` fixed: max t with ``M ≤ -t I``.

    Returns ``(prog, c, (Ah, Bh, Ch, Dh, t))``. The hats are bounded entrywise in norm
    by ``bound`` through ``[[bound I, H], [Hᵀ, bound I]] ≥ 0`` on ``H = [[Â, B̂], [Ĉ, D̂]]``.
    """
    A, B1, B2, C1, C2, D11, D12, D21, _ = b
    n, nw, nz = A.shape[0], B1.shape[1], C1.shape[0]
    nu, ny = B2.shape[1], C2.shape[0]
    prog = Program()
    Ah, Bh = prog.var(n, n), prog.var(n, ny)
    Ch, Dh = prog.var(nu, n), prog.var(nu, ny)
    t = prog.var(1)
    m = 2 * n + nw + nz
    i1, i2, iw, iz = 0, n, 2 * n, 2 * n + nw
    In, Iw, Iz = np.eye(n), np.eye(nw), np.eye(nz)
    e = prog.expr(m)
    e.const(2 * A @ Y, (i1, i1)).term(2 * B2, Ch, In, (i1, i1))
    e.const(2 * A, (i1, i2)).term(2 * B2, Dh, C2, (i1, i2))
    e.term(2 * In, Ah, In, (i2, i1))
    e.const(2 * X @ A, (i2, i2)).term(2 * In, Bh, C2, (i2, i2))
    e.const(2 * B1, (i1, iw)).term(2 * B2, Dh, D21, (i1, iw))
    e.const(2 * X @ B1, (i2, iw)).term(2 * In, Bh, D21, (i2, iw))
    e.const(2 * C1 @ Y, (iz, i1)).term(2 * D12, Ch, In, (iz, i1))
    e.const(2 * C1, (iz, i2)).term(2 * D12, Dh, C2, (iz, i2))
    e.const(2 * D11, (iz, iw)).term(2 * D12, Dh, D21, (iz, iw))
    e.const(-gamma * Iw, (iw, iw)).const(-gamma * Iz, (iz, iz))
    e.scaled(t, np.eye(m))
    prog.add(e, "<=")
    # bound on H = [[Ah, Bh], [Ch, Dh]] (rows n + nu, cols n + ny)
    p, q = n + nu, n + ny
    eb = prog.expr(p + q)
    eb.const(bound * np.eye(p + q))
    Pn = np.vstack([np.eye(n), np.zeros((nu, n))])
    Pu = np.vstack([np.zeros((n, nu)), np.eye(nu)])
    Qn = np.hstack([np.eye(n), np.zeros((n, ny))])
    Qy = np.hstack([np.zeros((ny, n)), np.eye(ny)])
    # off-diagonal block H at rows 0..p, cols p..p+q, doubled for the symmetrisation
    eb.term(2 * Pn, Ah, Qn, (0, p)).term(2 * Pn, Bh, Qy, (0, p))
    eb.term(2 * Pu, Ch, Qn, (0, p)).term(2 * Pu, Dh, Qy, (0, p))
    prog.add(eb, ">=")
    et = prog.expr(1)
    et.scaled(t, np.eye(1)).const(-gamma * np.eye(1))
    prog.add(et, "<=")
    c = np.zeros(prog.n)
    c[t.offset] = -1.0
    return prog, c, (Ah, Bh, Ch, Dh, t)


def sgc_interior_program(b: PlantBlocks, gamma: float, bound: float, eps: float):
    """SGC LMI at fixed γ in all variables: max t with ``X - Y⁻¹ ≥ tI`` (``t ≤ 1``).

    The change-of-variables LMI ``M(X, Y, Â, B̂, Ĉ, D̂) ≤ -eps I`` with ``X, Y ≤ bound I``
    and ``[[Y, I], [I, X - tI]] ≥ 0``: the most interior ``X - Y⁻¹`` keeps ``I - XY``
    well conditioned for the reconstruction. Returns ``(prog, c, (X, Y, Â, B̂, Ĉ, D̂, t))``.
    """
    A, B1, B2, C1, C2, D11, D12, D21, _ = b
    n, nw, nz = A.shape[0], B1.shape[1], C1.shape[0]
    nu, ny = B2.shape[1], C2.shape[0]
    prog = Program()
    X, Y = prog.var(n, sym=True), prog.var(n, sym=True)
    Ah, Bh = prog.var(n, n), prog.var(n, ny)
    Ch, Dh = prog.var(nu, n), prog.var(nu, ny)
    t = prog.var(1)
    m = 2 * n + nw + nz
    i1, i2, iw, iz = 0, n, 2 * n, 2 * n + nw
    In, Iw, Iz = np.eye(n), np.eye(nw), np.eye(nz)
    e = prog.expr(m)
    e.term(2 * A, Y, In, (i1, i1)).term(2 * B2, Ch, In, (i1, i1))
    e.const(2 * A, (i1, i2)).term(2 * B2, Dh, C2, (i1, i2))
    e.term(2 * In, Ah, In, (i2, i1))
    e.term(2 * In, X, A, (i2, i2)).term(2 * In, Bh, C2, (i2, i2))
    e.const(2 * B1, (i1, iw)).term(2 * B2, Dh, D21, (i1, iw))
    e.term(2 * In, X, B1, (i2, iw)).term(2 * In, Bh, D21, (i2, iw))
    e.term(2 * C1, Y, In, (iz, i1)).term(2 * D12, Ch, In, (iz, i1))
    e.const(2 * C1, (iz, i2)).term(2 * D12, Dh, C2, (iz, i2))
    e.const(2 * D11, (iz, iw)).term(2 * D12, Dh, D21, (iz, iw))
    e.const(-gamma * Iw, (iw, iw)).const(-gamma * Iz, (iz, iz))
    e.const(eps * np.eye(m))
    prog.add(e, "<=")
    E1 = np.vstack([In, np.zeros((n, n))])
    E2 = np.vstack([np.zeros((n, n)), In])
    c3 = prog.expr(2 * n)
    c3.term(E1, Y, E1.T).term(E2, X, E2.T)
    c3.const(E1 @ E2.T + E2 @ E1.T)
    c3.scaled(t, -E2 @ E2.T)
    prog.add(c3, ">=")
    for V in (X, Y):
        ek = prog.expr(n)
        ek.term(In, V, In).const(-bound * In)
        prog.add(ek, "<=")
    et = prog.expr(1)
    et.scaled(t, np.eye(1)).const(-np.eye(1))
    prog.add(et, "<=")
    c = np.zeros(prog.n)
    c[t.offset] = -1.0
    return prog, c, (X, Y, Ah, Bh, Ch, Dh, t)
