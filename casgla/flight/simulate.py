"""Nonlinear free-flight simulation with IDAS under gusts, control and thrust inputs.

Starts from a trim (or any consistent :class:`FlightState`); rotations are measured from
the start's nodal frames, the accelerations are made consistent before the first step,
and the gust reaches each strip at its own time (:class:`casgla.gust.GustField` built on
``model.strip_le_x``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from casgla.dae import IDAS, wrapped_dae
from casgla.flight.kinematics import euler_angles
from casgla.flight.model import FreeFlightModel
from casgla.gust import GustField

__all__ = ["FlightState", "FlightSimulation", "simulate_flight"]


@dataclass(frozen=True)
class FlightState:
    """A starting point of a simulation.

    Attributes
    ----------
    x : ndarray (n_x,)
        State (see :class:`casgla.flight.model.FreeFlightModel`).
    qr : ndarray (4 n_nodes,)
        Nodal reference quaternions.
    params : ndarray (3,)
        ``[U_inf, rho, g]``.
    u : ndarray (n_u,)
        Held inputs.
    """

    x: np.ndarray
    qr: np.ndarray
    params: np.ndarray
    u: np.ndarray


@dataclass(frozen=True)
class FlightSimulation:
    """Time histories of a free-flight simulation.

    Attributes
    ----------
    t : ndarray (nt,)
        Times [s].
    x : ndarray (nt, n_x)
        States.
    z : ndarray (nt, n_z)
        Accelerations ``[qdd, v_B', omega_B']``.
    u : ndarray (nt, n_u)
        Inputs.
    gust : ndarray (nt, n_strips)
        Gust seen by each strip [m/s].
    quat_norm : ndarray (nt,)
        |quat| (1 up to the integration error).
    euler : ndarray (nt, 3)
        Roll, pitch, yaw [rad].
    tip_z : ndarray (nt,)
        Wing-tip vertical displacement relative to the body, from the undeformed
        position [m].
    wall_time : float
        Integration wall time [s].
    stats : dict
    """

    t: np.ndarray
    x: np.ndarray
    z: np.ndarray
    u: np.ndarray
    gust: np.ndarray
    quat_norm: np.ndarray
    euler: np.ndarray
    tip_z: np.ndarray
    wall_time: float
    stats: dict


def simulate_flight(model: FreeFlightModel, start, t_grid: np.ndarray, *,
                    gust: GustField | None = None,
                    controls: Callable[[ca.SX], ca.SX] | None = None,
                    rtol: float, atol: float, max_step: float | None = None,
                    max_order: int = 2, progress=None) -> FlightSimulation:
    """Integrate the nonlinear free-flight DAE from ``start``.

    Parameters
    ----------
    model : FreeFlightModel
    start : FlightTrim or FlightState
        Initial state, nodal frames, parameters and held inputs.
    t_grid : ndarray
        Output times [s], increasing, starting at the initial time.
    gust : GustField, optional
        Vertical (inertial) gust per strip; ``gust.x`` must be ``model.strip_le_x``.
    controls : callable, optional
        ``controls(t) -> du`` (n_u,), a CasADi expression of the SX time ``t`` added to the
        held inputs: ``[delta, delta_dot, delta_ddot]`` per surface [rad, rad/s, rad/s^2]
        and thrust per thrust point [N].
    rtol, atol : float
        IDAS tolerances.
    max_step : float, optional
        Largest step [s] (default 0.05 s).
    max_order : int
        Largest BDF order (2: A-stable).
    progress : casgla.io.Progress, optional
        Reports the simulated time reached (see :func:`casgla.dae.integrate_dae`).
    """
    ns = model.n_strips
    asm = model.assembled
    lay = asm.layout
    ts = ca.SX.sym("t")
    if gust is not None:
        if gust.x.shape != (ns,):
            raise ValueError(f"gust: the gust field needs one position per strip ({ns}); "
                             f"build it with x=model.strip_le_x")
        wg_sx = gust.as_function()(ts)
    else:
        wg_sx = ca.SX.zeros(ns)
    u_sx = ca.SX(ca.DM(np.asarray(start.u, float)))
    if controls is not None:
        du = controls(ts)
        if du.shape[0] != model.n_u:
            raise ValueError(f"controls: must return {model.n_u} values (surface "
                             f"[delta, delta_dot, delta_ddot] per surface, then thrust [N])")
        u_sx = u_sx + du
    fw = ca.Function("w", [ts], [wg_sx, u_sx])
    t = ca.MX.sym("t")
    X, z, p = ca.MX.sym("x", lay.n_x), ca.MX.sym("z", lay.n_z), ca.MX.sym("p", 0)
    wg, u = fw(t)
    par = model.par(start.params, start.qr)
    dae = wrapped_dae(asm, t=t, X=X, z=z, p=p, x=X, u=u, wg=wg, par=ca.DM(par),
                      name="flight_gust")
    t_grid = np.asarray(t_grid, dtype=float)
    w0, u0 = (np.asarray(v).ravel() for v in fw(t_grid[0]))
    z0 = asm.consistent_z(np.asarray(start.x, float), u0, w0, par)
    t1 = time.perf_counter()
    idas = IDAS(dae, rtol=rtol, atol=atol, max_step=0.05 if max_step is None else max_step,
                name="flight_gust", max_order=max_order)
    res = idas.run(t_grid, np.asarray(start.x, float), z0, np.zeros(0), progress=progress)
    wall = time.perf_counter() - t1
    s = model.slices()
    quat = res.x[:, s["quat"]]
    wv, uv = (np.asarray(a).T.reshape(res.t.size, -1) for a in fw.map(res.t.size)(res.t))
    tip = int(np.argmax(model.aircraft.nodes[:, 1]))
    if tip == model.aircraft.root_node:
        tip_z = np.zeros(res.t.size)
    else:
        k = model.beam.dofs.node_slice(tip).start + 2
        tip_z = res.x[:, k] - model.aircraft.nodes[tip, 2]
    return FlightSimulation(res.t, res.x, res.z, uv, wv, np.linalg.norm(quat, axis=1),
                            np.array([euler_angles(qq) for qq in quat]), tip_z, wall,
                            res.stats)
