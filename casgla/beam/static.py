"""Nonlinear static equilibrium of the beam structure: Newton with exact sparse Jacobian.

Large rotations are handled by re-basing: after every Newton update the nodal rotation
vectors are folded into the nodes' reference quaternions (``Lambda_ref <- exp(psi)
Lambda_ref``, ``psi <- 0``). The Jacobian is therefore always evaluated at ``psi = 0``,
where the rotation-vector parametrisation is regular, and a tip rotation of 2 pi (beam
rolled into a circle) is no singularity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from casgla.beam.model import BeamModel

__all__ = ["NodalLoads", "StaticResult", "StaticConvergenceError", "solve_static",
           "absolute_coordinates",
           "rebase", "rotation_vectors"]


class StaticConvergenceError(RuntimeError):
    """Newton did not converge; ``history`` holds the residual norms per iteration."""

    def __init__(self, message: str, history: list[float], load_factor: float):
        super().__init__(message)
        self.history = history
        self.load_factor = load_factor


@dataclass(frozen=True)
class NodalLoads:
    """Concentrated loads on nodes.

    Attributes
    ----------
    dead : ndarray, shape (n_nodes, 6)
        ``[Fx, Fy, Fz, Mx, My, Mz]`` per node, fixed in body axes [N, N m].
    follower : ndarray, shape (n_nodes, 6)
        Loads given in body axes in the reference configuration that rotate with their
        node [N, N m].
    """

    dead: np.ndarray
    follower: np.ndarray

    @staticmethod
    def zeros(n_nodes: int) -> NodalLoads:
        return NodalLoads(np.zeros((n_nodes, 6)), np.zeros((n_nodes, 6)))

    def add(self, node: int, load, *, follower: bool = False) -> NodalLoads:
        """A copy with ``load`` (6,) [N, N m] added at ``node``."""
        load = np.asarray(load, dtype=float)
        if load.shape != (6,) or not np.all(np.isfinite(load)):
            raise ValueError("load: expected 6 finite values [Fx, Fy, Fz (N), Mx, My, Mz (N m)]")
        n = self.dead.shape[0]
        if not (0 <= node < n):
            raise ValueError(f"node: must be in 0..{n - 1}, got {node}")
        d, f = self.dead.copy(), self.follower.copy()
        (f if follower else d)[node] += load
        return NodalLoads(d, f)

    def scaled(self, s: float) -> NodalLoads:
        return NodalLoads(self.dead * s, self.follower * s)


@dataclass(frozen=True)
class StaticResult:
    """A converged static equilibrium.

    Attributes
    ----------
    q : ndarray, shape (n_free,)
        Free coordinates (rotation vectors re-based to zero).
    qr : ndarray, shape (4 n_nodes,)
        Nodal reference quaternions: the nodes' total rotations.
    positions : ndarray, shape (n_nodes, 3)
        Deformed node positions [m].
    rotations : ndarray, shape (n_nodes, 3)
        Total rotation vectors of the nodes (angle in [0, pi]) [rad].
    residual_norm : float
        Final max-norm of the residual [N or N m].
    iterations : int
        Newton iterations, all load steps.
    history : tuple of float
        Residual max-norm after each iteration (rejected steps included).
    load_factors : tuple of float
        Load factor at the end of each accepted load step (the last is 1).
    """

    q: np.ndarray
    qr: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    residual_norm: float
    iterations: int
    history: tuple[float, ...] = field(default_factory=tuple)
    load_factors: tuple[float, ...] = field(default_factory=tuple)


def rebase(model: BeamModel, q: np.ndarray, qr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fold the rotation vectors of ``q`` into the reference quaternions ``qr``."""
    q = np.array(q, dtype=float)
    qr = np.array(qr, dtype=float).reshape(-1, 4)
    for k, node in enumerate(model.dofs.free_nodes):
        psi = q[6 * k + 3: 6 * k + 6]
        qr[node] = _qmul(_qexp(psi), qr[node])
        qr[node] /= np.linalg.norm(qr[node])
        q[6 * k + 3: 6 * k + 6] = 0.0
    return q, qr.ravel()


