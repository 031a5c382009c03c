"""A scripted "human" guiding the robot by hand: a spring-damper toward where they mean to go, plus the push they
intend, with person-like variability (docs/design.md, "Demonstrations").

Shared by every teacher. Units: N, N m, m, s; world axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from force_envs.sim.rotations import rotation_between


@dataclass(frozen=True)
class HandParams:
    """Impedance of a person's arm holding the robot (mid-range values from human-arm stiffness studies)."""

    stiffness: float = 400.0  # N/m
    damping: float = 80.0  # N s/m: co-contracted for a precise task
    rot_stiffness: float = 4.0  # N m/rad
    rot_damping: float = 0.3  # N m s/rad


@dataclass(frozen=True)
class Variability:
    """How much one demonstration differs from the next (drawn once per demo, and smooth noise within it).

    speed: relative std of the person's mean speed; hesitation: depth (0-1) of slow-downs; path_noise: std (m) of
    the lateral wander; force_level: relative std of how hard they push; force_noise: std (N) of their push.
    """

    speed: float = 0.15
    hesitation: float = 0.35
    path_noise: float = 0.0008
    force_level: float = 0.04
    force_noise: float = 0.25


def smooth_noise(rng: np.random.Generator, n: int, dt: float, std: float, corr_time: float) -> np.ndarray:
    """Gaussian noise (n,) with standard deviation ``std`` and correlation time ``corr_time`` (s): an AR(1)."""
    if std == 0 or n == 0:
        return np.zeros(n)
    a = np.exp(-dt / corr_time)
    e = rng.normal(0.0, std * np.sqrt(1 - a * a), n)
    out = np.empty(n)
    out[0] = rng.normal(0.0, std)
    for i in range(1, n):
        out[i] = a * out[i - 1] + e[i]
    return out


def speed_profile(rng: np.random.Generator, n: int, dt: float, var: Variability) -> np.ndarray:
    """Relative speed (n,) of a person along a stroke: 1 on average, with slow-downs ("hesitation") and wander."""
    t = np.arange(n) * dt
    profile = 1.0 + smooth_noise(rng, n, dt, 0.12, 0.6)
    for _ in range(rng.integers(0, 3)):  # a couple of hesitations
        t0, width = rng.uniform(0.15, 0.85) * t[-1], rng.uniform(0.2, 0.5)
        profile *= 1.0 - var.hesitation * np.exp(-((t - t0) ** 2) / (2 * width**2))
    return np.clip(profile, 0.2, 2.0)


def hand_wrench(
    hand: HandParams,
    pos: np.ndarray,
    vel: np.ndarray,
    quat: np.ndarray,
    angvel: np.ndarray,
    goal_pos: np.ndarray,
    goal_vel: np.ndarray,
    goal_quat: np.ndarray,
    push: np.ndarray,
) -> np.ndarray:
    """The wrench (6,) a person applies: arm impedance toward the intended pose plus the intended push (N)."""
    rot_err = rotation_between(goal_quat, quat)
    force = hand.stiffness * (goal_pos - pos) + hand.damping * (goal_vel - vel) + push
    torque = hand.rot_stiffness * rot_err - hand.rot_damping * angvel
    return np.concatenate([force, torque])


def force_noise(env: Any) -> np.ndarray:
    """(3,) N: the per-axis force noise std of ``env``'s F/T sensor, the data sheet's (its profile's, privileged, as
    a teacher designing its set-up may read); zeros for the ideal sensor."""
    return np.asarray(env.unwrapped.sensor.noise.noise_std, dtype=float)[:3]


def touch_threshold(noise: np.ndarray, floor: float, factor: float = 4.0) -> float:
    """The sensed force (N) at which a teaching person notices a touch: ``floor``, or ``factor`` standard deviations
    of the largest axis of the sensor's force noise ``noise`` (3,) N (:func:`force_noise`) where that is higher
    (below it they cannot tell a touch from what they feel in the air); the ideal sensor keeps ``floor``."""
    return max(floor, factor * float(np.max(noise)))
