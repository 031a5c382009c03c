"""RL warm start: teacher demos seed an SB3 replay buffer in the agent's action mode; SAC trains on top."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from demos.polish_teacher import record_polish_demos
from demos.recorder import write_dataset
from policies.rl import demo_transitions, seed_replay_buffer

sb3 = pytest.importorskip("stable_baselines3")


def test_demo_seeded_sac_trains(tmp_path):
    run, env, _ = record_polish_demos("floating", [0.0], 1, seed=2)
    ds = write_dataset(env, run, "force_envs/polish/rl-test-v0", tmp_path, description="test")
    transitions = demo_transitions(ds.iterate_episodes(), "delta_pose")
    n = ds.total_steps
    assert transitions["actions"].shape == (n, 6) and np.all(np.abs(transitions["actions"]) <= 1.0)
    assert transitions["dones"].sum() == 1  # the replay terminates at the path end
    assert np.any(np.abs(transitions["actions"][:, 2]) > 0.05)  # the approach moves down

    agent_env = gym.make("force_envs/Polish-v0", robot="floating", control="delta_pose", control_hz=125)
    model = sb3.SAC("MultiInputPolicy", agent_env, buffer_size=5000, learning_starts=10, batch_size=32, seed=0)
    assert seed_replay_buffer(model.replay_buffer, transitions) == n
    assert model.replay_buffer.size() == n
    model.learn(total_timesteps=30)
    assert model.replay_buffer.size() == n + 30
    action, _ = model.predict(agent_env.reset(seed=0)[0], deterministic=True)
    assert agent_env.action_space.contains(action)


def test_unknown_action_mode_is_refused(tmp_path):
    with pytest.raises(ValueError, match="impedance"):
        demo_transitions([], "impedance")
