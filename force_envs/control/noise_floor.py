"""Noise floors of a force/torque reading: the threshold its noise does not cross, and the first-order low-pass that
brings the noise under a threshold. Pure numpy; used by the seed 002 teaching controller's contact detector
(:class:`force_envs.control.admittance.ContactDetector`) and by the policies' tares (:mod:`policies.models.tare`).

Noise model: a reading's noise per channel is white with the tare window's standard
deviation ``sigma_i``, independent between channels, plus the error of the tare's mean (variance ``sigma_i^2 / N``
for ``N`` samples). A test on the Euclidean norm of several channels (seed 004 sec. III.B.b compares the norms of
force and torque with its thresholds) sees the noise's RMS norm ``sqrt(sum_i sigma_i^2)`` (:func:`norm_std`); a
threshold ``k`` times that (:func:`noise_threshold`, ``k = 4``: beyond one channel's 4 sigma, ``P < 1e-4`` a sample)
is not crossed by noise alone. A first-order low-pass ``y_k = y_{k-1} + a (x_k - y_{k-1})`` scales white noise's
standard deviation by ``sqrt(a / (2 - a))`` (:func:`lowpass_noise_gain`, its stationary variance).

Units: the samples' own (N for force channels, N m for torque channels).
"""

from __future__ import annotations

import math

import numpy as np


def norm_std(std: np.ndarray) -> float:
    """RMS norm ``sqrt(sum_i std_i^2)`` of independent zero-mean noise with per-channel std ``std`` (C,)."""
    s = np.asarray(std, dtype=float)
    return float(np.sqrt(s @ s))


def noise_threshold(std: float, count: int, factor: float = 4.0) -> float:
    """The smallest threshold a tared reading's noise does not cross: ``factor * std * sqrt(1 + 1 / count)``.

    Args:
        std: the noise's std (one channel) or RMS norm (:func:`norm_std`) measured during the tare.
        count: the tare's samples (its mean's error adds ``std^2 / count`` to the variance); 0 gives ``factor * std``.
        factor: ``k``, standard deviations of margin (module docstring).
    """
    return factor * std * math.sqrt(1.0 + 1.0 / count) if count > 0 else factor * std


def lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    """Smoothing factor ``a = 1 - exp(-2 pi f_c dt)`` of a first-order low-pass with cut-off ``cutoff_hz`` (Hz)
    sampled every ``dt`` (s)."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)


def lowpass_noise_gain(alpha: float) -> float:
    """Ratio of output to input std of a first-order low-pass with smoothing factor ``alpha`` in (0, 1] on white
    noise: ``sqrt(alpha / (2 - alpha))`` (1 for ``alpha = 1``, no filter)."""
    return math.sqrt(alpha / (2.0 - alpha))


def smoothing_for(threshold: float, noise: float, alpha_min: float) -> float:
    """The weakest first-order smoothing ``alpha`` in ``[alpha_min, 1]`` that brings ``noise`` under ``threshold``.

    ``noise * lowpass_noise_gain(alpha) = threshold`` gives ``alpha = 2 r^2 / (1 + r^2)`` with ``r = threshold /
    noise``; 1 (no filter) where the noise is already under the threshold, ``alpha_min`` (the strongest filter the
    caller allows) where even that is not enough.
    """
    if noise <= threshold:
        return 1.0
    r2 = (threshold / noise) ** 2
    return max(alpha_min, 2.0 * r2 / (1.0 + r2))
