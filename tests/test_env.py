"""The base env on Polish: construction in every mode, API checks, determinism, sensing, bad input, divergence."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import force_envs  # noqa: F401
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.sim.heightfield import Workpiece
from force_envs.timing import StepTiming

MODES = ("delta_pose", "variable_impedance", "impedance", "kinesthetic")
DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # tool z = world -z


def flat(u, v):
    z = np.zeros_like(u)
    return z + 0.02, z, z, z, z, z


FLAT = Workpiece(center=(0.44, 0.0), size=0.4, base_height=0.02, height=flat)


@pytest.mark.parametrize("robot", ["jaco", "floating"])
@pytest.mark.parametrize("control", MODES)
def test_make_every_mode(robot, control):
    env = gym.make("force_envs/Polish-v0", robot=robot, control=control)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert info == {"is_success": False, "physics_diverged": False, "ft_saturated": False, "protective_stop": False}
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs) and np.isfinite(reward)
    assert {"is_success", "physics_diverged", "progress"} <= set(info)


def test_gymnasium_check_env():
    env = gym.make("force_envs/Polish-v0", robot="floating")
    check_env(env.unwrapped, skip_render_check=True)


def test_sb3_check_env():
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3.check_env(gym.make("force_envs/Polish-v0", robot="floating").unwrapped, warn=True)


def _rollout(seed: int, steps: int = 30, robot: str = "jaco"):
    env = gym.make(
        "force_envs/Polish-v0",
        robot=robot,
        ft_noise=force_envs.ft_sensor.FTNoise(noise_std=(0.1,) * 6, bias_std=(0.2,) * 6, lowpass_hz=20.0),
        randomize_joints=True,
    )
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    out = [obs]
    for _ in range(steps):
        out.append(env.step(rng.uniform(-1, 1, 6).astype(np.float32))[0])
    return out


def test_same_seed_same_observations():
    a, b = _rollout(7), _rollout(7)
    for oa, ob in zip(a, b, strict=True):
        for key in oa:
            np.testing.assert_array_equal(oa[key], ob[key], err_msg=key)
    c = _rollout(8)
    assert not np.array_equal(a[-1]["wrench_raw"], c[-1]["wrench_raw"])


@pytest.mark.parametrize("robot", ["jaco", "floating"])
def test_static_push_reads_10N_and_zero_in_free_space(robot):
    """Seed 001 sec. 3.2's scale experiment: a -10 N feed-forward push on a flat surface reads 10 N +- 0.3 N."""
    env = gym.make("force_envs/Polish-v0", robot=robot, control="impedance", control_hz=125, workpiece=FLAT)
    obs, _ = env.reset(seed=0, options={"path_angle": 0.0})
    start = obs["tcp_pos"].copy()
    hold = impedance_action(ImpedanceCommand(pos=start, quat=DOWN, stiffness_pos=[1000, 1000, 1000]))
    for _ in range(125):
        obs = env.step(hold)[0]
    assert np.all(np.abs(obs["wrench"]) < 0.05), obs["wrench"]
    push = impedance_action(
        ImpedanceCommand(pos=start, quat=DOWN, stiffness_pos=[1000, 1000, 0.0], wrench=[0, 0, -10.0, 0, 0, 0])
    )
    readings = []
    for _ in range(500):
        obs = env.step(push)[0]
        readings.append(obs["wrench_world"][2])
    assert abs(np.mean(readings[-125:]) - 10.0) < 0.3
    assert np.std(readings[-125:]) < 0.3


@pytest.mark.parametrize("robot", ["jaco", "floating"])
def test_kinesthetic_arm_is_damped(robot):
    """A steady 2 N hand push in free air settles at a walking-hand speed, it does not keep accelerating."""
    env = gym.make("force_envs/Polish-v0", robot=robot, control="kinesthetic", control_hz=125)
    obs, _ = env.reset(seed=0)
    speeds = []
    for _ in range(125):
        obs = env.step(np.array([2.0, 0, 0, 0, 0, 0], np.float32))[0]
        speeds.append(obs["tcp_linvel"][0])
    assert 0.01 < speeds[-1] < 0.15 and abs(speeds[-1] - speeds[-25]) < 0.2 * speeds[-1]


def test_bad_actions_raise():
    env = gym.make("force_envs/Polish-v0", robot="floating")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(5, dtype=np.float32))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0, 0, 0, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.inf, 0, 0, 0, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="control"):
        gym.make("force_envs/Polish-v0", control="teleport")


def test_energy_reported_at_episode_end():
    env = gym.make("force_envs/Polish-v0", robot="jaco", max_episode_seconds=0.5)
    env.reset(seed=0)
    info = {}
    for _ in range(10):
        _, _, terminated, truncated, info = env.step(np.full(6, 0.5, dtype=np.float32))
        if terminated or truncated:
            break
    assert truncated and info["energy"] > 0.0


def test_divergence_truncates_with_flag():
    env = gym.make("force_envs/Polish-v0", robot="floating")
    env.reset(seed=0)
    env.unwrapped.data.qvel[:] = 1e15
    _, reward, terminated, truncated, info = env.step(np.zeros(6, dtype=np.float32))
    assert info["physics_diverged"] and truncated and not terminated and reward == 0.0