def rotation_vectors(qr: np.ndarray) -> np.ndarray:
    """Rotation vectors (n, 3) of unit quaternions ``qr`` (4 n,), angles in [0, pi]."""
    qq = np.asarray(qr, dtype=float).reshape(-1, 4).copy()
    qq[qq[:, 0] < 0] *= -1
    s = np.linalg.norm(qq[:, 1:], axis=1)
    ang = 2 * np.arctan2(s, qq[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(s > 1e-12, ang / np.where(s > 0, s, 1), 2.0)
    return f[:, None] * qq[:, 1:]


def _qexp(psi: np.ndarray) -> np.ndarray:
    t = np.linalg.norm(psi)
    if t < 1e-12:
        return np.concatenate([[1.0], 0.5 * psi])
    return np.concatenate([[np.cos(t / 2)], np.sin(t / 2) / t * psi])


def _qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.concatenate([[p[0] * q[0] - p[1:] @ q[1:]],
                           p[0] * q[1:] + q[0] * p[1:] + np.cross(p[1:], q[1:])])


class _StaticFunctions:
    """Residual and sparse Jacobian of the static problem, built once per model."""

    def __init__(self, model: BeamModel):
        n, nn = model.n, model.aircraft.n_nodes
        q = ca.MX.sym("q", n)
        qr = ca.MX.sym("qr", 4 * nn)
        env = ca.MX.sym("env", 9)
        fd = ca.MX.sym("fd", 6 * nn)
        ff = ca.MX.sym("ff", 6 * nn)
        z = ca.DM.zeros(n)
        r = model.residual(q, z, z, qr, env, fd, ff)
        self.r = ca.Function("static_r", [q, qr, env, fd, ff], [r]).expand()
        self.J = ca.Function("static_J", [q, qr, env, fd, ff], [ca.jacobian(r, q)]).expand()

    def residual(self, *args) -> np.ndarray:
        return np.asarray(self.r(*args)).ravel()

    def jacobian(self, *args) -> sp.csc_matrix:
        return sp.csc_matrix(self.J(*args).sparse())


_CACHE: dict[int, _StaticFunctions] = {}


def static_functions(model: BeamModel) -> _StaticFunctions:
    key = id(model.residual)
    if key not in _CACHE:
        _CACHE[key] = _StaticFunctions(model)
    return _CACHE[key]


def _det_sign(lu) -> int:
    """Sign of the determinant of the matrix factorised by ``splu`` (``Pr A Pc = L U``,
    unit-diagonal ``L``)."""
    d = lu.U.diagonal()
    if np.any(d == 0):
        return 0
    sign = -1 if np.count_nonzero(d < 0) % 2 else 1
    for perm in (lu.perm_r, lu.perm_c):
        seen = np.zeros(perm.size, bool)
        cycles = 0
        for i in range(perm.size):
            if not seen[i]:
                cycles += 1
                j = i
                while not seen[j]:
                    seen[j] = True
                    j = perm[j]
        if (perm.size - cycles) % 2:
            sign = -sign
    return sign


#: Largest model whose tangent stiffness is tested for positive definiteness densely.
_DENSE_BRANCH_MAX = 4000


def branch_signature(J: sp.spmatrix) -> tuple[str, int]:
    """What the branch check compares between load steps.

    For a symmetric tangent stiffness (dead loads and gravity: a conservative system) it
    is positive definiteness (a stable equilibrium; Cholesky): ``("pd", 1)`` or
    ``("pd", 0)``. For a non-symmetric one (follower loads) or a large model, the sign of
    the determinant (``("det", +-1)``), which changes when a real eigenvalue crosses zero.
    An equilibrium with two negative eigenvalues (e.g. a wing folded back on itself) has a
    positive determinant: only the first test sees it.
    """
    Jc = sp.csr_matrix(J)
    n = Jc.shape[0]
    asym = abs(Jc - Jc.T).max() if n else 0.0
    if n <= _DENSE_BRANCH_MAX and asym <= 1e-10 * abs(Jc).max():
        try:
            np.linalg.cholesky(0.5 * (Jc + Jc.T).toarray())
        except np.linalg.LinAlgError:
            return ("pd", 0)
        return ("pd", 1)
    return ("det", _det_sign(_factor(Jc)) if n else 1)


def _rotation_change(qr0: np.ndarray, qr1: np.ndarray) -> float:
    """Largest nodal rotation between two sets of unit quaternions [rad]."""
    c = np.abs(np.sum(np.reshape(qr0, (-1, 4)) * np.reshape(qr1, (-1, 4)), axis=1))
    return float(2 * np.arccos(np.clip(c, 0.0, 1.0)).max(initial=0.0))


#: Safety factor of the round-off floor of a residual row over ``eps |J_i| |y|``: the
#: 48-element Patil wing's stiff axial rows reach 0.3 eps |J_i| |y| (6e-6 N).
FLOOR_FACTOR = 10.0


def row_floor(J: sp.spmatrix, y: np.ndarray) -> np.ndarray:
    """Round-off floor of each residual row: ``FLOOR_FACTOR eps max_j |J_ij| max(1,
    max|y|)``.

    A row cannot be driven below the round-off of its own terms: the stiff axial and
    shear rows (EA/L ~ 1e9) stop near 1e-5 N, while bending, torsion and aerodynamic rows
    reach 1e-9 of the load. One global floor from the largest entry of ``J`` (with a
    factor 1e3) let the 48-element Patil wing's aeroelastic trim stop at 7.5e-4 N, where
    two more Newton steps reach 6e-6 N and move the tip by 32 um.
    """
    Jr = sp.csr_matrix(J)
    row_max = np.asarray(abs(Jr).max(axis=1).toarray()).ravel()
    return FLOOR_FACTOR * np.finfo(float).eps * row_max * max(
        1.0, float(np.abs(y).max(initial=0.0)))


def stalled(history: list[float], step: np.ndarray, y: np.ndarray) -> bool:
    """Newton has reached round-off: the last two iterations did not halve the residual
    and the last update is below 1e-9 of the coordinates. (Guards the floor of
    :func:`row_floor` against a machine whose round-off is larger.)"""
    if len(history) < 3:
        return False
    tiny = float(np.abs(step).max(initial=0.0)) <= 1e-9 * max(
        1.0, float(np.abs(y).max(initial=0.0)))
    return tiny and history[-1] > 0.5 * history[-3]


def solve_static(model: BeamModel, loads: NodalLoads | None = None, *, gravity: bool | float =
                 False, steps: int = 1, tol: float = 1e-9, max_iter: int = 30,
                 start: StaticResult | None = None, max_rotation: float = 0.5,
                 max_halvings: int = 10) -> StaticResult:
    """Nonlinear static equilibrium under nodal loads (and gravity).

    Load control with adaptive steps: the load factor (scaling the nodal loads and
    gravity) rises from 0 to 1 in steps of at most ``1 / steps``. A step is accepted when
    Newton converges, no node rotates by more than ``max_rotation`` within it, and the
    tangent stiffness keeps the sign of its determinant. That is the branch check: a sign
    change means an eigenvalue crossed zero (a limit or bifurcation point), or Newton
    jumped to another equilibrium branch (e.g. a wing folded back on itself). A rejected
    step is halved and retried; after an accepted one the step grows again, up to
    ``1 / steps``.

    Parameters
    ----------
    model : BeamModel
    loads : NodalLoads, optional
        Dead and follower nodal loads [N, N m]; none if omitted.
    gravity : bool or float
        Standard gravity along -z (True), a magnitude [m/s^2], or none (False).
    steps : int
        The largest load step is ``1 / steps`` (>= 1), from ``start`` (or the undeformed
        state).
    tol : float
        Convergence when every residual row ``|r_i| <= max(tol * scale, floor_i)``, scale
        = max(1, largest load or weight), ``floor_i`` the row's round-off floor
        (:func:`row_floor`).
    max_iter : int
        Newton iterations per load step.
    start : StaticResult, optional
        Initial guess (e.g. the previous point of a continuation).
    max_rotation : float
        Largest nodal rotation within one load step [rad] (> 0).
    max_halvings : int
        Successive halvings of a rejected step before giving up (the smallest step is
        ``1 / (steps 2**max_halvings)``).

    Raises
    ------
    StaticConvergenceError
        With the residual history and the load factor reached, if a load step cannot be
        completed even at the smallest step.
    """
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps: must be an integer >= 1, got {steps!r}")
    if not (tol > 0 and np.isfinite(tol)):
        raise ValueError(f"tol: must be > 0, got {tol}")
    if not (np.isfinite(max_rotation) and max_rotation > 0):
        raise ValueError(f"max_rotation: must be > 0 rad, got {max_rotation}")
    if not (isinstance(max_halvings, int) and max_halvings >= 0):
        raise ValueError(f"max_halvings: must be an integer >= 0, got {max_halvings!r}")
    nn = model.aircraft.n_nodes
    loads = loads or NodalLoads.zeros(nn)
    if loads.dead.shape != (nn, 6) or loads.follower.shape != (nn, 6):
        raise ValueError(f"loads: expected arrays of shape ({nn}, 6)")
    env = model.env(gravity=gravity)
    fn = static_functions(model)
    if start is None:
        q, qr = model.q0(), model.identity_ref()
    else:
        q, qr = rebase(model, start.q, start.qr)
    weight = float(np.linalg.norm(env[6:9]) * model.aircraft.total_mass())
    scale = max(1.0, np.abs(loads.dead).max(initial=0), np.abs(loads.follower).max(initial=0),
                weight)
    history: list[float] = []
    iters = 0
    # the branch check's reference: the initial state without load (positive definite
    # for a restrained structure about a stable state)
    fd0 = np.zeros(6 * nn)
    J0 = fn.jacobian(q, qr, env_at(env, 0.0), fd0, fd0)
    sign0 = branch_signature(J0)
    det0 = sign0 if sign0[0] == "det" else ("det", _det_sign(_factor(J0)))
    lam, dlam_max = 0.0, 1.0 / steps
    dlam, dlam_min = dlam_max, dlam_max / 2**max_halvings * (1 - 1e-9)
    reason = ""
    accepted: list[float] = []
    r = fn.residual(q, qr, env_at(env, 0.0), fd0, fd0)
    while lam < 1.0 - 1e-12:
        lam_k = min(1.0, lam + dlam)
        out = _newton(model, fn, q, qr, env_at(env, lam_k), loads, lam_k,
                      tol * scale, max_iter, history)
        iters += out[4]
        if out[5] is None:
            q1, qr1, r1, J1 = out[:4]
            turn = _rotation_change(qr, qr1)
            sign = branch_signature(J1)
            ref = sign0 if sign[0] == sign0[0] else det0  # follower loads: J non-symmetric
            if turn > max_rotation:
                reason = (f"nodes rotate {np.rad2deg(turn):.3g} deg in one step (limit "
                          f"{np.rad2deg(max_rotation):.3g} deg)")
            elif sign != ref:
                reason = ("the equilibrium reached is on another branch: its tangent "
                          "stiffness lost " + ("positive definiteness (an unstable "
                          "equilibrium)" if sign[0] == "pd" else "the sign of its "
                          "determinant") + " (a limit or bifurcation point such as buckling "
                          "or snap-through, or a jump to another equilibrium branch)")
            else:
                q, qr, r, lam = q1, qr1, r1, lam_k
                accepted.append(lam)
                dlam = min(2 * dlam, dlam_max)
                continue
        else:
            reason = out[5]
        if dlam / 2 < dlam_min:
            res = float(np.abs(out[2]).max())
            raise StaticConvergenceError(
                f"load step from load factor {lam:g} to {lam_k:g} failed after "
                f"{max_halvings} halvings of the step: {reason}; max|residual| = {res:.3e} "
                f"at the last attempt. Try more load steps (--steps), or the load is beyond "
                f"a limit point of the structure.", history, lam)
        dlam /= 2
    if not np.all(np.isfinite(q)):
        raise StaticConvergenceError("non-finite state", history, lam)
    res = float(np.abs(r).max())
    return StaticResult(q=q, qr=qr, positions=model.dofs.positions(q),
                        rotations=rotation_vectors(qr), residual_norm=res, iterations=iters,
                        history=tuple(history), load_factors=tuple(accepted))


def env_at(env: np.ndarray, lam: float) -> np.ndarray:
    """The environment vector with gravity (``env[6:9]``) scaled by the load factor."""
    out = np.array(env, dtype=float)
    out[6:9] *= lam
    return out


def _factor(J: sp.spmatrix):
    try:
        return spla.splu(sp.csc_matrix(J))
    except RuntimeError:
        return None


def _newton(model, fn, q, qr, env, loads, lam, tol_abs, max_iter, history):
    """Newton at load factor ``lam`` from ``(q, qr)``: ``(q, qr, r, J, iterations, None)``
    on convergence, ``(..., reason)`` on failure."""
    fd, ff = (loads.dead * lam).ravel(), (loads.follower * lam).ravel()
    r = fn.residual(q, qr, env, fd, ff)
    J = fn.jacobian(q, qr, env, fd, ff)
    r_start = float(np.abs(r).max())
    h0 = len(history)
    for it in range(max_iter + 1):
        ok = np.abs(r) <= np.maximum(tol_abs, row_floor(J, q))
        if np.all(ok):
            return q, qr, r, J, it, None
        if it == max_iter:
            break
        lu = _factor(J)
        if lu is None:
            return q, qr, r, J, it, f"singular Jacobian at load factor {lam:g}"
        dq = lu.solve(-r)
        if not np.all(np.isfinite(dq)):
            return q, qr, r, J, it, (f"singular Jacobian at load factor {lam:g} "
                                     f"(unrestrained structure or a mechanism?)")
        q, qr = rebase(model, q + dq, qr)
        r = fn.residual(q, qr, env, fd, ff)
        history.append(float(np.abs(r).max()))
        if not np.all(np.isfinite(r)) or history[-1] > 1e6 * max(r_start, tol_abs):
            return q, qr, r, J, it + 1, f"Newton diverged at load factor {lam:g}"
        J = fn.jacobian(q, qr, env, fd, ff)
        if stalled(history[h0:], dq, q):
            return q, qr, r, J, it + 1, None
    worst = int(np.argmax(np.abs(r) - np.maximum(tol_abs, row_floor(J, q))))
    return q, qr, r, J, max_iter, (
        f"Newton did not converge at load factor {lam:g} after {max_iter} iterations: "
        f"max|residual| = {float(np.abs(r).max()):.3e} (tolerance {tol_abs:.3e}); worst "
        f"equation {worst}")


def absolute_coordinates(model: BeamModel, result: StaticResult) -> np.ndarray:
    """Free coordinates of ``result`` relative to the undeformed reference (identity
    quaternions): rotation vectors hold the total rotations (angles below pi)."""
    q = np.array(result.q, dtype=float)
    rv = rotation_vectors(result.qr)
    for k, node in enumerate(model.dofs.free_nodes):
        if np.linalg.norm(q[6 * k + 3: 6 * k + 6]) > 0:
            q, qr = rebase(model, q, result.qr)
            rv = rotation_vectors(qr)
        q[6 * k + 3: 6 * k + 6] = rv[node]
    return q
