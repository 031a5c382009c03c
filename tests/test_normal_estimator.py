"""Surface-normal estimator (seed 002 eqs. 2-7) on synthetic sliding motions over known planes."""

import numpy as np
import pytest
from scipy.linalg import expm

from force_envs.control.normal_estimator import SurfaceNormalEstimator, contact_point_velocity, expm_skew, skew
from policies.models.serialization import load, save

DT = 0.002  # s, a 500 Hz control loop as in seed 002


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = normal / np.linalg.norm(normal)
    t1 = np.cross(n, [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    return n, t1, np.cross(n, t1)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def _run_circle(outward: np.ndarray, seed: int, seconds: float = 8.0, noise: float = 2e-3):
    """Approach ~31 deg off the normal, then slide in circles (5 cm/s, 0.5 Hz) with velocity noise (m/s)."""
    rng = np.random.default_rng(seed)
    n, t1, t2 = _plane_basis(outward)
    est = SurfaceNormalEstimator(gamma=3000.0, beta=1.0)
    first = est.step(-0.05 * n + 0.03 * t1, 5.0 * n, DT)
    steps = int(seconds / DT)
    estimates = np.empty((steps, 3))
    for k in range(steps):
        phase = 2 * np.pi * 0.5 * k * DT
        v = 0.05 * (np.cos(phase) * t1 + np.sin(phase) * t2) + noise * rng.standard_normal(3)
        estimates[k] = est.step(v, 5.0 * n + rng.standard_normal(3), DT)
    return n, first, estimates


@pytest.mark.parametrize("outward, seed", [([0.3, -0.2, 1.0], 0), ([1.0, 0.5, 0.2], 1), ([0.0, 0.0, 1.0], 2)])
def test_converges_to_inward_normal_with_unit_norm(outward, seed):
    n, first, estimates = _run_circle(np.asarray(outward, float), seed)
    errors = np.array([_angle_deg(e, -n) for e in estimates])
    assert _angle_deg(first, -n) > 25.0  # it starts far off: the approach velocity is not normal to the plane
    assert np.abs(np.linalg.norm(estimates, axis=1) - 1.0).max() < 1e-12
    settle = np.flatnonzero(errors > 1.0)
    assert settle.size and (settle[-1] + 1) * DT < 3.0  # below 1 deg within 3 s, and for good
    assert errors[-500:].max() < 0.6


def test_stays_in_initial_hemisphere_and_stays_put_without_excitation():
    n, t1, _ = _plane_basis(np.array([0.0, 0.0, 1.0]))
    est = SurfaceNormalEstimator(gamma=3000.0, beta=1.0)
    est.step(-0.05 * n + 0.04 * t1, np.zeros(3), DT)
    start = est.normal
    for _ in range(200):
        est.step(np.zeros(3), np.zeros(3), DT)  # no motion: L stays 0, nothing to learn
    np.testing.assert_allclose(est.normal, start, atol=1e-15)
    for _ in range(3000):  # straight sliding along t1 only: converges within the plane spanned by n and t1
        est.step(0.05 * t1, np.zeros(3), DT)
    assert est.normal @ -n > 0.99 and abs(est.normal @ np.cross(n, t1)) < 1e-9


def test_force_initialises_when_the_tool_stopped_on_impact():
    est = SurfaceNormalEstimator(gamma=1.0, beta=1.0)
    np.testing.assert_allclose(est.step(np.zeros(3), np.array([0.0, 0.0, 8.0]), DT), [0.0, 0.0, -1.0])
    est.reset()
    assert est.normal is None and not est.excitation.any()
    with pytest.raises(ValueError, match="cannot initialise"):
        est.step(np.zeros(3), np.zeros(3), DT)


def test_excitation_follows_eq7():
    est = SurfaceNormalEstimator(gamma=10.0, beta=2.0)
    est.step(np.array([0.0, 0.0, -0.1]), np.zeros(3), DT)  # initialising sample: not added to L
    assert not est.excitation.any()
    v = np.array([0.3, -0.4, 0.0])
    est.step(v, np.zeros(3), DT)
    est.step(v, np.zeros(3), DT)
    step = DT / (1 + v @ v) * np.outer(v, v)
    np.testing.assert_allclose(est.excitation, (1 - DT * 2.0) * step + step, rtol=1e-12)


def test_expm_skew_matches_scipy_and_contact_velocity_eq3():
    rng = np.random.default_rng(3)
    for w in [
        *rng.standard_normal((5, 3)),
        np.array([1e-9, -2e-9, 0.0]),
        np.zeros(3),
        np.array([0, 0, np.pi]),
    ]:
        np.testing.assert_allclose(expm_skew(w), expm(skew(w)), atol=1e-14)
    np.testing.assert_allclose(skew(np.array([1.0, 2, 3])) @ [4.0, 5, 6], np.cross([1.0, 2, 3], [4.0, 5, 6]))
    # Tool tip 0.1 m along the end-effector x axis, end effector yawed by 90 deg, spinning at 1 rad/s about z.
    rotation = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    tip_v = contact_point_velocity(np.array([0.01, 0, 0]), np.array([0, 0, 1.0]), rotation, np.array([0.1, 0, 0]))
    np.testing.assert_allclose(tip_v, [0.01 - 0.1, 0.0, 0.0])


def test_rejects_bad_inputs_and_round_trips(tmp_path):
    with pytest.raises(ValueError, match="gamma"):
        SurfaceNormalEstimator(gamma=0.0, beta=1.0)
    est = SurfaceNormalEstimator(gamma=5.0, beta=1.0, min_speed=0.01, min_force=0.5)
    with pytest.raises(ValueError, match="shape"):
        est.step(np.zeros(2), np.zeros(3), DT)
    with pytest.raises(ValueError, match="dt"):
        est.step(np.ones(3), np.zeros(3), 1.5)
    with pytest.raises(ValueError, match="finite"):
        est.step(np.array([np.nan, 0, 0]), np.zeros(3), DT)
    loaded = load(save(est, tmp_path / "est"))
    assert isinstance(loaded, SurfaceNormalEstimator)
    assert (loaded.gamma, loaded.beta, loaded.min_speed, loaded.min_force) == (5.0, 1.0, 0.01, 0.5)
