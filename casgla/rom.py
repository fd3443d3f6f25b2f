"""Nonlinear model order reduction by projection on biorthonormal eigenvectors (NMOR).

The descriptor linear model ``E dx' = A dx + Bc d + Bc1 d' + Bc2 d'' + Bg w_g`` is
projected on ``m`` right eigenvectors ``Phi`` and left eigenvectors ``Psi`` of the pencil
``(A, E)``, biorthonormalised so that ``Psi^H E Phi = I``: ``dx ~ Phi z`` and::

    z' = Lambda z + Psi^H (Bc d + Bc1 d' + Bc2 d'' + Bg w_g) + sum_ij D_kij z_i z_j

Conjugate pairs are then written as an equivalent *real* state ``eta`` (``dx ~ V eta``,
``eta = W^T E dx``, ``W^T E V = I``) for control design.

Computing the modes
-------------------
* The gust (Kuessner) states are pure input filters: their rows of ``A`` and ``E`` only
  hold the diagonal, so the pencil is block triangular. Their eigenvalues are the
  diagonal (``-eps_i U_t / b`` of each strip), their left eigenvectors unit vectors, and
  their right eigenvectors follow from one sparse solve each. The other eigenvalues are
  those of the pencil without them, computed by shift-invert Arnoldi (ARPACK through
  ``scipy.sparse.linalg.eigs`` on ``(A - sigma E)^-1 E``, one sparse LU per shift), with
  shifts walking up the imaginary axis until the requested oscillatory modes are covered.
  Left eigenvectors come from inverse iteration on the transposed pencil, completed on the
  gust states in closed form.
* Kuessner eigenvalues of strips with (nearly) the same semichord and local speed are
  (nearly) degenerate and "the" gust mode is not unique. Within a cluster (relative spread
  below ``cluster_rtol``) the gust mode is the combination driven by the gust input
  ``Bg @ gust_shape``: for an exactly degenerate cluster the response of the whole
  eigenspace to that input is exactly this one mode; for a near-degenerate one it is an
  approximation whose spread is recorded. The representative eigenvalue is the member
  with the largest input weight (a full-order eigenvalue).

Mode selection (recorded in :attr:`ReducedModel.selection`)
-----------------------------------------------------------
* ``n_structural`` oscillatory (complex) modes with frequency in ``band``: the lowest in
  frequency (``select="frequency"``) or those with the largest participation
  (``select="participation"``);
* ``n_gust`` gust modes and ``n_aero`` real non-gust (aerodynamic lag) modes with the
  largest participation;
* any modes nearest to explicit ``targets`` (e.g. rigid-body modes of a free aircraft).
The participation of mode ``i`` is its contribution to the steady output:
``|c phi_i| |psi_i^H b| / |lambda_i|`` summed over the gust input ``Bg @ gust_shape`` and
the flap inputs, with ``c`` the first output row (tip displacement).

Quadratic terms
---------------
With ``G(x, x') = 0`` the implicit model (``dG/dx' = E``, ``-dG/dx = A``), substituting
``x = x_0 + V eta`` and, in the second-order terms, ``x' = V A_r eta``, the projected
second-order term is ``-1/2 W^T d^2 G/d eta^2 [eta, eta]``: ``D_kij`` are exact second
directional derivatives of the CasADi model along the basis vectors (no dense Hessian of
the full model). The bilinear state-gust terms ``Dg_kil eta_i w_l`` are kept too (the gust
acts along the rotating section normal).

Cubic terms (``cubic=True``)
----------------------------
The quadratic terms also drive the truncated modes, whose response feeds back at third
order; on a beam that is stiff axially and in shear this feedback cancels most of the
third-order terms of the retained modes (the axial shortening of a bent beam). The second-
order invariant manifold ``x = x_0 + V eta + 1/2 Theta(eta, eta)`` carries it: with the
retained dynamics ``eta' = A_r eta + D(eta, eta)`` and ``W^T E Theta = 0`` (graph style), the
truncated part of the expansion of ``G = 0`` gives, in the complex modal coordinates of
``A_r``, ``((lam_i + lam_j) E - A) theta_ij = -(I - E V W^T) G''[v_i, v_j]``, and the
retained part the cubic coefficients
``D3(eta^3) = -W^T (G''[d_1, d_2] + 1/6 G'''[d_1, d_1, d_1])`` with ``d_1 = (V eta,
V A_r eta)`` and ``d_2 = (1/2 Theta(eta, eta), V D(eta, eta) + Theta(A_r eta, eta))``. The
outputs of the cubic ROM include the manifold term ``1/2 C Theta(eta, eta)``. Gust terms
beyond the bilinear ``Dg`` are not included.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from casgla.linearise import LinearModel

__all__ = ["ReducedModel", "ModeInfo", "ReductionError", "reduce", "full_frf",
           "ROMSimulation"]


class ReductionError(RuntimeError):
    """The eigen-solve or the projection failed; the message carries the diagnostics."""


@dataclass(frozen=True)
class ModeInfo:
    """One retained mode (a conjugate pair counts once).

    Attributes
    ----------
    kind : str
        ``"structural"`` (oscillatory), ``"gust"`` (Kuessner filter), ``"aero"`` (real
        non-gust) or ``"target"``.
    eigenvalue : complex
        Full-order eigenvalue [1/s] (upper half-plane member of a pair).
    participation : float
        Steady output contribution used for ranking [m per unit input].
    cluster_size : int
        Number of full-order eigenvalues lumped into this mode (gust clusters), else 1.
    cluster_spread : float
        Spread of the cluster's eigenvalues relative to the largest magnitude (0 when
        exact; at most ``cluster_rtol``).
    real_states : int
        1 for a real mode, 2 for a conjugate pair.
    """

    kind: str
    eigenvalue: complex
    participation: float
    cluster_size: int = 1
    cluster_spread: float = 0.0
    real_states: int = 1

    @property
    def frequency(self) -> float:
        """Damped frequency |Im lambda| [rad/s]."""
        return abs(self.eigenvalue.imag)

    @property
    def damping(self) -> float:
        """Damping ratio -Re lambda / |lambda|."""
        return -self.eigenvalue.real / abs(self.eigenvalue)


@dataclass(frozen=True)
class ROMSimulation:
    """ROM time histories: ``t`` (nt,), ``eta`` (nt, m), outputs ``y`` (nt, n_out) in the
    rows of :attr:`ReducedModel.output_names` (increments from the trim; with the manifold
    term for a cubic run), wall time [s], and which nonlinear terms were integrated."""

    t: np.ndarray
    eta: np.ndarray
    y: np.ndarray
    output_names: tuple[str, ...]
    wall_time: float
    quadratic: bool
    cubic: bool = False


@dataclass(frozen=True)
class ReducedModel:
    """Real reduced-order model ``eta' = A eta + Bc d + Bc1 d' + Bc2 d'' + Bg w_g (+ D)``.

    Attributes
    ----------
    A : ndarray (m, m)
    Bc, Bc1, Bc2 : ndarray (m, n_surfaces)
        Flap angle, rate and acceleration inputs.
    Bg : ndarray (m, n_strips)
        Gust input per strip.
    C : ndarray (n_out, m)
        Physical outputs (rows of the full model's ``C``), increments from the trim.
    output_names : tuple of str
    V : ndarray (n_x, m)
        Real basis: ``x ~ x_trim + V eta``.
    W : ndarray (n_x, m)
        Real left basis, ``W^T E V = I``.
    eigenvalues : ndarray (m,) complex
        Eigenvalues of ``A`` ordered like the real states (pairs as ``lambda, conj``).
    modes : tuple of ModeInfo
    D : ndarray (m, m, m) or None
        Quadratic coefficients ``D[k, i, j]``: ``eta_k' += sum_ij D_kij eta_i eta_j``.
    Dg : ndarray (m, m, n_strips) or None
        Bilinear state-gust coefficients: ``eta_k' += sum_il Dg_kil eta_i w_l``.
    biorthonormality_error : float
        ``max |Psi^H E Phi - I|`` of the computed eigenvectors, each pair normalised,
        before the oblique correction: the accuracy of the eigenvectors (~1e-7 on a stiff
        beam model, set by its conditioning), or of the order of the gust clusters'
        spread when they are only nearly degenerate.
    biorthonormality_final : float
        ``max |Psi^H E Phi - I|`` after the correction ``Psi <- Psi (Psi^H E Phi)^-H``
        (round-off).
    eigenvalue_error : float
        Largest relative distance of an eigenvalue of ``A`` from the selected full-order
        eigenvalue.
    Phi, Psi : ndarray (n_x, n_modes) complex
        Right and left eigenvectors of the retained modes (one per conjugate pair),
        ``Psi^H E Phi = I`` (with the conjugates).
    selection : dict
        The arguments and criteria of the selection (JSON-ready).
    D3 : ndarray (m, m, m, m) or None
        Cubic coefficients, symmetric in the last three indices:
        ``eta_k' += sum_abc D3_kabc eta_a eta_b eta_c``.
    Theta : ndarray (m, m, n_x) or None
        Second-order manifold correction of the cubic ROM: the full state is
        ``x ~ x_trim + V eta + 1/2 sum_ab Theta_ab eta_a eta_b``.
    C2 : ndarray (n_out, m, m) or None
        Second-order output map of the cubic ROM, ``C Theta``:
        ``y = C eta + 1/2 sum_ab C2_ab eta_a eta_b``.
    """

    A: np.ndarray
    Bc: np.ndarray
    Bc1: np.ndarray
    Bc2: np.ndarray
    Bg: np.ndarray
    C: np.ndarray
    output_names: tuple[str, ...]
    V: np.ndarray
    W: np.ndarray
    eigenvalues: np.ndarray
    modes: tuple[ModeInfo, ...]
    D: np.ndarray | None
    Dg: np.ndarray | None
    biorthonormality_error: float
    biorthonormality_final: float
    eigenvalue_error: float
    Phi: np.ndarray
    Psi: np.ndarray
    selection: dict = field(default_factory=dict)
    D3: np.ndarray | None = None
    Theta: np.ndarray | None = None
    C2: np.ndarray | None = None

    @property
    def m(self) -> int:
        """Number of real states."""
        return int(self.A.shape[0])

    def rhs(self, eta: np.ndarray, u: np.ndarray | None = None, wg: np.ndarray | None = None,
            *, quadratic: bool = False, cubic: bool = False) -> np.ndarray:
        """State derivative.

        Parameters
        ----------
        eta : ndarray (m,)
        u : ndarray (3 n_surfaces,), optional
            ``[delta, delta_dot, delta_ddot]`` per surface [rad, rad/s, rad/s^2],
            increments from the trim.
        wg : ndarray (n_strips,), optional
            Gust velocity per strip [m/s].
        quadratic : bool
            Add the quadratic (and bilinear gust) terms; needs ``D``.
        cubic : bool
            Add the quadratic and the cubic terms; needs ``D3``.
        """
        self._check_order(quadratic, cubic)
        quadratic = quadratic or cubic
        d = self.A @ eta
        ns = self.Bc.shape[1]
        if u is not None:
            d = d + self.Bc @ u[:ns] + self.Bc1 @ u[ns:2 * ns] + self.Bc2 @ u[2 * ns:]
        if wg is not None:
            d = d + self.Bg @ wg
        if quadratic:
            d = d + np.einsum("kij,i,j->k", self.D, eta, eta)
            if wg is not None and self.Dg is not None:
                d = d + np.einsum("kil,i,l->k", self.Dg, eta, wg)
        if cubic:
            d = d + np.einsum("kabc,a,b,c->k", self.D3, eta, eta, eta)
        return d

    def _check_order(self, quadratic: bool, cubic: bool) -> None:
        if quadratic and self.D is None:
            raise ValueError("quadratic: this ROM has no quadratic terms; build it with "
                             "reduce(..., quadratic=True, model=...)")
        if cubic and self.D3 is None:
            raise ValueError("cubic: this ROM has no cubic terms; build it with "
                             "reduce(..., cubic=True, model=...)")

    def outputs(self, eta: np.ndarray, *, second_order: bool = False) -> np.ndarray:
        """Physical outputs (n_out,) or (nt, n_out) of reduced states (m,) or (nt, m).

        ``second_order`` adds the manifold term ``1/2 C Theta(eta, eta)`` (cubic ROM)."""
        eta = np.asarray(eta, dtype=float)
        y = eta @ self.C.T
        if second_order:
            if self.C2 is None:
                raise ValueError("second_order: this ROM has no manifold correction; build it "
                                 "with reduce(..., cubic=True, model=...)")
            y = y + 0.5 * np.einsum("...a,...b,oab->...o", eta, eta, self.C2)
        return y

    def frf(self, omega: np.ndarray, b: np.ndarray | Callable[[complex], np.ndarray]
            ) -> np.ndarray:
        """Output frequency response ``C (j w I - A)^-1 b(j w)``, shape (n_omega, n_out).

        ``b`` is a reduced input vector (m,) or a function of ``s`` returning one."""
        out = []
        for w in np.asarray(omega, dtype=float):
            s = 1j * w
            bb = b(s) if callable(b) else b
            out.append(self.C @ np.linalg.solve(s * np.eye(self.m) - self.A, bb))
        return np.array(out)

    def gust_input(self, gust_shape: np.ndarray | None = None) -> np.ndarray:
        """Reduced input vector of a uniform (or ``gust_shape``-weighted) gust (m,)."""
        g = np.ones(self.Bg.shape[1]) if gust_shape is None else np.asarray(gust_shape)
        return self.Bg @ g

    def flap_input(self, surface: int = 0) -> Callable[[complex], np.ndarray]:
        """``s -> Bc + s Bc1 + s^2 Bc2`` of one surface (flap angle to state)."""
        k = int(surface)
        return lambda s: self.Bc[:, k] + s * self.Bc1[:, k] + s * s * self.Bc2[:, k]

    def simulate(self, t_grid: np.ndarray, *, gust=None, flap=None, quadratic: bool = False,
                 cubic: bool = False, rtol: float = 1e-8, atol: float = 1e-10,
                 max_step: float | None = None) -> ROMSimulation:
        """Integrate the ROM from the trim (``eta = 0``).

        Parameters
        ----------
        t_grid : ndarray (nt,)
            Output times [s].
        gust : GustField, casadi.Function or callable, optional
            Gust velocity per strip (n_strips,) [m/s] as a function of time: a
            :class:`casgla.gust.GustField`, a CasADi function of ``t``, or a Python
            callable ``gust(t)``.
        flap : callable, optional
            ``[delta, delta_dot, delta_ddot]`` (3 n_surfaces,) as a function of time:
            either a CasADi expression of the SX symbol ``t`` (as for
            :func:`casgla.simulate.simulate_wing`) or a Python callable of a float.
        quadratic : bool
            Include ``D`` (and ``Dg``).
        cubic : bool
            Include ``D``, ``Dg`` and ``D3``; the outputs ``y`` then include the manifold
            term (:meth:`outputs` with ``second_order=True``).
        rtol, atol : float
            Integrator tolerances.
        max_step : float, optional
            Largest step [s]; default the output spacing, so that an input that starts
            after a quiet spell (a gust) is never stepped over.

        Notes
        -----
        When every input is CasADi-expressible the ROM is integrated by CVODES (BDF,
        compiled right-hand side); a Python callable falls back to SciPy's ``LSODA``.
        """
        import time

        import casadi as ca

        t_grid = np.asarray(t_grid, dtype=float)
        if t_grid.ndim != 1 or t_grid.size < 2 or np.any(np.diff(t_grid) <= 0):
            raise ValueError("t_grid: needs at least two increasing times [s]")
        self._check_order(quadratic, cubic)
        quadratic = quadratic or cubic
        if max_step is None:
            max_step = float(np.diff(t_grid).min())
        # MX graph: the dense quadratic products stay matrix products (an SX expansion
        # of the m^3 terms evaluates ~3 times slower)
        t = ca.MX.sym("t")
        ts = ca.SX.sym("t")
        wg_sx = u_sx = None
        symbolic = True
        if gust is not None:
            fun = gust.as_function() if hasattr(gust, "as_function") else gust
            if isinstance(fun, ca.Function):
                wg_sx = fun(t)
            else:
                symbolic = False
        if flap is not None and symbolic:
            try:
                u_sx = ca.Function("flap", [ts], [ca.SX(flap(ts))])(t)
            except Exception:  # a Python callable of a float
                symbolic = False
        if symbolic:
            eta = ca.MX.sym("eta", self.m)
            rhs = self._rhs_sx(eta, u_sx, wg_sx, quadratic, cubic)
            # a diverging polynomial ROM would print one warning per non-finite evaluation
            # (megabytes); the failure is raised below with the integrator's message
            opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 1_000_000,
                    "max_step_size": float(max_step), "show_eval_warnings": False}
            F = ca.integrator("rom", "cvodes", {"x": eta, "t": t, "ode": rhs},
                              float(t_grid[0]), t_grid[1:].tolist(), opts)
            t0 = time.perf_counter()
            try:
                xf = np.asarray(F(x0=np.zeros(self.m))["xf"]).T
            except RuntimeError as exc:
                raise ReductionError(f"ROM integration failed: {exc}") from exc
            wall = time.perf_counter() - t0
            eta_v = np.vstack([np.zeros(self.m), xf])
        else:
            from scipy.integrate import solve_ivp

            gfun = None
            if gust is not None:
                gfun = gust.velocity if hasattr(gust, "velocity") else gust

            def f(tt, e):
                u = None if flap is None else np.asarray(flap(tt), float)
                w = None if gfun is None else np.asarray(gfun(tt), float)
                return self.rhs(e, u, w, quadratic=quadratic, cubic=cubic)

            t0 = time.perf_counter()
            sol = solve_ivp(f, (t_grid[0], t_grid[-1]), np.zeros(self.m), t_eval=t_grid,
                            rtol=rtol, atol=atol, method="LSODA", max_step=max_step)
            wall = time.perf_counter() - t0
            if not sol.success:
                raise ReductionError(f"ROM integration failed at t = {sol.t[-1]:.4g} s: "
                                     f"{sol.message}")
            eta_v = sol.y.T
        if not np.all(np.isfinite(eta_v)):
            raise ReductionError("ROM integration produced non-finite states (the quadratic "
                                 "ROM may have diverged at this amplitude)")
        return ROMSimulation(t_grid, eta_v, self.outputs(eta_v, second_order=cubic),
                             self.output_names, wall, quadratic, cubic)

    def _rhs_sx(self, eta, u, wg, quadratic: bool, cubic: bool = False):
        """The right-hand side as a CasADi (SX or MX) expression (see :meth:`rhs`)."""
        import casadi as ca

        m, ns = self.m, self.Bc.shape[1]
        d = ca.mtimes(ca.DM(self.A), eta)
        if u is not None:
            d += (ca.mtimes(ca.DM(self.Bc), u[:ns]) + ca.mtimes(ca.DM(self.Bc1), u[ns:2 * ns])
                  + ca.mtimes(ca.DM(self.Bc2), u[2 * ns:]))
        if wg is not None:
            d += ca.mtimes(ca.DM(self.Bg), wg)
        if quadratic:
            # D[k, i, j] eta_i eta_j with the outer product vectorised column-major
            d += ca.mtimes(ca.DM(self.D.transpose(0, 2, 1).reshape(m, m * m)),
                           ca.vec(ca.mtimes(eta, eta.T)))
            if wg is not None and self.Dg is not None:
                nw = self.Dg.shape[2]
                d += ca.mtimes(ca.DM(self.Dg.transpose(0, 2, 1).reshape(m, nw * m)),
                               ca.vec(ca.mtimes(eta, wg.T)))
        if cubic:
            # the distinct monomials eta_a eta_b eta_c (a <= b <= c), each with its
            # multiplicity in the symmetric tensor
            tri = _triples(m)
            mult = np.array([{3: 6, 2: 3, 1: 1}[len(set(t))] for t in tri])
            K = self.D3[:, tri[:, 0], tri[:, 1], tri[:, 2]] * mult
            mono = eta[tri[:, 0].tolist()] * eta[tri[:, 1].tolist()] * eta[tri[:, 2].tolist()]
            d += ca.mtimes(ca.DM(K), mono)
        return d

    # ----------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write ``path`` (.npz) with the matrices and ``path``.json with the metadata."""
        path = Path(path).with_suffix(".npz")
        arrays = {k: getattr(self, k) for k in ("A", "Bc", "Bc1", "Bc2", "Bg", "C", "V", "W",
                                                 "eigenvalues", "Phi", "Psi")}
        if self.D is not None:
            arrays["D"] = self.D
        for k in ("Dg", "D3", "Theta", "C2"):
            if getattr(self, k) is not None:
                arrays[k] = getattr(self, k)
        np.savez_compressed(path, **arrays)
        meta = {
            "output_names": list(self.output_names),
            "modes": [{**asdict(mo), "eigenvalue": [mo.eigenvalue.real, mo.eigenvalue.imag]}
                      for mo in self.modes],
            "biorthonormality_error": self.biorthonormality_error,
            "biorthonormality_final": self.biorthonormality_final,
            "eigenvalue_error": self.eigenvalue_error,
            "selection": self.selection,
        }
        path.with_suffix(".json").write_text(json.dumps(meta, indent=2))
        return path

    @classmethod
    def load(cls, path: str | Path) -> ReducedModel:
        path = Path(path).with_suffix(".npz")
        with np.load(path) as z:
            arr = {k: z[k] for k in z.files}
        meta = json.loads(path.with_suffix(".json").read_text())
        modes = tuple(ModeInfo(**{**mo, "eigenvalue": complex(*mo["eigenvalue"])})
                      for mo in meta["modes"])
        return cls(arr["A"], arr["Bc"], arr["Bc1"], arr["Bc2"], arr["Bg"], arr["C"],
                   tuple(meta["output_names"]), arr["V"], arr["W"], arr["eigenvalues"], modes,
                   arr.get("D"), arr.get("Dg"), meta["biorthonormality_error"],
                   meta["biorthonormality_final"], meta["eigenvalue_error"], arr["Phi"],
                   arr["Psi"], meta["selection"], arr.get("D3"), arr.get("Theta"), arr.get("C2"))


# --------------------------------------------------------------------------------------
# eigen-solution
# --------------------------------------------------------------------------------------
def _filter_states(lin: LinearModel, rtol: float = 1e-9) -> np.ndarray:
    """Indices of pure input-filter states (gust states): their rows of A and E hold only
    the diagonal (off-diagonal entries below ``rtol`` of the row's largest, which removes
    round-off of the trimmed gust states) and they are driven by the gust."""
    A = sp.csr_matrix(lin.A)
    E = sp.csr_matrix(lin.E)
    bg = np.asarray(abs(lin.Bg).sum(axis=1)).ravel()
    out = []
    for i in np.flatnonzero(bg > 0):
        a = A.getrow(i).toarray().ravel()
        e = E.getrow(i).toarray().ravel()
        d = a[i]
        a[i] = 0.0
        ed = e[i]
        e[i] = 0.0
        if d < 0 and ed == 1.0 and np.abs(a).max() <= rtol * abs(d) \
                and np.abs(e).max() <= rtol:
            out.append(i)
    return np.asarray(out, dtype=int)


def _shift_invert_eigs(A: sp.csc_matrix, E: sp.csc_matrix, sigma: complex, k: int
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``k`` eigenpairs of ``(A, E)`` nearest ``sigma`` (right eigenvectors)."""
    n = A.shape[0]
    if sigma.imag == 0:
        sigma = sigma.real
    M = (A - sigma * E).tocsc()
    try:
        lu = spla.splu(M)
    except RuntimeError as exc:  # exactly singular: move the shift a little
        raise ReductionError(f"shift {sigma} is an eigenvalue of the pencil: {exc}") from exc
    dtype = complex if np.iscomplexobj(sigma) else float
    op = spla.LinearOperator((n, n), matvec=lambda v: lu.solve(np.asarray(E @ v, dtype)),
                             dtype=dtype)
    k = min(k, n - 2)
    # a fixed start vector: the same modes (and digits) on every run
    v0 = np.random.default_rng(12345).standard_normal(n).astype(dtype)
    nu, X = spla.eigs(op, k=k, which="LM", tol=1e-12, maxiter=20 * n, v0=v0)
    lam = sigma + 1.0 / nu
    return lam, X


def _refine(A: sp.csc_matrix, E: sp.csc_matrix, lam: complex, x: np.ndarray
            ) -> tuple[complex, np.ndarray, np.ndarray]:
    """Two-sided Rayleigh-quotient iteration: refined eigenvalue, right and left
    eigenvectors of the pencil ``(A, E)`` (the shift is kept a hair away from the current
    estimate so that the factorisation stays regular)."""
    x = np.asarray(x, complex)
    rng = np.random.default_rng(0)
    y = E @ x + 1e-3 * np.linalg.norm(x) * (rng.standard_normal(x.size)
                                           + 1j * rng.standard_normal(x.size))
    for _ in range(2):
        mu = lam + 1e-10 * max(abs(lam), 1.0) * (1 + 1j)
        lu = spla.splu((A - mu * E).astype(complex).tocsc())
        for _ in range(2):
            x = lu.solve(np.asarray(E @ x, complex))
            x /= np.linalg.norm(x)
            y = lu.solve(np.asarray(E.conj().T @ y, complex), trans="H")
            y /= np.linalg.norm(y)
        lam = complex((y.conj() @ (A @ x)) / (y.conj() @ (E @ x)))
    return lam, x, y


def _refine_real(A: sp.csc_matrix, E: sp.csc_matrix, lam: complex, x: np.ndarray
                 ) -> tuple[complex, np.ndarray, np.ndarray]:
    """:func:`_refine` for a real eigenvalue, in real arithmetic: real shift, real
    vectors, and the Rayleigh quotient of the real vectors."""
    lam = float(np.real(lam))
    x = np.real(np.asarray(x) * np.exp(-1j * np.angle(x[np.argmax(np.abs(x))])))
    y = np.asarray(E @ x, float) + 1e-3 * np.linalg.norm(x) * \
        np.random.default_rng(0).standard_normal(x.size)
    for _ in range(2):
        lu = spla.splu((A - (lam + 1e-10 * max(abs(lam), 1.0)) * E).tocsc())
        for _ in range(2):
            x = lu.solve(np.asarray(E @ x, float))
            x /= np.linalg.norm(x)
            y = lu.solve(np.asarray(E.T @ y, float), trans="T")
            y /= np.linalg.norm(y)
        lam = float((y @ (A @ x)) / (y @ (E @ x)))
    return complex(lam, 0.0), x, y


def _residual(A, E, lam, x) -> float:
    """Backward error of an eigenpair: ``|A x - lam E x| / ((|A| + |lam| |E|) |x|)``
    (1-norms of the matrices), the attainable accuracy scale."""
    r = A @ x - lam * (E @ x)
    scale = (spla.norm(A, 1) + abs(lam) * spla.norm(E, 1)) * np.linalg.norm(x)
    return float(np.linalg.norm(r) / (scale + 1e-300))


def _add_unique(found: list, lam: complex, x: np.ndarray) -> None:
    """Append an eigenpair unless it is already there (found again from another shift:
    same eigenvalue to 1e-6 and parallel eigenvector)."""
    for lf, xf in found:
        if abs(lf - lam) <= 1e-6 * abs(lam) and \
                abs(np.vdot(xf, x)) >= 0.99 * np.linalg.norm(xf) * np.linalg.norm(x):
            return
    found.append((lam, x))


def _oscillatory_modes(A, E, n_wanted: int, band: tuple[float, float], k_shift: int,
                       max_shifts: int = 40) -> tuple[list[tuple[complex, np.ndarray]], float]:
    """Oscillatory eigenpairs (Im > 0) with frequency in ``band``, by shift-invert Arnoldi at
    shifts on the imaginary axis. Each shift finds the ``k_shift`` eigenvalues nearest it,
    i.e. every eigenvalue inside a disc; the next shift goes to the disc's upper edge.
    Stops when ``n_wanted`` modes lie below the covered frequency (or the band ends).
    Returns the pairs sorted by frequency and the covered frequency [rad/s]."""
    w_lo, w_hi = band
    found: list[tuple[complex, np.ndarray]] = []
    w = max(w_lo, 0.0)
    covered = w
    for _ in range(max_shifts):
        sigma = complex(-1e-3 * max(w, 1.0), w)  # off the axis: never exactly an eigenvalue
        lam, X = _shift_invert_eigs(A, E, sigma, k_shift)
        r = np.abs(lam - sigma).max()
        for lj, xj in zip(lam, X.T, strict=True):
            if lj.imag > 1e-5 * abs(lj) and w_lo <= lj.imag <= w_hi:
                _add_unique(found, lj, xj)
        covered = w + r * 0.999
        below = [v[0].imag for v in found if v[0].imag <= covered]
        if len(below) >= n_wanted or covered >= w_hi:
            break
        w = covered
    else:
        raise ReductionError(f"found {len(found)} of {n_wanted} oscillatory modes in "
                             f"{max_shifts} shifts up to {covered:.4g} rad/s; widen k_shift")
    modes = sorted((v for v in found if v[0].imag <= covered), key=lambda v: v[0].imag)
    return modes, covered


def _real_modes(A, E, k: int, radius: float = 0.0, max_shifts: int = 40
                ) -> list[tuple[complex, np.ndarray]]:
    """Real eigenpairs (aerodynamic lag, rigid-body) nearest the origin: the ``k`` nearest,
    and then, by shifts walking down the negative real axis, every one with
    ``|lambda| <= radius`` (a fine mesh has many nearly equal strip lags near the origin,
    which would otherwise crowd the coupled lag modes out of a fixed-size search)."""
    out: list[tuple[complex, np.ndarray]] = []
    x = 0.0
    for _ in range(max_shifts):
        sigma = complex(-max(x, 1e-6), 0.0)
        lam, X = _shift_invert_eigs(A, E, sigma, k)
        keep = np.abs(lam.imag) <= 1e-8 * np.maximum(np.abs(lam), 1e-12)
        for i in np.flatnonzero(keep):
            li = complex(lam[i].real, 0.0)
            if not any(abs(li - o[0]) <= 1e-9 * max(abs(li), 1e-12) for o in out):
                out.append((li, np.real(X[:, i])))
        # the disc's edge; a minimum step keeps an exactly degenerate cluster larger than k
        # (identical strips) from stalling the walk
        x = x + max(0.999 * float(np.abs(lam - sigma).max()), 1e-3 * max(x, 1e-3))
        if x >= radius:
            return out
    raise ReductionError(f"real-mode search reached {x:.4g} 1/s of {radius:.4g} in "
                         f"{max_shifts} shifts; widen k_shift")


# --------------------------------------------------------------------------------------
def reduce(lin: LinearModel, *, n_structural: int = 5, n_gust: int | None = None,
           n_aero: int | None = None,
           band: tuple[float, float] | None = None, gust_shape: np.ndarray | None = None,
           targets: Sequence[complex] = (), select: str = "frequency",
           cluster_rtol: float = 0.05, k_shift: int | None = None,
           quadratic: bool = False, cubic: bool = False, model=None) -> ReducedModel:
    """Eigenvector-projection ROM of a linear model.

    Parameters
    ----------
    lin : LinearModel
        Descriptor model (``E``, ``A``, input and output matrices).
    n_structural : int
        Oscillatory modes (conjugate pairs) to retain (>= 0).
    n_gust : int, optional
        Gust (Kuessner) modes to retain (>= 0), largest participation first. Default:
        every gust cluster whose participation is at least 1e-3 of the largest (one per
        Kuessner term on a constant-chord wing).
    n_aero : int, optional
        Real non-gust modes to retain (>= 0), largest participation first. Default: those
        whose participation is at least 5e-3 of the largest participation of any retained
        oscillatory or real mode (aerodynamically overdamped bending of a flexible wing
        becomes a pair of real modes that carry most of the low-frequency response).
    band : (float, float), optional
        Frequency band of the oscillatory modes [rad/s]; default ``(0, inf)``.
    gust_shape : ndarray (n_strips,), optional
        Gust weight of each strip for the gust mode combination and the participation
        (default: a uniform gust, 1 on every strip).
    targets : sequence of complex
        Extra modes: the eigenvalue nearest each target [1/s] is added.
    select : {"frequency", "participation"}
        Ranking of the oscillatory modes in the band.
    cluster_rtol : float
        Gust eigenvalues within this relative distance form one cluster (0 < . < 1).
    k_shift : int, optional
        Eigenvalues per shift-invert solve (default ``max(40, 6 n_structural)``).
    quadratic : bool
        Compute the quadratic terms ``D`` (and ``Dg``); needs ``model``.
    cubic : bool
        Also compute the second-order manifold ``Theta`` and the cubic terms ``D3``; needs
        ``model``. Costs ``m(m+1)/2`` sparse factorisations and ``~m^3/2`` directional
        derivative evaluations.
    model : CoupledModel, optional
        The nonlinear model ``lin`` was built from (for ``quadratic``).

    Raises
    ------
    ValueError
        Bad arguments.
    ReductionError
        Eigen-solve failure, too few modes, or an ill-conditioned basis.
    """
    for name, v in (("n_structural", n_structural), ("n_gust", 0 if n_gust is None else n_gust),
                    ("n_aero", 0 if n_aero is None else n_aero)):
        if not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name}: number of modes must be an integer >= 0, got {v!r}")
    if select not in ("frequency", "participation"):
        raise ValueError(f"select: must be 'frequency' or 'participation', got {select!r}")
    if not 0 < cluster_rtol < 1:
        raise ValueError(f"cluster_rtol: relative tolerance must be in (0, 1), got "
                         f"{cluster_rtol}")
    band = (0.0, np.inf) if band is None else (float(band[0]), float(band[1]))
    if not (0 <= band[0] < band[1]):
        raise ValueError(f"band: needs 0 <= low < high [rad/s], got {band}")
    if select == "participation" and np.isinf(band[1]):
        raise ValueError("band: ranking by participation needs a finite band [rad/s]")
    if (quadratic or cubic) and model is None:
        raise ValueError("model: the quadratic and cubic terms need the nonlinear model "
                         "(reduce(..., quadratic=True, model=coupled_model))")
    ns_strip = lin.Bg.shape[1]
    g = np.ones(ns_strip) if gust_shape is None else np.asarray(gust_shape, dtype=float)
    if g.shape != (ns_strip,) or not np.all(np.isfinite(g)):
        raise ValueError(f"gust_shape: needs {ns_strip} finite weights (one per strip)")
    auto_gust, auto_aero = n_gust is None, n_aero is None
    if auto_gust:
        n_gust = 1 if _filter_states(lin).size else 0
    if auto_aero:
        n_aero = 1
    if n_structural + n_gust + n_aero + len(targets) == 0:
        raise ValueError("n_structural, n_gust, n_aero, targets: select at least one mode")

    n = lin.n
    A = sp.csc_matrix(lin.A)
    E = sp.csc_matrix(lin.E)
    kf = _filter_states(lin)
    ky = np.setdiff1d(np.arange(n), kf)
    Ayy, Eyy = A[ky][:, ky].tocsc(), E[ky][:, ky].tocsc()
    Ayk, Eyk = A[ky][:, kf].tocsc(), E[ky][:, kf].tocsc()
    lam_k = A.diagonal()[kf]

    bg = np.asarray(lin.Bg @ g).ravel()
    b_in = [bg] + [np.asarray(B[:, j].toarray()).ravel() for B in (lin.Bc,)
                   for j in range(B.shape[1])]
    c_out = np.asarray(lin.C[0], dtype=float)

    def embed(xy: np.ndarray, xk: np.ndarray | None = None) -> np.ndarray:
        x = np.zeros(n, dtype=complex)
        x[ky] = xy
        if xk is not None:
            x[kf] = xk
        return x

    def left_full(lam: complex, py: np.ndarray) -> np.ndarray:
        # gust-state part of a non-gust left eigenvector, in closed form
        r = np.asarray((Ayk - lam * Eyk).T @ py.conj()).ravel()
        return embed(py, np.conj(r / (lam - lam_k)))

    def participation(lam: complex, phi: np.ndarray, psi: np.ndarray) -> float:
        nrm = psi.conj() @ (E @ phi)
        return float(sum(abs(c_out @ phi) * abs(psi.conj() @ b) for b in b_in)
                     / abs(nrm) / max(abs(lam), 1e-12))

    picked: list[tuple[ModeInfo, np.ndarray, np.ndarray]] = []  # (info, phi, psi)
    k_shift = max(40, 6 * n_structural) if k_shift is None else int(k_shift)

    # --- oscillatory modes
    covered = 0.0
    if n_structural:
        osc, covered = _oscillatory_modes(Ayy, Eyy, n_structural if select == "frequency"
                                          else 10**9, band, k_shift)
        cand = []
        for lam, xy in osc:
            lam, xy, py = _refine(Ayy, Eyy, lam, xy)
            if lam.imag < 0:  # keep the upper half-plane member of the pair
                lam, xy, py = lam.conjugate(), xy.conj(), py.conj()
            # a canonical phase (largest component real and positive): the real basis of a
            # pair is otherwise rotated by whatever phase the eigen-solver returned, and
            # with it the ROM's coordinates and coefficients (on another machine too)
            xy = xy * (abs(xy[np.argmax(np.abs(xy))]) / xy[np.argmax(np.abs(xy))])
            phi, psi = embed(xy), left_full(lam, py)
            cand.append((ModeInfo("structural", complex(lam), participation(lam, phi, psi),
                                  real_states=2), phi, psi))
        # one entry per refined eigenpair: shifts that find the same mode return different
        # (unrefined) vectors, and a near-neutral mode (a phugoid) can be found twice
        uniq: list = []
        for c in cand:
            lam_c, phi_c = c[0].eigenvalue, c[1]
            if not any(abs(lam_c - u[0].eigenvalue) <= 1e-8 * max(abs(lam_c), 1e-12)
                       and abs(np.vdot(u[1], phi_c)) >= 0.99 * np.linalg.norm(u[1])
                       * np.linalg.norm(phi_c) for u in uniq):
                uniq.append(c)
        cand = uniq
        if select == "participation":
            cand.sort(key=lambda c: -c[0].participation)
        if len(cand) < n_structural:
            raise ReductionError(f"only {len(cand)} oscillatory modes in the band {band} "
                                 f"rad/s (asked for {n_structural})")
        picked += cand[:n_structural]

    # --- real non-gust modes
    if n_aero:
        cand = []
        # search radius: the gust filters' fastest lag (the aerodynamic time scales)
        radius = float(np.abs(lam_k).max()) if lam_k.size else 0.0
        for lam, xy in _real_modes(Ayy, Eyy, max(k_shift, 4 * n_aero), radius):
            if any(abs(lam - c[0].eigenvalue) <= 1e-6 * abs(lam) for c in cand):
                continue  # found twice (a degenerate real eigenvalue keeps one vector)
            lam, xy, py = _refine_real(Ayy, Eyy, lam, xy)
            phi, psi = embed(xy), left_full(lam, py)
            cand.append((ModeInfo("aero", lam, participation(lam, phi, psi)), phi, psi))
        cand.sort(key=lambda c: -c[0].participation)
        if auto_aero:
            top = max([c[0].participation for c in cand[:1] + picked])
            n_aero = sum(c[0].participation >= 5e-3 * top for c in cand)
        if len(cand) < n_aero:
            raise ReductionError(f"only {len(cand)} real non-gust modes found near 0 "
                                 f"(asked for {n_aero})")
        picked += cand[:n_aero]

    # --- gust modes: clusters of the filter eigenvalues, input-driven combination
    if n_gust:
        if kf.size == 0:
            raise ReductionError("n_gust: the model has no gust-filter states (Kuessner "
                                 "rows decoupled from the other states)")
        cb = bg[kf]  # input weight of each gust state
        order = np.argsort(lam_k)
        clusters: list[list[int]] = []
        for i in order:
            if clusters and abs(lam_k[i] - lam_k[clusters[-1][0]]) <= \
                    cluster_rtol * abs(lam_k[clusters[-1][0]]):
                clusters[-1].append(i)
            else:
                clusters.append([i])
        cand = []
        for cl in clusters:
            w = np.zeros(kf.size)
            w[cl] = cb[cl]
            if not np.any(w):
                continue
            rep = cl[int(np.argmax(np.abs(cb[cl])))]
            lam = complex(lam_k[rep])
            rhs = -(Ayk - lam.real * Eyk) @ w
            xy = spla.spsolve((Ayy - lam.real * Eyy).tocsc(), rhs)
            nw = np.linalg.norm(w)
            phi = embed(xy / nw, w / nw)
            psi = embed(np.zeros(ky.size), w / nw)
            spread = float(np.ptp(lam_k[cl]) / np.abs(lam_k[cl]).max())
            cand.append((ModeInfo("gust", lam, participation(lam, phi, psi), len(cl), spread),
                         phi, psi))
        cand.sort(key=lambda c: -c[0].participation)
        if auto_gust:
            n_gust = sum(c[0].participation >= 1e-3 * cand[0][0].participation for c in cand)
        if len(cand) < n_gust:
            raise ReductionError(f"only {len(cand)} gust-mode clusters (asked for {n_gust}; "
                                 f"lower cluster_rtol to split clusters)")
        picked += cand[:n_gust]

    # --- explicit targets
    for tgt in targets:
        lam, X = _shift_invert_eigs(Ayy, Eyy, complex(tgt) + 1e-9, 6)
        j = int(np.argmin(np.abs(lam - tgt)))
        lam_t, xy, py = _refine(Ayy, Eyy, complex(lam[j]), X[:, j])
        if lam_t.imag < 0:
            lam_t, xy, py = lam_t.conjugate(), xy.conj(), py.conj()
        rs = 2 if abs(lam_t.imag) > 1e-5 * abs(lam_t) else 1
        if rs == 1:
            lam_t, xy, py = _refine_real(Ayy, Eyy, lam_t, xy)
        if any(abs(lam_t - mi.eigenvalue) <= 1e-6 * max(abs(lam_t), 1e-12)
               for mi, _, _ in picked):
            continue  # already retained (e.g. a rigid-body mode that also participates)
        phi, psi = embed(xy), left_full(lam_t, py)
        picked.append((ModeInfo("target", lam_t, participation(lam_t, phi, psi),
                                real_states=rs), phi, psi))

    # eigen-residual check of every retained vector (gust clusters excluded: combination)
    for info, phi, _ in picked:
        if info.kind != "gust" or info.cluster_spread == 0.0:
            res = _residual(A, E, info.eigenvalue, phi)
            if res > 1e-12:
                raise ReductionError(f"eigenvector of {info.eigenvalue:.6g} has relative "
                                     f"residual {res:.2e} (eigen-solve not converged)")

    # --- normalise psi^H E phi = 1 and measure the biorthonormality of the complex basis
    Phi = np.column_stack([p for _, p, _ in picked])
    Psi = np.column_stack([q for _, _, q in picked])
    d = np.einsum("ij,ij->j", Psi.conj(), E @ Phi)
    if np.any(np.abs(d) < 1e-14 * np.linalg.norm(Phi, axis=0) * np.linalg.norm(Psi, axis=0)):
        raise ReductionError("a left and right eigenvector are orthogonal in E (defective "
                             "eigenvalue); cannot biorthonormalise")
    Psi = Psi / d.conj()
    full_phi = np.hstack([Phi, Phi[:, [i for i, (mi, _, _) in enumerate(picked)
                                       if mi.real_states == 2]].conj()])
    full_psi = np.hstack([Psi, Psi[:, [i for i, (mi, _, _) in enumerate(picked)
                                       if mi.real_states == 2]].conj()])
    G = full_psi.conj().T @ (E @ full_phi)
    bio_err = float(np.abs(G - np.eye(G.shape[0])).max())
    cond = np.linalg.cond(G)
    if not np.isfinite(cond) or cond > 1e8:
        sel = ", ".join(f"{mi.kind} {mi.eigenvalue.real:.5g}{mi.eigenvalue.imag:+.5g}i"
                        for mi, _, _ in picked)
        raise ReductionError(f"the reduced basis is ill-conditioned (cond(Psi^H E Phi) = "
                             f"{cond:.3g}): two selected modes are (nearly) the same; "
                             f"selected: {sel}")
    # oblique correction: Psi^H E Phi = I to round-off (keeps the conjugate structure)
    Psi = (full_psi @ np.linalg.inv(G).conj().T)[:, : len(picked)]
    full_psi = np.hstack([Psi, Psi[:, [i for i, (mi, _, _) in enumerate(picked)
                                       if mi.real_states == 2]].conj()])
    bio_final = float(np.abs(full_psi.conj().T @ (E @ full_phi) - np.eye(G.shape[0])).max())

    # --- real form
    Vc, Wc, lam_list = [], [], []
    for (info, _, _), phi, psi in zip(picked, Phi.T, Psi.T, strict=True):
        if info.real_states == 2:
            Vc += [2 * phi.real, -2 * phi.imag]
            Wc += [psi.real, -psi.imag]
            lam_list += [info.eigenvalue, info.eigenvalue.conjugate()]
        else:
            Vc.append(phi.real)
            Wc.append(psi.real)
            lam_list.append(complex(info.eigenvalue.real, 0))
    V = np.column_stack(Vc)
    W = np.column_stack(Wc)
    W = W @ np.linalg.inv(W.T @ (E @ V)).T  # removes the last round-off: W^T E V = I
    Ar = W.T @ (A @ V)
    proj = {k: W.T @ np.asarray(getattr(lin, k).toarray()) for k in ("Bc", "Bc1", "Bc2", "Bg")}
    Cr = np.asarray(lin.C) @ V
    ev = np.linalg.eigvals(Ar)
    lam_sel = np.asarray(lam_list)
    ev_err = 0.0
    for lm in lam_sel:
        ev_err = max(ev_err, float(np.min(np.abs(ev - lm)) / abs(lm)))

    selection = {
        "n_structural": int(n_structural), "n_gust": int(n_gust), "n_gust_auto": auto_gust,
        "n_aero": int(n_aero), "n_aero_auto": auto_aero,
        "band_rad_s": [band[0], None if np.isinf(band[1]) else band[1]],
        "covered_rad_s": covered, "select": select, "cluster_rtol": cluster_rtol,
        "targets": [[complex(t).real, complex(t).imag] for t in targets],
        "gust_shape": "uniform" if gust_shape is None else "user",
        "gust_states": int(kf.size), "participation_output": lin.output_names[0],
        "criteria": "structural: oscillatory modes in the band by " + select
                    + "; gust and aero: largest steady output participation "
                      "|c phi| |psi^H b| / |lambda| over the gust and flap inputs",
    }
    D = Dg = D3 = Theta = C2 = None
    if quadratic or cubic:
        fns = _second_derivatives(model, lin, third=cubic)
        D, Dg, H = _quadratic_terms(model, lin, V, W, Ar, proj["Bg"], fns)
        if cubic:
            res: list = []
            D3, Theta = _cubic_terms(model, lin, V, W, Ar, D, H, fns, res)
            # the closest pair sums to truncated eigenvalues: near an internal resonance
            # the second-order manifold (and the cubic ROM) loses accuracy quickly
            selection["resonances"] = res[:5]
            C2 = np.einsum("on,abn->oab", np.asarray(lin.C), Theta)
    return ReducedModel(Ar, proj["Bc"], proj["Bc1"], proj["Bc2"], proj["Bg"], Cr,
                        tuple(lin.output_names), V, W, lam_sel,
                        tuple(p[0] for p in picked), D, Dg, bio_err, bio_final, ev_err, Phi,
                        Psi, selection, D3, Theta, C2)


def _second_derivatives(model, lin: LinearModel, third: bool = False):
    """CasADi functions of the implicit residual ``G(x, xdot, wg)`` of the coupled model at
    the trim's inputs and parameters (``dG/dxdot = E``, ``-dG/dx = A``): ``G`` itself, the
    second directional derivative ``G''[d1, d2]`` along directions ``d = (dx, dxdot)``, the
    mixed derivative ``d/dwg (G'[d1])`` (n_x, n_strips) and, with ``third``, the third
    directional derivative ``G'''[d1, d2, d3]`` (else None). Forward-over-forward AD of the
    SX graph: each evaluation costs a few residual evaluations, no Hessian is formed."""
    import casadi as ca

    tr = lin.trim
    n, nx = model.n_q, model.n_x
    x = ca.SX.sym("x", nx)
    xd = ca.SX.sym("xd", nx)
    wg = ca.SX.sym("wg", model.n_strips)
    env = model.beam.env(gravity=tr.gravity)
    ode, alg = model.dae(x, xd[n:2 * n], tr.u, wg, tr.params, tr.qr, env)
    G = ca.vertcat(xd[:n] - ode[:n], alg, xd[2 * n:] - ode[2 * n:])
    zv = ca.vertcat(x, xd)
    d1, d2, d3 = (ca.SX.sym(f"d{i}", 2 * nx) for i in (1, 2, 3))
    g1 = ca.jtimes(G, zv, d1)
    g2 = ca.jtimes(g1, zv, d2)
    fG = ca.Function("G", [x, xd, wg], [G])
    f2 = ca.Function("G2", [x, xd, wg, d1, d2], [g2])
    fw = ca.Function("G1w", [x, xd, wg, d1], [ca.jacobian(g1, wg)])
    f3 = (ca.Function("G3", [x, xd, wg, d1, d2, d3], [ca.jtimes(g2, zv, d3)]) if third
          else None)
    return fG, f2, fw, f3


def _batched(f, n_calls: int, *args) -> np.ndarray:
    """``f`` evaluated on ``n_calls`` column-stacked argument sets, (n_out, n_calls)."""
    return np.asarray(f.map(n_calls)(*args))


def _quadratic_terms(model, lin: LinearModel, V: np.ndarray, W: np.ndarray, Ar: np.ndarray,
                     Bg: np.ndarray, fns=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Second-order terms along ``x = x_0 + V eta``, ``xdot = V (A_r eta + B_g w)``:

    ``D_kij = -1/2 W^T G''[v_i, v_j]`` with ``v_i = (V e_i, V A_r e_i)``, and the
    state-gust terms ``Dg_kil = -W^T (d/dw_l G'[v_i] + G''[v_i, (0, V B_g e_l)])``: the
    gust acts along the rotating section normal, and the gust-driven accelerations meet
    the configuration-dependent mass matrix. Also returns the full-order vectors
    ``H[i, j] = G''[v_i, v_j]`` (m, m, n_x) for the cubic terms."""
    _, f2, fw, _ = _second_derivatives(model, lin) if fns is None else fns
    nx, m = V.shape
    ns = model.n_strips
    x0 = lin.trim.x
    zero = np.zeros_like(x0)
    w0 = np.zeros(ns)
    dirs = np.vstack([V, V @ Ar])  # (2 n_x, m)
    vel = np.vstack([np.zeros_like(V), V])  # (0, V e_j): velocity-only directions
    iu, ju = np.triu_indices(m)
    Hc = _batched(f2, iu.size, x0, zero, w0, dirs[:, iu], dirs[:, ju])  # (n_x, m(m+1)/2)
    H = np.zeros((m, m, nx))
    H[iu, ju] = Hc.T
    H[ju, iu] = Hc.T
    D = -0.5 * np.einsum("nk,ijn->kij", W, H)
    Dg = np.zeros((m, m, ns))
    ii, jj = np.repeat(np.arange(m), m), np.tile(np.arange(m), m)
    Hv = W.T @ _batched(f2, ii.size, x0, zero, w0, dirs[:, ii], vel[:, jj])  # (m, m m)
    for i in range(m):
        Dg[:, i, :] = -(W.T @ np.asarray(fw(x0, zero, w0, dirs[:, i]))
                        + Hv[:, i * m:(i + 1) * m] @ Bg)
    if not (np.all(np.isfinite(D)) and np.all(np.isfinite(Dg))):
        raise ReductionError("non-finite quadratic coefficients")
    return D, Dg, H


def _nearest_truncated(lu, E, s: complex, excluded: np.ndarray, n_vec: int = 3
                       ) -> complex | None:
    """Eigenvalue of the full pencil nearest to ``s`` that is not in ``excluded``, from the
    factorisation ``lu`` of ``s E - A`` (shift-invert Arnoldi on ``(s E - A)^-1 E``)."""
    n = E.shape[0]
    op = spla.LinearOperator((n, n), matvec=lambda v: lu.solve(np.asarray(E @ v)),
                             dtype=complex)
    try:
        nu = spla.eigs(op, k=min(n_vec, n - 2), which="LM", return_eigenvectors=False,
                       v0=np.ones(n, dtype=complex), maxiter=2000, tol=1e-8)
    except spla.ArpackNoConvergence as exc:
        nu = exc.eigenvalues
    mu = s - 1.0 / nu[np.abs(nu) > 0]  # (s E - A)^-1 E x = x / (s - mu)
    keep = [m for m in mu
            if np.min(np.abs(excluded - m)) > 1e-6 * max(abs(m), 1.0)]
    return min(keep, key=lambda m: abs(m - s)) if keep else None


def _manifold(lin: LinearModel, V: np.ndarray, W: np.ndarray, Ar: np.ndarray,
              H: np.ndarray, resonances: list | None = None) -> np.ndarray:
    """Second-order invariant-manifold correction ``Theta`` (m, m, n_x), real, symmetric:
    ``x = x_0 + V eta + 1/2 Theta(eta, eta)``.

    The quadratic forcing ``-P G''[v_i, v_j]`` (``P = I - E V W^T`` removes the retained
    modes) drives the truncated modes. In the complex modal coordinates of ``A_r``
    (``eta = Q z``) the manifold terms decouple, ``((lam_i + lam_j) E - A) theta_ij =
    -P g_ij``, one sparse solve each. ``W^T E Theta = 0``: the reduced coordinates stay
    ``eta = W^T E (x - x_0)``. A pair sum near a truncated eigenvalue (internal resonance)
    amplifies ``theta_ij``; with a list ``resonances``, the nearest truncated eigenvalue of
    every pair sum is appended to it (closest first)."""
    E, A = sp.csc_matrix(lin.E), sp.csc_matrix(lin.A)
    nx, m = V.shape
    lam, Q = np.linalg.eig(Ar)
    # retained modes and the gust filters (no state-quadratic forcing reaches them)
    excluded = np.concatenate([lam, A.diagonal()[_filter_states(lin)]])
    T = np.linalg.inv(Q)
    g = np.einsum("ai,bj,abn->ijn", Q, Q, H)
    theta = np.zeros((m, m, nx), dtype=complex)
    for i in range(m):
        for j in range(i, m):
            Pg = g[i, j] - E @ (V @ (W.T @ g[i, j]))
            try:
                lu = spla.splu(((lam[i] + lam[j]) * E - A).tocsc())
            except RuntimeError as exc:
                raise ReductionError(f"cubic: the pair sum {lam[i] + lam[j]:.6g} of retained "
                                     f"eigenvalues is an eigenvalue of the full model "
                                     f"(internal resonance): {exc}") from exc
            theta[i, j] = theta[j, i] = -lu.solve(Pg)
            if resonances is not None and lam[i].imag >= 0 and lam[j].imag >= -1e-12:
                ssum = complex(lam[i] + lam[j])
                mu = _nearest_truncated(lu, E, ssum, excluded)
                if mu is not None:
                    resonances.append({
                        "pair_eigenvalues": [[lam[i].real, lam[i].imag],
                                             [lam[j].real, lam[j].imag]],
                        "pair_sum": [ssum.real, ssum.imag],
                        "nearest_truncated": [mu.real, mu.imag],
                        "relative_distance": abs(mu - ssum) / max(abs(ssum), 1e-12)})
    if resonances is not None:
        resonances.sort(key=lambda r: r["relative_distance"])
    Th = np.einsum("ijn,ia,jb->abn", theta, T, T)
    scale = max(float(np.abs(Th.real).max()), 1e-300)
    if not np.all(np.isfinite(Th)) or float(np.abs(Th.imag).max()) > 1e-6 * scale:
        raise ReductionError(f"cubic: the manifold correction is not real (imag/real = "
                             f"{float(np.abs(Th.imag).max()) / scale:.2e}); the retained "
                             f"modes do not come in complete conjugate pairs")
    Th = Th.real
    # the solves leave a retained component of the order of the eigenvectors' accuracy
    # (~1e-5 relative on a stiff beam); remove it so that W^T E Theta = 0 holds exactly
    WE = np.asarray((E.T @ W).T)
    return Th - np.einsum("nk,kab->abn", V, np.einsum("kn,abn->kab", WE, Th))


def _triples(m: int) -> np.ndarray:
    """The index triples ``a <= b <= c`` of the distinct cubic monomials, (n, 3)."""
    return np.array([(a, b, c) for a in range(m) for b in range(a, m) for c in range(b, m)])


def _cubic_terms(model, lin: LinearModel, V: np.ndarray, W: np.ndarray, Ar: np.ndarray,
                 D: np.ndarray, H: np.ndarray, fns, resonances: list | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Cubic coefficients ``D3[k, a, b, c]`` (symmetric in ``a, b, c``) and the manifold
    ``Theta`` (m, m, n_x) of the graph-style expansion (see the module docstring):

    ``D3(eta^3) = -W^T (G''[d_1, d_2] + 1/6 G'''[d_1, d_1, d_1])`` with
    ``d_1 = (V eta, V A_r eta)`` and ``d_2 = (1/2 Theta(eta, eta), V D(eta, eta) +
    Theta(A_r eta, eta))``."""
    import itertools

    _, f2, _, f3 = fns
    nx, m = V.shape
    x0 = lin.trim.x
    zero = np.zeros_like(x0)
    w0 = np.zeros(model.n_strips)
    Th = _manifold(lin, V, W, Ar, H, resonances)
    dirs = np.vstack([V, V @ Ar])
    ThA = np.einsum("abn,ac->bcn", Th, Ar)
    d2 = np.concatenate([0.5 * Th, np.einsum("nk,kbc->bcn", V, D)
                         + 0.5 * (ThA + ThA.transpose(1, 0, 2))], axis=2)  # (m, m, 2 n_x)
    iu, ju = np.triu_indices(m)
    aa = np.repeat(np.arange(m), iu.size)
    pp = np.tile(np.arange(iu.size), m)
    P2 = -(W.T @ _batched(f2, aa.size, x0, zero, w0, dirs[:, aa],
                          d2[iu[pp], ju[pp]].T))  # (m, m n_pairs)
    D3 = np.zeros((m, m, m, m))
    for col in range(aa.size):
        a, b, c = aa[col], iu[pp[col]], ju[pp[col]]
        D3[:, a, b, c] += P2[:, col]
        if b != c:  # d_2(eta, eta) holds eta_b eta_c twice
            D3[:, a, c, b] += P2[:, col]
    tri = _triples(m)
    P3 = -(W.T @ _batched(f3, len(tri), x0, zero, w0, dirs[:, tri[:, 0]], dirs[:, tri[:, 1]],
                          dirs[:, tri[:, 2]])) / 6.0
    for col, abc in enumerate(tri):
        for p in set(itertools.permutations(abc)):
            D3[(slice(None), *p)] += P3[:, col]
    # only the symmetric part meets eta_a eta_b eta_c
    D3 = sum(D3.transpose(0, *p) for p in itertools.permutations((1, 2, 3))) / 6.0
    if not np.all(np.isfinite(D3)):
        raise ReductionError("non-finite cubic coefficients")
    return D3, Th


def full_frf(lin: LinearModel, omega: np.ndarray,
             b: np.ndarray | Callable[[complex], np.ndarray]) -> np.ndarray:
    """Output frequency response of the full descriptor model,
    ``C (j w E - A)^-1 b(j w)`` by one sparse LU per frequency, shape (n_omega, n_out)."""
    A = sp.csc_matrix(lin.A)
    E = sp.csc_matrix(lin.E)
    out = []
    for w in np.asarray(omega, dtype=float):
        s = 1j * w
        bb = b(s) if callable(b) else b
        x = spla.spsolve((s * E - A).tocsc().astype(complex), np.asarray(bb, complex))
        out.append(np.asarray(lin.C) @ x)
    return np.array(out)


def full_flap_input(lin: LinearModel, surface: int = 0) -> Callable[[complex], np.ndarray]:
    """``s -> Bc + s Bc1 + s^2 Bc2`` of one surface of the full model (n_x,)."""
    cols = [np.asarray(B[:, surface].toarray()).ravel() for B in (lin.Bc, lin.Bc1, lin.Bc2)]
    return lambda s: cols[0] + s * cols[1] + s * s * cols[2]
