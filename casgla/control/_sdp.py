"""Small dense SDPs built directly as sparse cone programs (no modelling layer).

A linear matrix inequality ``F(x) = F0 + Σ x_i F_i ≼ 0`` is kept as ``vec F(x) = f0 + G x``
(column-major ``vec``). Terms ``L V R`` of a matrix variable ``V`` enter through
``vec(L V R) = (Rᵀ ⊗ L) vec V``; a symmetric variable is ``vec V = D v`` with ``v`` its
upper triangle. The program goes to CLARABEL (interior point) in its own form: ``s = b - A x``
in the positive semidefinite triangle cone (upper triangle, column-major, off-diagonal
entries scaled by √2). Building the operator costs milliseconds where a modelling layer's
compilation took most of a small LMI's solve time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp


@dataclass
class Var:
    """A block of the decision vector: an ``r × c`` matrix, symmetric if ``sym``."""

    offset: int
    rows: int
    cols: int
    sym: bool

    @property
    def size(self) -> int:
        return self.rows * (self.rows + 1) // 2 if self.sym else self.rows * self.cols

    def basis(self) -> np.ndarray:
        """``D`` with ``vec V = D v`` (shape (rows·cols, size))."""
        r, c = self.rows, self.cols
        if not self.sym:
            return np.eye(r * c)
        D = np.zeros((r * r, self.size))
        k = 0
        for j in range(r):
            for i in range(j + 1):
                D[i + j * r, k] = 1.0
                D[j + i * r, k] = 1.0
                k += 1
        return D

    def value(self, x: np.ndarray) -> np.ndarray:
        """The matrix for the decision vector ``x``."""
        v = x[self.offset:self.offset + self.size]
        return (self.basis() @ v).reshape(self.rows, self.cols, order="F")


@dataclass
class Program:
    """Decision variables and LMIs ``F(x) ≼ 0``; linear objective ``cᵀ x``."""

    variables: list[Var] = field(default_factory=list)
    lmis: list[tuple[np.ndarray, np.ndarray, int]] = field(default_factory=list)
    #: linear equalities ``f0 + G x = 0`` (rows)
    eqs: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    _basis: dict[int, np.ndarray] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return sum(v.size for v in self.variables)

    def var(self, rows: int, cols: int | None = None, *, sym: bool = False) -> Var:
        v = Var(self.n, rows, rows if cols is None else cols, sym)
        self.variables.append(v)
        return v

    def expr(self, m: int) -> Expr:
        """A zero ``m × m`` expression over the current variables."""
        return Expr(self, m, np.zeros(m * m), {})

    def add(self, e: Expr, sign: str = "<=") -> None:
        """Add ``e ≼ 0`` (``sign="<="``) or ``e ≽ 0`` (``">="``); ``e`` is symmetrised."""
        f0, G = e.symmetric()
        if sign == ">=":
            f0, G = -f0, -G
        self.lmis.append((f0, G, e.m))

    def zero(self, e: Expr) -> None:
        """Add ``e = 0`` entrywise (not symmetrised; identically zero rows are dropped)."""
        G = np.zeros((e.m * e.m, self.n))
        for v in self.variables:
            if v.offset in e.G:
                G[:, v.offset:v.offset + v.size] = e.G[v.offset]
        keep = np.any(G != 0.0, axis=1) | (e.f0 != 0.0)
        if np.any(keep):
            self.eqs.append((e.f0[keep], G[keep]))

    def _equalities(self) -> tuple[np.ndarray, np.ndarray]:
        """``(f0, G)`` of all equalities stacked (zero rows if none)."""
        if not self.eqs:
            return np.zeros(0), np.zeros((0, self.n))
        f0 = np.concatenate([f for f, _ in self.eqs])
        G = np.vstack([np.hstack([g, np.zeros((g.shape[0], self.n - g.shape[1]))])
                       for _, g in self.eqs])
        return f0, G

    def _D(self, v: Var) -> np.ndarray:
        if v.offset not in self._basis:
            self._basis[v.offset] = v.basis()
        return self._basis[v.offset]


@dataclass
class Expr:
    """``vec M = f0 + Σ_var G_var v`` for an ``m × m`` matrix expression."""

    prog: Program
    m: int
    f0: np.ndarray
    G: dict[int, np.ndarray]

    def const(self, M: np.ndarray, at: tuple[int, int] = (0, 0)) -> Expr:
        """Add the constant block ``M`` with its top-left corner at ``at``."""
        F = np.zeros((self.m, self.m))
        i, j = at
        F[i:i + M.shape[0], j:j + M.shape[1]] = M
        self.f0 = self.f0 + F.ravel(order="F")
        return self

    def term(self, L: np.ndarray, v: Var, R: np.ndarray, at: tuple[int, int] = (0, 0)
             ) -> Expr:
        """Add ``L V R`` (``V`` the variable ``v``) as a block at ``at``."""
        p, q = L.shape[0], R.shape[1]
        K = np.kron(R.T, L) @ self.prog._D(v)          # (p q, v.size)
        i, j = at
        rows = ((np.arange(q)[:, None] + j) * self.m + (np.arange(p)[None, :] + i)).ravel()
        G = self.G.get(v.offset)
        if G is None:
            G = np.zeros((self.m * self.m, v.size))
            self.G[v.offset] = G
        G[rows] += K
        return self

    def scaled(self, v: Var, Q: np.ndarray, at: tuple[int, int] = (0, 0)) -> Expr:
        """Add ``v Q`` for a scalar (1 × 1) variable ``v`` and a constant block ``Q``."""
        F = np.zeros((self.m, self.m))
        i, j = at
        F[i:i + Q.shape[0], j:j + Q.shape[1]] = Q
        G = self.G.get(v.offset)
        if G is None:
            G = np.zeros((self.m * self.m, 1))
            self.G[v.offset] = G
        G[:, 0] += F.ravel(order="F")
        return self

    def symmetric(self) -> tuple[np.ndarray, np.ndarray]:
        """``(f0, G)`` of ``(M + Mᵀ)/2`` over the whole decision vector."""
        m = self.m
        # vec(Mᵀ)[i + j m] = vec(M)[j + i m]
        perm = (np.arange(m)[:, None] + m * np.arange(m)[None, :]).ravel()
        G = np.zeros((m * m, self.prog.n))
        for v in self.prog.variables:
            if v.offset in self.G:
                G[:, v.offset:v.offset + v.size] = self.G[v.offset]
        return 0.5 * (self.f0 + self.f0[perm]), 0.5 * (G + G[perm])


def _svec_rows(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices into ``vec`` of the upper triangle, column-major, and the √2 weights."""
    idx, wt = [], []
    for j in range(m):
        for i in range(j + 1):
            idx.append(i + j * m)
            wt.append(1.0 if i == j else np.sqrt(2.0))
    return np.array(idx), np.array(wt)


