"""Teacher demonstrations recorded to Minari: readable, robot-side only, atomic."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from demos.polish_teacher import record_polish_demos
from demos.recorder import load_dataset, write_dataset

DATASET = "force_envs/polish/test-v0"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("datasets")
    run, env, successes = record_polish_demos("floating", [0.0], 2, seed=3)
    ds = write_dataset(env, run, DATASET, root, description="test")
    return root, ds, successes


def test_dataset_loads_with_minari(dataset):
    root, ds, _ = dataset
    import minari

    assert ds.total_episodes == 2
    again = load_dataset(DATASET, root)
    assert again.total_steps == ds.total_steps
    ep = next(again.iterate_episodes())
    assert ep.actions.shape[1] == 24  # impedance mode
    assert ep.observations["tcp_pos"].shape == (len(ep.actions) + 1, 3)
    assert isinstance(again, minari.MinariDataset)


def test_dataset_holds_only_robot_side_data(dataset):
    _, ds, _ = dataset
    ep = next(ds.iterate_episodes())
    assert not [k for k in ep.observations if k.startswith("priv_")]
    assert set(ep.infos) == {"is_success", "action_delta_pose", "action_variable_impedance"}
    assert np.all(np.abs(ep.infos["action_delta_pose"]) <= 1.0)


def test_teacher_demo_polishes_the_path(dataset):
    """The replayed demonstration reaches the path end in contact (what the dataset teaches)."""
    _, ds, _ = dataset
    for ep in ds.iterate_episodes():
        assert ep.terminations[-1], "the replay did not reach the path end"
        f_n = np.einsum("ij,ij->i", ep.observations["wrench_world"][:, :3], ep.observations["path_normals"][:, 0])
        first = int(np.argmax(f_n > 3.0))
        assert first > 0 and np.mean(f_n[first:] > 3.0) > 0.85  # in firm contact after the approach


def test_failed_recording_leaves_nothing(tmp_path):
    env = gym.make("force_envs/Polish-v0", robot="floating", control="impedance")

    def broken(recording_env):
        recording_env.reset(seed=0)
        recording_env.step(recording_env.action_space.sample())
        raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError):
        write_dataset(env, broken, DATASET, tmp_path, description="x")
    assert not (tmp_path / DATASET).exists()
    with pytest.raises(FileNotFoundError):
        load_dataset(DATASET, tmp_path)


def test_privileged_env_cannot_be_recorded(tmp_path):
    env = gym.make("force_envs/Polish-v0", robot="floating", control="impedance", privileged=True)
    with pytest.raises(ValueError, match="privileged"):
        write_dataset(env, lambda e: None, DATASET, tmp_path, description="x")


def test_relative_dataset_root(tmp_path, monkeypatch):
    """A relative root (the README's `results/datasets`) works: minari mis-joins relative folders."""
    monkeypatch.chdir(tmp_path)
    run, env, _ = record_polish_demos("floating", [0.0], 1, seed=4)
    ds = write_dataset(env, run, DATASET, "rel/datasets", description="test")
    assert ds.total_episodes == 1 and load_dataset(DATASET, "rel/datasets").total_episodes == 1