def test_hidden_state_only_when_privileged():
    env = gym.make("force_envs/Polish-v0", robot="floating")
    obs, _ = env.reset(seed=0)
    assert not [k for k in obs if k.startswith("priv_")]
    env = gym.make("force_envs/Polish-v0", robot="floating", privileged=True)
    obs, _ = env.reset(seed=0)
    assert {"priv_force_target", "priv_contact_force", "priv_path_angle"} <= set(obs)


def test_path_angle_option_and_path_in_observation():
    env = gym.make("force_envs/Polish-v0", robot="floating")
    obs, _ = env.reset(seed=0, options={"path_angle": 90.0})
    d = obs["path_points"][-1] - obs["path_points"][0]
    assert abs(d[0]) < 1e-9 and d[1] > 0.15
    np.testing.assert_allclose(np.linalg.norm(obs["path_normals"], axis=1), 1.0)


def test_render_rgb_array():
    env = gym.make("force_envs/Polish-v0", robot="floating", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0


def test_collision_surface_matches_the_analytic_workpiece():
    """Rays onto the height field land on the analytic surface (paths, normals and F* are defined on it)."""
    import mujoco

    env = gym.make("force_envs/Polish-v0", robot="floating")
    env.reset(seed=0)
    m, d = env.unwrapped.model, env.unwrapped.data
    wp, gid = env.unwrapped.task.workpiece, m.geom("workpiece_geom").id
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(100):
        xy = np.asarray(wp.center) + rng.uniform(-0.18, 0.18, 2)
        hit = np.array([-1], dtype=np.int32)
        dist = mujoco.mj_ray(m, d, np.r_[xy, 0.1], np.array([0.0, 0.0, -1.0]), None, 1, -1, hit)  # below the tool
        assert hit[0] == gid
        errors.append(0.1 - dist - wp.surface_z(xy))
    assert np.max(np.abs(errors)) < 5e-4  # facets of the 10 mm grid: ~0.13 mm sag


def test_delta_pose_can_press_10N_at_125Hz():
    """The delta-mode target leads the TCP (up to max_lead), so an agent can press hard at a fast control rate."""
    env = gym.make("force_envs/Polish-v0", robot="floating", control="delta_pose", control_hz=125, workpiece=FLAT)
    env.reset(seed=0, options={"path_angle": 0.0})
    down = np.array([0, 0, -1.0, 0, 0, 0], dtype=np.float32)
    for _ in range(250):
        obs, _, _, _, info = env.step(down)
    assert 10.0 < info["contact_force_true"] < 35.0
    assert np.linalg.norm(env.unwrapped.mode.target_pos - obs["tcp_pos"]) <= 0.02 + 1e-4  # TCP moved since


def test_touching_the_path_end_does_not_complete_it():
    """Progress is polished arc length: jumping to the end of the path in contact earns nothing."""
    env = gym.make("force_envs/Polish-v0", robot="floating", control="impedance", control_hz=125)
    obs, _ = env.reset(seed=0, options={"path_angle": 0.0})
    task = env.unwrapped.task
    end, n_end = obs["path_points"][-1], obs["path_normals"][-1]
    above = impedance_action(ImpedanceCommand(pos=end + 0.03 * n_end, quat=DOWN, stiffness_pos=[1500] * 3))
    press = impedance_action(
        ImpedanceCommand(
            pos=end + task.pad_radius * (n_end - [0, 0, 1]) - 0.004 * n_end, quat=DOWN, stiffness_pos=[1500] * 3
        )
    )
    for _ in range(300):
        _, _, terminated, _, info = env.step(above)
    for _ in range(250):
        _, _, terminated, _, info = env.step(press)
    assert info["in_contact"] and not terminated and info["progress"] < 0.05


def test_timing_hook_counts_steps_and_physics():
    """``env.timing``: every step's wall time and the ``mj_step`` inside it; the figures are consistent."""
    env = gym.make("force_envs/Polish-v0", robot="floating", control="delta_pose", control_hz=100.0)
    base = env.unwrapped
    assert base.timing is None
    env.reset(seed=0)
    env.step(env.action_space.sample())  # untimed
    base.timing = timing = StepTiming()
    with pytest.raises(ValueError, match="no step timed"):
        timing.figures()
    for _ in range(25):
        env.step(env.action_space.sample())
    base.timing = None
    env.step(env.action_space.sample())  # untimed again: nothing added
    assert timing.steps == 25
    assert timing.sim_s == pytest.approx(25 * base.dt)
    assert 0.0 < timing.physics_s < timing.env_s
    figures = timing.figures()
    assert figures["env_steps_per_s"] == pytest.approx(25 / timing.env_s)
    assert figures["raw_sim_s_per_wall_s"] >= figures["sim_s_per_wall_s"] > 0.0
    assert figures["ratio_env_to_raw"] == pytest.approx(timing.env_s / timing.physics_s)
    assert figures["ratio_env_to_raw"] >= 1.0
