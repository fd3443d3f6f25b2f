"""Coupled aeroelastic model: geometrically-exact beam + unsteady strip theory (CasADi).

One aerodynamic strip per lifting element, evaluated at the element mid-point in the
*deformed* section frame (follower loads). The states and equations are::

    x = [q, qd, x_aero]   (structure coordinates and rates; 4 aero states per strip)
    z = qdd               (accelerations: algebraic)
    q'      = qd
    qd'     = qdd
    x_aero' = f_aero(q, qd, x_aero, u, w_g)
    0       = R_struct(q, qd, qdd) - Q_aero(q, qd, qdd, x_aero, u, w_g)

``R_struct`` is the beam's Lagrangian residual (inertia, elasticity, gravity) and ``Q_aero``
the generalised aerodynamic forces (circulatory lift normal to the local relative wind and
drag along it by default, as in free flight; moment about the elastic axis; half of each
strip's load to each node of its element). The equations are assembled from the per-entity
kernels of :mod:`casgla.kernels` by :func:`casgla.assembly.assemble`, the same kernels as
the free-flying aircraft's. The apparent-mass terms depend on ``qdd``: they enter the
algebraic equation, never a symbolic inverse. Inputs ``u = [delta, delta_dot, delta_ddot]``
per control surface, the gust ``w_g`` per strip (inertial vertical velocity, positive up, at
the strip's leading edge), parameters ``p = [U_inf, rho, alpha_0]``: the free stream comes
at the root angle of attack ``alpha_0`` (body axes: the air moves with ``U (cos a, 0, sin
a)`` relative to a clamped wing).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from casgla.aircraft import Aircraft
from casgla.assembly import AssembledDAE, assemble, strip_table
from casgla.beam.model import BeamModel, build_beam
from casgla.kernels import LIFT_AXES, N_AERO, N_STRIP

__all__ = ["CoupledModel", "build_coupled", "N_AERO", "N_STRIP", "strip_table"]


@dataclass(frozen=True)
class CoupledModel:
    """Symbolic coupled aeroelastic model of a clamped wing (or of the structure of an
    aircraft held at its root).

    Attributes
    ----------
    beam : BeamModel
    n_q : int
        Structural coordinates (free nodal DOF).
    n_strips, n_surfaces : int
    strip_data : ndarray, shape (13, n_strips)
    strip_le_x : ndarray, shape (n_strips,)
        Body x of each strip's leading edge in the reference configuration [m] (for gust
        delays).
    dae : casadi.Function
        ``(x, z, u, wg, p, qr, env) -> (ode, alg)`` (SX, built on first use) with ``u`` (3
        n_surfaces,) ordered ``[delta (n_s), delta_dot (n_s), delta_ddot (n_s)]``, ``wg``
        (n_strips,), ``p = [U_inf, rho, alpha_0]``; of ``env``
        (:meth:`casgla.beam.model.BeamModel.env`) only the vertical gravity ``g_B = (0, 0,
        -g)`` is used.
    strip_loads : casadi.Function
        ``(x, z, u, wg, p, qr) -> (kin, L, M)``: per strip ``[Ut, Vn, q]`` (3, n_strips),
        lift [N/m] and moment about the elastic axis [N m/m].
    assembled : AssembledDAE
        The kernel assembly behind ``dae``: residual with its sparse Jacobian, compiled
        kernels (fast simulation and linearisation), parameters ``par`` from :meth:`par`.
    lift_axis : str
        ``"wind"`` or ``"normal"`` (:func:`casgla.kernels.strip_kernel`).
    """

    beam: BeamModel
    n_q: int
    n_strips: int
    n_surfaces: int
    strip_data: np.ndarray
    strip_le_x: np.ndarray
    assembled: AssembledDAE
    lift_axis: str = "wind"

    @cached_property
    def _symbolic(self) -> dict[str, ca.Function]:
        return _symbolic_functions(self)

    @property
    def dae(self) -> ca.Function:
        return self._symbolic["dae"]

    @property
    def strip_loads(self) -> ca.Function:
        return self._symbolic["strip_loads"]

    @property
    def aircraft(self) -> Aircraft:
        return self.beam.aircraft

    @property
    def n_x(self) -> int:
        return 2 * self.n_q + N_AERO * self.n_strips

    @property
    def n_u(self) -> int:
        return 3 * self.n_surfaces

    def params(self, *, speed: float, rho: float, aoa: float = 0.0) -> np.ndarray:
        """Parameter vector; ``speed`` [m/s] > 0, ``rho`` [kg/m^3] > 0, ``aoa`` [rad]."""
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed: the free-stream speed must be > 0 m/s, got {speed}")
        if not (np.isfinite(rho) and rho > 0):
            raise ValueError(f"rho: the air density must be > 0 kg/m^3, got {rho}")
        if not (np.isfinite(aoa) and abs(aoa) < np.pi / 2):
            raise ValueError(f"aoa: root angle of attack must be in (-90, 90) deg, got "
                             f"{np.rad2deg(aoa)} deg")
        return np.array([speed, rho, aoa], dtype=float)

    def par(self, params: np.ndarray, qr: np.ndarray, gravity: float) -> np.ndarray:
        """Assembly parameters ``par`` of ``params = [U, rho, alpha_0]``, the reference
        quaternions ``qr`` and the gravity magnitude [m/s^2]."""
        U, rho, a = (float(v) for v in params)
        return self.assembled.layout.par(qr, rho=rho, g=float(gravity),
                                         v_air=U * np.array([np.cos(a), 0.0, np.sin(a)]))

    def x0(self) -> np.ndarray:
        """Undeformed state, aero states zero."""
        x = np.zeros(self.n_x)
        x[: self.n_q] = self.beam.q0()
        return x


def _par_sym(asm: AssembledDAE, p, qr, g):
    """Symbolic ``par`` of ``p = [U, rho, alpha]``, ``qr`` and the gravity ``g``."""
    return ca.vertcat(qr, p[1], g, p[0] * ca.cos(p[2]), 0, p[0] * ca.sin(p[2]), 0)


def build_coupled(aircraft: Aircraft, *, profile_drag: bool = True, lift_axis: str = "wind",
                  use_c: bool | None = None) -> CoupledModel:
    """Build the coupled aeroelastic model of a clamped aircraft definition.

    Parameters
    ----------
    aircraft : Aircraft
    profile_drag : bool
        Include the strips' profile drag (c_d0). Its chordwise preload couples out-of-plane
        bending and torsion through the deflection (drag x vertical offset twists the
        wing), which lowers the divergence speed of a very flexible wing noticeably.
        Classical linear flutter/divergence analyses of the unloaded wing leave it out:
        ``profile_drag=False``.
    lift_axis : {"wind", "normal"}
        Direction of the circulatory lift (:func:`casgla.kernels.strip_kernel`): normal to
        the local relative wind with the profile drag along it (default, the same as
        :func:`casgla.flight.model.build_free_flight`), or along the chord normal with the
        drag along the chord (no leading-edge suction; the default before both families
        shared one strip kernel, kept for comparison).
    use_c : bool, optional
        Compiled kernels for the assembled residual and Jacobian (default: yes when a C
        compiler works, :func:`casgla.assembly.assemble`).
    """
    if lift_axis not in LIFT_AXES:
        raise ValueError(f"lift_axis: must be one of {LIFT_AXES}, got {lift_axis!r}")
    if aircraft.aero is None:
        raise ValueError(f"model {aircraft.name!r} has no aerodynamic strips ([beams.aero])")
    beam = build_beam(aircraft, expand=False)
    asm = assemble(aircraft, free=False, profile_drag=profile_drag, lift_axis=lift_axis,
                   use_c=use_c)
    lay = asm.layout
    sdat, le_x = strip_table(aircraft, profile_drag)
    return CoupledModel(beam, lay.n_q, lay.n_strips, lay.n_surfaces, sdat, le_x, asm,
                        lift_axis)


def _symbolic_functions(m: CoupledModel) -> dict[str, ca.Function]:
    """The SX DAE and strip loads in the signatures of :class:`CoupledModel`."""
    asm = m.assembled
    lay = asm.layout
    n, ns, nn = lay.n_q, lay.n_strips, m.aircraft.n_nodes
    x, z = ca.SX.sym("x", lay.n_x), ca.SX.sym("z", n)
    u, wg = ca.SX.sym("u", lay.n_u), ca.SX.sym("wg", ns)
    p, qr, env = ca.SX.sym("p", 3), ca.SX.sym("qr", 4 * nn), ca.SX.sym("env", 9)
    ode, alg = asm.expanded(x, z, u, wg, _par_sym(asm, p, qr, -env[8]))
    dae = ca.Function("coupled_dae", [x, z, u, wg, p, qr, env], [ode, alg],
                      ["x", "z", "u", "wg", "p", "qr", "env"], ["ode", "alg"])
    kin, Ls, Ms = asm.strip_outputs(x, z, u, wg, _par_sym(asm, p, qr, 0.0))[:3]
    strip_loads = ca.Function("strip_loads", [x, z, u, wg, p, qr], [kin, Ls, Ms],
                              ["x", "z", "u", "wg", "p", "qr"], ["kin", "L", "M"])
    return {"dae": dae, "strip_loads": strip_loads}
