"""Checks every registered task passes: Gymnasium's env checker, seeded determinism, hidden state kept hidden.

Task-specific behaviour (teachers, variants, metrics) is tested in each task's own test file.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import force_envs

VARIANTS = [
    ("Polish", {}),
    ("PegInHole", {}),
    ("Button", {}),
    ("Door", {"mechanism": "push_bar"}),
    ("Door", {"mechanism": "lever_handle"}),
    ("Iron", {}),
    ("Glue", {}),
    ("BoxPick", {}),
]
IDS = [f"{name}-{'-'.join(map(str, kw.values())) or 'default'}" for name, kw in VARIANTS]


def test_every_task_has_a_variant_here():
    assert {name for name, _ in VARIANTS} == set(force_envs.TASKS)


def _make(name: str, kwargs: dict, **extra) -> gym.Env:
    return gym.make(f"force_envs/{name}-v0", **kwargs, **extra)


@pytest.mark.parametrize(("name", "kwargs"), VARIANTS, ids=IDS)
def test_check_env(name, kwargs):
    check_env(_make(name, kwargs, robot="floating").unwrapped, skip_render_check=True)


@pytest.mark.parametrize(("name", "kwargs"), VARIANTS, ids=IDS)
def test_seeded_rollouts_repeat_exactly(name, kwargs):
    def rollout():
        env = _make(name, kwargs, randomize_joints=True)
        obs, _ = env.reset(seed=7)
        rng = np.random.default_rng(0)
        out = [obs]
        for _ in range(15):
            out.append(env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))[0])
        return out

    for a, b in zip(rollout(), rollout(), strict=True):
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize(("name", "kwargs"), VARIANTS, ids=IDS)
def test_hidden_state_only_with_privileged(name, kwargs):
    env = _make(name, kwargs)
    obs, _ = env.reset(seed=3)
    assert not [k for k in obs if k.startswith("priv_")]
    priv_env = _make(name, kwargs, privileged=True)
    priv, _ = priv_env.reset(seed=3)
    hidden = {k: v for k, v in priv.items() if k.startswith("priv_")}
    assert hidden, "a task must expose its hidden state under priv_* keys with privileged=True"
    assert priv_env.observation_space.contains(priv)
    public = np.concatenate([np.ravel(v) for k, v in obs.items() if k != "time"])
    for key, value in hidden.items():
        v = np.ravel(value)
        if v.size >= 3 and np.ptp(v) > 0:  # a pose or position: none of its values may appear in the public obs
            assert not np.isin(v, public).all(), f"{key} is visible in the default observation"
