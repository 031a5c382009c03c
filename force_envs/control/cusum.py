"""Contact detection: non-restarting CUSUM on the contact power ``phi = v . f`` (seed 002 sec. 4.1.2, eq. 8).

``phi = p_dot_tip^T f_tip`` (seed 002 eq. 8), with ``f_tip`` the force the environment exerts on the tool, is
~0 in free motion and turns negative on impact, when the force opposes the motion. A one-sided (lower) CUSUM
chart (Page 1954) accumulates the evidence of such a drop::

    g(k) = min(ceiling, max(0, g(k - 1) + (target - phi(k)) - drift)),  g(-1) = 0
    alarm(k) = g(k) > threshold

It is *non-restarting* (seed 002 cites Gandy & Lau 2013): an alarm does not reset ``g`` to 0, so the chart
keeps running through the contact and the alarm flag reads as "in contact". With ``ceiling = inf`` (the
plain chart) ``g`` grows by about ``|shift| - drift`` per sample during a long contact, and the alarm
clears only about ``(g - threshold) / drift`` samples after ``phi`` returns to ``target``. A finite
``ceiling`` (our addition, not in the paper) bounds that release delay by ``(ceiling - threshold) / drift``
samples.

Units: ``phi``, ``target`` and ``drift`` in W (N m/s); ``g``, ``threshold`` and ``ceiling`` in W x samples, so
they depend on the sampling rate.

Choosing drift and threshold (standard CUSUM design, e.g. Basseville & Nikiforov 1993, ch. 2):

1. Record free motion and estimate the mean ``target`` and the standard deviation ``sigma`` of ``phi``.
2. Choose the smallest drop ``shift`` (W, > 0) of ``phi`` that must be detected (e.g. the power of the slowest
   approach speed times the smallest impact force) and set ``drift = shift / 2``, optimal for a Gaussian
   mean change.
3. Choose the acceptable mean number of samples between false alarms ``arl0`` (e.g. 1e7 samples = 5.6 h at
   500 Hz) and get ``threshold = cusum_threshold(drift, sigma, arl0)``. The expected detection delay of a drop
   ``shift`` is then ``cusum_arl(threshold, drift, -shift, sigma)`` samples, ~``threshold / (shift - drift)``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

_SIEGMUND_CORRECTION = 1.166  # overshoot correction of Siegmund's approximation, in units of sigma
_LOG_FLOAT_MAX = math.log(np.finfo(float).max)


def _update(g: float, phi: float, target: float, drift: float, ceiling: float) -> float:
    """One step of the lower CUSUM recursion (module docstring); all in W / W x samples."""
    return min(ceiling, max(0.0, g + (target - phi) - drift))


def cusum_statistic(phi: np.ndarray, drift: float, target: float = 0.0, ceiling: float = np.inf) -> np.ndarray:
    """The chart ``g(k)`` (N,), W x samples, of a whole record ``phi`` (N,), W, starting from ``g = 0``."""
    phi = np.asarray(phi, dtype=float)
    if phi.ndim != 1 or not np.isfinite(phi).all():
        raise ValueError(f"phi must be a finite 1-d array, got shape {phi.shape}")
    _check_chart(drift, target, ceiling)
    g, out = 0.0, np.empty_like(phi)
    for k, p in enumerate(phi.tolist()):
        g = _update(g, p, target, drift, ceiling)
        out[k] = g
    return out


def contact_alarms(
    velocity: np.ndarray,
    force: np.ndarray,
    drift: float,
    threshold: float,
    target: float = 0.0,
    ceiling: float = np.inf,
) -> np.ndarray:
    """Batch detector: the alarm flag (N,) bool of a recorded motion, equal to :meth:`Cusum.step` run over it.

    Args:
        velocity: (N, 3) tool-tip velocity, base frame, m/s.
        force: (N, 3) force exerted on the tool by the environment, same frame, N.
        drift, threshold, target, ceiling: as in :class:`Cusum`.
    """
    v, f = np.asarray(velocity, dtype=float), np.asarray(force, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape != f.shape:
        raise ValueError(f"velocity and force must both have shape (N, 3), got {v.shape} and {f.shape}")
    _check_threshold(threshold, ceiling)
    return cusum_statistic(np.einsum("ij,ij->i", v, f), drift, target, ceiling) > threshold


def cusum_arl(threshold: float, drift: float, shift: float, sigma: float) -> float:
    """Siegmund's approximation of the mean run length (samples) of the chart until its first alarm.

    For i.i.d. Gaussian ``phi`` of mean ``target + shift`` and standard deviation ``sigma`` (W): ``shift = 0``
    gives the in-control ARL (mean samples between false alarms), ``shift < 0`` (a contact) the mean detection
    delay. With ``delta = (-shift - drift) / sigma`` and ``b = threshold / sigma + 1.166``:
    ``ARL = (exp(-2 delta b) + 2 delta b - 1) / (2 delta^2)`` (``b^2`` at ``delta = 0``; inf on overflow).
    """
    log_arl = _log_arl(threshold, drift, shift, sigma)
    return math.exp(log_arl) if log_arl < _LOG_FLOAT_MAX else math.inf


def _log_arl(threshold: float, drift: float, shift: float, sigma: float) -> float:
    """``log`` of :func:`cusum_arl`, evaluated without overflow."""
    if not (sigma > 0 and drift >= 0 and threshold >= 0):
        raise ValueError(f"need sigma > 0, drift >= 0, threshold >= 0; got {sigma}, {drift}, {threshold}")
    delta = (-shift - drift) / sigma
    b = threshold / sigma + _SIEGMUND_CORRECTION
    if abs(delta) < 1e-9:
        return 2.0 * math.log(b)
    x = 2.0 * delta * b
    if x < 0:  # exp(-x) dominates: log(e^-x - (-x) - 1) = -x + log1p(-(1 - x) e^x)
        return -x + math.log1p(-(1.0 - x) * math.exp(x)) - math.log(2.0 * delta * delta)
    return math.log(math.expm1(-x) + x) - math.log(2.0 * delta * delta)


def cusum_threshold(drift: float, sigma: float, arl0: float) -> float:
    """The threshold (W x samples) of in-control ARL ``arl0`` samples (:func:`cusum_arl`, ``shift = 0``)."""
    if not (drift > 0 and sigma > 0):
        raise ValueError(f"need drift > 0 and sigma > 0, got {drift}, {sigma}")
    if not arl0 > cusum_arl(0.0, drift, 0.0, sigma):
        raise ValueError(f"arl0 = {arl0} is below the ARL of a zero threshold; choose a larger one")
    log_arl0 = math.log(arl0)
    return float(brentq(lambda h: _log_arl(h, drift, 0.0, sigma) - log_arl0, 0.0, 1e3 * sigma))


def _check_chart(drift: float, target: float, ceiling: float) -> None:
    if not (np.isfinite(drift) and drift >= 0):
        raise ValueError(f"drift must be finite and >= 0, got {drift}")
    if not np.isfinite(target):
        raise ValueError(f"target must be finite, got {target}")
    if not ceiling > 0:
        raise ValueError(f"ceiling must be > 0, got {ceiling}")


def _check_threshold(threshold: float, ceiling: float) -> None:
    if not (np.isfinite(threshold) and 0 <= threshold < ceiling):
        raise ValueError(f"need 0 <= threshold < ceiling, got threshold={threshold}, ceiling={ceiling}")


class Cusum:
    """Online non-restarting CUSUM contact detector on ``phi = v . f`` (seed 002 eq. 8).

    Args:
        drift: W, >= 0; ~half the smallest drop of ``phi`` to detect (module docstring).
        threshold: W x samples, >= 0; see :func:`cusum_threshold`.
        target: W; the mean of ``phi`` in free motion.
        ceiling: W x samples, > threshold; upper clip of the statistic (``inf``: the plain chart).
    """

    def __init__(self, drift: float, threshold: float, target: float = 0.0, ceiling: float = np.inf) -> None:
        _check_chart(drift, target, ceiling)
        _check_threshold(threshold, ceiling)
        self.drift, self.threshold = float(drift), float(threshold)
        self.target, self.ceiling = float(target), float(ceiling)
        self.statistic = 0.0

    def reset(self) -> None:
        """Set the statistic ``g`` back to 0."""
        self.statistic = 0.0

    def step(self, velocity: np.ndarray, force: np.ndarray) -> bool:
        """Update with one sample and return the alarm (in contact) flag ``g(k) > threshold``.

        Args:
            velocity: (3,) tool-tip velocity, base frame, m/s.
            force: (3,) force exerted on the tool by the environment, same frame, N.
        """
        v, f = np.asarray(velocity, dtype=float), np.asarray(force, dtype=float)
        if v.shape != (3,) or f.shape != (3,):
            raise ValueError(f"velocity and force must have shape (3,), got {v.shape} and {f.shape}")
        phi = float(v @ f)
        if not np.isfinite(phi):
            raise ValueError("velocity and force must be finite")
        self.statistic = _update(self.statistic, phi, self.target, self.drift, self.ceiling)
        return self.statistic > self.threshold

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The configuration; the running statistic is not saved."""
        return {
            "drift": np.asarray(self.drift),
            "threshold": np.asarray(self.threshold),
            "target": np.asarray(self.target),
            "ceiling": np.asarray(self.ceiling),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> Cusum:
        """A fresh detector (statistic 0) with the saved configuration."""
        return cls(*(float(arrays[k]) for k in ("drift", "threshold", "target", "ceiling")))
