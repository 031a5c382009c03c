"""Signal filters shared by the LfD pipelines."""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt


def lowpass(signal: np.ndarray, rate_hz: float, cutoff_hz: float, order: int = 1) -> np.ndarray:
    """Zero-phase Butterworth low-pass of ``signal (N, ...)`` along axis 0 (forward and backward, so the magnitude
    response is squared and edges are not delayed).

    Seed 000 sec. 4.1.1 low-passes the demonstrated wrench with a Butterworth filter (order unstated; Polish uses
    2); seed 004 III.B.a uses a 1 Hz Butterworth (order 1 here). Offline use only: it looks ahead.

    Args:
        signal: samples at ``rate_hz`` (Hz) along axis 0.
        cutoff_hz: -3 dB frequency of one pass (Hz), in ``(0, rate_hz / 2)``.
        order: Butterworth order of one pass.
    """
    if not 0 < cutoff_hz < rate_hz / 2:
        raise ValueError(f"cutoff_hz must be in (0, rate_hz / 2), got {cutoff_hz} at {rate_hz} Hz")
    x = np.asarray(signal, dtype=float)
    sos = butter(order, cutoff_hz, fs=rate_hz, output="sos")
    short = len(x) <= 3 * (2 * len(sos) + 1)  # scipy's default padding needs a longer signal
    return sosfiltfilt(sos, x, axis=0, padlen=len(x) - 1 if short else None)
