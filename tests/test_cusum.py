"""Non-restarting CUSUM contact detector (seed 002 eq. 8) on synthetic contact power with known changes."""

import numpy as np
import pytest

from force_envs.control.cusum import Cusum, contact_alarms, cusum_arl, cusum_statistic, cusum_threshold
from policies.models.serialization import load, save

SPEED = 0.05  # m/s, approach along -z
FORCE_NOISE = 2.0  # N per axis, so sigma(phi) = SPEED * FORCE_NOISE = 0.1 W
CONTACT_FORCE = 4.0  # N along +z on impact, so phi drops by 0.2 W
SIGMA, SHIFT = SPEED * FORCE_NOISE, SPEED * CONTACT_FORCE
DRIFT = SHIFT / 2
THRESHOLD = cusum_threshold(DRIFT, SIGMA, arl0=1e8)


def _record(rng: np.random.Generator, n: int, contact_from: int, contact_to: int | None = None):
    v = np.tile([0.0, 0.0, -SPEED], (n, 1))
    f = FORCE_NOISE * rng.standard_normal((n, 3))
    f[contact_from:contact_to, 2] += CONTACT_FORCE
    return v, f


def test_detects_a_step_within_the_predicted_delay():
    rng = np.random.default_rng(0)
    predicted = cusum_arl(THRESHOLD, DRIFT, -SHIFT, SIGMA)
    delays = []
    for _ in range(200):
        detector = Cusum(DRIFT, THRESHOLD)
        v, f = _record(rng, 300, contact_from=200)
        alarms = [detector.step(vk, fk) for vk, fk in zip(v, f, strict=True)]
        first = int(np.argmax(alarms))
        assert alarms[first] and first >= 200  # no alarm before contact
        delays.append(first - 200)
    delays = np.array(delays)
    assert delays.max() <= 3 * predicted  # bounded delay
    assert abs(delays.mean() - predicted) < 0.25 * predicted  # and as Siegmund's approximation predicts


def test_no_false_alarm_on_long_stationary_noise():
    rng = np.random.default_rng(1)
    v, f = _record(rng, 1_000_000, contact_from=1_000_000)
    assert not contact_alarms(v, f, DRIFT, THRESHOLD).any()
    # The same noise does alarm with a threshold tuned for an ARL of 1e3 samples: the test can fail.
    loose = cusum_threshold(DRIFT, SIGMA, arl0=1e3)
    assert contact_alarms(v[:100_000], f[:100_000], DRIFT, loose).sum() > 10


def test_non_restarting_alarm_holds_through_contact_and_ceiling_bounds_release():
    rng = np.random.default_rng(2)
    v, f = _record(rng, 3000, contact_from=500, contact_to=2000)
    ceiling = THRESHOLD + 10 * DRIFT
    plain = contact_alarms(v, f, DRIFT, THRESHOLD)
    capped = contact_alarms(v, f, DRIFT, THRESHOLD, ceiling=ceiling)
    onset = int(np.argmax(plain))
    assert 500 <= onset < 520 and plain[onset:2000].all() and capped[onset:2000].all()
    release = 2000 + int(np.argmin(capped[2000:]))
    assert release - 2000 <= 12  # (ceiling - threshold) / drift = 10 samples, plus noise
    assert plain[2000:2500].all()  # the plain chart holds the alarm for long: g grew ~0.1 W per sample


def test_batch_equals_online_and_lindley_form():
    rng = np.random.default_rng(3)
    v, f = _record(rng, 2000, contact_from=800, contact_to=1200)
    detector = Cusum(DRIFT, THRESHOLD, ceiling=THRESHOLD + 1.0)
    online = np.array([detector.step(vk, fk) for vk, fk in zip(v, f, strict=True)])
    np.testing.assert_array_equal(online, contact_alarms(v, f, DRIFT, THRESHOLD, ceiling=THRESHOLD + 1.0))
    phi = np.einsum("ij,ij->i", v, f)
    s = np.cumsum(-phi - DRIFT)
    np.testing.assert_allclose(cusum_statistic(phi, DRIFT), s - np.minimum(0.0, np.minimum.accumulate(s)), atol=1e-9)


def test_threshold_inverts_arl_and_validation(tmp_path):
    assert cusum_arl(cusum_threshold(0.5, 1.0, 1e4), 0.5, 0.0, 1.0) == pytest.approx(1e4, rel=1e-9)
    assert cusum_arl(4.0, 0.5, -1.0, 1.0) < cusum_arl(4.0, 0.5, -0.5, 1.0) < cusum_arl(4.0, 0.5, 0.0, 1.0)
    with pytest.raises(ValueError):
        Cusum(drift=-1.0, threshold=1.0)
    with pytest.raises(ValueError):
        Cusum(drift=1.0, threshold=2.0, ceiling=1.0)
    with pytest.raises(ValueError):
        cusum_threshold(0.5, 1.0, arl0=1.0)
    with pytest.raises(ValueError, match="shape"):
        Cusum(1.0, 1.0).step(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="shape"):
        contact_alarms(np.zeros((4, 3)), np.zeros((5, 3)), 1.0, 1.0)
    detector = Cusum(0.1, 2.0, target=-0.05, ceiling=9.0)
    detector.step(np.ones(3), -np.ones(3))
    loaded = load(save(detector, tmp_path / "cusum"))
    assert isinstance(loaded, Cusum) and loaded.statistic == 0.0
    assert (loaded.drift, loaded.threshold, loaded.target, loaded.ceiling) == (0.1, 2.0, -0.05, 9.0)
