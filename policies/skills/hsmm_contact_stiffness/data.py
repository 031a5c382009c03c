"""Recorded episodes -> the HSMM's observation sequences ``z_t = [x, xdot, q, qdot, f]`` (seed 003 eq. 4).

Columns (all base frame): ``x`` TCP position (m), ``xdot`` TCP velocity (m/s), ``q`` TCP orientation (w-first
unit quaternion, on the hemisphere of a reference quaternion so that ``q`` and ``-q`` never mix), ``qdot`` its
derivative (1/s), ``qdot = 1/2 [0, omega] (x) q`` with ``omega`` the measured world-frame angular velocity
(the form :func:`policies.models.hsmm.integrate_pose` inverts), and ``f`` the gravity-compensated F/T force on the
tool (N, ``wrench_world[:3]``: what seed 003 recorded with its F/T sensor and what Tables I-II compare). Without
force (seed 003 Condition 1, "without training of the force profiles") the ``f`` columns are left out.

One row per recorded observation, the reset observation included; the demonstrations are not aligned or resampled
(seed 003 sec. IV-A: "no alignment of the signals was performed").
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from policies.models import quaternion

POS = (0, 1, 2)
LINVEL = (3, 4, 5)
QUAT = (6, 7, 8, 9)
QDOT = (10, 11, 12, 13)
FORCE = (14, 15, 16)
#: Forward-variable input (eqs. 6-8): the pose ``[x, q]``; GMR outputs (eqs. 9-11): the twist ``[xdot, qdot]``.
POSE_IDX = POS + QUAT
TWIST_IDX = LINVEL + QDOT


def align_quat(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``q (..., 4)`` with the sign that puts it on the hemisphere of the unit quaternion ``reference (4,)``."""
    q = np.asarray(q, dtype=float)
    sign = np.where(q @ np.asarray(reference, dtype=float) < 0.0, -1.0, 1.0)
    return q * sign[..., None]


def quat_rate(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``qdot = 1/2 [0, omega] (x) q`` (1/s) of unit quaternions ``q (..., 4)`` turning at world-frame ``omega``
    (rad/s, ``(..., 3)``)."""
    omega = np.asarray(omega, dtype=float)
    return 0.5 * quaternion.multiply(np.concatenate([np.zeros(omega.shape[:-1] + (1,)), omega], axis=-1), q)


def observation_rows(obs: Mapping[str, np.ndarray], reference_quat: np.ndarray, with_force: bool) -> np.ndarray:
    """``z (T, 17)`` (``(T, 14)`` without force) from observation arrays with leading time axis ``T``
    (``tcp_pos``, ``tcp_linvel``, ``tcp_quat``, ``tcp_angvel``, ``wrench_world``; public keys only)."""
    q = align_quat(np.atleast_2d(obs["tcp_quat"]), reference_quat)
    cols = [
        np.atleast_2d(obs["tcp_pos"]),
        np.atleast_2d(obs["tcp_linvel"]),
        q,
        quat_rate(q, np.atleast_2d(obs["tcp_angvel"])),
    ]
    if with_force:
        cols.append(np.atleast_2d(obs["wrench_world"])[:, :3])
    return np.concatenate(cols, axis=1).astype(float)


def demonstration_sequences(episodes: Iterable, with_force: bool = True) -> tuple[list[np.ndarray], np.ndarray]:
    """Minari episodes -> ``(sequences, reference_quat)``: one ``z`` array per demonstration (see the module
    docstring) and the quaternion whose hemisphere they share (the first demonstration's first orientation)."""
    sequences, reference = [], None
    for ep in episodes:
        obs = ep.observations
        if reference is None:
            reference = np.asarray(obs["tcp_quat"][0], dtype=float)
        sequences.append(observation_rows(obs, reference, with_force))
    if reference is None:
        raise ValueError("need at least one demonstration episode")
    return sequences, reference
