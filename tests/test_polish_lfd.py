"""End to end on Polish: teacher demos -> seed 000 model -> the LfD policy beats the constant-force baseline."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
import policies
from demos.polish_teacher import record_polish_demos
from demos.recorder import write_dataset
from policies.tasks.polish.data import demos_from_episodes
from policies.tasks.polish.fit import fit_polish_policy

HELD_OUT = 50.0  # between the demonstrated paths at 40 and 60 degrees


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    root = tmp_path_factory.mktemp("datasets")
    run, env, _ = record_polish_demos("floating", list(np.arange(18) * 20.0), 1, seed=11)
    ds = write_dataset(env, run, "force_envs/polish/lfd-test-v0", root, description="test")
    return fit_polish_policy(demos_from_episodes(ds.iterate_episodes()))[0]


def _rollout(policy, seed: int = 0) -> tuple[dict, list]:
    env = gym.make("force_envs/Polish-v0", robot="floating", control="impedance", control_hz=125)
    obs, _ = env.reset(seed=seed, options={"path_angle": HELD_OUT})
    state, start, actions = None, True, []
    while True:
        visible = {k: v for k, v in obs.items() if not k.startswith("priv_")}
        action, state = policy.predict(visible, state=state, episode_start=start)
        start = False
        assert env.action_space.contains(action)
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info, actions


def test_lfd_policy_beats_constant_force_on_a_held_out_path(fitted):
    lfd, _ = _rollout(fitted)
    constant, _ = _rollout(fitted.as_constant_force())
    assert lfd["progress"] > 0.95
    assert lfd["force_in_band"] > constant["force_in_band"] + 0.1
    assert lfd["force_rmse"] < constant["force_rmse"]


def test_saved_policy_acts_identically(fitted, tmp_path):
    path = policies.save(fitted, tmp_path / "polish_policy")
    loaded = policies.load(path)
    _, a = _rollout(fitted, seed=3)
    _, b = _rollout(loaded, seed=3)
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
