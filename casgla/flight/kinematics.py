"""Attitude kinematics of the body frame: Hamilton unit quaternions and gravity.

The attitude quaternion ``quat = [w, x, y, z]`` (scalar first) rotates body axes into
inertial axes: ``a_I = R(quat) a_B``. Both frames follow docs/conventions.md (x aft,
y starboard, z up), so the aircraft flies towards -x and a nose-up pitch is a positive
rotation about +y. The functions accept CasADi symbols (model building) and, where noted,
NumPy arrays (post-processing).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from casgla.beam.rotations import quat_normalised, quat_rate, rotmat_from_quat

__all__ = ["GRAVITY", "quat_rate", "quat_normalised", "body_gravity", "quat_from_pitch",
           "rotmat", "euler_angles", "pitch_from_quat"]

GRAVITY = 9.80665  # m/s^2, standard gravity (along -z inertial)


def body_gravity(quat, g):
    """Gravity in body axes ``R(quat)^T [0, 0, -g]`` [m/s^2] (CasADi)."""
    R = rotmat_from_quat(quat_normalised(quat))
    return R.T @ ca.vertcat(0, 0, -g)


def quat_from_pitch(theta: float) -> np.ndarray:
    """Attitude of a nose-up pitch ``theta`` [rad] (rotation about +y), shape (4,)."""
    return np.array([np.cos(0.5 * theta), 0.0, np.sin(0.5 * theta), 0.0])


def rotmat(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (NumPy; normalised first)."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def pitch_from_quat(quat: np.ndarray) -> float:
    """Nose-up pitch angle [rad] of the body x axis (aft) below the horizon."""
    aft = rotmat(quat)[:, 0]
    return float(np.arctan2(-aft[2], np.hypot(aft[0], aft[1])))


def euler_angles(quat: np.ndarray) -> np.ndarray:
    """Roll, pitch (nose up), yaw (nose to starboard) [rad] of the attitude, shape (3,).

    Small-angle meaning: roll is right wing down, about the forward axis -x.
    """
    R = rotmat(quat)
    aft, starboard = R[:, 0], R[:, 1]
    pitch = np.arctan2(-aft[2], np.hypot(aft[0], aft[1]))
    yaw = np.arctan2(-aft[1], aft[0])
    roll = np.arcsin(np.clip(-starboard[2], -1.0, 1.0))
    return np.array([roll, pitch, yaw])
