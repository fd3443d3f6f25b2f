"""Flap hinge moments per control surface: the full model's and their linearisation.

The strip kernels compute the hinge moment per unit span ``Mh`` [N m/m] (about the hinge,
trailing edge down positive; :mod:`casgla.aero.section`). A surface's hinge moment is its
strips' sum ``H_s = sum_k L_k Mh_k`` (``L_k`` the strip's span, as for its force). It depends
on the state, the accelerations ``z`` (apparent mass), the flap angle, rate and
acceleration and the gust::

    H(x, z, u, w_g),      z = z*(x, u, w_g)   (the consistent accelerations, 0 = alg)

Linearised about an equilibrium, with ``dz = S dx'`` (``S`` selects the rate states whose
derivatives ``z`` are) and ``dx' = E^-1 (A dx + Bc dδ + Bc1 dδ̇ + Bc2 dδ̈ + Bg dw_g)``
(:func:`casgla.linearise.descriptor_form`)::

    dH = C dx + Dc dδ + Dc1 dδ̇ + Dc2 dδ̈ + Dg dw_g,
    C = H_x + v A,   D* = H_u* + v B*,   Dg = H_w + v Bg,   v = H_z S E^-1

so that the feedthroughs of the flap rate and acceleration (apparent mass of the flap and of
the wing it moves) are exact. :class:`LinearOutputs` carries these rows; projected on a
reduced basis (:meth:`LinearOutputs.project`) they are the reduced model's hinge moments.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["LinearOutputs", "hinge_moment_function", "hinge_moment_series", "hinge_names",
           "linear_hinge_moments"]


def hinge_names(surface_names) -> tuple[str, ...]:
    """Output names ``hinge_moment_<surface>``."""
    return tuple(f"hinge_moment_{s}" for s in surface_names)


def _strip_weights(system) -> np.ndarray:
    """(n_surfaces, n_strips): strip span ``L_k`` on the strips of each surface."""
    ac = system.aircraft
    st = ac.aero
    ns = len(system.surface_names)
    span = np.asarray(system.model.beam.props[0, st.element], dtype=float)
    Wt = np.zeros((ns, st.n))
    for k in range(st.n):
        if st.surface[k] >= 0:
            Wt[st.surface[k], k] = span[k]
    return Wt


def hinge_moment_function(system, *, differentiable: bool = False) -> ca.Function:
    """``(x, z, u, wg, par) -> H (n_surfaces,)``: hinge moment of each control surface [N m]
    (trailing edge down positive), from the assembled strip outputs (compiled kernels;
    ``differentiable``: the expanded SX strip outputs, which carry derivatives)."""
    asm = system.assembled
    lay = asm.layout
    if lay.n_surfaces == 0:
        raise ValueError("system: the model has no control surface (no hinge moment)")
    x, z = ca.MX.sym("x", lay.n_x), ca.MX.sym("z", lay.n_z)
    u, wg = ca.MX.sym("u", lay.n_u), ca.MX.sym("wg", lay.n_strips)
    par = ca.MX.sym("par", lay.n_par)
    so = asm.strip_outputs_sx if differentiable else asm.strip_outputs
    mh = so(x, z, u, wg, par)[3]
    H = ca.mtimes(ca.DM(_strip_weights(system)), ca.reshape(mh, lay.n_strips, 1))
    return ca.Function("hinge_moments", [x, z, u, wg, par], [H],
                       ["x", "z", "u", "wg", "par"], ["H"])


def hinge_moment_series(system, par: np.ndarray, X: np.ndarray, U: np.ndarray,
                        WG: np.ndarray, function: ca.Function | None = None, *,
                        Z: np.ndarray | None = None) -> np.ndarray:
    """Hinge moments (nt, n_surfaces) [N m] along a trajectory of the full model.

    Parameters
    ----------
    system : AeroelasticSystem
    par : ndarray (n_par,)
    X : ndarray (nt, n_x)
        States.
    U : ndarray (nt, n_u)
        Inputs ``[δ, δ̇, δ̈]`` per surface (then thrust), as the wing sees them.
    WG : ndarray (nt, n_strips)
        Gust velocity at each strip [m/s].
    function : casadi.Function, optional
        :func:`hinge_moment_function` of ``system`` (built if not given).
    Z : ndarray (nt, n_z), optional
        The accelerations of the integrator that produced ``X`` (its algebraic states).

    Without ``Z`` the accelerations are the consistent ones (:meth:`AssembledDAE.consistent_z`,
    one sparse Jacobian and solve per sample). With it, one mapped evaluation: the
    integrator's accelerations are its Newton solution of the same algebraic equation.
    The two differ only where the state carries the unresolved, tolerance-sized residue
    of the beam's stiff shear/rotary modes, whose consistent accelerations are large
    (omega^2 times the residue) but which BDF damps. The hinge moments differ by
    integration error, which falls with the tolerance (measured on the Patil wing: 1.4e-3
    of the increment's peak at rtol 1e-5, 2.3e-4 at 1e-6; tests/test_gla.py).
    """
    asm = system.assembled
    f = function or hinge_moment_function(system)
    X, U, WG = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (X, U, WG))
    nt = X.shape[0]
    if U.shape[0] != nt or WG.shape[0] != nt:
        raise ValueError(f"X, U, WG: need the same number of samples, got {X.shape[0]}, "
                         f"{U.shape[0]}, {WG.shape[0]}")
    if Z is not None:
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        if Z.shape != (nt, asm.layout.n_z):
            raise ValueError(f"Z: need shape ({nt}, {asm.layout.n_z}) (samples, "
                             f"accelerations), got {Z.shape}")
        P = np.repeat(np.asarray(par, dtype=float).reshape(-1, 1), nt, axis=1)
        out = np.asarray(f.map(nt)(X.T, Z.T, U.T, WG.T, P)).T
    else:
        out = np.empty((nt, len(system.surface_names)))
        for i in range(nt):
            z = asm.consistent_z(X[i], U[i], WG[i], par)
            out[i] = np.asarray(f(X[i], z, U[i], WG[i], par)).ravel()
    if not np.all(np.isfinite(out)):
        raise ValueError("hinge moments: non-finite values along the trajectory")
    return out


@dataclass(frozen=True)
class LinearOutputs:
    """Linear outputs with feedthrough, ``y = C dx + Dc dδ + Dc1 dδ̇ + Dc2 dδ̈ + Dg dw_g``.

    Attributes
    ----------
    names : tuple of str
        One per row (``hinge_moment_<surface>``).
    unit : str
    C : ndarray (k, n)
        Rows over the states (full ``dx`` or reduced ``eta``).
    Dc, Dc1, Dc2 : ndarray (k, n_surfaces)
        Feedthrough of the flap angle [unit/rad], rate [unit s/rad], acceleration
        [unit s^2/rad].
    Dg : ndarray (k, n_strips)
        Feedthrough of each strip's gust [unit s/m].
    """

    names: tuple[str, ...]
    unit: str
    C: np.ndarray
    Dc: np.ndarray
    Dc1: np.ndarray
    Dc2: np.ndarray
    Dg: np.ndarray

    def __post_init__(self):
        k = len(self.names)
        for nm in ("C", "Dc", "Dc1", "Dc2", "Dg"):
            a = np.atleast_2d(np.asarray(getattr(self, nm), dtype=float))
            if a.shape[0] != k or not np.all(np.isfinite(a)):
                raise ValueError(f"{nm}: need {k} finite rows, got shape {a.shape}")
            a = a.copy()
            a.flags.writeable = False
            object.__setattr__(self, nm, a)

    def index(self, name: str) -> int:
        if name not in self.names:
            raise ValueError(f"name: unknown output {name!r}; outputs are {list(self.names)}")
        return self.names.index(name)

    def project(self, V: np.ndarray) -> LinearOutputs:
        """The rows on a reduced basis ``dx ~ V eta`` (``C V``)."""
        return LinearOutputs(self.names, self.unit, self.C @ np.asarray(V), self.Dc, self.Dc1,
                             self.Dc2, self.Dg)

    def without_states(self, drop: np.ndarray) -> LinearOutputs:
        """The rows without the state columns ``drop`` (cf. ``LinearModel.without_states``;
        the dropped states must not enter, as a free aircraft's position does not)."""
        drop = np.asarray(drop, dtype=int)
        if drop.size and np.any(self.C[:, drop]):
            raise ValueError("drop: the outputs depend on these states")
        keep = np.setdiff1d(np.arange(self.C.shape[1]), drop)
        return LinearOutputs(self.names, self.unit, self.C[:, keep], self.Dc, self.Dc1,
                             self.Dc2, self.Dg)

    def evaluate(self, dx, delta, delta_dot, delta_ddot, wg) -> np.ndarray:
        """Values (nt, k) for ``dx`` (nt, n), flap signals (nt, n_surfaces), gust
        (nt, n_strips)."""
        a = [np.atleast_2d(np.asarray(v, dtype=float)) for v in
             (dx, delta, delta_dot, delta_ddot, wg)]
        return (a[0] @ self.C.T + a[1] @ self.Dc.T + a[2] @ self.Dc1.T + a[3] @ self.Dc2.T
                + a[4] @ self.Dg.T)


def linear_hinge_moments(system, eq, lin) -> LinearOutputs:
    """Exact linearisation of every surface's hinge moment at ``eq`` (module docstring),
    consistent with ``lin = system.linearise(eq)`` (same states and inputs)."""
    asm = system.assembled
    lay = asm.layout
    f = hinge_moment_function(system, differentiable=True)
    x, z = ca.MX.sym("x", lay.n_x), ca.MX.sym("z", lay.n_z)
    u, wg = ca.MX.sym("u", lay.n_u), ca.MX.sym("wg", lay.n_strips)
    par = ca.MX.sym("par", lay.n_par)
    H = f(x, z, u, wg, par)
    jac = ca.Function("hinge_jac", [x, z, u, wg, par],
                      [ca.jacobian(H, v) for v in (x, z, u, wg)])
    z0 = np.zeros(lay.n_z)
    w0 = np.zeros(lay.n_strips)
    Hx, Hz, Hu, Hw = (np.asarray(ca.densify(m)) for m in jac(eq.x, z0, eq.u, w0, eq.par))
    if lin.n != lay.n_x:
        raise ValueError(f"lin: {lin.n} states, the system has {lay.n_x}; linearise the full "
                         f"model (drop states afterwards with LinearOutputs.without_states)")
    rate = np.asarray(system.rate_states, dtype=int)
    S = sp.csr_matrix((np.ones(rate.size), (np.arange(rate.size), rate)),
                      shape=(rate.size, lay.n_x))
    # v = H_z S E^-1: one sparse solve with E^T per surface
    rhs = np.asarray(S.T @ Hz.T)
    lu = spla.splu(sp.csc_matrix(lin.E).T.tocsc())
    v = np.atleast_2d(lu.solve(rhs).T) if rhs.size else np.zeros((Hx.shape[0], lay.n_x))
    ns = lay.n_surfaces
    C = Hx + np.asarray(sp.csr_matrix(lin.A).T @ v.T).T
    D = [Hu[:, j * ns:(j + 1) * ns] + np.asarray(sp.csr_matrix(B).T @ v.T).T
         for j, B in enumerate((lin.Bc, lin.Bc1, lin.Bc2))]
    Dg = Hw + np.asarray(sp.csr_matrix(lin.Bg).T @ v.T).T
    return LinearOutputs(hinge_names(system.surface_names), "N m", C, *D, Dg)
