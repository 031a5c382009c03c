"""The push-bar Door-v0's seed 001 policies: the door opens with the force profile and not without it (seed 001 sec.
3.4), the quick ``door_push_bar`` experiment, save/load, and that the policy reads only public keys."""

import gymnasium as gym
import numpy as np
import pytest

import policies
from policies.experiments import Context, cached_dataset
from policies.protocol import public_observation
from policies.tasks.registry import experiments, get_policy


@pytest.fixture(scope="module")
def data_root(shared_datasets):
    return shared_datasets


@pytest.fixture(scope="module")
def quick_rows(data_root):
    context = Context(quick=True, data_root=data_root, robot="floating", quiet=True)
    return {r.label: r for r in experiments()["door_push_bar"].run(context)}


def test_force_profile_opens_the_door_position_alone_stalls_at_the_bar(quick_rows):
    with_force, without, teacher = (quick_rows[k].ours for k in ("position_force", "position_only", "teacher"))
    assert with_force["success_rate"] == 1.0 and np.isfinite(with_force["unlatch_time_s"])
    assert without["success_rate"] == 0.0 and np.isnan(without["unlatch_time_s"])  # never unlatched
    assert without["stall_fraction"] > 0.3 > with_force["stall_fraction"]  # it stands at the bar, pushing
    assert teacher["success_rate"] == 1.0


def test_save_load_round_trip_on_public_observations(data_root, quick_rows, tmp_path):
    datasets = {  # recorded by the quick experiment above (3 kinesthetic, 2 force demonstrations)
        "door_push_bar_positional": cached_dataset(data_root, "door_push_bar_positional", "floating", 3, 0),
        "door_push_bar": cached_dataset(data_root, "door_push_bar", "floating", 2, 0),
    }
    policy = get_policy("door_push_bar", "position_force").fit_from(datasets)
    loaded = policies.load(policies.save(policy, tmp_path / "door"))
    env = gym.make(
        "force_envs/Door-v0",
        mechanism="push_bar",
        robot="floating",
        control="impedance",
        control_hz=125,
        privileged=True,
    )
    obs, _ = env.reset(seed=5)
    state_a = state_b = None
    for i in range(80):
        public = public_observation(obs)
        a, state_a = policy.predict(public, state_a, i == 0)
        b, state_b = loaded.predict(public, state_b, i == 0)
        np.testing.assert_array_equal(a, b)
        obs, *_ = env.step(a)
    env.close()
