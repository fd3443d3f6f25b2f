"""Static aeroelastic equilibrium (clamped wing): Newton with the exact sparse Jacobian.

Unknowns: structural coordinates ``q`` and aerodynamic states ``x_aero`` with ``qd = 0``,
``qdd = 0`` and ``x_aero' = 0``. Rotations are re-based after every update (see
:mod:`casgla.beam.static`), so the equilibrium is returned with ``psi = 0`` and the nodal
rotations in ``qr``: the natural point for linearisation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from casgla.beam.static import StaticConvergenceError, rebase, rotation_vectors, row_floor, stalled
from casgla.model import CoupledModel

__all__ = ["TrimResult", "TrimError", "static_equilibrium"]


class TrimError(StaticConvergenceError):
    """The equilibrium iteration failed; carries the residual history."""


@dataclass(frozen=True)
class TrimResult:
    """A static aeroelastic equilibrium.

    Attributes
    ----------
    x : ndarray, shape (n_x,)
        State ``[q, qd = 0, x_aero]`` with rotations re-based (``psi = 0``).
    qr : ndarray, shape (4 n_nodes,)
        Nodal rotation quaternions of the equilibrium.
    params : ndarray, shape (3,)
        ``[U_inf, rho, alpha_0]`` [m/s, kg/m^3, rad].
    gravity : float
        Gravity magnitude used [m/s^2].
    u : ndarray
        Control inputs held (flap angles; rates zero).
    positions : ndarray, shape (n_nodes, 3)
        Deformed node positions [m].
    rotations : ndarray, shape (n_nodes, 3)
        Nodal rotation vectors [rad].
    residual_norm : float
    iterations : int
    history : tuple of float
    forces : ndarray, shape (n_nodes, 3), or None
        Dead nodal forces applied [N] (``static_equilibrium(forces=...)``), or None.
    """

    x: np.ndarray
    qr: np.ndarray
    params: np.ndarray
    gravity: float
    u: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    residual_norm: float
    iterations: int
    history: tuple[float, ...] = field(default_factory=tuple)
    forces: np.ndarray | None = None

    def tip_displacement(self, model: CoupledModel, node: int | None = None) -> np.ndarray:
        """Displacement of ``node`` (default: tip of the first beam) [m], shape (3,)."""
        node = model.aircraft.tip_node() if node is None else node
        return self.positions[node] - model.aircraft.nodes[node]


class _Sparse:
    """A SciPy sparse matrix behind CasADi's ``DM.sparse()`` interface."""

    def __init__(self, m: sp.spmatrix):
        self._m = m

    def sparse(self) -> sp.csc_matrix:
        return sp.csc_matrix(self._m)


class _EquilibriumFunctions:
    """Residual of the static equilibrium ``[alg; x_aero']`` at ``x = [q, 0, x_aero]`` and
    its Jacobian w.r.t. ``y = [q, x_aero]``, from the model's assembled residual and
    sparse Jacobian (no symbolic differentiation)."""

    def __init__(self, model: CoupledModel):
        self.model = model
        lay = model.assembled.layout
        n, na = lay.n_q, 4 * lay.n_strips
        self.n, self.na = n, na
        self.rows = np.concatenate([lay.n_x + np.arange(n), 2 * n + np.arange(na)])
        self.cols = np.concatenate([np.arange(n), 2 * n + np.arange(na)])

    def f(self, y, u, p, qr, env):
        m, n = self.model, self.n
        asm = m.assembled
        x = np.concatenate([y[:n], np.zeros(n), y[n:]])
        z, wg = np.zeros(n), np.zeros(m.n_strips)
        par = m.par(p, qr, -float(env[8]))
        ode, alg = asm.residual(x, z, u, wg, par)
        r = np.concatenate([np.asarray(alg).ravel(), np.asarray(ode).ravel()[2 * n:]])
        J = asm.jacobian_csc(x, z, u, wg, par)
        return r, _Sparse(J[self.rows][:, self.cols])


_CACHE: dict[int, _EquilibriumFunctions] = {}


