"""Physics faults (issue 16): F/T sensor range, protective stop, divergence detection, MuJoCo's warnings."""

from __future__ import annotations

import logging

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from force_envs.control.action_modes import ModeLimits, make_mode
from force_envs.env import MAX_TABLE_PENETRATION, ForceEnv
from force_envs.ft_sensor import MINI45_RANGE
from force_envs.tasks.polish import PolishTask

PRESS = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0], dtype=np.float32)  # delta_pose: lead the target downward


def _press(env: gym.Env, steps: int) -> list[dict]:
    env.reset(seed=0, options={"path_angle": 0.0})
    infos = []
    for _ in range(steps):
        *_, terminated, truncated, info = env.step(PRESS)
        infos.append(info)
        if terminated or truncated:
            break
    return infos


def test_sensor_saturates_at_its_range_and_says_so():
    small = (2.0, 2.0, 2.0, 0.05, 0.05, 0.05)  # below the hanging tool's own weight (about 4 N)
    env = gym.make("force_envs/Polish-v0", robot="floating", ft_range=small)
    obs, info = env.reset(seed=0)
    obs, *_, info = env.step(np.zeros(6, dtype=np.float32))
    assert info["ft_saturated"]
    assert (np.abs(obs["wrench_raw"]) <= np.asarray(small) + 1e-12).all()
    assert np.isclose(np.abs(obs["wrench_raw"]).max(), 2.0)
    # In range (the default Mini45 range): nothing changes, the flag stays down.
    default = gym.make("force_envs/Polish-v0", robot="floating")
    assert default.unwrapped.sensor._range.tolist() == list(MINI45_RANGE)
    assert not any(i["ft_saturated"] for i in _press(default, 15))


@pytest.mark.parametrize("enabled", [True, False])
def test_protective_stop_truncates_above_the_task_limit(enabled):
    task = PolishTask()
    task.max_contact_force = 5.0  # N: the delta_pose press reaches about 30 N
    env = ForceEnv(task, robot="floating", protective_stop=enabled)
    infos = _press(env, 30)
    if enabled:
        assert infos[-1]["protective_stop"] and not infos[-1]["physics_diverged"]
        assert len(infos) < 30 and all(not i["protective_stop"] for i in infos[:-1])
    else:
        assert len(infos) == 30 and not any(i["protective_stop"] for i in infos)


@pytest.mark.parametrize("fault", ["speed", "below_table"])
def test_divergence_is_caught_early_and_metrics_are_nan(fault):
    env = gym.make("force_envs/Polish-v0", robot="floating", control="delta_pose")
    env.reset(seed=0)
    base = env.unwrapped
    qadr = base._qadr[0]
    if fault == "speed":
        base.data.qvel[base._dofs[:3]] = (0.0, 0.0, 100.0)  # m/s: still 8 m/s after the control step's damping
    else:
        base.data.qpos[qadr + 2] -= 0.3 + MAX_TABLE_PENETRATION  # the TCP deep inside the table
    *_, terminated, truncated, info = env.step(np.zeros(6, dtype=np.float32))
    assert info["physics_diverged"] and truncated and not terminated and not info["is_success"]
    assert np.isnan(info["energy"]) and np.isnan(info["force_rmse"]) and np.isnan(info["mean_force"])


def test_mujoco_warnings_go_to_logging_not_a_file(tmp_path, monkeypatch, caplog):
    monkeypatch.chdir(tmp_path)
    env = gym.make("force_envs/Polish-v0", robot="floating")
    env.reset(seed=0)
    env.unwrapped.data.qvel[:] = 1e12  # MuJoCo's bad-qvel warning
    with caplog.at_level(logging.WARNING, logger="force_envs.mujoco"):
        *_, truncated, info = env.step(np.zeros(6, dtype=np.float32))
    assert info["physics_diverged"] and truncated
    assert any("MuJoCo: Nan, Inf or huge value" in r.getMessage() for r in caplog.records)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_damping_ratio_is_bounded_below():
    space = make_mode("impedance", 0.05).space
    assert space.low[17] == np.float32(ModeLimits().min_damping_ratio) == np.float32(0.3)
