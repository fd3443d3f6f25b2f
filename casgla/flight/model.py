"""Free-flying flexible aircraft: structure, strip aerodynamics and flight dynamics (CasADi).

The body frame B has its origin at the body-axes origin of the model (``Aircraft.nodes``
coordinates) and the reference node ``Aircraft.root_node`` is clamped to it. States and
algebraic variables (all body axes except the attitude and the position)::

    x = [q, qd, x_aero, v_B, omega_B, quat, X_I]      z = [qdd, v_B', omega_B']

* ``q`` free nodal coordinates relative to B (positions [m], rotation vectors [rad]),
  ``qd`` their rates, ``x_aero`` 4 aerodynamic states per strip (2 Wagner, 2 Kuessner);
* ``v_B`` [m/s], ``omega_B`` [rad/s] the inertial velocity of the origin and the angular
  velocity of B, in body axes (quasi-coordinates);
* ``quat`` Hamilton attitude (scalar first, body to inertial), ``X_I`` [m] the inertial
  position of the origin.

With the total kinetic energy ``T(q, qd, v, w)`` (elements and lumped masses, exact
rigid-body/flexible coupling), strain energy ``U(q)`` and gravity potential
``V = -g_B . S(q)`` (``S`` the first mass moment about the origin, ``g_B = R^T g_I``), the
equations are Lagrange's for ``q`` and Kirchhoff's (Boltzmann-Hamel) for the
quasi-coordinates::

    d/dt(dT/dqd) - dT/dq + dU/dq + dV/dq = Q_q
    d/dt(dT/dv) + w x dT/dv              = F_aero + F_thrust + m g_B
    d/dt(dT/dw) + w x dT/dw + v x dT/dv  = M_aero + M_thrust + S x g_B

Each ``d/dt`` is expanded with exact directional derivatives (``jtimes``), so the
algebraic equation is ``M(q) z + h(x) = 0`` with the generalised mass matrix (including
the aerodynamic apparent mass) kept as an operator. They are assembled entity by entity
(elements, lumped masses, strips, thrust points) from the kernels of :mod:`casgla.kernels`
(:func:`casgla.assembly.assemble`), which are also the clamped wing's. Kinematics::

    quat' = 1/2 quat (x) [0, omega_B] + k (1 - |quat|^2) quat,    X_I' = R(quat) v_B

The aerodynamic strip of each lifting element is the clamped wing's, with the local air
velocity ``-(v_B + omega_B x r + r')`` (still air) and the section angular
velocity ``omega_B + omega_elastic``; the gust is an inertial vertical velocity whose
component along the deformed section normal drives the Kuessner states.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from casgla.aircraft import Aircraft
from casgla.assembly import AssembledDAE, assemble, strip_table
from casgla.beam.model import BeamModel, build_beam
from casgla.beam.rotations import quat_normalised, rotmat_from_quat
from casgla.flight.kinematics import GRAVITY
from casgla.kernels import N_AERO, N_STRIP

__all__ = ["ThrustPoint", "FreeFlightModel", "build_free_flight", "stiffened", "N_AERO"]

N_PAR = 3  # U_inf, rho, g


@dataclass(frozen=True)
class ThrustPoint:
    """A thrust force applied at a node (for aircraft definitions without thrust).

    Attributes
    ----------
    name : str
    node : int
        Node index.
    direction : ndarray, shape (3,)
        Unit direction of positive thrust, body axes (forward is -x).
    follower : bool
        The direction turns with the node's rotation.
    """

    name: str
    node: int
    direction: Any = (-1.0, 0.0, 0.0)
    follower: bool = False

    def __post_init__(self) -> None:
        d = np.asarray(self.direction, dtype=float).reshape(-1)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or abs(np.linalg.norm(d) - 1) > 1e-9:
            raise ValueError(f"direction: thrust direction must be a unit 3-vector (body axes), "
                             f"got {self.direction!r}")
        d.flags.writeable = False
        object.__setattr__(self, "direction", d)


def stiffened(aircraft: Aircraft, factor: float = 1e4) -> Aircraft:
    """Copy of ``aircraft`` with every section stiffness multiplied by ``factor`` (> 0): the
    rigid-aircraft limit used to check trim and flight modes against closed forms."""
    if not (np.isfinite(factor) and factor > 0):
        raise ValueError(f"factor: stiffness multiplier must be > 0, got {factor}")
    return dataclasses.replace(aircraft, stiffness=np.asarray(aircraft.stiffness) * factor)


@dataclass(frozen=True)
class FreeFlightModel:
    """Symbolic model of a free-flying flexible aircraft (see the module docstring).

    Attributes
    ----------
    beam : BeamModel
        Structure with the reference node clamped to the body frame.
    n_q, n_strips, n_surfaces : int
    thrust : tuple of ThrustPoint-like
        Thrust points (``name``, ``node``, ``direction``, ``follower``).
    strip_data : ndarray, shape (13, n_strips)
    strip_le_x : ndarray, shape (n_strips,)
        Body x of each strip's leading edge, undeformed [m] (gust arrival delays).
    mass : float
        Total mass [kg].
    quat_stabilisation : float
        Norm-restoring rate ``k`` of the quaternion kinematics [1/s].
    dae : casadi.Function
        ``(x, z, u, wg, p, qr) -> (ode, alg)`` (SX, built on first use); ``u = [delta
        (n_s), delta_dot (n_s), delta_ddot (n_s), thrust (n_thrust)]`` [rad, rad/s, rad/s^2,
        N], ``wg`` (n_strips,) inertial vertical gust at each strip's leading edge [m/s],
        ``p = [U_inf, rho, g]`` [m/s, kg/m^3, m/s^2] (U_inf is only a reference: the airspeed
        follows from v_B).
    energy : casadi.Function
        ``(x, qr, p) -> (T, U, V)`` kinetic, strain and gravitational energy [J]
        (``V = -m g_I . X_cg``).
    momentum : casadi.Function
        ``(x, qr) -> (P_I, H_I)``: linear momentum [kg m/s] and angular momentum about the
        inertial origin [kg m^2/s], inertial axes.
    loads : casadi.Function
        ``(x, z, u, wg, p, qr) -> (F_aero, M_aero, F_thrust, M_thrust)`` resultants about
        the body origin, body axes [N, N m].
    strip_loads : casadi.Function
        ``(x, z, u, wg, p, qr) -> (kin, L, M)``: per strip ``[Ut, Vn, q]`` (3, n_strips),
        lift [N/m] and moment about the elastic axis [N m/m].
    assembled : casgla.assembly.AssembledDAE
        The kernel assembly behind ``dae`` (residual with its sparse Jacobian, compiled
        kernels), parameters from :meth:`par`.
    lift_axis : str
        ``"wind"`` or ``"normal"``, see :func:`build_free_flight`.
    """

    beam: BeamModel
    n_q: int
    n_strips: int
    n_surfaces: int
    thrust: tuple
    strip_data: np.ndarray
    strip_le_x: np.ndarray
    mass: float
    quat_stabilisation: float
    assembled: AssembledDAE
    lift_axis: str = "wind"

    # symbolic functions, built on first use (the fast paths use ``assembled``)
    @cached_property
    def _symbolic(self) -> dict[str, ca.Function]:
        return _symbolic_functions(self)

    @property
    def dae(self) -> ca.Function:
        return self._symbolic["dae"]

    @property
    def energy(self) -> ca.Function:
        return self._symbolic["energy"]

    @property
    def momentum(self) -> ca.Function:
        return self._symbolic["momentum"]

    @property
    def loads(self) -> ca.Function:
        return self._symbolic["loads"]

    @property
    def strip_loads(self) -> ca.Function:
        return self._symbolic["strip_loads"]

    @property
    def aircraft(self) -> Aircraft:
        return self.beam.aircraft

    @property
    def n_thrust(self) -> int:
        return len(self.thrust)

    @property
    def n_x(self) -> int:
        return 2 * self.n_q + N_AERO * self.n_strips + 13

    @property
    def n_z(self) -> int:
        return self.n_q + 6

    @property
    def n_u(self) -> int:
        return 3 * self.n_surfaces + self.n_thrust

    def slices(self) -> dict[str, slice]:
        """Slices of the state vector: ``q, qd, aero, v, w, quat, pos``."""
        n, na = self.n_q, N_AERO * self.n_strips
        o = 2 * n + na
        return {"q": slice(0, n), "qd": slice(n, 2 * n), "aero": slice(2 * n, o),
                "v": slice(o, o + 3), "w": slice(o + 3, o + 6), "quat": slice(o + 6, o + 10),
                "pos": slice(o + 10, o + 13)}

    def state_names(self) -> tuple[str, ...]:
        """A name per state (structural DOF as ``q[node].x`` etc.)."""
        comp = ("x", "y", "z", "psi_x", "psi_y", "psi_z")
        qn = [f"q[{k}].{c}" for k in self.beam.dofs.free_nodes for c in comp]
        aero = [f"aero[{s}].{i}" for s in range(self.n_strips) for i in range(N_AERO)]
        return tuple(qn + [f"d/dt {s}" for s in qn] + aero
                     + ["v_B.x", "v_B.y", "v_B.z", "omega_B.x", "omega_B.y", "omega_B.z",
                        "quat.w", "quat.x", "quat.y", "quat.z", "X_I.x", "X_I.y", "X_I.z"])

    def params(self, *, speed: float, rho: float, gravity: bool | float = True) -> np.ndarray:
        """Parameter vector ``[U_inf, rho, g]``; speed [m/s] > 0, rho [kg/m^3] >= 0,
        gravity True (standard), False (none) or a magnitude [m/s^2] >= 0."""
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed: the flight speed must be > 0 m/s, got {speed}")
        if not (np.isfinite(rho) and rho >= 0):
            raise ValueError(f"rho: the air density must be >= 0 kg/m^3, got {rho}")
        g = GRAVITY if gravity is True else float(gravity or 0.0)
        if not (np.isfinite(g) and g >= 0):
            raise ValueError(f"gravity: magnitude must be >= 0 m/s^2, got {gravity}")
        return np.array([speed, rho, g], dtype=float)

    def par(self, params: np.ndarray, qr: np.ndarray) -> np.ndarray:
        """Assembly parameters ``par`` of ``params = [U, rho, g]`` and the reference
        quaternions ``qr``."""
        return self.assembled.layout.par(qr, rho=float(params[1]), g=float(params[2]),
                                         k_quat=self.quat_stabilisation)

    def x0(self, *, v_body=(0.0, 0.0, 0.0), omega_body=(0.0, 0.0, 0.0),
           quat=(1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
        """Undeformed state with the given body velocities and attitude, aero states 0."""
        x = np.zeros(self.n_x)
        s = self.slices()
        x[s["q"]] = self.beam.q0()
        x[s["v"]] = v_body
        x[s["w"]] = omega_body
        x[s["quat"]] = np.asarray(quat, float) / np.linalg.norm(quat)
        return x

    def consistent_z(self, x: np.ndarray, u: np.ndarray, wg: np.ndarray, p: np.ndarray,
                     qr: np.ndarray) -> np.ndarray:
        """Accelerations ``z`` solving the (affine in z) algebraic equation at ``x``."""
        return self.assembled.consistent_z(x, u, wg, self.par(p, qr))


def build_free_flight(aircraft: Aircraft, *, profile_drag: bool = True,
                      thrust: tuple | None = None, quat_stabilisation: float = 1.0,
                      lift_axis: str = "wind", use_c: bool | None = None) -> FreeFlightModel:
    """Build the free-flight DAE of ``aircraft`` (its reference node = body-frame node).

    Parameters
    ----------
    aircraft : Aircraft
        Any boundary type: the reference node ``root_node`` is clamped to the body frame
        (a clamped definition is flown free about its clamp node).
    profile_drag : bool
        Include the strips' profile drag c_d0.
    thrust : tuple of ThrustPoint, optional
        Thrust points; default ``aircraft.thrust`` (none if the definition has none).
    quat_stabilisation : float
        Rate k [1/s] >= 0 of the quaternion norm restoring term.
    lift_axis : {"wind", "normal"}
        Direction of the circulatory strip lift. ``"wind"`` (default): normal to the air
        velocity relative to the section in the section plane (gust included), with the
        profile drag along it: the Kutta-Joukowski force (thin-aerofoil leading-edge suction
        cancels the chordwise part of the normal force), so the trim thrust is the profile
        drag. ``"normal"``: along the chord normal with the drag along the chord, as in the
        clamped-wing model :mod:`casgla.model`; in free flight ``L sin(alpha)`` then acts as
        a fictitious drag (the UAV trims with 3.6 times its profile drag), and on a strongly
        bent wing that aft force, applied above the inner wing, twists it nose-up (the Patil
        HALE aircraft trims 4 deg below the published elastic trim, docs/flight.md). The
        apparent-mass lift acts along the normal in both.
    use_c : bool, optional
        Compiled kernels for the assembled residual and Jacobian
        (:func:`casgla.assembly.assemble`).
    """
    if lift_axis not in ("wind", "normal"):
        raise ValueError(f"lift_axis: must be 'wind' or 'normal', got {lift_axis!r}")
    if not (np.isfinite(quat_stabilisation) and quat_stabilisation >= 0):
        raise ValueError(f"quat_stabilisation: rate must be >= 0 1/s, got {quat_stabilisation}")
    thrust = tuple(getattr(aircraft, "thrust", ()) or ()) if thrust is None else tuple(thrust)
    nn = aircraft.n_nodes
    for t in thrust:
        if not 0 <= int(t.node) < nn:
            raise ValueError(f"thrust {t.name!r}: node must be in [0, {nn - 1}], got {t.node}")
    beam = build_beam(aircraft, expand=False)
    asm = assemble(aircraft, free=True, profile_drag=profile_drag, lift_axis=lift_axis,
                   thrust=thrust, use_c=use_c)
    lay = asm.layout
    n, ns = lay.n_q, lay.n_strips
    sdat, le_x = (strip_table(aircraft, profile_drag) if ns
                  else (np.zeros((N_STRIP, 0)), np.zeros(0)))
    return FreeFlightModel(beam, n, ns, lay.n_surfaces, thrust, sdat, le_x,
                           aircraft.total_mass(), float(quat_stabilisation), asm,
                           lift_axis=lift_axis)


def _symbolic_functions(m: FreeFlightModel) -> dict[str, ca.Function]:
    """The model's symbolic functions: DAE (SX, from the kernels), energies, momenta and
    resultants (see :class:`FreeFlightModel`)."""
    asm, beam = m.assembled, m.beam
    lay = asm.layout
    n, ns, nn = lay.n_q, lay.n_strips, m.aircraft.n_nodes
    x, z = ca.SX.sym("x", lay.n_x), ca.SX.sym("z", lay.n_z)
    u, wg = ca.SX.sym("u", lay.n_u), ca.SX.sym("wg", ns)
    p, qr = ca.SX.sym("p", N_PAR), ca.SX.sym("qr", 4 * nn)
    par = _par_sym(p, qr, m.quat_stabilisation)
    ode, alg = asm.expanded(x, z, u, wg, par)
    dae = ca.Function("flight_dae", [x, z, u, wg, p, qr], [ode, alg],
                      ["x", "z", "u", "wg", "p", "qr"], ["ode", "alg"])

    # energies and momenta from the beam's energy function (an independent path: the
    # conservation tests compare them with the kernels' equations of motion)
    s = lay.slices()
    q, qd = x[s["q"]], x[s["qd"]]
    v, w, quat, pos = x[s["v"]], x[s["w"]], x[s["quat"]], x[s["pos"]]
    g = p[2]
    Rq = rotmat_from_quat(quat_normalised(quat))
    zero3 = ca.SX.zeros(3)
    T, U, _ = beam.energy(q, qd, qr, ca.vertcat(v, w, zero3))
    gs = ca.SX.sym("gs", 3)
    _, _, Vg = beam.energy(q, ca.SX.zeros(n), qr, ca.vertcat(zero3, zero3, gs))
    S = -ca.gradient(Vg, gs)  # first mass moment about the origin (independent of gs)
    mom = ca.gradient(T, ca.vertcat(v, w))
    Pv, Hw = mom[:3], mom[3:]
    g_I = ca.vertcat(0, 0, -g)
    energy = ca.Function("flight_energy", [x, qr, p],
                         [T, U, -ca.dot(g_I, m.mass * pos + Rq @ S)],
                         ["x", "qr", "p"], ["T", "U", "V"])
    PI = Rq @ Pv
    momentum = ca.Function("flight_momentum", [x, qr], [PI, ca.cross(pos, PI) + Rq @ Hw],
                           ["x", "qr"], ["P_I", "H_I"])
    ins = [x, z, u, wg, p, qr]
    names = ["x", "z", "u", "wg", "p", "qr"]
    loads = ca.Function("flight_loads", ins, asm.resultants(x, z, u, wg, par), names,
                        ["F_aero", "M_aero", "F_thrust", "M_thrust"])
    kin, Ls, Mea = asm.strip_outputs(x, z, u, wg, par)[:3]
    strip_loads = ca.Function("flight_strip_loads", ins, [kin, Ls, Mea], names,
                              ["kin", "L", "M"])
    return {"dae": dae, "energy": energy, "momentum": momentum, "loads": loads,
            "strip_loads": strip_loads}


def _par_sym(p, qr, k_quat: float):
    """Symbolic assembly parameters of ``p = [U, rho, g]`` and ``qr`` (still air)."""
    return ca.vertcat(qr, p[1], p[2], 0, 0, 0, float(k_quat))
