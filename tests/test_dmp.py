"""Tests for policies.models.dmp: demo reproduction, goal change, unit quaternions, phase-encoded signals, saving."""

import numpy as np
import pytest

import policies
from policies.models.dmp import CartesianDMP
from policies.models.quaternion import conjugate as quat_conj
from policies.models.quaternion import exp as quat_exp
from policies.models.quaternion import log as quat_log
from policies.models.quaternion import multiply as quat_mul

DT = 0.002
T = 1001


def _demo():
    """A 2 s minimum-jerk-timed curved motion with a rotation of ~80 deg and a turning surface normal."""
    t = np.linspace(0.0, 1.0, T)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    p = np.stack([0.3 * s, 0.1 * np.sin(np.pi * s), 0.2 - 0.15 * s + 0.05 * np.sin(2 * np.pi * s)], axis=1)
    q = quat_exp(np.stack([0.4 * s, -0.3 * np.sin(np.pi * s), 0.6 * s], axis=1))
    normals = np.stack([np.sin(s), np.zeros_like(s), np.cos(s)], axis=1)
    return p, q, normals


def _angle(q1, q2):
    return 2 * np.linalg.norm(quat_log(quat_mul(q1, quat_conj(q2))), axis=-1)


def test_quaternion_log_exp_inverse_and_sign():
    r = np.array([[0.3, -0.2, 0.5], [0.0, 0.0, 0.0], [1.2, 0.4, -0.9]])
    q = quat_exp(r)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0)
    np.testing.assert_allclose(quat_log(q), r, atol=1e-12)
    np.testing.assert_allclose(quat_log(-q), r, atol=1e-12)  # same rotation, shortest log
    np.testing.assert_allclose(quat_mul(q, quat_conj(q)), np.tile([1.0, 0, 0, 0], (3, 1)), atol=1e-12)


def test_reproduces_demonstration():
    p, q, _ = _demo()
    dmp = CartesianDMP.fit(p, q, DT)
    traj = dmp.rollout(DT, T - 1)
    rmse = np.sqrt(np.mean(np.sum((traj.p - p) ** 2, axis=1)))
    ang_rmse = np.sqrt(np.mean(_angle(traj.q, q) ** 2))
    print(f"DMP reproduction RMSE: position {rmse * 1e3:.3f} mm, orientation {np.degrees(ang_rmse):.4f} deg")
    assert rmse < 1e-3 and ang_rmse < np.radians(0.2)
    v_demo = np.gradient(p, DT, axis=0)
    assert np.sqrt(np.mean(np.sum((traj.v - v_demo) ** 2, axis=1))) < 5e-3  # m/s


def test_sign_flipped_demo_quaternions_give_the_same_model():
    p, q, _ = _demo()
    flipped = q.copy()
    flipped[::2] *= -1
    a = CartesianDMP.fit(p, q, DT).rollout(DT, 200)
    b = CartesianDMP.fit(p, flipped, DT).rollout(DT, 200)
    np.testing.assert_allclose(b.q, a.q, atol=1e-9)


