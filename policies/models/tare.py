"""Taring a force/torque sensor in free space, and contact thresholds and filters from the noise seen meanwhile.

A robot program zeroes its wrist sensor in free space before a force task: it holds still for a moment, takes the
mean of the readings as the sensor's offset and subtracts it from every later reading (docs/design.md, "Sensing and
randomisation"; a UR program's ``zero_ftsensor``, a JR3 receiver's offset reset). The spread of the same readings is
the noise that every later contact test has to clear. :class:`Tare` accumulates the window (Welford's running mean
and variance, so a policy keeps it in its recurrent state without storing samples); the functions below turn its
noise into the threshold a test may use and into the first-order low-pass that brings the noise under a threshold.

The noise model and the floor and filter functions (re-exported here) are in :mod:`force_envs.control.noise_floor`.
Units: the samples' own (N for force channels, N m for torque channels).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import median_filter

from force_envs.control.noise_floor import lowpass_alpha, lowpass_noise_gain, noise_threshold, norm_std, smoothing_for

__all__ = [
    "Tare",
    "drift_baseline",
    "lowpass_alpha",
    "lowpass_noise_gain",
    "noise_threshold",
    "norm_std",
    "recording_noise",
    "recording_offset",
    "smoothing_for",
]


@dataclass(frozen=True)
class Tare:
    """Offset and noise of a sensor's samples taken in free space (Welford's running mean and variance).

    Immutable: :meth:`add` returns the tare with one more sample, so a tare can live in a policy's frozen recurrent
    state. Start one with ``Tare()`` (six channels: force N, torque N m) or :meth:`of` ``(channels)``.

    Attributes:
        count: samples taken.
        mean: (C,) their mean per channel: the offset :meth:`remove` subtracts.
        m2: (C,) their sum of squared deviations from ``mean`` per channel.
    """

    count: int = 0
    mean: np.ndarray = field(default_factory=lambda: np.zeros(6))
    m2: np.ndarray = field(default_factory=lambda: np.zeros(6))

    @classmethod
    def of(cls, channels: int) -> Tare:
        """An empty tare of ``channels`` channels."""
        return cls(0, np.zeros(channels), np.zeros(channels))

    def add(self, sample: np.ndarray) -> Tare:
        """This tare with ``sample`` (C,) added (Welford's update)."""
        x = np.asarray(sample, dtype=float)
        if x.shape != self.mean.shape or not np.isfinite(x).all():
            raise ValueError(f"a tare sample must be {self.mean.shape} finite values, got {x!r}")
        count = self.count + 1
        delta = x - self.mean
        mean = self.mean + delta / count
        return Tare(count, mean, self.m2 + delta * (x - mean))

    @property
    def offset(self) -> np.ndarray:
        """(C,) the sensor's offset: the mean reading in free space (zeros before any sample)."""
        return self.mean.copy()

    @property
    def std(self) -> np.ndarray:
        """(C,) the sample standard deviation per channel (``ddof = 1``; zeros below two samples)."""
        if self.count < 2:
            return np.zeros_like(self.mean)
        return np.sqrt(self.m2 / (self.count - 1))

    def remove(self, sample: np.ndarray) -> np.ndarray:
        """The tared reading: ``sample`` (C,) minus :attr:`offset`."""
        return np.asarray(sample, dtype=float) - self.mean


def _tare_window(wrench: np.ndarray, time: np.ndarray, window: float, settle: float) -> np.ndarray:
    """The samples of ``wrench`` (N, C) in the tare window of :func:`recording_offset` (M, C), M > 0."""
    w, t = np.asarray(wrench, dtype=float), np.asarray(time, dtype=float).reshape(-1)
    if len(w) != len(t) or len(t) == 0:
        raise ValueError(f"a recording needs as many times as wrench samples (> 0), got {len(t)} and {len(w)}")
    if not (window >= 0.0 and settle >= 0.0):
        raise ValueError(f"the tare window and settle time must be >= 0 s, got {window!r} and {settle!r}")
    inside = (t >= t[0] + settle) & (t <= t[0] + settle + window)
    if not inside.any():
        raise ValueError(f"the recording ({t[-1] - t[0]:.3g} s) has no sample in its tare window")
    return w[inside]


def recording_offset(wrench: np.ndarray, time: np.ndarray, window: float, settle: float = 0.1) -> np.ndarray:
    """The sensor offset of a recorded demonstration: the mean of ``wrench`` (N, C) over ``window`` s after its
    first ``settle`` s (``time`` (N,) s), while the tool is still in free space; what a robot's start-up tare
    subtracts. ``settle`` leaves out the reset's transient (the arm settles onto its controller in the first
    ~0.1 s: up to ~0.9 N of inertial force on an ideal sensor). A fitting function takes the offset off the
    recorded wrench so that a demonstration recorded with a biased sensor teaches the force the tool pressed with,
    not that force plus the bias (the policy tares its own sensor the same way)."""
    return _tare_window(wrench, time, window, settle).mean(axis=0)


def recording_noise(wrench: np.ndarray, time: np.ndarray, window: float, settle: float = 0.1) -> tuple[np.ndarray, int]:
    """The noise of a recorded demonstration's sensor over the tare window of :func:`recording_offset`: the
    per-channel standard deviation (C,) (``ddof = 1``; zeros below two samples) and the window's sample count,
    what a :class:`Tare` over the same samples reports (:attr:`Tare.std`, :attr:`Tare.count`)."""
    samples = _tare_window(wrench, time, window, settle)
    std = samples.std(axis=0, ddof=1) if len(samples) > 1 else np.zeros(samples.shape[1])
    return std, len(samples)


def drift_baseline(wrench: np.ndarray, time: np.ndarray, window: float, where: np.ndarray | None = None) -> np.ndarray:
    """The slow offset a recording's sensor drifted by: per channel the running median of ``wrench`` (N, C) over
    ``window`` s (``time`` (N,) s; ``scipy.ndimage.median_filter``, edges held), taken over the samples ``where``
    (N,) is True only (default all) and zero elsewhere. Subtracted, it re-tares the recording continuously.

    What it is for: a tare at the start removes the bias, not the drift after it (a random walk: 0.04 N/sqrt(s) is
    0.2 N after 25 s, as large as a 1 Hz filtered touch). Contacts shorter than half the window (touches of
    0.3 s against a 3 s window) leave the median alone, so they stand out of the re-tared reading as they did
    out of an ideal sensor's. ``where`` leaves out samples that are not the tool's own reading (a held payload's
    weight), so they do not shift the baseline around them; the samples it keeps are filtered as one sequence.
    """
    w, t = np.asarray(wrench, dtype=float), np.asarray(time, dtype=float).reshape(-1)
    if w.ndim != 2 or len(w) != len(t) or len(t) < 2:
        raise ValueError(f"a recording needs as many times as wrench samples (>= 2), got {len(t)} and {w.shape}")
    if not (np.isfinite(window) and window > 0.0):
        raise ValueError(f"the drift window must be > 0 s, got {window!r}")
    keep = np.ones(len(t), dtype=bool) if where is None else np.asarray(where, dtype=bool).reshape(-1)
    if len(keep) != len(t):
        raise ValueError(f"where must have one flag per sample ({len(t)}), got {len(keep)}")
    out = np.zeros_like(w)
    if keep.any():
        size = max(1, int(round(window / float(np.median(np.diff(t))))))
        out[keep] = median_filter(w[keep], size=(size, 1), mode="nearest")
    return out
