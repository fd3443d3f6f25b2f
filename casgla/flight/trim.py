"""Trim of steady, symmetric, level flight: Newton with the exact sparse Jacobian.

At speed U the aircraft flies towards -x inertial with the wings level. The unknowns are
the structural coordinates ``q``, the aerodynamic states, the pitch angle ``theta`` (equal
to the angle of attack of the body x axis in level flight), the trim-surface deflection
``delta`` and the thrust ``T`` (the same at every thrust point)::

    qd = 0,  omega_B = 0,  v_B = U (-cos theta, 0, -sin theta),  quat = (cos theta/2, 0,
    sin theta/2, 0),  z = 0

The equations are the structural equations, the aero state equations and the three
longitudinal body equations (force along x and z, moment about y). The three lateral body
equations (side force, roll and yaw moments) vanish identically for a laterally symmetric
aircraft; they are not unknowns' equations here and their residual is reported and checked.
Continuation runs in the load factor (gravity scaled from 0 to g in ``steps``; a failed
step is halved); rotations are re-based after every update (:func:`casgla.beam.static.
rebase`), so the trim is returned with ``psi = 0`` and the nodal rotations in ``qr``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from casgla.beam.static import StaticConvergenceError, rebase, rotation_vectors
from casgla.flight.kinematics import quat_from_pitch
from casgla.flight.model import FreeFlightModel

__all__ = ["FlightTrim", "FlightTrimError", "trim_flight", "wing_tip_node"]


class FlightTrimError(StaticConvergenceError):
    """Trim failed. Attributes: ``history`` (residual norms), ``aoa`` [rad], ``controls``
    (name -> rad), ``thrust`` [N], ``load_factor`` reached, ``continuation`` (one row per
    converged load step: load factor, AoA [rad], trim-surface deflection [rad], and the
    tangents d AoA / d load, d delta / d load [rad]) and ``fold_suspected`` (the AoA
    tangent grew: see :func:`trim_flight`)."""

    def __init__(self, message: str, *, history, aoa, controls, thrust, load_factor,
                 continuation=(), fold_suspected=False):
        super().__init__(message, list(history), load_factor)
        self.aoa = aoa
        self.controls = controls
        self.thrust = thrust
        self.continuation = tuple(tuple(float(v) for v in row) for row in continuation)
        self.fold_suspected = bool(fold_suspected)


@dataclass(frozen=True)
class FlightTrim:
    """A trimmed steady level flight.

    Attributes
    ----------
    x : ndarray, shape (n_x,)
        State (rotations re-based: ``psi = 0``; position 0).
    qr : ndarray, shape (4 n_nodes,)
        Nodal rotation quaternions of the deformed aircraft.
    params : ndarray, shape (3,)
        ``[U, rho, g]`` [m/s, kg/m^3, m/s^2].
    u : ndarray, shape (n_u,)
        Held inputs: surface deflections (rates 0), thrust per thrust point.
    speed, rho, gravity : float
    aoa : float
        Angle of attack of the body x axis [rad] (= pitch in level flight).
    pitch : float
        Pitch attitude [rad].
    controls : dict
        Surface name -> deflection [rad] (trailing edge down positive).
    trim_surface : str
    thrust : float
        Thrust of each thrust point [N].
    positions : ndarray, shape (n_nodes, 3)
        Deformed node positions, body axes [m].
    rotations : ndarray, shape (n_nodes, 3)
        Nodal rotation vectors [rad].
    tip_node : int
        Wing-tip node (largest |y|, starboard side).
    tip_deflection : float
        Vertical (body z) displacement of the tip node [m].
    residual_norm : float
        Largest absolute residual of the solved equations.
    lateral_residual : float
        Largest |side force| [N] or |roll/yaw moment| [N m] left at the trim.
    iterations : int
    history : tuple of float
    continuation : tuple of tuple
        Per converged load step: load factor, AoA [rad], trim-surface deflection [rad],
        d AoA / d load, d delta / d load [rad] (see :class:`FlightTrimError`).
    """

    x: np.ndarray
    qr: np.ndarray
    params: np.ndarray
    u: np.ndarray
    speed: float
    rho: float
    gravity: float
    aoa: float
    pitch: float
    controls: dict
    trim_surface: str
    thrust: float
    positions: np.ndarray
    rotations: np.ndarray
    tip_node: int
    tip_deflection: float
    residual_norm: float
    lateral_residual: float
    iterations: int
    history: tuple[float, ...] = field(default_factory=tuple)
    continuation: tuple[tuple[float, ...], ...] = field(default_factory=tuple)


def _fold_suspected(path: list[tuple[float, ...]], growth: float = 3.0) -> bool:
    """True if the last AoA tangent d AoA / d load (column 3) exceeds ``growth`` times the
    first (at least two converged load steps). At a fold every tangent diverges; the AoA's
    is the robust one (the trim surface's may start near zero and change sign)."""
    if len(path) < 2:
        return False
    return bool(abs(path[-1][3]) > growth * max(abs(path[0][3]), 1e-12))


def wing_tip_node(model: FreeFlightModel) -> int:
    """Node with the largest starboard coordinate y (the right wing tip)."""
    return int(np.argmax(model.aircraft.nodes[:, 1]))


class _TrimFunctions:
    """Residual of the level-flight trim (structural, three longitudinal body and the aero
    state equations), its Jacobian w.r.t. ``y = [q, x_aero, theta, delta, T]`` and the
    lateral residuals, from the model's assembled residual and sparse Jacobian: the chain
    rule through the trim kinematics ``v = U (-cos theta, 0, -sin theta)``, ``quat =
    (cos theta/2, 0, sin theta/2, 0)`` and the inputs (no symbolic differentiation)."""

    def __init__(self, model: FreeFlightModel, surface: int):
        self.model, self.surface = model, surface
        lay = model.assembled.layout
        n, na = lay.n_q, 4 * lay.n_strips
        self.n, self.na = n, na
        nx = lay.n_x
        self.rows = np.concatenate([nx + np.arange(n), nx + n + np.array([0, 2, 4]),
                                    2 * n + np.arange(na)])
        self.lat_rows = nx + n + np.array([1, 3, 5])
        self.s = model.slices()

    def _state(self, y, u_fixed, p):
        m, n, na, s = self.model, self.n, self.na, self.s
        th, de, T = y[n + na], y[n + na + 1], y[n + na + 2]
        U = float(p[0])
        x = np.zeros(m.n_x)
        x[s["q"]] = y[:n]
        x[s["aero"]] = y[n:n + na]
        x[s["v"]] = [-U * np.cos(th), 0.0, -U * np.sin(th)]
        x[s["quat"]] = [np.cos(th / 2), 0.0, np.sin(th / 2), 0.0]
        u = np.array(u_fixed, dtype=float)
        if self.surface >= 0:
            u[self.surface] = de
        u[3 * m.n_surfaces:] = T
        return x, u, th, U

    def f(self, y, u_fixed, p, qr):
        m, n, na, s = self.model, self.n, self.na, self.s
        asm = m.assembled
        lay = asm.layout
        y = np.asarray(y, dtype=float)
        x, u, th, U = self._state(y, u_fixed, p)
        z, wg = np.zeros(lay.n_z), np.zeros(lay.n_strips)
        par = m.par(p, qr)
        ode, alg = asm.residual(x, z, u, wg, par)
        R = np.concatenate([np.asarray(ode).ravel(), np.asarray(alg).ravel()])
        J = asm.jacobian_csc(x, z, u, wg, par).tocsr()
        ny = n + na + 3
        # d[x, z, u, wg] / dy
        rows, cols, vals = [], [], []
        rows += list(range(n)) + list(range(2 * n, 2 * n + na))
        cols += list(range(n)) + list(range(n, n + na))
        vals += [1.0] * (n + na)
        iv, iq = s["v"].start, s["quat"].start
        rows += [iv, iv + 2, iq, iq + 2]
        cols += [n + na] * 4
        vals += [U * np.sin(th), -U * np.cos(th), -0.5 * np.sin(th / 2), 0.5 * np.cos(th / 2)]
        ou = lay.n_x + lay.n_z
        if self.surface >= 0:
            rows.append(ou + self.surface)
            cols.append(n + na + 1)
            vals.append(1.0)
        for k in range(m.n_thrust):
            rows.append(ou + 3 * m.n_surfaces + k)
            cols.append(n + na + 2)
            vals.append(1.0)
        D = sp.csr_matrix((vals, (rows, cols)), shape=(J.shape[1], ny))
        Jy = J[self.rows] @ D
        return R[self.rows], _Sparse(Jy), R[self.lat_rows]


class _Sparse:
    """A SciPy sparse matrix behind CasADi's ``DM.sparse()`` interface."""

    def __init__(self, m: sp.spmatrix):
        self._m = m

    def sparse(self) -> sp.csc_matrix:
        return sp.csc_matrix(self._m)


_CACHE: dict[tuple[int, int], _TrimFunctions] = {}


def trim_flight(model: FreeFlightModel, *, speed: float, rho: float,
                gravity: bool | float = True, trim_surface: str | None = None,
                controls: dict | None = None, steps: int = 1, tol: float = 1e-9,
                max_iter: int = 30, max_halvings: int = 6,
                start: FlightTrim | None = None) -> FlightTrim:
    """Trim the aircraft in steady symmetric level flight at (speed, rho).

    Parameters
    ----------
    model : FreeFlightModel
        Needs at least one thrust point and one control surface.
    speed : float
        Flight speed U [m/s] > 0.
    rho : float
        Air density [kg/m^3] > 0.
    gravity : bool or float
        Standard gravity (True) or a magnitude [m/s^2].
    trim_surface : str, optional
        Control surface that trims the pitching moment; default the aircraft's
        ``flight.trim_surface`` (else the first surface).
    controls : dict, optional
        Other surfaces held at fixed deflections [rad].
    steps : int
        Load-factor continuation steps (>= 1); a failed step is halved, never below
        ``1 / (steps 2**max_halvings)``.
    tol : float
        Residual tolerance relative to the weight (and the dynamic-pressure load).
    start : FlightTrim, optional
        Initial guess (e.g. the trim at a neighbouring speed).

    Raises
    ------
    FlightTrimError
        With the residual history, the last angle of attack, controls and thrust, and the
        continuation path. At every converged load step the tangent ``dy/d load = -J^-1
        dr/d load`` is computed (the residual is affine in gravity); an AoA tangent more
        than 3 times its value at the first step marks a suspected fold of the trim branch
        (the trimmed lift has a maximum below the weight: no trim nearby at full load,
        whatever the continuation).
    """
    p = model.params(speed=speed, rho=rho, gravity=gravity)
    if rho <= 0:
        raise ValueError(f"rho: trim needs air, density must be > 0 kg/m^3, got {rho}")
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps: must be an integer >= 1, got {steps!r}")
    ac = model.aircraft
    if model.n_thrust == 0:
        raise ValueError("model: trim needs a thrust point (aircraft thrust or build_free_flight"
                         "(..., thrust=...))")
    if model.n_surfaces == 0:
        raise ValueError("model: trim needs a control surface to balance the pitching moment")
    names = ac.aero.surface_names
    if trim_surface is None:
        fc = getattr(ac, "flight", None)
        trim_surface = getattr(fc, "trim_surface", None) or names[0]
    if trim_surface not in names:
        raise ValueError(f"trim_surface: {trim_surface!r} is not a control surface; surfaces "
                         f"are {names}")
    isurf = names.index(trim_surface)
    u_fixed = np.zeros(model.n_u)
    for name, val in (controls or {}).items():
        if name not in names or name == trim_surface:
            raise ValueError(f"controls: {name!r} must be a surface other than the trim "
                             f"surface; surfaces are {names}")
        if not np.isfinite(val):
            raise ValueError(f"controls[{name!r}]: deflection [rad] must be finite")
        u_fixed[names.index(name)] = float(val)
    key = (id(model.assembled), isurf)
    if key not in _CACHE:
        _CACHE[key] = _TrimFunctions(model, isurf)
    f = _CACHE[key].f
    beam = model.beam
    n, ns = model.n_q, model.n_strips
    g = float(p[2])
    strips = ac.aero
    qdyn = 0.5 * rho * speed**2
    area = float(np.sum(strips.chord * ac.lengths[strips.element]))
    cla = float(np.mean(strips.cl_alpha))
    weight = model.mass * g
    scale = max(1.0, weight, qdyn * area * 1e-2)
    if start is None:
        q, qr, xa = beam.q0(), beam.identity_ref(), np.zeros(4 * ns)
        th = float(np.clip(weight / (qdyn * area * cla), -0.3, 0.3))
        de = 0.0
        T = qdyn * area * float(np.mean(strips.cd0)) / model.n_thrust
    else:
        s = model.slices()
        q, qr = rebase(beam, start.x[s["q"]], start.qr)
        xa = start.x[s["aero"]].copy()
        th, de, T = start.aoa, start.controls[trim_surface], start.thrust
    y = np.concatenate([q, xa, [th, de, T]])
    history: list[float] = []
    iters = 0
    lam, dlam, halvings = 0.0, 1.0 / steps, 0
    dlam_min = 1.0 / (steps * 2**max_halvings) * (1 - 1e-9)
    lat = np.zeros(3)
    path: list[tuple[float, ...]] = []
    i_th, i_de = n + 4 * ns, n + 4 * ns + 1
    while lam < 1.0 - 1e-12:
        lam_k = min(1.0, lam + dlam)
        pk = p.copy()
        pk[2] = g * lam_k
        y_save, qr_save = y.copy(), qr.copy()
        converged = False
        for _ in range(max_iter):
            r, J, lat = f(y, u_fixed, pk, qr)
            r = np.asarray(r).ravel()
            lat = np.asarray(lat).ravel()
            res = float(np.abs(r[:n + 3]).max(initial=0.0))
            # round-off floor of each equation from its own Jacobian row: the stiff
            # structural rows of a stiffened aircraft cannot get below eps |J_i| |y|, but the
            # force and moment rows (entries ~ q S c_l_alpha) must meet the tolerance
            Js = sp.csr_matrix(J.sparse())
            row_max = np.asarray(abs(Js).max(axis=1).toarray()).ravel()[:n + 3]
            floor = 1e3 * np.finfo(float).eps * row_max * max(
                1.0, float(np.abs(y[:n]).max(initial=0.0)))
            history.append(res)
            if not np.all(np.isfinite(r)):
                break
            if (np.all(np.abs(r[:n + 3]) <= np.maximum(tol * scale, floor))
                    and np.abs(r[n + 3:]).max(initial=0.0) <= 1e-9 * speed):
                converged = True
                break
            dy = spla.spsolve(sp.csc_matrix(J.sparse()), -r)
            if not np.all(np.isfinite(dy)):
                break
            # limit the attitude and control steps (0.1 rad): keeps Newton in the attached-
            # flow range of the strip model from a poor first guess
            big = max(abs(dy[n + 4 * ns]), abs(dy[n + 4 * ns + 1])) / 0.1
            if big > 1:
                dy /= big
            y = y + dy
            q, qr = rebase(beam, y[:n], qr)
            y[:n] = q
            iters += 1
        if converged:
            lam, halvings = lam_k, 0
            if lam_k > 0 and g > 0:
                # tangent of the branch: r is affine in the load factor
                p0 = pk.copy()
                p0[2] = 0.0
                r0 = np.asarray(f(y, u_fixed, p0, qr)[0]).ravel()
                dy = spla.spsolve(sp.csc_matrix(J.sparse()), -(r - r0) / lam_k)
                path.append((lam, y[i_th], y[i_de], dy[i_th], dy[i_de]))
            dlam = min(2 * dlam, 1.0 - lam) if lam < 1 else dlam
            continue
        halvings += 1
        y, qr = y_save, qr_save
        if halvings > max_halvings or dlam / 2 < dlam_min:
            th, de, T = y[n + 4 * ns:]
            fold = _fold_suspected(path)
            msg = (f"trim did not converge at U = {speed:.4g} m/s, rho = {rho:.4g} kg/m^3: "
                   f"load factor {lam:.3g} reached, max|residual| {history[-1]:.3e} "
                   f"(tolerance {tol * scale:.3e}); last iterate AoA {np.rad2deg(th):.3f} "
                   f"deg, {trim_surface} {np.rad2deg(de):.3f} deg, thrust {T:.4g} N")
            if path:
                a = path[-1]
                msg += (f"; at load {a[0]:.3g}: d AoA/d load {np.rad2deg(a[3]):.3g} deg, "
                        f"d {trim_surface}/d load {np.rad2deg(a[4]):.3g} deg (first step "
                        f"{np.rad2deg(path[0][3]):.3g}, {np.rad2deg(path[0][4]):.3g} deg)")
            if fold:
                msg += ("; the tangent grows: suspected fold of the trim branch (the trimmed "
                        "lift peaks below the weight), no trim near this branch: change the "
                        "speed, the trim surface or the mass balance")
            raise FlightTrimError(msg, history=history, aoa=float(th),
                                  controls={trim_surface: float(de)}, thrust=float(T),
                                  load_factor=lam, continuation=path, fold_suspected=fold)
        dlam /= 2
    th, de, T = (float(v) for v in y[n + 4 * ns:])
    x = np.zeros(model.n_x)
    s = model.slices()
    x[s["q"]] = y[:n]
    x[s["aero"]] = y[n:n + 4 * ns]
    x[s["v"]] = [-speed * np.cos(th), 0.0, -speed * np.sin(th)]
    x[s["quat"]] = quat_from_pitch(th)
    u = u_fixed.copy()
    u[isurf] = de
    u[3 * model.n_surfaces:] = T
    lat_res = float(np.abs(lat).max(initial=0.0))
    if lat_res > max(1e-6 * scale, 1e-8):
        raise FlightTrimError(
            f"lateral equations not satisfied at the symmetric trim (max {lat_res:.3e} N or "
            f"N m): the aircraft is not laterally symmetric; symmetric level flight has no "
            f"solution without lateral controls", history=history, aoa=th,
            controls={trim_surface: de}, thrust=T, load_factor=1.0)
    controls_out = {nm: float(u[k]) for k, nm in enumerate(names)}
    pos = beam.dofs.positions(y[:n])
    tip = wing_tip_node(model)
    return FlightTrim(x=x, qr=qr, params=p, u=u, speed=float(speed), rho=float(rho),
                      gravity=g, aoa=th, pitch=th, controls=controls_out,
                      trim_surface=trim_surface, thrust=T, positions=pos,
                      rotations=rotation_vectors(qr), tip_node=tip,
                      tip_deflection=float(pos[tip, 2] - ac.nodes[tip, 2]),
                      residual_norm=history[-1], lateral_residual=lat_res, iterations=iters,
                      history=tuple(history),
                      continuation=tuple(tuple(float(v) for v in row) for row in path))

