"""H∞ + energy-to-peak output bounds in the change of variables of Scherer, Gahinet &
Chilali (1997), built as a direct cone program (:mod:`casgla.control._sdp`).

For the plant ``(A, B1, B2, C1, C2, D11, D12, D21)`` (``D22 = 0``) and peak outputs
``e_i = c_i x + d_i u`` (``c_i`` a row over the plant states, ``d_i`` over the control
inputs, both divided by the output's bound ``ν_i``), the program is ::

    [[𝒜 + 𝒜ᵀ, ℬ, 𝒞ᵀ], [ℬᵀ, -I, 𝒟ᵀ], [𝒞, 𝒟, -μ I]] ≤ -eps I         (H∞, γ² = μ)
    [[Y, I, 𝒞_iᵀ], [I, X, ·], [𝒞_i, ·, 1]] ≥ 0,  𝒞_i = [c_i Y + d_i Ĉ, c_i + d_i D̂ C2]
    d_i D̂ D21 = 0      (no feedthrough from the gust to a peak-bounded output)
    [[Y, I], [I, X]] ≥ (eps + t E₂) ,   X, Y ≤ bound I

The leading block ``[[𝒜 + 𝒜ᵀ, ℬ], [ℬᵀ, -I]] < 0`` is the energy-to-peak Lyapunov
inequality of the same closed loop (one Lyapunov matrix for both objectives), so
``sup_t |e_i(t)| < ν_i`` for every input of unit energy. When ``d_i = 0`` the output LMI
reduces exactly to the scalar ``c_i Y c_iᵀ ≤ 1``.
"""

from __future__ import annotations

import numpy as np

from casgla.control._sdp import Program
from casgla.control.plant import PlantBlocks


def multiobjective_program(b: PlantBlocks, rows: list[tuple[np.ndarray, np.ndarray]], *,
                           mu: float | None, bound: float, eps: float, alpha: float = 0.0):
    """min μ (``mu=None``) or, at fixed μ, the most interior ``X - Y⁻¹`` (max t ≤ 1).

    ``rows``: ``(c, d)`` per peak output, already divided by its bound (shapes (n,),
    (n_u,)). Returns ``(prog, c, vars)`` with ``vars = (X, Y, Â, B̂, Ĉ, D̂, μ or t)``.
    """
    A, B1, B2, C1, C2, D11, D12, D21, _ = b
    n, nw, nz = A.shape[0], B1.shape[1], C1.shape[0]
    nu, ny = B2.shape[1], C2.shape[0]
    prog = Program()
    X, Y = prog.var(n, sym=True), prog.var(n, sym=True)
    Ah, Bh = prog.var(n, n), prog.var(n, ny)
    Ch, Dh = prog.var(nu, n), prog.var(nu, ny)
    s = prog.var(1)                         # μ (min γ²) or t (interior)
    m = 2 * n + nw + nz
    i1, i2, iw, iz = 0, n, 2 * n, 2 * n + nw
    In, Iw, Iz = np.eye(n), np.eye(nw), np.eye(nz)
    # BRL in its γ² form (lower triangle doubled; the program symmetrises)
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
    if alpha > 0.0:
        # decay rate: 𝒜 + 𝒜ᵀ + 2α 𝒫 with 𝒫 = [[Y, I], [I, X]] puts every closed-loop pole
        # left of -α (the certificate is then a Lyapunov function decaying at 2α)
        e.term(2 * alpha * In, Y, In, (i1, i1)).term(2 * alpha * In, X, In, (i2, i2))
        e.const(4 * alpha * In, (i2, i1))
    e.const(-Iw, (iw, iw))
    if mu is None:
        e.scaled(s, -Iz, (iz, iz))
    else:
        e.const(-float(mu) * Iz, (iz, iz))
    e.const(eps * np.eye(m))
    prog.add(e, "<=")
    # coupling [[Y, I], [I, X - t I]] ≥ eps I
    E1 = np.vstack([In, np.zeros((n, n))])
    E2 = np.vstack([np.zeros((n, n)), In])
    c3 = prog.expr(2 * n)
    c3.term(E1, Y, E1.T).term(E2, X, E2.T)
    c3.const(E1 @ E2.T + E2 @ E1.T - eps * np.eye(2 * n))
    if mu is not None:
        c3.scaled(s, -E2 @ E2.T)
    prog.add(c3, ">=")
    for V in (X, Y):
        ek = prog.expr(n)
        ek.term(In, V, In).const(-bound * In)
        prog.add(ek, "<=")
    # peak outputs
    for c, d in rows:
        c = np.asarray(c, dtype=float).reshape(1, n)
        d = np.zeros((1, nu)) if d is None else np.asarray(d, dtype=float).reshape(1, nu)
        if not np.any(d):
            ep = prog.expr(1)                 # c Y cᵀ ≤ 1
            ep.term(c, Y, c.T).const(-np.eye(1))
            prog.add(ep, "<=")
            continue
        k = 2 * n + 1
        ep = prog.expr(k)
        F1 = np.vstack([In, np.zeros((n + 1, n))])
        F2 = np.vstack([np.zeros((n, n)), In, np.zeros((1, n))])
        ep.term(F1, Y, F1.T).term(F2, X, F2.T)
        ep.const(F1 @ F2.T + F2 @ F1.T)
        ep.const(np.eye(1), (2 * n, 2 * n))
        # last row (doubled): [c Y + d Ĉ, c + d D̂ C2]
        ep.term(2 * c, Y, In, (2 * n, 0)).term(2 * d, Ch, In, (2 * n, 0))
        ep.const(2 * c, (2 * n, n)).term(2 * d, Dh, C2, (2 * n, n))
        prog.add(ep, ">=")
        if np.any(D21):
            ez = prog.expr(max(1, D21.shape[1]))
            ez.term(d, Dh, D21)
            prog.zero(ez)
    c_obj = np.zeros(prog.n)
    if mu is None:
        c_obj[s.offset] = 1.0
    else:
        c_obj[s.offset] = -1.0
        et = prog.expr(1)   # t ≤ 1 keeps the objective bounded
        et.scaled(s, np.eye(1)).const(-np.eye(1))
        prog.add(et, "<=")
    return prog, c_obj, (X, Y, Ah, Bh, Ch, Dh, s)