@dataclass(frozen=True)
class Solution:
    x: np.ndarray
    status: str
    iterations: int
    solve_time: float
    objective: float


def solve_clarabel(prog: Program, c: np.ndarray, *, tol: float = 1e-8,
                   max_iter: int = 200, time_limit: float | None = None,
                   static_reg: float | None = None) -> Solution:
    """Minimise ``cᵀ x`` subject to the program's LMIs with CLARABEL."""
    import clarabel

    rows_A, b, cones = [], [], []
    e0, Ge = prog._equalities()
    if e0.size:  # f0 + G x = 0  ⇔  s = -f0 - G x ∈ {0}
        rows_A.append(sp.csr_matrix(Ge))
        b.append(-e0)
        cones.append(clarabel.ZeroConeT(e0.size))
    for f0, G, m in prog.lmis:
        idx, wt = _svec_rows(m)
        # F(x) ≼ 0  ⇔  s = -F(x) = -f0 - G x ∈ PSD:  b = -f0, A = G
        rows_A.append(sp.csr_matrix(G[idx] * wt[:, None]))
        b.append(-f0[idx] * wt)
        cones.append(clarabel.PSDTriangleConeT(m))
    A = sp.vstack(rows_A).tocsc()
    bb = np.concatenate(b)
    n = prog.n
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.max_iter = max_iter
    s.tol_gap_abs = s.tol_gap_rel = tol
    s.tol_feas = tol
    if static_reg is not None:
        s.static_regularization_constant = static_reg
    if time_limit is not None:
        s.time_limit = max(float(time_limit), 1e-3)
    solver = clarabel.DefaultSolver(sp.csc_matrix((n, n)), np.asarray(c, dtype=float), A, bb,
                                    cones, s)
    r = solver.solve()
    return Solution(np.asarray(r.x, dtype=float), str(r.status), int(r.iterations),
                    float(r.solve_time), float(r.obj_val))