def static_equilibrium(model: CoupledModel, *, speed: float, rho: float, aoa: float = 0.0,
                       gravity: bool | float = False, flap: np.ndarray | None = None,
                       steps: int = 1, tol: float = 1e-9, max_iter: int = 40,
                       start: TrimResult | None = None,
                       forces: np.ndarray | None = None) -> TrimResult:
    """Nonlinear static aeroelastic equilibrium of a clamped wing.

    Parameters
    ----------
    model : CoupledModel
    speed : float
        Free-stream speed U_inf [m/s].
    rho : float
        Air density [kg/m^3].
    aoa : float
        Root angle of attack alpha_0 [rad].
    gravity : bool or float
        Standard gravity (True), a magnitude [m/s^2] or none.
    flap : ndarray, optional
        Flap angle of each control surface [rad] (default 0).
    steps : int
        Continuation steps in the dynamic pressure (>= 1).
    tol : float
        Relative residual tolerance (scaled by the largest aerodynamic/weight load).
    start : TrimResult, optional
        Initial guess.
    forces : ndarray, shape (n_nodes, 3), optional
        Dead nodal forces in body axes [N] (e.g. a tip load that sets the static
        deflection, as in flutter-vs-deflection studies). Fixed in magnitude and direction,
        they add nothing to the Jacobian, so :func:`casgla.linearise.linearise` about the
        result is exact. A force on the clamped node goes into the support. Scaled with the
        continuation steps like the dynamic pressure.

    Raises
    ------
    TrimError
        With the residual history, on divergence or a singular Jacobian (e.g. beyond the
        divergence speed).
    """
    p = model.params(speed=speed, rho=rho, aoa=aoa)
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps: must be an integer >= 1, got {steps!r}")
    key = id(model.assembled)
    if key not in _CACHE:
        _CACHE[key] = _EquilibriumFunctions(model)
    f = _CACHE[key].f
    beam = model.beam
    n, ns = model.n_q, model.n_strips
    g = 9.80665 if gravity is True else float(gravity or 0.0)
    env = beam.env(gravity=g)
    u = np.zeros(model.n_u)
    f_q = np.zeros(n)
    if forces is not None:
        forces = np.asarray(forces, dtype=float)
        nn = model.aircraft.n_nodes
        if forces.shape != (nn, 3) or not np.all(np.isfinite(forces)):
            raise ValueError(f"forces: expected finite dead nodal forces of shape ({nn}, 3) "
                             f"[N], got shape {forces.shape}")
        full = np.zeros((nn, 6))
        full[:, :3] = forces
        f_q = beam.dofs.P.T @ full.ravel()
    if flap is not None:
        flap = np.asarray(flap, dtype=float).ravel()
        if flap.shape != (model.n_surfaces,) or not np.all(np.isfinite(flap)):
            raise ValueError(f"flap: expected {model.n_surfaces} finite angles [rad]")
        u[: model.n_surfaces] = flap
    if start is None:
        q, qr, xa = beam.q0(), beam.identity_ref(), np.zeros(4 * ns)
    else:
        q, qr = rebase(beam, start.x[:n], start.qr)
        xa = start.x[2 * n:].copy()
    strips = model.aircraft.aero
    qdyn = 0.5 * rho * speed**2
    scale = max(1.0, qdyn * float(np.sum(strips.chord * model.aircraft.lengths[strips.element])),
                g * model.aircraft.total_mass(), float(np.abs(f_q).sum()))
    history: list[float] = []
    iters = 0
    for k in range(1, steps + 1):
        dy = np.full(n, np.inf)  # no update yet in this step
        h0 = len(history)
        pk = p.copy()
        pk[0] = speed * np.sqrt(k / steps)
        for _ in range(max_iter):
            r, J = f(np.concatenate([q, xa]), u, pk, qr, env)
            r = np.asarray(r).ravel()
            r[:n] -= (k / steps) * f_q  # alg = internal - applied
            Js = sp.csc_matrix(J.sparse())
            res = float(np.abs(r[:n]).max(initial=0.0))
            # round-off floor of each structural row from its own Jacobian row: the stiff
            # (EA, GA) rows stop near 1e-5 N, the bending, torsion and aerodynamic rows must
            # meet the tolerance (one global floor from max|J| let a 48-element wing stop at
            # 7.5e-4 N, 32 um of tip displacement short)
            floor = row_floor(Js[:n], q)
            history.append(res)
            if (np.all(np.abs(r[:n]) <= np.maximum(tol * scale, floor))
                    and np.abs(r[n:]).max(initial=0) <= 1e-9 * speed):
                break
            if stalled(history[h0:], dy, q) and np.abs(r[n:]).max(initial=0) <= 1e-9 * speed:
                break
            dy = spla.spsolve(Js, -r)
            if not np.all(np.isfinite(dy)):
                raise TrimError(f"singular aeroelastic Jacobian at U = {pk[0]:.4g} m/s (beyond "
                                f"divergence?)", history, k / steps)
            q, qr = rebase(beam, q + dy[:n], qr)
            xa = xa + dy[n:]
            iters += 1
        else:
            raise TrimError(f"static aeroelastic equilibrium did not converge at U = "
                            f"{pk[0]:.4g} m/s after {max_iter} iterations: max|residual| = "
                            f"{history[-1]:.3e} (tolerance {tol * scale:.3e}); worst equation "
                            f"{int(np.argmax(np.abs(r)))}", history, k / steps)
    x = np.concatenate([q, np.zeros(n), xa])
    return TrimResult(x=x, qr=qr, params=p, gravity=g, u=u,
                      positions=beam.dofs.positions(q), rotations=rotation_vectors(qr),
                      residual_norm=history[-1], iterations=iters, history=tuple(history),
                      forces=None if forces is None else forces.copy())
