"""Env registration by discovery: one env per ``force_envs/tasks/<module>.py``, named by the file."""

from __future__ import annotations

import importlib
import inspect
import subprocess
import sys

import gymnasium as gym
import pytest

import force_envs

EXPECTED = {
    "BoxPick": "force_envs.tasks.box_pick:BoxPickTask",
    "Button": "force_envs.tasks.button:ButtonTask",
    "Door": "force_envs.tasks.door:DoorTask",
    "Glue": "force_envs.tasks.glue:GlueTask",
    "Iron": "force_envs.tasks.iron:IronTask",
    "PegInHole": "force_envs.tasks.peg_in_hole:PegInHoleTask",
    "Polish": "force_envs.tasks.polish:PolishTask",
}


def test_discovered_tasks_are_the_seven_and_registered():
    assert force_envs.TASKS == EXPECTED
    assert all(f"force_envs/{name}-v0" in gym.registry for name in EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_task_file_defines_its_camel_case_class(name):
    module, cls = force_envs.TASKS[name].split(":")
    file = module.rpartition(".")[2]
    assert force_envs.env_name(file) == name and cls == f"{name}Task"
    task_cls = getattr(importlib.import_module(module), cls)
    assert inspect.isclass(task_cls) and task_cls.__module__ == module
    assert force_envs.task_class(name) is task_cls


def test_env_name_convention():
    assert [force_envs.env_name(m) for m in ("polish", "peg_in_hole", "box_pick")] == ["Polish", "PegInHole", "BoxPick"]


def test_import_force_envs_imports_no_task_module():
    code = "import sys, force_envs; print(' '.join(m for m in sys.modules if m.startswith('force_envs.tasks.')))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert not {t.split(":")[0] for t in EXPECTED.values()} & set(loaded)


def test_module_without_its_class_fails_loudly_naming_it(monkeypatch):
    monkeypatch.setitem(force_envs.TASKS, "Wipe", "force_envs.tasks.polish:WipeTask")
    with pytest.raises(ImportError, match=r"Wipe-v0: force_envs\.tasks\.polish defines no task class WipeTask"):
        force_envs.make_task_env("Wipe", robot="floating")


def test_unknown_task_name_raises():
    with pytest.raises(ValueError, match="name must be one of"):
        force_envs.make_task_env("Juggle")
