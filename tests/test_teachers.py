"""The teacher registry: gathered from the teacher modules, every entry resolves, and the phase-1 (positional)
recordings of seed 001 work."""

from __future__ import annotations

import dataclasses
import importlib
import subprocess
import sys
import types

import gymnasium as gym
import pytest

import force_envs  # noqa: F401
from demos.recorder import write_dataset
from demos.teachers import TEACHERS, gather, record, teacher_modules
from demos.teaching import TeacherInfo, at_least, teacher_env

#: The registry's keys in their order (the fingerprint report and fingerprints.json keep it).
ORDER = [
    "polish",
    "peg_in_hole",
    "button",
    "door_push_bar",
    "door_push_bar_positional",
    "door_lever_handle",
    "iron",
    "iron_positional",
    "glue",
    "box_pick",
]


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


def test_registry_is_gathered_from_the_teacher_modules_in_order():
    assert list(TEACHERS) == ORDER
    assert {info.module for info in TEACHERS.values()} == set(teacher_modules())
    for key, info in TEACHERS.items():  # each entry as its module declares it, with the module filled in
        assert info.key == key and dataclasses.replace(info, module="") in importlib.import_module(info.module).TEACHERS


def test_registry_is_read_only():
    with pytest.raises(TypeError):
        TEACHERS["juggle"] = TEACHERS["polish"]  # type: ignore[index]


def test_import_demos_teachers_imports_no_teacher_module():
    code = "import sys, demos.teachers; print(' '.join(m for m in sys.modules if m.endswith('_teacher')))"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split() == []


def _module(name: str, order: int, *keys: str, function: str = "record") -> types.ModuleType:
    """A stand-in teacher module declaring ``keys``."""
    module = types.ModuleType(name)
    module.ORDER = order
    module.TEACHERS = tuple(TeacherInfo(k, f"test/{k}-v0", "force_envs/Polish-v0", 1, k, function) for k in keys)
    module.record = lambda *args, **kwargs: None
    return module


def test_gather_orders_modules_by_order_and_refuses_clashes():
    assert list(gather([_module("m.b", 1, "b1", "b0"), _module("m.a", 0, "a")])) == ["a", "b1", "b0"]
    assert gather([_module("m.a", 0, "a")])["a"].module == "m.a"
    with pytest.raises(ValueError, match="teacher key 'a' is declared by m.a and m.b"):
        gather([_module("m.a", 0, "a"), _module("m.b", 1, "a")])
    with pytest.raises(ValueError, match="m.a and m.b both declare ORDER = 0"):
        gather([_module("m.a", 0, "a"), _module("m.b", 0, "b")])
    with pytest.raises(TypeError, match="names record_other"):
        gather([_module("m.a", 0, "a", function="record_other")])
    with pytest.raises(TypeError, match="must declare ORDER"):
        gather([types.ModuleType("m.empty")])


def test_recording_helpers_check_before_making_an_env():
    with pytest.raises(ValueError, match="episodes must be >= 1, got 0"):
        at_least(1, episodes=0)
    with pytest.raises(ValueError, match=r"must not set \['control_hz'\]: the force_envs/Polish-v0 teacher"):
        teacher_env("force_envs/Polish-v0", {"control_hz": 10.0}, control="impedance", robot="floating")
