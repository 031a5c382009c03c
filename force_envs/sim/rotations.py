"""Rotations on single (w, x, y, z) quaternions through MuJoCo's C helpers (fast in the step loop).

Shared by the controller, the action modes, the kinematics, the tasks and the teachers. (The LfD layer has its own
vectorised numpy versions of these, batched over arrays, in ``policies.models.quaternion``.)
"""

from __future__ import annotations

import mujoco
import numpy as np

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
CONJ = np.array([1.0, -1.0, -1.0, -1.0])  # q * CONJ is the conjugate of q


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, a, b)
    return out


def rotvec_to_quat(rotvec: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) -> unit quaternion."""
    angle = float(np.sqrt(rotvec @ rotvec))
    if angle < 1e-12:
        return IDENTITY.copy()
    q = np.empty(4)
    mujoco.mju_axisAngle2Quat(q, rotvec / angle, angle)
    return q


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Unit quaternion -> rotation vector (rad), the shorter way round."""
    out = np.empty(3)
    mujoco.mju_quat2Vel(out, q if q[0] >= 0 else -q, 1.0)
    return out


def rotation_between(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Rotation vector (rad, world axes) taking orientation ``current`` to ``target``."""
    return quat_to_rotvec(quat_mul(target, current * CONJ))


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Unit quaternion -> 3x3 rotation matrix."""
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, dtype=np.float64))
    return out.reshape(3, 3)


def frame_quat(z_axis: np.ndarray, x_hint: np.ndarray) -> np.ndarray:
    """Quaternion of the frame with the given z axis and its x axis as close as possible to ``x_hint``."""
    z = z_axis / np.linalg.norm(z_axis)
    x = x_hint - np.dot(x_hint, z) * z
    x /= np.linalg.norm(x)
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.column_stack([x, np.cross(z, x), z]).ravel())
    return q
