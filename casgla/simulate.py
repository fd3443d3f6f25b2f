"""Full nonlinear time simulation of the coupled wing with IDAS under gusts and flap inputs.

The simulation starts from a static aeroelastic equilibrium (:func:`casgla.trim.static_
equilibrium`); rotations are measured from the equilibrium's nodal frames, so the
rotation vectors stay small. The gust reaches each strip at its own time (leading-edge
position, :class:`casgla.gust.GustField`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from casgla.dae import IDAS, wrapped_dae
from casgla.gust import GustField
from casgla.model import CoupledModel
from casgla.outputs import root_moment, root_strains, wing_axes
from casgla.trim import TrimResult

__all__ = ["WingSimulation", "simulate_wing"]


@dataclass(frozen=True)
class WingSimulation:
    """Time histories of a nonlinear simulation.

    Attributes
    ----------
    t : ndarray (nt,)
        Times [s].
    x : ndarray (nt, n_x)
        States ``[q, qd, x_aero]`` (rotations relative to the equilibrium frames).
    tip_z : ndarray (nt,)
        Tip vertical displacement from the undeformed position [m].
    tip_z_trim : float
        Its value at the equilibrium [m].
    root_moment : ndarray (nt,)
        Root bending moment [N m]: the root element's section moment about the root
        chord axis, positive tip up on either wing (:mod:`casgla.outputs`).
    flap : ndarray (nt, n_surfaces)
        Flap angles [rad].
    gust : ndarray (nt, n_strips)
        Gust velocity seen by each strip [m/s].
    wall_time : float
        Integration wall time [s].
    stats : dict
        IDAS statistics.
    """

    t: np.ndarray
    x: np.ndarray
    tip_z: np.ndarray
    tip_z_trim: float
    root_moment: np.ndarray
    flap: np.ndarray
    gust: np.ndarray
    wall_time: float
    stats: dict

    @property
    def tip_z_increment(self) -> np.ndarray:
        """Tip displacement relative to the equilibrium [m]."""
        return self.tip_z - self.tip_z_trim


def root_bending_moment(model: CoupledModel, eps: np.ndarray) -> np.ndarray:
    """Root bending moment [N m] from the root element's strains ``eps`` (6, nt): the
    section moment about the root chord axis, positive tip up on either wing
    (:func:`casgla.outputs.root_moment`)."""
    return root_moment(model.beam, wing_axes(model.aircraft), eps)


def simulate_wing(model: CoupledModel, trim: TrimResult, t_grid: np.ndarray, *,
                  gust: GustField | None = None,
                  flap: Callable[[ca.SX], ca.SX] | None = None,
                  rtol: float, atol: float, max_step: float | None = None,
                  progress=None) -> WingSimulation:
    """Integrate the nonlinear coupled wing from the equilibrium ``trim``.

    Parameters
    ----------
    model : CoupledModel
    trim : TrimResult
        Initial equilibrium (flight condition and held flap angles).
    t_grid : ndarray
        Output times [s], starting at the initial time.
    gust : GustField, optional
        Vertical gust per strip; its ``x`` must be ``model.strip_le_x`` (one per strip).
    flap : callable, optional
        ``flap(t) -> [delta, delta_dot, delta_ddot]`` per surface (3 n_surfaces,) as a CasADi
        expression of the SX symbol ``t``, added to the equilibrium flap angles.
    rtol, atol : float
        IDAS tolerances.
    max_step : float, optional
        Largest step [s]; default a tenth of the shortest gust or 0.05 s.
    progress : casgla.io.Progress, optional
        Reports the simulated time reached (see :func:`casgla.dae.integrate_dae`).
    """
    import time

    if trim.forces is not None and np.any(trim.forces):
        raise ValueError("trim: an equilibrium under applied nodal forces "
                         "(static_equilibrium(forces=...)) cannot start a simulation, whose "
                         "DAE has no applied loads; it would leave the equilibrium at t = 0")
    n, ns = model.n_q, model.n_strips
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
    u_sx = ca.SX(ca.DM(trim.u))
    if flap is not None:
        du = flap(ts)
        if du.shape[0] != model.n_u:
            raise ValueError(f"flap: must return {model.n_u} values [delta, delta_dot, "
                             f"delta_ddot] per surface")
        u_sx = u_sx + du
    fw = ca.Function("w", [ts], [wg_sx, u_sx])
    t = ca.MX.sym("t")
    X, z, p = ca.MX.sym("x", lay.n_x), ca.MX.sym("z", lay.n_z), ca.MX.sym("p", 0)
    wg, u = fw(t)
    par = model.par(trim.params, trim.qr, trim.gravity)
    dae = wrapped_dae(asm, t=t, X=X, z=z, p=p, x=X, u=u, wg=wg, par=ca.DM(par),
                      name="wing_gust")
    t0 = float(np.asarray(t_grid)[0])
    w0, u0 = (np.asarray(v).ravel() for v in fw(t0))
    z0 = asm.consistent_z(trim.x, u0, w0, par)
    t1 = time.perf_counter()
    res = IDAS(dae, rtol=rtol, atol=atol, max_step=0.05 if max_step is None else max_step,
               name="wing_gust").run(np.asarray(t_grid, dtype=float), trim.x, z0, np.zeros(0),
                                     progress=progress)
    wall = time.perf_counter() - t1

    beam = model.beam
    axes = wing_axes(model.aircraft)
    tip = axes.tip_node
    k = int(np.flatnonzero(beam.dofs.free_nodes == tip)[0])
    tip_z = res.x[:, 6 * k + 2]
    root_m = root_moment(beam, axes, root_strains(beam, axes, res.x[:, :n], trim.qr))
    wv, uv = (np.asarray(a).T for a in fw.map(res.t.size)(res.t))
    return WingSimulation(res.t, res.x, tip_z, float(trim.positions[tip, 2]), root_m,
                          uv[:, : model.n_surfaces], wv, wall, res.stats)
