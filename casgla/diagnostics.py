"""Checks that a result is what it claims to be: stability of an equilibrium, growth of a
time response, validity of the strip theory at the angles of attack reached.

Every check returns a frozen dataclass whose ``warnings`` tuple holds one plain sentence
per problem found (empty when there is none); the command line prints them and writes them
to the JSON (``"warnings"``), and any stage can call the checks. ``as_dict()`` gives a
JSON-ready record.

* :func:`equilibrium_stability` — the rightmost eigenvalues of the pencil ``(A, E)`` of a
  :class:`casgla.linearise.LinearModel`, each with its own round-off bound
  ``sqrt(n) eps kappa (|A| + |lambda| |E|)`` of the equilibrated pencil (rows and columns
  scaled to unit largest entries, Ruiz iteration; ``kappa`` the eigenvalue's condition
  number from its left and right eigenvectors): an eigenvalue is unstable only when its
  real part exceeds that bound. The stiff axial and shear modes of a beam (|lambda| ~ 1e6
  rad/s, |A| ~ 1e10) carry round-off real parts of order 1e-4 to 1 that are not
  instabilities; their bounds are 1 to 60 1/s, while a flutter mode of the Patil wing at
  13 rad/s has a bound of 8e-5 1/s and the UAV's spiral mode (+0.0148 1/s) one of 3e-8.
  Without the equilibration the stiff rows' norm (1e9) swamped the spiral's bound (9 1/s).
* :func:`response_growth` — exponential fit of the envelope of the late part of a signal.
* :func:`strip_incidence` — angle of attack of every strip, ``atan2(Vn + wg, Ut)`` from the
  strip kinematics, against the attached-flow range :data:`ATTACHED_FLOW_LIMIT`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["ATTACHED_FLOW_LIMIT", "StabilityCheck", "GrowthCheck", "IncidenceCheck",
           "equilibrium_stability", "response_growth", "strip_incidence", "all_warnings"]

#: Largest strip angle of attack of attached flow [rad] (12 deg). Strip theory here has a
#: linear lift curve (Theodorsen, thin aerofoil); real sections stall at 10 to 16 deg
#: (thin aerofoils at the Reynolds numbers of HALE wings at the low end; Abbott & von
#: Doenhoff 1959), so beyond 12 deg the lift is overestimated and the result is not
#: physical.
ATTACHED_FLOW_LIMIT = float(np.deg2rad(12.0))

#: Above this many states the eigenvalues are found by sparse shift-invert near the
#: imaginary axis instead of a dense eigen-solve.
DENSE_MAX = 1200


def _fmt(lam: complex) -> str:
    if abs(lam.imag) <= 1e-12 * max(1.0, abs(lam)):
        return f"{lam.real:.4g} 1/s"
    return f"{lam.real:.4g} +- {abs(lam.imag):.4g}j 1/s"


@dataclass(frozen=True)
class StabilityCheck:
    """Stability of an equilibrium from its linearisation.

    Attributes
    ----------
    eigenvalues : ndarray (k,) complex
        The rightmost eigenvalues examined, by decreasing real part [1/s].
    bounds : ndarray (k,)
        Round-off bound of each eigenvalue's real part [1/s].
    unstable : ndarray (m,) complex
        Eigenvalues whose real part exceeds its bound (one of each conjugate pair) [1/s].
    max_real : float
        Largest real part among the eigenvalues resolved beyond round-off (those whose
        real part is not within its bound of zero) [1/s]; ``-inf`` if none.
    least_damped : complex
        The resolved eigenvalue with that real part [1/s] (nan if none).
    stable : bool
        No eigenvalue in the right half-plane beyond round-off.
    method : str
        ``"dense"`` or ``"sparse"`` (shift-invert on the imaginary axis up to
        ``omega_max``; faster modes not examined).
    omega_max : float
        Frequency band examined by the sparse search [rad/s] (``inf`` for dense).
    what : str
        Name of the equilibrium in the messages.
    warnings : tuple of str
    """

    eigenvalues: np.ndarray
    bounds: np.ndarray
    unstable: np.ndarray
    max_real: float
    least_damped: complex
    stable: bool
    method: str
    omega_max: float
    what: str
    warnings: tuple[str, ...]

    def summary(self) -> str:
        """One line for the printed output."""
        if not self.stable:
            lam = self.unstable[int(np.argmax(self.unstable.real))]
            return (f"{self.what}: UNSTABLE, {self.unstable.size} eigenvalue(s) in the right "
                    f"half-plane, largest {_fmt(lam)} (amplitude doubles every "
                    f"{np.log(2) / lam.real:.3g} s)")
        tail = (f"; least damped {_fmt(self.least_damped)}"
                if np.isfinite(self.least_damped) else "")
        return f"{self.what}: stable ({self.method} eigenvalues{tail})"

    def as_dict(self) -> dict:
        return {"stable": self.stable, "method": self.method,
                "max_real": self.max_real if np.isfinite(self.max_real) else None,
                "least_damped": None if not np.isfinite(self.least_damped) else
                [self.least_damped.real, self.least_damped.imag],
                "unstable_real": self.unstable.real, "unstable_imag": self.unstable.imag,
                "rightmost_real": self.eigenvalues.real, "rightmost_imag": self.eigenvalues.imag,
                "round_off_bound": self.bounds,
                "omega_max": self.omega_max if np.isfinite(self.omega_max) else None,
                "warnings": list(self.warnings)}


def _condition(A: sp.csc_matrix, E: sp.csc_matrix, lam: complex) -> tuple[complex, float]:
    """Refined eigenvalue and its condition number ``|x| |y| / |y^H E x|`` from two steps
    of two-sided inverse iteration at a shift a hair off ``lam``."""
    n = A.shape[0]
    mu = lam + 1e-10 * max(abs(lam), 1.0) * (1 + 1j)
    try:
        lu = spla.splu((A - mu * E).astype(complex).tocsc())
    except RuntimeError:
        return lam, np.inf
    rng = np.random.default_rng(7)
    x = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    y = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    for _ in range(3):
        x = lu.solve(np.asarray(E @ x, complex))
        x /= np.linalg.norm(x)
        y = lu.solve(np.asarray(E.conj().T @ y, complex), trans="H")
        y /= np.linalg.norm(y)
    d = complex(y.conj() @ (E @ x))
    if not np.isfinite(d) or d == 0:
        return lam, np.inf
    lam_r = complex((y.conj() @ (A @ x)) / d)
    if not np.isfinite(lam_r) or abs(lam_r - lam) > 1e-3 * max(abs(lam), 1.0):
        lam_r = lam  # inverse iteration went to a neighbour: keep the solver's value
    return lam_r, 1.0 / abs(d)


def _equilibrate(A: sp.csc_matrix, E: sp.csc_matrix, sweeps: int = 6
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scalings ``dr, dc`` of the pencil: ``(Dr A Dc, Dr E Dc)`` has the
    rows and columns of ``max(|A|, |E|)`` scaled towards a unit largest entry (Ruiz). The
    eigenvalues are the same; the norms are set by the pencil itself rather than by its
    stiffest rows."""
    n = A.shape[0]
    dr, dc = np.ones(n), np.ones(n)
    M = sp.csr_matrix(abs(A).maximum(abs(E)))
    for _ in range(sweeps):
        S = sp.diags(dr) @ M @ sp.diags(dc)
        r = np.sqrt(np.asarray(S.max(axis=1).toarray()).ravel())
        dr /= np.where(r > 0, r, 1.0)
        S = sp.diags(dr) @ M @ sp.diags(dc)
        c = np.sqrt(np.asarray(S.max(axis=0).toarray()).ravel())
        dc /= np.where(c > 0, c, 1.0)
    return dr, dc


