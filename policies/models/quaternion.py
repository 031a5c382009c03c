"""Unit-quaternion algebra on w-first arrays ``(..., 4)``, shared by the LfD models (numpy and scipy).

Conventions: quaternions are (w, x, y, z); ``log`` returns half the rotation vector (``exp(log(q)) = q``), so
a rotation vector r (rad) corresponds to ``exp(r / 2)``. Everything broadcasts over leading axes.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from force_envs.sim.rotations import frame_quat


def _hamilton_table() -> np.ndarray:
    """``C (4, 4, 4)`` with ``(a * b)_i = sum_jk C_ijk a_j b_k`` for w-first quaternions."""
    C = np.zeros((4, 4, 4))
    # (unit of a, unit of b) -> (sign, unit of the product), units ordered 1, i, j, k
    products = {
        (0, 0): (1, 0),
        (1, 1): (-1, 0),
        (2, 2): (-1, 0),
        (3, 3): (-1, 0),
        (1, 2): (1, 3),
        (2, 1): (-1, 3),
    }
    products |= {(2, 3): (1, 1), (3, 2): (-1, 1), (3, 1): (1, 2), (1, 3): (-1, 2)}
    products |= {(0, u): (1, u) for u in (1, 2, 3)} | {(u, 0): (1, u) for u in (1, 2, 3)}
    for (j, k), (sign, i) in products.items():
        C[i, j, k] = sign
    return C


_HAMILTON = _hamilton_table()


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of w-first quaternions ``(..., 4)`` (one einsum, fast on single ones)."""
    return np.einsum("ijk,...j,...k->...i", _HAMILTON, a, b)


_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse, for unit quaternions) of w-first quaternions ``(..., 4)``."""
    return q * _CONJ


def log(q: np.ndarray) -> np.ndarray:
    """Logarithm of unit quaternions ``(..., 4) -> (..., 3)``: ``arccos(w) u`` (half the rotation vector).

    ``q`` and ``-q`` give the same result, the one with ``w >= 0``: the shortest rotation.
    """
    w, v = q[..., :1], q[..., 1:]
    v = np.where(w < 0, -v, v)
    n = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    angle = np.arctan2(n, np.abs(w))
    return v * np.divide(angle, n, out=np.ones_like(n), where=n > 1e-12)


def exp(r: np.ndarray) -> np.ndarray:
    """Exponential ``(..., 3) -> (..., 4)``: ``[cos|r|, sin|r| r/|r|]``, the inverse of :func:`log`."""
    n = np.sqrt(np.sum(r * r, axis=-1, keepdims=True))
    s = np.divide(np.sin(n), n, out=np.ones_like(n), where=n > 1e-12)
    return np.concatenate([np.cos(n), s * r], axis=-1)


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=-2,
    )


def from_matrix(m: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)``, w >= 0, of rotation matrices ``(..., 3, 3)`` (scipy's conversion)."""
    out = Rotation.from_matrix(np.asarray(m, dtype=float)).as_quat(scalar_first=True)
    return np.where(out[..., :1] < 0, -out, out)


#: Quaternion of the frame with z axis ``z_axis`` (3,) and x axis as close as possible to ``x_hint`` (3,): the sim
#: layer's :func:`force_envs.sim.rotations.frame_quat` (``ValueError`` on a zero or parallel hint).
frame = frame_quat