def test_converges_to_goal_moved_online():
    p, q, _ = _demo()
    dmp = CartesianDMP.fit(p, q, DT)
    dmp.rollout(DT, T // 2)
    new_p = p[-1] + np.array([0.0, 0.0, -0.05])  # e.g. pushed along the surface normal (seed 002 sec. 4.4.1)
    new_q = quat_mul(quat_exp(np.array([0.0, 0.0, 0.4])), q[-1])
    dmp.set_goal(p=new_p, q=new_q)
    traj = dmp.rollout(DT, 3 * T)
    assert np.linalg.norm(traj.p[-1] - new_p) < 1e-3
    assert _angle(traj.q[-1], new_q) < 1e-3
    assert np.linalg.norm(traj.v[-1]) < 1e-3


def test_without_forcing_the_dmp_is_its_spring_damper():
    p, q, _ = _demo()
    arrays = CartesianDMP.fit(p, q, DT).to_arrays()
    forced, unforced = CartesianDMP.from_arrays(arrays), CartesianDMP.from_arrays(arrays)
    spring = CartesianDMP.from_arrays({**arrays, "weights": np.zeros_like(arrays["weights"])})
    for dmp in (forced, unforced, spring):  # mid-motion, where the forcing term is large: the same state in all
        dmp.x, dmp.p, dmp.z, dmp.q, dmp.eta = 0.5, p[T // 2].copy(), np.full(3, 0.1), q[T // 2].copy(), np.zeros(3)
    a, b, c = unforced.step(DT, forcing=False), spring.step(DT), forced.step(DT)
    for name in ("p", "v", "q", "omega"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert np.linalg.norm(c.v - a.v) > 1e-4  # the forcing term does act here


def test_new_start_pose_still_reaches_goal():
    p, q, _ = _demo()
    dmp = CartesianDMP.fit(p, q, DT)
    dmp.reset(p=p[0] + np.array([0.02, -0.01, 0.0]), q=quat_mul(quat_exp(np.array([0.2, 0, 0])), q[0]))
    traj = dmp.rollout(DT, 3 * T)
    assert np.linalg.norm(traj.p[-1] - p[-1]) < 1e-3 and _angle(traj.q[-1], q[-1]) < 1e-3


def test_quaternions_unit_norm_every_step():
    p, q, _ = _demo()
    dmp = CartesianDMP.fit(p, q, DT)
    dmp.set_goal(q=quat_exp(np.array([0.0, 1.45, 0.0])))  # ~166 deg away
    traj = dmp.rollout(0.01, 800)  # coarser step than the demo
    np.testing.assert_allclose(np.linalg.norm(traj.q, axis=1), 1.0, atol=1e-12)


def test_phase_encoded_signal_reproduced():
    p, q, normals = _demo()
    dmp = CartesianDMP.fit(p, q, DT, signals=normals)
    got = [dmp.signal()]
    for _ in range(T - 1):
        dmp.step(DT)
        got.append(dmp.signal())
    err = np.abs(np.array(got) - normals).max()
    assert err < 5e-3
    np.testing.assert_allclose(dmp.signal(x=1.0), normals[0], atol=5e-3)  # explicit phase


def test_save_load_round_trip(tmp_path):
    p, q, normals = _demo()
    dmp = CartesianDMP.fit(p, q, DT, signals=normals[:, :2], n_basis=25)
    back = policies.load(policies.save(dmp, tmp_path / "dmp"))
    assert isinstance(back, CartesianDMP)
    a, b = dmp.rollout(DT, 300), back.rollout(DT, 300)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(dmp.signal(), back.signal())


@pytest.mark.parametrize(
    "kwargs",
    [
        {"positions": np.zeros((10, 2))},
        {"positions": np.zeros((2, 3)), "quaternions": np.tile([1.0, 0, 0, 0], (2, 1))},
        {"positions": np.full((10, 3), np.nan)},
        {"quaternions": np.zeros((10, 4))},
        {"quaternions": np.tile([1.0, 0, 0, 0], (9, 1))},
        {"dt": 0.0},
        {"signals": np.zeros((9, 3))},
        {"signals": np.full((10, 1), np.inf)},
        {"n_basis": 1},
    ],
)
def test_bad_fit_input_raises(kwargs):
    args = {"positions": np.zeros((10, 3)), "quaternions": np.tile([1.0, 0, 0, 0], (10, 1)), "dt": 0.01}
    with pytest.raises(ValueError):
        CartesianDMP.fit(**(args | kwargs))


def test_bad_online_input_raises():
    p, q, _ = _demo()
    dmp = CartesianDMP.fit(p[::10], q[::10], 10 * DT)
    with pytest.raises(ValueError):
        dmp.set_goal(p=np.zeros(2))
    with pytest.raises(ValueError):
        dmp.set_goal(q=np.array([2.0, 0, 0, 0]))
    with pytest.raises(ValueError):
        dmp.reset(p=np.array([np.nan, 0, 0]))


def test_max_stable_dt_separates_a_diverging_short_demo_from_a_stable_one():
    """Semi-implicit Euler bound (``max_stable_dt``, tau / alpha): a 6-sample demonstration (a contact detected
    10 ms into a recording) diverges when stepped at its own rate, one of 16 samples (dt alpha / tau = 1.67, just past
    the 1.66 limit) too; one of 26 samples (alpha = 25: the bound) does not."""
    p, q, _ = _demo()
    for n, stable in ((6, False), (16, False), (26, True)):
        idx = np.linspace(0, T - 1, n).astype(int)
        dmp = CartesianDMP.fit(p[idx], q[idx], DT)
        assert (DT <= dmp.max_stable_dt * (1 + 1e-9)) is stable
        with np.errstate(over="ignore", invalid="ignore"):
            traj = dmp.rollout(DT, 2000)
        bounded = bool(np.isfinite(traj.p).all() and np.abs(traj.p).max() < 10.0)
        assert bounded is stable, (n, np.abs(traj.p).max())
