"""The seed 002 teaching controller (force_envs.control.admittance) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from force_envs.control.admittance import (
    AdaptiveAdmittance,
    AdmittanceParams,
    ContactDetector,
    TeachingController,
    normal_frame,
    variable_damping,
)
from force_envs.control.cusum import Cusum
from force_envs.control.normal_estimator import SurfaceNormalEstimator

DT = 0.002
FIXED = AdmittanceParams(alpha=0.0, rot_alpha=0.0)  # constant damping: eq. 1 alone


def test_constant_force_gives_the_discrete_first_order_response():
    adm = AdaptiveAdmittance(FIXED, DT)
    adm.reset(np.zeros(3), np.array([1.0, 0, 0, 0]))
    f = np.array([3.0, -1.0, 2.0])
    m, d = FIXED.mass, FIXED.damping
    r = (m / DT) / (m / DT + d)
    pos = np.zeros(3)
    for k in range(1, 400):
        adm.step(np.r_[f, 0, 0, 0])
        v = f / d * (1.0 - r**k)  # backward Euler of M dv/dt + D v = f
        pos += DT * v
        np.testing.assert_allclose(adm.linvel, v, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(adm.pos, pos, rtol=1e-10)
    np.testing.assert_allclose(adm.linvel, f / d, rtol=1e-3)  # 0.8 s = 8 time constants M / D


def test_stiffness_settles_at_f_over_k():
    params = AdmittanceParams(alpha=0.0, stiffness=500.0, damping=60.0)
    adm = AdaptiveAdmittance(params, DT)
    adm.reset(np.array([0.4, 0.0, 0.1]), np.array([1.0, 0, 0, 0]))
    f = np.array([0.0, 5.0, -2.0])
    for _ in range(5000):
        adm.step(np.r_[f, 0, 0, 0])
    np.testing.assert_allclose(adm.pos - adm.rest_pos, f / 500.0, atol=1e-9)


def test_constant_torque_turns_the_tool_about_its_axis():
    adm = AdaptiveAdmittance(FIXED, DT)
    adm.reset(np.zeros(3), np.array([1.0, 0, 0, 0]))
    mu, n = 0.05, 500
    j, d = FIXED.rot_inertia, FIXED.rot_damping
    r = (j / DT) / (j / DT + d)
    angle = sum(DT * mu / d * (1.0 - r**k) for k in range(1, n + 1))
    for _ in range(n):
        adm.step(np.array([0, 0, 0, 0, 0, mu]))
    np.testing.assert_allclose(adm.quat, [np.cos(angle / 2), 0, 0, np.sin(angle / 2)], atol=1e-12)
    np.testing.assert_allclose(adm.pos, 0.0)


def test_eq9_lowers_damping_when_pushing_along_the_motion_and_eq10_floors_it():
    d0 = np.full(3, 30.0)
    out = variable_damping(d0, 3.0, np.array([4.0, -4.0, 20.0]), np.array([0.1, 0.1, 0.1]), 12.0)
    np.testing.assert_allclose(out, [18.0, 42.0, 12.0])  # along: 30 - 12; against: 30 + 12; floor 12
    np.testing.assert_allclose(variable_damping(d0, 3.0, np.array([4.0, 0, 0]), np.zeros(3), 12.0), d0)


def test_contact_turns_the_damping_eigenaxes_to_the_normal():
    params = AdmittanceParams(alpha=0.0)
    adm = AdaptiveAdmittance(params, DT)
    adm.reset(np.zeros(3), np.array([1.0, 0, 0, 0]))
    n = np.array([0.3, -0.2, 0.93])
    n /= np.linalg.norm(n)
    f = 2.0 * n + np.cross(n, [1.0, 0, 0])
    for _ in range(3000):
        adm.step(np.r_[f, 0, 0, 0], normal=n, in_contact=True, since_contact=1.0)
    along = adm.linvel @ n
    tangential = adm.linvel - along * n
    np.testing.assert_allclose(along, 2.0 / params.contact_normal_damping, rtol=1e-6)
    np.testing.assert_allclose(tangential, (f - 2.0 * n) / params.contact_tangent_damping, rtol=1e-6, atol=1e-15)
    np.testing.assert_allclose(adm.frame[:, 2], n)
    assert np.allclose(normal_frame(n).T @ normal_frame(n), np.eye(3))


def test_impact_boosts_every_axis_then_returns_to_contact_values():
    adm = AdaptiveAdmittance(AdmittanceParams(alpha=0.0), DT)
    p = adm.params
    np.testing.assert_allclose(adm.base_damping(True, 0.1)[0], p.boost_damping)
    np.testing.assert_allclose(
        adm.base_damping(True, p.boost_time)[0], [p.contact_tangent_damping] * 2 + [p.contact_normal_damping]
    )
    np.testing.assert_allclose(adm.base_damping(False, 3.0)[0], p.damping)


def test_contact_detector_is_the_cusum_of_eq8_then_latches_and_releases():
    drift, threshold, ceiling = 0.0015, 0.01, 0.05
    ours, theirs = ContactDetector(drift, threshold, ceiling), Cusum(drift, threshold, ceiling=ceiling)
    v = np.array([0.0, 0.0, -0.01])
    free = [np.array([0.0, 0.0, 0.05])] * 50  # tool inertia: phi = -0.5 mW, below the drift
    impact = [np.array([0.0, 0.0, f]) for f in np.linspace(0.2, 1.5, 10)]
    alarms = []
    for f in free + impact:
        alarms.append(ours.step(v, f, DT))
        assert theirs.step(v, f) == alarms[-1]
        assert ours.statistic == pytest.approx(theirs.statistic, abs=1e-15)
    assert not any(alarms[:50]) and alarms[-1]
    for _ in range(30):  # pressing at rest: phi = 0, the CUSUM decays but the contact holds
        assert ours.step(np.zeros(3), np.array([0, 0, 5.0]), DT)
    steps = int(np.ceil(ours.release_time / DT))
    flags = [ours.step(np.array([0, 0, 0.01]), np.zeros(3), DT) for _ in range(steps + 1)]
    assert all(flags[: steps - 1]) and not flags[-1]


def test_contact_detector_for_noise_keeps_the_default_on_a_quiet_sensor_and_is_designed_for_a_noisy_one():
    quiet = ContactDetector.for_noise(np.zeros(3))
    default = ContactDetector()
    assert (quiet.cusum.threshold, quiet.cusum.ceiling, quiet.release_alpha) == (0.01, 0.05, 1.0)
    assert ContactDetector.for_noise(np.full(3, 0.005)).cusum.threshold == default.cusum.threshold  # far below drift
    noisy = ContactDetector.for_noise(np.ones(3), speed=0.02, arl0=1e4)
    assert noisy.cusum.threshold > default.cusum.threshold and noisy.release_alpha < 0.01
    assert noisy.cusum.ceiling == pytest.approx(5.0 * noisy.cusum.threshold)
    # In free air at the design speed the chart's mean run between false alarms is near arl0 (Siegmund's
    # approximation; 200k samples of 1 N noise along the motion).
    rng = np.random.default_rng(0)
    v, alarms, run = np.array([0.0, 0.0, -0.02]), [], 0
    for f in rng.normal(0.0, 1.0, (200_000, 3)):
        run += 1
        if noisy.cusum.step(v, f):
            alarms.append(run)
            noisy.cusum.reset()
            run = 0
    assert 0.3e4 < np.mean(alarms) < 3e4, np.mean(alarms)
    # A release at 0.3 N is read through the 1 N noise on the low-passed force (time constant ~0.5 s): held while
    # pressing 5 N, released within 2.5 s of the force's end.
    d = ContactDetector.for_noise(np.ones(3))
    d.in_contact = True
    pressing = [d.step(np.zeros(3), np.array([0.0, 0.0, 5.0]) + rng.normal(0.0, 1.0, 3), DT) for _ in range(1000)]
    assert all(pressing)
    after = [d.step(np.zeros(3), rng.normal(0.0, 1.0, 3), DT) for _ in range(int(2.5 / DT))]
    assert not after[-1] and after.count(True) > int(0.5 / DT)  # the filter's lag, then the release
    raw = ContactDetector()
    raw.in_contact = True
    assert all(raw.step(np.zeros(3), rng.normal(0.0, 1.0, 3), DT) for _ in range(int(1.0 / DT)))  # never at 1 N
    with pytest.raises(ValueError, match="force_std"):
        ContactDetector.for_noise(np.array([1.0, np.nan, 1.0]))
    with pytest.raises(ValueError, match="release_alpha"):
        ContactDetector(release_alpha=0.0)


def test_teaching_controller_resets_the_estimate_on_each_contact():
    ctrl = TeachingController(DT)
    ctrl.reset(np.zeros(3), np.array([1.0, 0, 0, 0]))
    v = np.array([0.0, 0.0, -0.01])
    for f in np.linspace(0.2, 2.0, 20):
        ctrl.step(np.r_[0, 0, f - 1.0, 0, 0, 0], v, np.array([0, 0, f]))
    assert ctrl.in_contact
    np.testing.assert_allclose(ctrl.normal, [0, 0, -1.0])  # inward: the approach velocity
    assert ctrl.admittance.damping_pos.min() >= ctrl.admittance.params.boost_damping - 1e-9 - 3.0 * 2.0


def test_bad_gains_raise():
    with pytest.raises(ValueError, match="admittance"):
        AdmittanceParams(mass=0.0)
    with pytest.raises(ValueError, match="admittance"):
        AdmittanceParams(damping=-1.0)
    with pytest.raises(ValueError, match="threshold"):
        ContactDetector(threshold=0.1, ceiling=0.05)
    with pytest.raises(ValueError, match="gamma"):
        SurfaceNormalEstimator(gamma=0.0, beta=1.0)
    with pytest.raises(ValueError, match="dt"):
        AdaptiveAdmittance(AdmittanceParams(), 0.0)
