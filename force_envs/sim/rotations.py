"""Rotations on single (w, x, y, z) quaternions through MuJoCo's C helpers (fast in the step loop).

Shared by the controller, the action modes, the kinematics, the tasks and the teachers. (The LfD layer has its own
vectorised numpy versions of these, batched over arrays, in ``policies.models.quaternion``; :func:`frame_quat`, a
set-up helper off the step loop, is the one both layers use.)
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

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
    """Quaternion (w >= 0) of the frame whose z axis is ``z_axis`` (3,) and whose x axis is as close as possible to
    ``x_hint`` (3,): the hint's component normal to z, normalised. Both in the same (e.g. base) frame; neither
    need be unit length. ``ValueError`` on a zero ``z_axis``, or a hint that is zero or (within 1e-6 rad)
    parallel to it: no x axis follows from those.

    The one implementation for every layer (``policies.models.quaternion.frame`` is this); scipy's matrix
    conversion, not MuJoCo's: its bits are those the LfD policies were built with.
    """
    z_norm = float(np.linalg.norm(z_axis))
    if not 1e-12 < z_norm < np.inf:
        raise ValueError(f"frame_quat: z_axis must be a non-zero, finite vector, got {z_axis}")
    z = np.asarray(z_axis, dtype=float) / z_norm
    x = np.asarray(x_hint, dtype=float) - np.dot(x_hint, z) * z
    x_norm = float(np.linalg.norm(x))
    if not x_norm > 1e-6 * float(np.linalg.norm(x_hint)):
        raise ValueError(f"frame_quat: x_hint must be non-zero and not parallel to z_axis, got {x_hint} for {z_axis}")
    x = x / x_norm
    q = Rotation.from_matrix(np.column_stack([x, np.cross(z, x), z])).as_quat(scalar_first=True)
    return -q if q[0] < 0 else q
