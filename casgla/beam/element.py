"""Geometrically-exact two-node beam element, written as energies in CasADi.

Each node carries its position ``x`` (body axes) and a rotation vector ``psi``; the node's
rotation from the reference configuration is ``Lambda = exp(psi) Lambda_ref`` (spatial,
``Lambda_ref`` a unit quaternion parameter used to re-base large static rotations).
An element's section triad at node i is ``Lambda_i R0`` with ``R0`` the element's reference
section frame (columns e1 along the element, e2, e3).

Strains (objective, one-point quadrature; cf. Simo & Vu-Quoc 1986, Crisfield & Jelenic
1999): with ``phi = log(Lambda_1^T Lambda_2)`` and the mid-rotation
``Lambda_m = Lambda_1 exp(phi / 2)``::

    gamma = R0^T Lambda_m^T (x2 - x1) / L0 - e1          (force strain)
    kappa = R0^T phi / L0                                 (moment strain)
    U     = L0 / 2 * [gamma; kappa]^T C [gamma; kappa]

Optional stiffness-proportional (Kelvin-Voigt) damping of the strain rates, with damping
times ``beta_f`` (force strains gamma) and ``beta_m`` (moment strains kappa), enters as the
dissipation function ``D = L0 / 2 * eps_dot^T B C B eps_dot`` with ``B = diag(sqrt(beta))``:
the section stresses gain ``beta C eps_dot`` and a mode of frequency ``omega`` carried by
those strains gets the damping ratio ``beta omega / 2``. ``D`` depends on the strain rates
only, so rigid motions are not damped.

Both strains are unchanged by a rigid rotation of the element, so the strain energy is objective.
The kinetic energy uses two-point Gauss quadrature of the centre-of-mass velocity (linear
interpolation of the reference line, section offset rotated by ``Lambda_m``) and of the
rotational energy (nodal angular velocities interpolated linearly), in a frame moving with
body velocities ``v_B``, ``omega_B``. The equations of motion follow by automatic
differentiation (Lagrange's equations), so inertia and gyroscopic terms are consistent
with the energies and the discrete system conserves energy.
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np

from casgla.beam.rotations import (
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_sqrt,
    rotmat_from_quat,
    rotvec_from_quat,
    spatial_rate,
)

# Element property vector layout: L0, R0 (9, column-major), C (36, column-major), m, cg (3),
# J (9, column-major), sqrt(beta_f), sqrt(beta_m). See :func:`element_properties`.
N_PROP = 1 + 9 + 36 + 1 + 3 + 9 + 2
N_ENV = 9  # v_B (3), omega_B (3), g_B (3), body axes
_SQRT_BETA_F, _SQRT_BETA_M = N_PROP - 2, N_PROP - 1  # damping entries of the vector
_GAUSS = ((0.5 - 0.5 / np.sqrt(3.0), 0.5), (0.5 + 0.5 / np.sqrt(3.0), 0.5))


def element_properties(length, frame, stiffness, mass, cg, inertia,
                       damping=(0.0, 0.0)) -> np.ndarray:
    """Pack one element's data into the property vector used by the CasADi functions.

    Parameters
    ----------
    length : float
        Reference length L0 [m].
    frame : ndarray, shape (3, 3)
        Section frame R0 (columns e1, e2, e3, body axes).
    stiffness : ndarray, shape (6, 6)
        Section stiffness C.
    mass : float
        Mass per length [kg/m].
    cg : ndarray, shape (3,)
        Centre-of-mass offset in the section frame [m].
    inertia : ndarray, shape (3, 3)
        Inertia per length about the centre of mass, section frame [kg m].
    damping : sequence of 2 floats
        Strain-rate damping times ``(beta_f, beta_m)`` of the force and moment strains [s],
        stored as their square roots (no square root in the symbolic residual).
    """
    damping = np.asarray(damping, dtype=float).reshape(2)
    if not np.all(np.isfinite(damping)) or np.any(damping < 0):
        raise ValueError(f"damping: strain-rate damping times [s] must be finite and >= 0, "
                         f"got {damping.tolist()}")
    return np.concatenate([
        [length], np.asarray(frame).ravel(order="F"), np.asarray(stiffness).ravel(order="F"),
        [mass], np.asarray(cg), np.asarray(inertia).ravel(order="F"),
        np.sqrt(damping),
    ])


def unpack(p):
    """Split a property vector into ``(L0, R0, C, m, cg, J)`` (CasADi)."""
    L0 = p[0]
    R0 = ca.reshape(p[1:10], 3, 3)
    C = ca.reshape(p[10:46], 6, 6)
    m = p[46]
    cg = p[47:50]
    J = ca.reshape(p[50:59], 3, 3)
    return L0, R0, C, m, cg, J


def dissipation(eps, qe, qde, prop):
    """Strain-rate dissipation of an element: ``(D, dD/dqde)`` (symbolic).

    ``eps = [gamma; kappa]`` (6,) are the element's strains as expressions of ``qe`` (from
    :func:`kinematics`, so that the graph is shared). ``D`` [W / 2] is the Rayleigh
    dissipation function of the module docstring; its gradient (12,) is the generalised
    damping force added to the residual, and ``qde . dD/dqde = 2 D`` the power it
    dissipates.
    """
    L0, _, C, _, _, _ = unpack(prop)
    eps_dot = ca.jtimes(eps, qe, qde)
    s = ca.vertcat(prop[_SQRT_BETA_F] * eps_dot[0:3], prop[_SQRT_BETA_M] * eps_dot[3:6])
    D = 0.5 * L0 * ca.dot(s, C @ s)
    return D, ca.gradient(D, qde)


def node_quaternion(psi, q_ref):
    """Total node rotation ``exp(psi) (x) q_ref`` as a unit quaternion."""
    return quat_mul(quat_from_rotvec(psi), q_ref)


def kinematics(qe, qr, prop):
    """Strains ``gamma, kappa``, mid-rotation matrix ``Lm`` and nodal quaternions ``Q1, Q2``
    of an element (symbolic)."""
    L0, R0, C, m, cg, J = unpack(prop)
    x1, x2 = qe[0:3], qe[6:9]
    Q1 = node_quaternion(qe[3:6], qr[0:4])
    Q2 = node_quaternion(qe[9:12], qr[4:8])
    qrel = quat_mul(quat_conj(Q1), Q2)
    # q and -q are one rotation: take the short way (the relative rotation of one element is
    # far below pi), which also keeps quat_sqrt regular.
    qrel = qrel * ca.sign(qrel[0] + 1e-300)
    phi = rotvec_from_quat(qrel)
    Qm = quat_mul(Q1, quat_sqrt(qrel))
    Lm = rotmat_from_quat(Qm)
    gamma = R0.T @ Lm.T @ (x2 - x1) / L0 - ca.DM([1.0, 0.0, 0.0])
    kappa = R0.T @ phi / L0
    return gamma, kappa, Lm, Q1, Q2


def kinetic(qe, qde, qr, prop, vB, wB):
    """Kinetic energy of an element in a frame moving with ``vB, wB`` and its two Gauss
    points ``[(weight, centre-of-mass position)]`` (symbolic)."""
    L0, R0, C, m, cg, J = unpack(prop)
    _, _, Lm, Q1, Q2 = kinematics(qe, qr, prop)
    w1 = spatial_rate(Q1, ca.jtimes(Q1, qe, qde))
    w2 = spatial_rate(Q2, ca.jtimes(Q2, qe, qde))
    Js = Lm @ R0 @ J @ R0.T @ Lm.T
    T = 0
    pts = []
    for xi, w in _GAUSS:
        p = (1 - xi) * qe[0:3] + xi * qe[6:9] + Lm @ R0 @ cg
        pdot = ca.jtimes(p, qe, qde)
        v = vB + ca.cross(wB, p) + pdot
        om = wB + (1 - xi) * w1 + xi * w2
        T += w * L0 * (0.5 * m * ca.dot(v, v) + 0.5 * ca.dot(om, Js @ om))
        pts.append((w, p))
    return T, pts


@cache
def element_functions() -> dict[str, ca.Function]:
    """CasADi functions of one element (built once, cached).

    Returns a dict with

    ``residual(qe, qde, qdde, qr, prop, env) -> r``
        ``d/dt(dT/dqdot) - dT/dq + dU/dq + dV/dq + dD/dqdot`` (12,), with ``v_B``, ``omega_B`` held
        constant (clamped structure, or the structural part of a free aircraft).
    ``energy(qe, qde, qr, prop, env) -> (T, U, V)``
        Kinetic, strain and gravitational potential energy [J].
    ``dissipation(qe, qde, qr, prop) -> D``
        Dissipation function [W / 2] (see :func:`dissipation`).
    ``strain(qe, qr, prop) -> (gamma, kappa)``
    ``kinetic(qe, qde, qr, prop, vB, wB) -> T``
    """
    qe = ca.SX.sym("qe", 12)
    qde = ca.SX.sym("qde", 12)
    qdde = ca.SX.sym("qdde", 12)
    qr = ca.SX.sym("qr", 8)
    prop = ca.SX.sym("prop", N_PROP)
    env = ca.SX.sym("env", N_ENV)
    vB, wB, gB = env[0:3], env[3:6], env[6:9]
    L0, R0, C, m, cg, J = unpack(prop)

    gamma, kappa, Lm, _, _ = kinematics(qe, qr, prop)
    eps = ca.vertcat(gamma, kappa)
    U = 0.5 * L0 * ca.dot(eps, C @ eps)
    T, pts = kinetic(qe, qde, qr, prop, vB, wB)
    V = 0
    for w, p in pts:
        V -= w * L0 * m * ca.dot(gB, p)

    pmom = ca.gradient(T, qde)
    inertial = ca.jtimes(pmom, qe, qde) + ca.jtimes(pmom, qde, qdde) - ca.gradient(T, qe)
    D, f_damp = dissipation(eps, qe, qde, prop)
    r = inertial + ca.gradient(U, qe) + ca.gradient(V, qe) + f_damp

    vBs, wBs = ca.SX.sym("vB", 3), ca.SX.sym("wB", 3)
    Tk, _ = kinetic(qe, qde, qr, prop, vBs, wBs)
    return {
        "residual": ca.Function("elem_residual", [qe, qde, qdde, qr, prop, env], [r],
                                ["qe", "qde", "qdde", "qr", "prop", "env"], ["r"]),
        "energy": ca.Function("elem_energy", [qe, qde, qr, prop, env], [T, U, V],
                              ["qe", "qde", "qr", "prop", "env"], ["T", "U", "V"]),
        "dissipation": ca.Function("elem_dissipation", [qe, qde, qr, prop], [D],
                                   ["qe", "qde", "qr", "prop"], ["D"]),
        "strain": ca.Function("elem_strain", [qe, qr, prop], [gamma, kappa],
                              ["qe", "qr", "prop"], ["gamma", "kappa"]),
        "kinetic": ca.Function("elem_kinetic", [qe, qde, qr, prop, vBs, wBs], [Tk],
                               ["qe", "qde", "qr", "prop", "vB", "wB"], ["T"]),
    }


@cache
def node_functions() -> dict[str, ca.Function]:
    """CasADi functions of one node.

    ``loads(qn, qr, f_dead, f_fol) -> Q``
        Generalised force (6,) of a dead load ``f_dead = [F; M]`` (body axes) and a
        follower load ``f_fol`` (body axes in the reference configuration, rotating with
        the node): ``Q = [F; T_s^T M]`` with ``T_s = d(theta)/d(psi)`` the map from rotation
        vector variations to spatial virtual rotations.
    ``lumped(qn, qdn, qddn, qr, lm, env) -> r`` and ``lumped_energy(...) -> (T, V)``
        A rigid lumped mass ``lm = [M, offset (3, body axes at reference), J (9)]``.
    ``rotation(qn, qr) -> (R, Ts)``
    """
    qn = ca.SX.sym("qn", 6)
    qdn = ca.SX.sym("qdn", 6)
    qddn = ca.SX.sym("qddn", 6)
    qr = ca.SX.sym("qr", 4)
    fd = ca.SX.sym("f_dead", 6)
    ff = ca.SX.sym("f_fol", 6)
    lm = ca.SX.sym("lm", 13)
    env = ca.SX.sym("env", N_ENV)
    vB, wB, gB = env[0:3], env[3:6], env[6:9]

    psi = qn[3:6]
    Q = node_quaternion(psi, qr)
    R = rotmat_from_quat(Q)
    dQ = ca.jacobian(Q, psi)
    Ts = ca.horzcat(*[2 * quat_mul(dQ[:, j], quat_conj(Q))[1:4] for j in range(3)])
    F = fd[0:3] + R @ ff[0:3]
    M = fd[3:6] + R @ ff[3:6]
    Qgen = ca.vertcat(F, Ts.T @ M)

    mass, off, J = lm[0], lm[1:4], ca.reshape(lm[4:13], 3, 3)
    p = qn[0:3] + R @ off
    pdot = ca.jtimes(p, qn, qdn)
    om = wB + spatial_rate(Q, ca.jtimes(Q, qn, qdn))
    v = vB + ca.cross(wB, p) + pdot
    Js = R @ J @ R.T
    T = 0.5 * mass * ca.dot(v, v) + 0.5 * ca.dot(om, Js @ om)
    V = -mass * ca.dot(gB, p)
    pm = ca.gradient(T, qdn)
    r = ca.jtimes(pm, qn, qdn) + ca.jtimes(pm, qdn, qddn) - ca.gradient(T, qn) + ca.gradient(V, qn)
    return {
        "loads": ca.Function("node_loads", [qn, qr, fd, ff], [Qgen],
                             ["qn", "qr", "f_dead", "f_fol"], ["Q"]),
        "lumped": ca.Function("lumped_residual", [qn, qdn, qddn, qr, lm, env], [r],
                              ["qn", "qdn", "qddn", "qr", "lm", "env"], ["r"]),
        "lumped_energy": ca.Function("lumped_energy", [qn, qdn, qr, lm, env], [T, V],
                                     ["qn", "qdn", "qr", "lm", "env"], ["T", "V"]),
        "rotation": ca.Function("node_rotation", [qn, qr], [R, Ts], ["qn", "qr"], ["R", "Ts"]),
    }
