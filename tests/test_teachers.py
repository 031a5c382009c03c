"""The teacher registry: every entry resolves, and the phase-1 (positional) recordings of seed 001 work."""

from __future__ import annotations

import importlib

import gymnasium as gym
import pytest

import force_envs  # noqa: F401
from demos.recorder import write_dataset
from demos.teachers import TEACHERS, record


def test_every_registry_entry_resolves():
    assert len({info.dataset_id for info in TEACHERS.values()}) == len(TEACHERS)
    for task, info in TEACHERS.items():
        assert callable(getattr(importlib.import_module(info.module), info.function)), task
        assert info.env_id in gym.registry and info.paper_episodes >= 1


def test_unknown_task_raises():
    with pytest.raises(ValueError, match="task must be one of"):
        record("juggle", "floating", 1, seed=0)


@pytest.mark.parametrize("task", ["iron_positional", "door_push_bar_positional"])
def test_positional_demos_record_kinesthetic_episodes(task, tmp_path):
    run, env, successes = record(task, "floating", 1, seed=0)
    ds = write_dataset(env, run, TEACHERS[task].dataset_id, tmp_path, description="test")
    ep = next(ds.iterate_episodes())
    assert successes == [True] and ds.total_episodes == 1
    assert ep.actions.shape[1] == 6  # kinesthetic: the hand wrench
