"""Seed 001's two teacher datasets as arrays: phase-1 kinesthetic positions, phase-2 haptic force input.

Only what a robot logs is read (observations without ``priv_*``, and the actions it was commanded):

* Phase 1 (``*_positional`` datasets, ``control="kinesthetic"``): the TCP position ``tcp_pos`` (m, base frame) of
  every observation from the reset on, the whole demonstration (approach, contact, motion), as seed 001 sec. 2.1's
  ``{x_j}``; velocities and accelerations are differentiated later (:mod:`policies.models.pd_mixture`).
* Phase 2 (the task datasets, ``control="impedance"``): the robot replayed the positional profile and the person's
  haptic input reached it as the impedance action's feed-forward force (the ``force`` field of
  :data:`force_envs.control.command.IMPEDANCE_LAYOUT`). Our teachers record the force the robot exerts,
  ``F^F = beta^F f`` with seed 001's ``beta^F = 3`` (sec. 2.2); the haptic force ``f`` of eq. 5, which the paper
  encodes, is that divided by ``beta^F``. Sample ``k`` of a phase-2 demo is the force commanded at ``t = k dt``
  from its reset.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from force_envs.control.command import IMPEDANCE_LAYOUT


def sample_period(episodes: Iterable) -> float:
    """The control period (s) of the recorded episodes (from their ``time`` observations; all must agree)."""
    periods = {round(float(np.median(np.diff(e.observations["time"][:, 0]))), 9) for e in episodes}
    if len(periods) != 1:
        raise ValueError(f"demonstrations were recorded at different rates: periods {sorted(periods)} s")
    return periods.pop()


def positions(episodes: Iterable) -> list[np.ndarray]:
    """Phase-1 TCP positions, one ``(T_m + 1, 3)`` array (m, base frame) per episode, from its reset observation."""
    return [np.asarray(e.observations["tcp_pos"], dtype=float) for e in episodes]


def haptic_forces(episodes: Iterable, beta_f: float) -> list[np.ndarray]:
    """Phase-2 haptic forces ``f = F^F / beta^F``, one ``(T_m, 3)`` array (N, base frame) per episode (see the
    module docstring)."""
    if not beta_f > 0:
        raise ValueError(f"beta_f must be positive, got {beta_f}")
    return [np.asarray(e.actions[:, IMPEDANCE_LAYOUT.force], dtype=float) / beta_f for e in episodes]


def mean_orientation(episodes: Iterable) -> np.ndarray:
    """The demonstrations' mean tool orientation (unit quaternion (4,), w-first, base frame; the sign of each sample
    aligned to the first). Seed 001 sec. 4: "the orientation of the end-effector was kept constant"."""
    q = np.concatenate([np.asarray(e.observations["tcp_quat"], dtype=float) for e in episodes])
    q = q * np.where(q @ q[0] < 0, -1.0, 1.0)[:, None]
    mean = q.mean(axis=0)
    return mean / np.linalg.norm(mean)