def solve_scs(prog: Program, c: np.ndarray, *, tol: float = 1e-8, max_iters: int = 20000,
              time_limit: float | None = None) -> Solution:
    """Minimise ``cᵀ x`` subject to the program's LMIs with SCS (first order)."""
    import scs

    rows_A, b, sizes = [], [], []
    e0, Ge = prog._equalities()
    if e0.size:
        rows_A.append(sp.csr_matrix(Ge))
        b.append(-e0)
    for f0, G, m in prog.lmis:
        # SCS: lower triangle, column-major (= upper, row-major), √2 off the diagonal
        idx, wt = [], []
        for j in range(m):
            for i in range(j, m):
                idx.append(i + j * m)
                wt.append(1.0 if i == j else np.sqrt(2.0))
        idx, wt = np.array(idx), np.array(wt)
        rows_A.append(sp.csr_matrix(G[idx] * wt[:, None]))
        b.append(-f0[idx] * wt)
        sizes.append(m)
    data = {"A": sp.vstack(rows_A).tocsc(), "b": np.concatenate(b),
            "c": np.asarray(c, dtype=float)}
    kw = {"verbose": False, "eps_abs": tol, "eps_rel": tol, "max_iters": max_iters}
    if time_limit is not None:
        kw["time_limit_secs"] = max(float(time_limit), 1e-3)
    cone = {"s": sizes}
    if e0.size:
        cone["z"] = int(e0.size)
    solver = scs.SCS(data, cone, **kw)
    r = solver.solve()
    info = r["info"]
    return Solution(np.asarray(r["x"], dtype=float), str(info["status"]),
                    int(info["iter"]), float(info["solve_time"]) / 1e3,
                    float(info["pobj"]))


#: statuses that count as a solved program, per solver
SOLVED = {"Solved", "solved"}
INACCURATE = {"AlmostSolved", "solved (inaccurate - reached max_iters)",
              "solved_inaccurate", "MaxIterations", "MaxTime", "InsufficientProgress"}


def solve_cvxopt(prog: Program, c: np.ndarray, *, tol: float = 1e-8, max_iter: int = 100,
                 time_limit: float | None = None) -> Solution:
    """Minimise ``cᵀ x`` subject to the program's LMIs with CVXOPT (``solvers.sdp``).

    CVXOPT's primal-dual method reduces each step to the Schur complement in ``x``, which
    suits these programs (few hundred variables, dense blocks).
    """
    import time as _time

    import cvxopt
    from cvxopt import solvers

    Gs = [cvxopt.matrix(np.asarray(G, dtype=float)) for _, G, _ in prog.lmis]
    hs = [cvxopt.matrix(-np.asarray(f0, dtype=float).reshape(m, m, order="F"))
          for f0, _, m in prog.lmis]
    opts = {"show_progress": False, "abstol": tol, "reltol": tol, "feastol": tol,
            "maxiters": max_iter}
    e0, Ge = prog._equalities()
    eq = {} if not e0.size else {"A": cvxopt.matrix(Ge), "b": cvxopt.matrix(-e0)}
    t0 = _time.perf_counter()
    r = solvers.sdp(cvxopt.matrix(np.asarray(c, dtype=float)), Gs=Gs, hs=hs, options=opts,
                    **eq)
    dt = _time.perf_counter() - t0
    x = np.array(r["x"]).ravel() if r["x"] is not None else np.full(prog.n, np.nan)
    status = {"optimal": "Solved", "unknown": "AlmostSolved", "primal infeasible":
              "PrimalInfeasible", "dual infeasible": "DualInfeasible"}.get(r["status"],
                                                                          r["status"])
    obj = float(r["primal objective"]) if r.get("primal objective") is not None else np.nan
    return Solution(x, status, int(r.get("iterations", 0)), dt, obj)
