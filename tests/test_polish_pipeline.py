"""Seed 000 polishing pipeline (policies.tasks.polish): GMR per path, GP surface map, planner, eq. 9 controller."""

from __future__ import annotations

from collections.abc import Mapping
from types import SimpleNamespace

import numpy as np
import pytest

from policies import load, save
from policies.models import quaternion
from policies.tasks.polish.data import PathDemo, SurfacePath, demos_from_episodes, group_by_path, sensed_normal_force
from policies.tasks.polish.fit import fit_polish_policy
from policies.tasks.polish.path_model import fit_path_model
from policies.tasks.polish.policy import APPROACH, CONTACT, PolishPolicy

CENTER = np.array([0.44, 0.0])
R0, R1 = 0.015, 0.17
FAST = dict(k_range=range(1, 5), n_alpha=30, max_gmm_points_per_path=150)


def height(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A smooth dome: height (m) and outward unit normals."""
    u, v = (xy - CENTER).T
    g = 0.03 * np.exp(-(u**2 + v**2) / (2 * 0.1**2))
    hx, hy = -g * u / 0.1**2, -g * v / 0.1**2
    n = np.column_stack([-hx, -hy, np.ones_like(u)])
    return 0.05 + g, n / np.linalg.norm(n, axis=1, keepdims=True)


def force_law(xy: np.ndarray) -> np.ndarray:
    """The known demonstrated force F(x, y) (N): smooth over the surface."""
    u, v = (xy - CENTER).T
    return 9.0 + 1.5 * np.sin(2 * np.pi * u / 0.3 + 0.3) * np.cos(2 * np.pi * v / 0.35) + 1.5 * u / 0.2


def path(angle_deg: float, n: int = 32) -> tuple[np.ndarray, np.ndarray]:
    r = np.linspace(R0, R1, n)
    a = np.deg2rad(angle_deg)
    xy = CENTER + np.column_stack([r * np.cos(a), r * np.sin(a)])
    z, normals = height(xy)
    return np.column_stack([xy, z]), normals


def synthetic_demo(angle: float, rng: np.random.Generator, dt: float = 0.02, noise: float = 0.3) -> PathDemo:
    """A stroke along the path at a person-like uneven speed, pressing with force_law + noise."""
    pts, normals = path(angle)
    fine_pts, _ = path(angle, 400)
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(fine_pts, axis=0), axis=1))]
    speed = 0.03 * (1.0 + 0.1 * rng.standard_normal())
    s, ss = 0.0, []
    k = 0
    while s < arc[-1]:
        ss.append(s)
        s += speed * (1.0 + 0.3 * np.sin(0.7 * k * dt + rng.uniform(0, 6))) * dt
        k += 1
    ss = np.asarray(ss)
    pos = np.column_stack([np.interp(ss, arc, fine_pts[:, j]) for j in range(3)])
    pos[:, :2] += 2e-4 * rng.standard_normal((len(ss), 2))
    vel = np.gradient(pos, dt, axis=0)
    force = force_law(pos[:, :2]) + noise * rng.standard_normal(len(ss))
    return PathDemo(np.arange(len(ss)) * dt, pos, vel, force, pts, normals)


@pytest.fixture(scope="module")
def train_angles() -> list[float]:
    return [float(a) for a in range(0, 360, 15)]


@pytest.fixture(scope="module")
def fitted(train_angles):
    rng = np.random.default_rng(0)
    demos = [synthetic_demo(a, rng) for a in train_angles for _ in range(3)]
    return fit_polish_policy(demos, max_gp_points=300, **FAST)


def test_gmr_of_one_path_follows_the_known_profile():
    rng = np.random.default_rng(1)
    demos = [synthetic_demo(40.0, rng) for _ in range(5)]
    model = fit_path_model(demos, **FAST)
    assert 1 <= model.n_components <= 4 and model.n_demos == 5
    truth = force_law(model.xy)
    assert np.sqrt(np.mean((model.force - truth) ** 2)) < 0.15
    assert np.max(np.abs(model.force - truth)) < 0.4
    # sigma_F is the spread of the demonstrations (noise 0.3 N, low-passed) plus model error: same order.
    assert 0.03 < np.median(model.sigma) < 0.6
    assert np.all(np.abs(model.speed - 0.03) < 0.015)
    # xy(alpha) runs from the path start to its end.
    pts, _ = path(40.0)
    assert np.linalg.norm(model.xy[-1] - pts[-1, :2]) < 0.01
    assert np.all(np.diff(np.linalg.norm(model.xy - CENTER, axis=1)) > -1e-3)


def test_gp_map_predicts_the_force_on_an_unseen_path(fitted):
    policy, fit = fitted
    assert len(fit.path_models) == 24
    for angle in (7.5, 97.5, 202.5, 307.5):
        pts, normals = path(angle)
        plan = policy.plan(pts, normals)
        truth = force_law(pts[:, :2])
        assert np.sqrt(np.mean((plan.force - truth) ** 2)) < 0.15, angle
        assert np.all(np.abs(plan.speed - 0.03) < 0.01)
        assert np.all(plan.sigma >= policy.params.sigma_min)


def test_constant_force_baseline_uses_the_demonstrated_means(fitted):
    policy, fit = fitted
    base = policy.as_constant_force()
    pts, normals = path(33.0)
    plan = base.plan(pts, normals)
    Y = np.concatenate([np.column_stack([m.speed, m.force, m.sigma]) for m in fit.path_models])
    np.testing.assert_allclose(plan.force, Y[:, 1].mean())
    np.testing.assert_allclose(plan.speed, Y[:, 0].mean())
    assert not base.use_map and policy.use_map


def _observations(angle: float, n: int = 60, priv: dict | None = None) -> list[dict]:
    """A scripted observation stream: above the path start, then pressing with a growing force."""
    pts, normals = path(angle)
    out = []
    for k in range(n):
        f = max(0.0, 0.5 * (k - 20))
        obs = {
            "time": np.array([k / 125.0]),
            "tcp_pos": pts[0] + normals[0] * max(0.0, 0.02 - 0.001 * k),
            "tcp_quat": np.array([0.0, 1.0, 0.0, 0.0]),  # tool z = world -z
            "tcp_linvel": np.zeros(3),
            "wrench": np.array([0.0, 0.0, -f, 0.0, 0.0, 0.0]),
            "path_points": pts,
            "path_normals": normals,
        }
        if priv is not None:
            obs.update({k2: v(k) for k2, v in priv.items()})
        out.append(obs)
    return out


def _rollout(policy: PolishPolicy, observations: list[Mapping]) -> tuple[np.ndarray, list]:
    state, actions, states = None, [], []
    for obs in observations:
        a, state = policy.predict(obs, state)
        actions.append(a)
        states.append(state)
    return np.asarray(actions), states


def test_save_load_round_trip_gives_identical_predictions(fitted, tmp_path):
    policy, _ = fitted
    path_file = save(policy, tmp_path / "polish_policy")
    loaded = load(path_file)
    assert isinstance(loaded, PolishPolicy)
    pts, normals = path(123.0)
    for a, b in zip(policy.plan(pts, normals)[1:], loaded.plan(pts, normals)[1:], strict=True):
        np.testing.assert_array_equal(a, b)
    assert loaded.params == policy.params
    np.testing.assert_array_equal(loaded.path_components, policy.path_components)
    obs = _observations(123.0)
    np.testing.assert_array_equal(_rollout(policy, obs)[0], _rollout(loaded, obs)[0])
    base = load(save(policy.as_constant_force(), tmp_path / "base"))
    np.testing.assert_array_equal(_rollout(base, obs)[0], _rollout(policy.as_constant_force(), obs)[0])


class _Guard(dict):
    """An observation dict that fails on any read of a privileged key."""

    def __getitem__(self, key):
        if str(key).startswith("priv_"):
            raise AssertionError(f"policy read {key}")
        return super().__getitem__(key)

    def get(self, key, default=None):
        if str(key).startswith("priv_"):
            raise AssertionError(f"policy read {key}")
        return super().get(key, default)


def test_policy_never_reads_privileged_keys(fitted):
    policy, _ = fitted
    rng = np.random.default_rng(5)
    garbage = {
        "priv_force_target": lambda k: rng.normal(0, 100, 1),
        "priv_contact_force": lambda k: rng.normal(0, 100, 1),
        "priv_path_angle": lambda k: rng.uniform(0, 360, 1),
    }
    clean, _ = _rollout(policy, _observations(250.0))
    dirty, _ = _rollout(policy, _observations(250.0, priv=garbage))
    guarded, _ = _rollout(policy, [_Guard(o) for o in _observations(250.0, priv=garbage)])
    np.testing.assert_array_equal(clean, dirty)
    np.testing.assert_array_equal(clean, guarded)


def test_demos_from_episodes_keeps_the_in_contact_stroke_and_ignores_privileged_keys():
    rng = np.random.default_rng(3)
    demo = synthetic_demo(60.0, rng, dt=1 / 125)
    T = len(demo.t)
    pre, post = 40, 30
    pos = np.concatenate([np.repeat(demo.pos[:1] + [0, 0, 0.01], pre, 0), demo.pos, np.repeat(demo.pos[-1:], post, 0)])
    force = np.r_[np.zeros(pre), demo.force, np.zeros(post)]
    n = len(force)
    obs = _Guard(
        time=np.arange(n)[:, None] / 125.0,
        tcp_pos=pos,
        tcp_quat=np.tile([0.0, 1.0, 0.0, 0.0], (n, 1)),
        tcp_linvel=np.gradient(pos, 1 / 125.0, axis=0),
        wrench=np.column_stack([np.zeros((n, 2)), -force, np.zeros((n, 3))]),
        path_points=np.repeat(demo.path_points[None], n, 0),
        path_normals=np.repeat(demo.path_normals[None], n, 0),
        priv_force_target=np.full((n, 1), np.nan),
    )
    (out,) = demos_from_episodes([SimpleNamespace(observations=obs)], trim_stationary=0.0)
    assert T - 5 <= len(out.t) <= T
    # F_n is the normal component of the sensed force: the tool points down, so F_n = f * n_z on the dome.
    surface = SurfacePath(demo.path_points, demo.path_normals)
    first = int(np.flatnonzero(force > 1.0)[0])
    expected = force[first : first + len(out.t)] * surface.normal_at(surface.project_many(out.pos))[:, 2]
    np.testing.assert_allclose(out.force, expected, rtol=1e-9)
    np.testing.assert_allclose(out.pos, pos[first : first + len(out.t)])
    (trimmed,) = demos_from_episodes([SimpleNamespace(observations=obs)])
    assert len(trimmed.t) <= len(out.t)
    assert len(group_by_path([out, trimmed, synthetic_demo(61.0, rng)])) == 2


def test_sensed_normal_force_is_minus_wrench_z_with_the_tool_along_the_normal():
    n = np.array([0.3, -0.2, 0.93])
    n /= np.linalg.norm(n)
    q = quaternion.frame(-n, np.array([1.0, 0.0, 0.0]))
    w = np.array([0.4, -0.3, -7.5, 0.0, 0.0, 0.0])
    assert sensed_normal_force(w, q, n) == pytest.approx(7.5)


def test_controller_on_a_spring_surface_tracks_the_force_and_the_path():
    """Closed loop against a toy plant: the TCP reaches the commanded target, the surface is a 1.6 kN/m spring."""
    pts, normals = path(30.0)
    f_d, v = 8.0, 0.04
    policy = PolishPolicy(None, [v, f_d, 0.5], use_map=False)
    k_surface, dt = 1600.0, 1 / 125
    tcp = pts[0] + 0.02 * normals[0]
    state, forces, phases, ss = None, [], [], []
    quat = np.array([0.0, 1.0, 0.0, 0.0])
    for k in range(800):
        s_near = state.s if state is not None else 0.0
        geom_n = policy.plan(pts, normals).path.normal_at(s_near)
        geom_p = policy.plan(pts, normals).path.point_at(s_near)
        depth = max(0.0, float(np.dot(geom_p - tcp, geom_n)))
        f = k_surface * depth
        world_force = f * geom_n  # external force on the tool, world frame
        wrench = np.r_[quaternion.to_matrix(quat).T @ world_force, np.zeros(3)]  # in the sensor (= TCP) frame
        obs = {
            "time": np.array([k * dt]),
            "tcp_pos": tcp,
            "tcp_quat": quat,
            "wrench": wrench,
            "path_points": pts,
            "path_normals": normals,
        }
        action, state = policy.predict(obs, state)
        tcp = 0.5 * tcp + 0.5 * action[:3].astype(float)  # first-order tracking of the target
        quat = action[3:7].astype(float)
        forces.append(f)
        phases.append(state.phase)
        ss.append(state.s)
    forces, phases, ss = np.asarray(forces), np.asarray(phases), np.asarray(ss)
    assert phases[0] == APPROACH and phases[-1] == CONTACT
    first = int(np.argmax(phases == CONTACT))
    assert 0 < first < 150
    settled = forces[first + 60 :]
    assert np.all(np.abs(settled - f_d) < 0.3)
    length = policy.plan(pts, normals).path.length
    assert ss[-1] == pytest.approx(length)  # stopped at the path end
    moving = (ss > 0.01) & (ss < length - 0.01)
    assert np.median(np.diff(ss)[moving[1:]]) == pytest.approx(v * dt, rel=1e-6)
    # episode_start resets the state
    lifted = {**obs, "wrench": np.zeros(6)}
    _, fresh = policy.predict(lifted, state, episode_start=np.array([True]))
    assert fresh.phase == APPROACH and fresh.s == 0.0 and fresh.integral == 0.0
    _, same = policy.predict(lifted, state, episode_start=np.array([False]))
    assert same.phase == CONTACT and same.s == pytest.approx(length)
    _, restarted = policy.predict({**lifted, "time": np.array([0.0])}, state)  # the clock went back
    assert restarted.phase == APPROACH


@pytest.mark.parametrize("biased", [False, True])
def test_constant_force_on_polish_env_tracks_the_force(biased):
    """Polish-v0 (floating robot, impedance mode): the eq. 9 loop holds a hand-set force while moving; with a
    sensor biased by ~2 N per axis as well (the policy's tare removes it: without, it pressed the bias too)."""
    gym = pytest.importorskip("gymnasium")
    import force_envs  # noqa: F401
    from force_envs.ft_sensor import FTNoise

    noise = FTNoise(bias_std=(2.0, 2.0, 2.0, 0.1, 0.1, 0.1)) if biased else None
    env = gym.make("force_envs/Polish-v0", robot="floating", control="impedance", control_hz=125, ft_noise=noise)
    policy = PolishPolicy(None, [0.03, 9.0, 0.5], use_map=False)
    obs, _ = env.reset(seed=0, options={"path_angle": 60.0})
    state, forces, contact = None, [], []
    for _ in range(440):  # 0.3 s of them hold still while the policy tares its sensor
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        forces.append(info["contact_force_true"])  # ground truth, for this check only
        contact.append(info["in_contact"])
        if terminated or truncated:
            break
    env.close()
    first = int(np.argmax(contact))
    late = np.asarray(forces[first + 60 :])
    assert len(late) > 200
    assert np.sqrt(np.mean((late - 9.0) ** 2)) < 0.6
    assert np.mean(np.abs(late - 9.0) <= 1.5) > 0.97
    assert state.s > 0.05
