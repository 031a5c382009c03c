"""Taring in free space (policies.models.tare): offset and noise of a biased, noisy signal, and the thresholds and
low-pass smoothing derived from that noise, against closed forms."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from policies.models.tare import (
    Tare,
    lowpass_alpha,
    lowpass_noise_gain,
    noise_threshold,
    norm_std,
    smoothing_for,
)

BIAS = np.array([2.5, -1.0, 4.0, 0.05, -0.12, 0.02])  # N, N m
STD = np.array([0.7, 0.5, 1.0, 0.02, 0.03, 0.01])


def _tared(samples: np.ndarray) -> Tare:
    tare = Tare.of(samples.shape[1])
    for x in samples:
        tare = tare.add(x)
    return tare


def test_tare_removes_a_known_bias_and_measures_the_noise():
    samples = np.random.default_rng(0).normal(BIAS, STD, size=(400, 6))
    tare = _tared(samples)
    assert tare.count == 400
    # Welford's running values are the batch ones
    np.testing.assert_allclose(tare.offset, samples.mean(axis=0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(tare.std, samples.std(axis=0, ddof=1), rtol=1e-12)
    # and recover the signal's: the offset within 4 standard errors, the std within 15 %
    assert np.all(np.abs(tare.offset - BIAS) < 4 * STD / np.sqrt(400))
    np.testing.assert_allclose(tare.std, STD, rtol=0.15)
    # the tared signal is zero-mean
    tared = np.array([tare.remove(x) for x in samples])
    np.testing.assert_allclose(tared.mean(axis=0), 0.0, atol=1e-12)


def test_tare_is_immutable_and_starts_empty():
    empty = Tare()
    assert empty.count == 0 and empty.mean.shape == (6,)
    np.testing.assert_array_equal(empty.std, 0.0)
    np.testing.assert_array_equal(empty.remove(BIAS), BIAS)  # no offset yet
    one = empty.add(BIAS)
    assert empty.count == 0 and one.count == 1  # add returns a new tare
    np.testing.assert_array_equal(one.offset, BIAS)
    np.testing.assert_array_equal(one.std, 0.0)  # one sample: no spread
    with pytest.raises(dataclasses.FrozenInstanceError):
        one.count = 2
    with pytest.raises(ValueError):
        Tare.of(3).add(BIAS)
    with pytest.raises(ValueError):
        empty.add(np.full(6, np.nan))


def test_noise_threshold_is_k_sigma_with_the_tare_error():
    assert noise_threshold(0.5, 0) == pytest.approx(2.0)  # k = 4
    assert noise_threshold(0.5, 4, factor=3.0) == pytest.approx(3.0 * 0.5 * np.sqrt(1.25))
    assert norm_std(np.array([0.3, 0.4, 1.2])) == pytest.approx(1.3)
    # k times the RMS norm is crossed by a Gaussian noise vector's norm about as rarely as a chi-3 beyond 4 sqrt(3)
    noise = np.random.default_rng(1).normal(0.0, 0.7, size=(20000, 3))
    assert np.mean(np.linalg.norm(noise, axis=1) > noise_threshold(norm_std(np.full(3, 0.7)), 0)) == 0.0


def test_lowpass_gain_and_smoothing_match_their_closed_forms():
    dt = 0.04
    alpha = lowpass_alpha(1.0, dt)
    assert alpha == pytest.approx(1.0 - np.exp(-2 * np.pi * dt))
    # the first-order low-pass scales white noise's std by sqrt(a / (2 - a))
    x = np.random.default_rng(2).normal(0.0, 1.0, 200_000)
    y, out = 0.0, np.empty_like(x)
    for k, v in enumerate(x):
        y += alpha * (v - y)
        out[k] = y
    assert out[1000:].std() == pytest.approx(lowpass_noise_gain(alpha), rel=0.02)
    assert lowpass_noise_gain(1.0) == 1.0
    # the weakest smoothing that brings the noise to the threshold, clipped to [alpha_min, 1]
    a = smoothing_for(0.7, 2.0, alpha_min=0.05)
    assert 0.05 < a < 1.0 and 2.0 * lowpass_noise_gain(a) == pytest.approx(0.7)
    assert smoothing_for(0.7, 0.5, alpha_min=0.05) == 1.0  # quiet enough: no filter
    assert smoothing_for(0.1, 5.0, alpha_min=0.05) == 0.05  # not reachable: the strongest allowed


def test_recording_offset_is_the_mean_of_the_window_after_the_settle():
    from policies.models.tare import recording_offset

    t = np.arange(10) * 0.1
    wrench = np.zeros((10, 6))
    wrench[0] = 9.0  # the reset's transient: left out
    wrench[1:4] = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]  # the still start: 0.1, 0.2, 0.3 s
    wrench[4:] = 50.0  # contact later on
    np.testing.assert_allclose(recording_offset(wrench, t, 0.2), [1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="as many times"):
        recording_offset(wrench, t[:5], 0.2)
    with pytest.raises(ValueError, match=">= 0"):
        recording_offset(wrench, t, float("nan"))
    with pytest.raises(ValueError, match="no sample"):
        recording_offset(wrench[:1], t[:1], 0.2)


def test_recording_noise_is_what_a_tare_over_the_same_window_measures():
    from policies.models.tare import recording_noise

    rng = np.random.default_rng(0)
    t = np.arange(100) * 0.01
    wrench = rng.normal(0.0, [0.5, 0.5, 1.0, 0.01, 0.01, 0.02], (100, 6))
    wrench[0] = 40.0  # the reset's transient: left out
    std, count = recording_noise(wrench, t, 0.2)
    tare = Tare()
    for sample in wrench[(t >= 0.1) & (t <= 0.3)]:
        tare = tare.add(sample)
    assert count == tare.count == 21
    np.testing.assert_allclose(std, tare.std, rtol=1e-12)
    one_std, one = recording_noise(np.ones((10, 6)), t[:10], 0.0, settle=0.0)
    assert one == 1 and not one_std.any()  # one sample: no spread measured


def test_drift_baseline_removes_a_random_walk_and_keeps_short_touches():
    from policies.models.tare import drift_baseline

    rng = np.random.default_rng(1)
    t = np.arange(3000) * 0.008  # 24 s at 125 Hz
    drift = np.cumsum(rng.normal(0.0, 0.04 * np.sqrt(0.008), (3000, 1)), axis=0)  # 0.04 N/sqrt(s)
    touches = np.zeros((3000, 1))
    for start in (500, 1400, 2300):  # 0.3 s touches of 1 N
        touches[start : start + 38] = 1.0
    payload = np.zeros((3000, 1))
    payload[1800:2100] = 2.45  # a held box's weight, left out of the baseline
    held = payload[:, 0] > 0
    wrench = drift + touches + payload
    retared = wrench - drift_baseline(wrench, t, 3.0, where=~held)
    free = ~held & (touches[:, 0] == 0)
    assert np.abs(drift[free]).max() > 0.15  # the drift alone would pass a 0.25 N contact test's margin
    assert np.abs(retared[free]).max() < 0.1
    for start in (500, 1400, 2300):
        assert retared[start + 20, 0] == pytest.approx(1.0, abs=0.1)
    np.testing.assert_array_equal(retared[held], wrench[held])  # not the tool's reading: left as it is
    with pytest.raises(ValueError, match="as many times"):
        drift_baseline(wrench, t[:10], 3.0)
    with pytest.raises(ValueError, match="> 0 s"):
        drift_baseline(wrench, t, 0.0)
    with pytest.raises(ValueError, match="one flag per sample"):
        drift_baseline(wrench, t, 3.0, where=held[:10])
