"""Seed 003 sec. IV-A on Door-v0's lever handle (policies.tasks.door.lever_handle): a fitted HSMM skill pulls the
handle down (floating robot, 2 demonstrations), replays bit for bit, round-trips through save/load and is measured
against its demonstrations as Table I."""

import gymnasium as gym
import numpy as np
import pytest

import policies
from policies.experiments import Context, cached_dataset
from policies.protocol import public_observation, rollout
from policies.skills.hsmm_contact_stiffness.reproduction import reference_of, table_row
from policies.tasks.door.lever_handle.card import CARD, fit
from policies.tasks.registry import experiments

TASK = "door_lever_handle"


def _env() -> gym.Env:
    return gym.make(
        "force_envs/Door-v0", robot="floating", control="impedance", control_hz=100.0, mechanism="lever_handle"
    )


@pytest.fixture(scope="module")
def dataset(shared_datasets):
    return cached_dataset(shared_datasets, TASK, "floating", 2, 0, quiet=True)


@pytest.fixture(scope="module")
def policy(dataset):
    return fit({TASK: dataset})


def test_policy_unlatches_the_handle(policy):
    env = _env()
    episode = rollout(env, policy, seed=1000)
    env.close()
    assert episode.success and episode.info["unlatched"]
    assert episode.info["mechanism_angle_max_deg"] > 35.0


def test_replay_is_bit_for_bit(policy):
    env = _env()
    infos = [rollout(env, policy, seed=1001).info for _ in range(2)]
    env.close()
    assert infos[0]["time_to_unlatch"] == infos[1]["time_to_unlatch"]
    assert infos[0]["peak_force"] == infos[1]["peak_force"]


def test_save_load_gives_identical_actions(policy, tmp_path):
    loaded = policies.load(policies.save(policy, tmp_path / "lever"))
    env = _env()
    obs, _ = env.reset(seed=1002)
    s1 = s2 = None
    for k in range(80):
        a1, s1 = policy.predict(public_observation(obs), s1, episode_start=k == 0)
        a2, s2 = loaded.predict(public_observation(obs), s2, episode_start=k == 0)
        np.testing.assert_array_equal(a1, a2)
        obs, *_ = env.step(a1)
    env.close()


def test_table_i_row_is_measured_against_the_demonstrations(policy, dataset, tmp_path):
    context = Context(quick=True, data_root=tmp_path, robot="floating", quiet=True)
    ours, trace = table_row(CARD.policies[0], policy, reference_of(dataset), 1, context, seed=1000)
    assert set(ours) == {"rmse_pos_m", "rmse_rot_deg", "rmse_force_n", "success_rate"}
    assert 0.0 < ours["rmse_pos_m"] < 0.05 and 0.0 < ours["rmse_force_n"] < 15.0 and ours["success_rate"] == 1.0
    arrays = trace.arrays(0)
    assert arrays["stiffness"].shape[1] == 3 and arrays["stiffness"].min() < 0.5 * arrays["stiffness"].max()
    assert experiments()["door_handle_table1"].task == TASK
