"""Finite rotations for CasADi symbols (and floats): rotation vectors and unit quaternions.

Quaternions are Hamilton, scalar first, ``q = [w, x, y, z]``. The maps are written as smooth
expressions of the squared angle with Taylor branches near zero, so that first and second
derivatives are exact at the undeformed state (the linearisation point of most analyses).
"""

from __future__ import annotations

import casadi as ca

_SMALL = 1e-10  # squared angle [rad^2] below which Taylor series replace the closed forms


def skew(v):
    """Skew-symmetric matrix ``[v]x`` with ``skew(v) @ w == cross(v, w)``."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def quat_mul(p, q):
    """Hamilton product ``p (x) q`` of two 4-vectors."""
    pw, pv = p[0], p[1:4]
    qw, qv = q[0], q[1:4]
    return ca.vertcat(pw * qw - ca.dot(pv, qv), pw * qv + qw * pv + ca.cross(pv, qv))


def quat_conj(q):
    """Conjugate (inverse of a unit quaternion)."""
    return ca.vertcat(q[0], -q[1:4])


def quat_from_rotvec(psi):
    """Unit quaternion of the rotation vector ``psi`` (angle |psi| about psi/|psi|).

    ``q = [cos(t/2), sin(t/2)/t * psi]`` with ``t = |psi|``; exact for every angle.
    """
    t2 = ca.dot(psi, psi)
    t = ca.sqrt(t2 + _SMALL * (t2 < _SMALL))  # never sqrt(0): keeps derivatives finite
    c = ca.if_else(t2 < _SMALL, 1 - t2 / 8 + t2**2 / 384, ca.cos(t / 2))
    s = ca.if_else(t2 < _SMALL, 0.5 - t2 / 48 + t2**2 / 3840, ca.sin(t / 2) / t)
    return ca.vertcat(c, s * psi)


def rotvec_from_quat(q):
    """Rotation vector of a unit quaternion with ``q[0] > 0`` (angle below pi)."""
    v = q[1:4]
    s2 = ca.dot(v, v)  # sin^2(t/2)
    s = ca.sqrt(s2 + _SMALL * (s2 < _SMALL))
    # t / sin(t/2) = 2 * atan2(s, w) / s ; series in s^2 for small s (w ~ 1)
    f = ca.if_else(s2 < _SMALL, 2 + s2 / 3 + 3 * s2**2 / 20, 2 * ca.atan2(s, q[0]) / s)
    return f * v


def quat_sqrt(q):
    """Half rotation ``h`` with ``h (x) h = q`` for a unit quaternion with ``q[0] > -1``."""
    w1 = 1 + q[0]
    return ca.vertcat(w1, q[1:4]) / ca.sqrt(2 * w1)


def rotmat_from_quat(q):
    """Rotation matrix of a unit quaternion (also correct to first order if not unit)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def spatial_rate(q, q_dot):
    """Spatial angular velocity ``omega`` from ``q_dot = 1/2 [0, omega] (x) q``."""
    return 2 * quat_mul(q_dot, quat_conj(q))[1:4]


def quat_normalised(quat):
    """``quat / |quat|`` (CasADi): the rotation is evaluated on the unit sphere, so a small
    numerical drift of the norm never scales the rotation matrix."""
    return quat / ca.sqrt(ca.dot(quat, quat))


def quat_rate(quat, omega_b, stabilisation: float = 0.0):
    """Quaternion derivative ``1/2 quat (x) [0, omega_B] + k (1 - |quat|^2) quat``.

    The first term preserves ``|quat|`` exactly; the second (rate ``k`` [1/s] >= 0) pulls a
    numerically drifted norm back to 1 (it vanishes on the unit sphere, so it does not
    change the solution there).
    """
    d = 0.5 * quat_mul(quat, ca.vertcat(0, omega_b))
    if stabilisation:
        d = d + stabilisation * (1 - ca.dot(quat, quat)) * quat
    return d