def _eigen_dense(A: sp.csc_matrix, E: sp.csc_matrix, dr: np.ndarray, dc: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Every finite eigenvalue of ``(A, E)`` and its condition number in the equilibrated
    pencil ``(Dr A Dc, Dr E Dc)``: ``|Dc^-1 x| |Dr^-1 y|`` with ``y^H E x = 1``."""
    Ed, Ad = E.toarray(), A.toarray()
    Es, As = dr[:, None] * Ed * dc[None, :], dr[:, None] * Ad * dc[None, :]
    # the standard problem E^-1 A where E is well conditioned (5-7 times faster than
    # QZ): on the given pencil or on the equilibrated one
    for M, N, r, c in ((Ed, Ad, 1 / dr, 1 / dc), (Es, As, np.ones_like(dr), np.ones_like(dc))):
        if np.linalg.cond(M, 1) < 1e8:
            w, V = np.linalg.eig(np.linalg.solve(M, N))
            try:  # left vectors of the pencil: rows of V^-1 M^-1 (y^H M x = 1)
                Y = np.linalg.solve(M.T, np.linalg.inv(V).T)
            except np.linalg.LinAlgError:
                Y = np.full_like(V, np.inf)
            kappa = np.linalg.norm(c[:, None] * V, axis=0) * np.linalg.norm(
                r[:, None] * Y, axis=0)
            break
    else:
        w, vl, vr = sl.eig(As, Es, left=True, right=True)
        d = np.abs(np.einsum("ij,ij->j", vl.conj(), Es @ vr))
        with np.errstate(divide="ignore"):
            kappa = np.linalg.norm(vl, axis=0) * np.linalg.norm(vr, axis=0) / d
    ok = np.isfinite(w)
    return w[ok], np.where(np.isfinite(kappa[ok]), kappa[ok], np.inf)


def _eigenvalues_sparse(A: sp.csc_matrix, E: sp.csc_matrix, omega_max: float, k: int
                        ) -> np.ndarray:
    n = A.shape[0]
    shifts = [0.0] + list(np.geomspace(1.0, omega_max, max(2, int(np.ceil(np.log(
        omega_max) / np.log(3.0))) + 1)))
    found: list[complex] = []
    for w in shifts:
        sigma = complex(1e-3 * max(w, 1.0), w)  # right of the axis, never an eigenvalue
        lu = spla.splu((A - sigma * E).astype(complex).tocsc())
        op = spla.LinearOperator((n, n), dtype=complex,
                                 matvec=lambda v, lu=lu: lu.solve(np.asarray(E @ v, complex)))
        v0 = np.random.default_rng(12345).standard_normal(n).astype(complex)
        # a wide Krylov space: the strips' near-equal Wagner/Kuessner lags (a cluster of
        # multiplicity ~ n_strips near the real axis) stall ARPACK with the default ncv;
        # 1e-6 is enough to find them, the condition step refines each one
        kk = min(k, n - 2)
        nu = spla.eigs(op, k=kk, which="LM", tol=1e-6, ncv=min(n - 1, max(4 * kk, 60)),
                       maxiter=20 * n, v0=v0, return_eigenvectors=False)
        found.extend(sigma + 1.0 / nu)
    lam = np.asarray(found)
    lam = lam[np.isfinite(lam)]
    # merge duplicates found from neighbouring shifts; add the conjugates
    lam = np.concatenate([lam, lam.conj()])
    keep: list[complex] = []
    for v in lam[np.argsort(-lam.real)]:
        if all(abs(v - u) > 1e-8 * max(abs(v), 1.0) for u in keep):
            keep.append(v)
    return np.asarray(keep)


def equilibrium_stability(lin, *, what: str = "equilibrium", n_keep: int = 8,
                          dense_max: int = DENSE_MAX, omega_max: float = 1000.0,
                          max_condition: int = 600) -> StabilityCheck:
    """Is the equilibrium of the linear model ``lin`` stable?

    Parameters
    ----------
    lin : LinearModel
        Anything with sparse ``A`` and ``E`` (n, n): ``E dx' = A dx``.
    what : str
        Name of the equilibrium in the messages (e.g. ``"static aeroelastic
        equilibrium at U = 25 m/s"``).
    n_keep : int
        Rightmost eigenvalues reported.
    dense_max : int
        Largest model solved densely; larger ones by sparse shift-invert.
    omega_max : float
        Band of the sparse search [rad/s]: shifts on the imaginary axis from 0 to
        ``omega_max`` (unused by the dense solve, which finds every eigenvalue).
    max_condition : int
        Sparse search: most condition numbers computed (by inverse iteration) for
        eigenvalues left of the axis; those right of it are always examined.

    Returns
    -------
    StabilityCheck
        ``stable`` is False when an eigenvalue's real part exceeds its round-off bound
        ``sqrt(n) eps kappa (|A|_1 + |lambda| |E|_1)`` of the equilibrated pencil (its
        norms and the eigenvalue's condition number ``kappa``); ``warnings`` then says
        so.
    """
    A = sp.csc_matrix(lin.A, dtype=float)
    E = sp.csc_matrix(lin.E, dtype=float)
    n = A.shape[0]
    if A.shape != (n, n) or E.shape != (n, n):
        raise ValueError(f"lin: A and E must be square of one size, got {A.shape}, {E.shape}")
    if not (np.all(np.isfinite(A.data)) and np.all(np.isfinite(E.data))):
        raise ValueError("lin: A or E holds non-finite entries")
    dr, dc = _equilibrate(A, E)
    nA = float(abs(sp.diags(dr) @ A @ sp.diags(dc)).sum(axis=0).max())
    nE = float(abs(sp.diags(dr) @ E @ sp.diags(dc)).sum(axis=0).max())

    def round_off(lr, kappa):
        return np.sqrt(n) * np.finfo(float).eps * kappa * (nA + np.abs(lr) * nE)

    if n <= dense_max:
        method, band = "dense", np.inf
        w, kap = _eigen_dense(A, E, dr, dc)
        pair = w.imag >= 0  # one of each conjugate pair
        lam, bnd = w[pair], round_off(w[pair], kap[pair])
        # the dense solve may go through E^-1 A, whose error grows with cond(E) beyond the
        # pencil's bound: the rightmost eigenvalues (every one that could be unstable and
        # the n_keep reported) are refined on the equilibrated sparse pencil by two-sided
        # inverse iteration, which also gives their condition numbers
        As = sp.csc_matrix(sp.diags(dr) @ A @ sp.diags(dc))
        Es = sp.csc_matrix(sp.diags(dr) @ E @ sp.diags(dc))
        o = np.argsort(-lam.real)
        top = o[: max(2 * n_keep, int(np.sum(lam.real > -bnd)))]
        lam, bnd = lam.copy(), bnd.copy()
        for i in top:
            lr, kappa = _condition(As, Es, complex(lam[i]))
            if np.isfinite(kappa):
                lam[i], bnd[i] = lr, float(round_off(lr, kappa))
    else:
        method, band = "sparse", float(omega_max)
        A = sp.csc_matrix(sp.diags(dr) @ A @ sp.diags(dc))
        E = sp.csc_matrix(sp.diags(dr) @ E @ sp.diags(dc))
        w = _eigenvalues_sparse(A, E, omega_max, 16)
        w = w[np.argsort(-w.real)]
        # condition numbers: of every eigenvalue that could be unstable (Re >= 0), then
        # down the real parts until n_keep are resolved left of the axis
        lam_l: list[complex] = []
        bound_l: list[float] = []
        n_left = 0
        for v in w:
            if v.imag < 0 or (v.real < 0 and (n_left >= n_keep or len(lam_l) >= max_condition)):
                continue
            lr, kappa = _condition(A, E, v)
            b = float(round_off(lr, kappa))
            lam_l.append(lr)
            bound_l.append(b)
            n_left += bool(lr.real < -b)
        lam, bnd = np.asarray(lam_l, complex), np.asarray(bound_l, float)
    order = np.argsort(-lam.real)
    lam, bnd = lam[order], bnd[order]
    bad = lam.real > bnd
    resolved = lam[np.abs(lam.real) > bnd]
    max_real = float(resolved.real.max()) if resolved.size else -np.inf
    least = complex(resolved[int(np.argmax(resolved.real))]) if resolved.size else complex(
        np.nan, np.nan)
    unstable = lam[bad]
    warnings: list[str] = []
    if unstable.size:
        top = unstable[int(np.argmax(unstable.real))]
        warnings.append(
            f"{what} is UNSTABLE: {unstable.size} eigenvalue(s) of the linearisation in the "
            f"right half-plane, the largest {_fmt(top)} (amplitude x2 every "
            f"{np.log(2) / top.real:.3g} s); a time response from it grows until the "
            f"nonlinearity limits it, and results about it are not a steady state")
    # report the rightmost n_keep of both signs, conjugates included
    keep = np.concatenate([lam, lam[lam.imag > 0].conj()])
    kb = np.concatenate([bnd, bnd[lam.imag > 0]])
    o = np.argsort(-keep.real, kind="stable")[: 2 * n_keep]
    return StabilityCheck(keep[o], kb[o], unstable, max_real, least, not bool(unstable.size),
                          method, band, what, tuple(warnings))


@dataclass(frozen=True)
class GrowthCheck:
    """Growth of the envelope of a time response.

    Attributes
    ----------
    name : str
        Signal name in the messages.
    rate : float
        Exponential rate of the envelope fitted on the late half of the analysed interval
        [1/s] (positive: growing).
    rate_std : float
        Its standard error [1/s].
    factor : float
        Growth of the fitted envelope over the late half, ``exp(rate T)`` [-].
    t_start : float
        Start of the analysed interval [s].
    growing : bool
    warnings : tuple of str
    """

    name: str
    rate: float
    rate_std: float
    factor: float
    t_start: float
    growing: bool
    warnings: tuple[str, ...]

    def as_dict(self) -> dict:
        return {"name": self.name, "growing": self.growing,
                "rate": self.rate if np.isfinite(self.rate) else None,
                "rate_std": self.rate_std if np.isfinite(self.rate_std) else None,
                "factor": self.factor if np.isfinite(self.factor) else None,
                "t_start": self.t_start, "warnings": list(self.warnings)}


def response_growth(t, y, *, name: str = "response", reference: float | None = None,
                    after: float | None = None, n_windows: int = 8,
                    min_factor: float = 1.5, significance: float = 3.0) -> GrowthCheck:
    """Does the response ``y(t)`` grow in its late part?

    The deviation ``|y - reference|`` on ``t >= after`` is cut in two halves; the late half
    into ``n_windows`` windows. The logarithm of each window's peak is fitted by a line.
    The response grows when the slope is positive beyond ``significance`` standard
    errors and the fitted envelope grows by more than ``min_factor`` over the late half:
    a decaying or stationary (e.g. turbulence) response does neither; an unstable mode
    does both once it dominates.

    Parameters
    ----------
    t : array_like (nt,)
        Times [s], increasing.
    y : array_like (nt,)
        Signal (any unit).
    name : str
        Its name in the messages.
    reference : float, optional
        Equilibrium value (default ``y[0]``).
    after : float, optional
        Analyse only ``t >= after`` [s], e.g. once a discrete gust has passed
        (default ``t[0]``).
    n_windows : int
        Windows of the late half (>= 3); each should hold at least one period of the
        slowest oscillation for the peaks to follow the envelope.
    min_factor : float
        Smallest envelope growth over the late half counted as growth (> 1).
    significance : float
        Slope threshold in standard errors.

    Raises
    ------
    ValueError
        Mismatched shapes, fewer than ``2 n_windows`` samples after ``after``.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape != t.shape:
        raise ValueError(f"t, y: need two 1-d arrays of one length, got {t.shape}, {y.shape}")
    if not (isinstance(n_windows, int) and n_windows >= 3):
        raise ValueError(f"n_windows: must be an integer >= 3, got {n_windows!r}")
    if not min_factor > 1:
        raise ValueError(f"min_factor: must be > 1, got {min_factor}")
    if not np.all(np.isfinite(y)):
        k = int(np.argmax(~np.isfinite(y)))
        return GrowthCheck(name, np.inf, 0.0, np.inf, float(t[0]), True,
                           (f"{name} is not finite from t = {t[k]:.4g} s: the simulation "
                            f"diverged",))
    ref = float(y[0]) if reference is None else float(reference)
    t0 = float(t[0]) if after is None else float(after)
    m = t >= t0
    if m.sum() < 4 * n_windows:
        return GrowthCheck(name, np.nan, np.nan, np.nan, t0, False, ())
    ts, d = t[m], np.abs(y[m] - ref)
    t_mid = ts[0] + 0.5 * (ts[-1] - ts[0])
    late = ts >= t_mid
    tl, dl = ts[late], d[late]
    edges = np.linspace(tl[0], tl[-1], n_windows + 1)
    idx = np.clip(np.searchsorted(edges, tl, side="right") - 1, 0, n_windows - 1)
    peak = np.array([dl[idx == k].max(initial=0.0) for k in range(n_windows)])
    scale = max(float(d.max()), 1e-300)
    if peak.min() <= 1e-12 * scale:
        return GrowthCheck(name, np.nan, np.nan, np.nan, t0, False, ())
    tc = 0.5 * (edges[:-1] + edges[1:])
    X = np.vstack([tc - tc.mean(), np.ones_like(tc)]).T
    coef, *_ = np.linalg.lstsq(X, np.log(peak), rcond=None)
    resid = np.log(peak) - X @ coef
    se = float(np.sqrt(resid @ resid / (n_windows - 2) / np.sum((tc - tc.mean()) ** 2)))
    rate = float(coef[0])
    factor = float(np.exp(rate * (tl[-1] - tl[0])))
    growing = bool(rate > significance * se and factor > min_factor)
    warnings = ()
    if growing:
        warnings = (f"{name} GROWS: its envelope rises as exp({rate:.3g} t/s) over "
                    f"{tl[0]:.3g}-{tl[-1]:.3g} s (x{factor:.3g}); the motion is unstable and "
                    f"the peaks reported depend on the duration",)
    return GrowthCheck(name, rate, se, factor, t0, growing, warnings)


@dataclass(frozen=True)
class IncidenceCheck:
    """Strip angles of attack against the attached-flow range.

    Attributes
    ----------
    alpha : ndarray (n_strips,)
        Largest |angle of attack| of each strip over the states examined [rad].
    max_alpha : float
        Largest |angle of attack| [rad].
    strip : int
        Strip where it occurs.
    time : float or None
        Time of it [s] (None for a single state).
    limit : float
        Attached-flow limit used [rad].
    reverse_flow : bool
        Some strip sees the air from behind (chordwise speed <= 0): outside strip theory.
    warnings : tuple of str
    """

    alpha: np.ndarray
    max_alpha: float
    strip: int
    time: float | None
    limit: float
    reverse_flow: bool
    warnings: tuple[str, ...]

    def as_dict(self) -> dict:
        return {"max_alpha_deg": float(np.rad2deg(self.max_alpha)), "strip": self.strip,
                "time": self.time, "limit_deg": float(np.rad2deg(self.limit)),
                "reverse_flow": self.reverse_flow,
                "alpha_deg": np.rad2deg(self.alpha), "warnings": list(self.warnings)}


def strip_incidence(model, x, *, u, params, qr, wg=None, t=None,
                    limit: float = ATTACHED_FLOW_LIMIT, what: str = "") -> IncidenceCheck:
    """Angle of attack of every strip, ``atan2(Vn + wg, Ut)``, from the strip kinematics
    ``model.strip_loads`` (``[Ut, Vn, q]`` per strip).

    Parameters
    ----------
    model : CoupledModel or FreeFlightModel
        Anything with ``strip_loads(x, z, u, wg, p, qr) -> (kin, L, M)`` and ``n_strips``.
    x : ndarray (n_x,) or (nt, n_x)
        One state or a time history (rows).
    u : ndarray (n_u,) or (nt, n_u)
        Inputs.
    params : ndarray
        Model parameters (``TrimResult.params`` or ``FlightTrim.params``).
    qr : ndarray
        Nodal reference quaternions of the states.
    wg : ndarray (n_strips,) or (nt, n_strips), optional
        Gust at each strip [m/s], added to the normal velocity (exact for a strip whose
        normal is vertical; the wing's bending tilts it by a few degrees).
    t : ndarray (nt,), optional
        Times of the rows [s], for the messages.
    limit : float
        Attached-flow limit [rad] (default :data:`ATTACHED_FLOW_LIMIT`).
    what : str
        Prefix of the messages (e.g. ``"static equilibrium: "``).
    """
    if not (np.isfinite(limit) and 0 < limit < np.pi / 2):
        raise ValueError(f"limit: attached-flow angle must be in (0, 90) deg, got "
                         f"{np.rad2deg(limit)} deg")
    X = np.atleast_2d(np.asarray(x, dtype=float))
    nt, ns = X.shape[0], int(model.n_strips)
    u2 = np.atleast_2d(np.asarray(u, dtype=float))
    U = np.broadcast_to(u2, (nt, u2.shape[1]))
    W = np.zeros((nt, ns)) if wg is None else np.broadcast_to(
        np.atleast_2d(np.asarray(wg, dtype=float)), (nt, ns))
    n_z = int(model.strip_loads.size1_in(1))
    f = model.strip_loads.map(nt) if nt > 1 else model.strip_loads
    kin = np.asarray(f(X.T, np.zeros((n_z, nt)), U.T, W.T, params, qr)[0])
    kin = kin.reshape(3, nt, ns) if nt > 1 else kin.reshape(3, 1, ns)
    Ut, Vn = kin[0], kin[1] + W
    alpha = np.arctan2(Vn, Ut)  # (nt, ns), in (-pi, pi]
    a_abs = np.abs(alpha)
    k_t, k_s = np.unravel_index(int(np.argmax(a_abs)), a_abs.shape)
    amax = float(a_abs[k_t, k_s])
    tk = None if t is None else float(np.asarray(t)[k_t])
    when = "" if tk is None else f" at t = {tk:.4g} s"
    reverse = bool(np.any(Ut <= 0))
    warnings: list[str] = []
    if reverse:
        warnings.append(f"{what}reverse flow: a strip sees the air from behind (chordwise "
                        f"airspeed <= 0){when}; strip theory does not hold")
    if amax > limit:
        n_out = int(np.sum(a_abs.max(axis=0) > limit))
        warnings.append(
            f"{what}strip angle of attack {np.rad2deg(alpha[k_t, k_s]):.3g} deg at strip "
            f"{k_s}{when}, {n_out} of {ns} strips beyond the attached-flow range "
            f"+-{np.rad2deg(limit):.3g} deg: the linear strip theory ignores stall and "
            f"overestimates the lift there")
    return IncidenceCheck(a_abs.max(axis=0), amax, int(k_s), tk, float(limit), reverse,
                          tuple(warnings))


def all_warnings(*checks) -> list[str]:
    """The warnings of the given checks (None skipped), in order."""
    return [w for c in checks if c is not None for w in c.warnings]
