"""force_envs: Gymnasium environments for force-relevant manipulation with a wrist F/T sensor.

``import force_envs`` registers the envs; then ``gym.make("force_envs/Polish-v0", robot="jaco", control=...)``.
Keywords of :class:`ForceEnv` (robot, control, control_hz, privileged, ...) go to the env, every other keyword to
the task (``gym.make("force_envs/Door-v0", mechanism="lever_handle")``); each task file documents its own.

Each file ``force_envs/tasks/<module>.py`` (but ``base.py``) is one env, found by its name: ``peg_in_hole.py`` is
``force_envs/PegInHole-v0``, whose task class it must define as ``PegInHoleTask``. Adding a task is adding its file.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import inspect
import pkgutil
from typing import Any

from gymnasium.envs.registration import register

from force_envs.env import ForceEnv

__version__ = "0.1.0"

#: Modules of ``force_envs/tasks/`` that hold no task.
_NOT_TASKS = frozenset({"base"})


def env_name(module: str) -> str:
    """The env name of task module ``module``: ``peg_in_hole`` -> ``PegInHole`` (``force_envs/PegInHole-v0``, whose
    task class is ``PegInHoleTask``)."""
    return "".join(part.capitalize() for part in module.split("_"))


def _discover_tasks() -> dict[str, str]:
    """Env name -> ``"module:Class"`` for every module ``force_envs/tasks/<module>.py`` but ``__init__``,
    :data:`_NOT_TASKS` and private (``_``) ones, in file-name order. Only the file names are read: no task module is
    imported until its env is made."""
    locations = importlib.util.find_spec(f"{__name__}.tasks").submodule_search_locations
    names = [m.name for m in pkgutil.iter_modules(locations) if not m.ispkg]
    return {
        env_name(n): f"{__name__}.tasks.{n}:{env_name(n)}Task"
        for n in names
        if n not in _NOT_TASKS and not n.startswith("_")
    }


#: Registered env name -> the task class behind it ("module:Class"), one per ``force_envs/tasks/<module>.py``.
TASKS = _discover_tasks()

_ENV_KEYWORDS = frozenset(inspect.signature(ForceEnv.__init__).parameters) - {"self", "task"}


def task_class(name: str) -> type:
    """The task class behind ``force_envs/<name>-v0`` (:data:`TASKS`), imported now.

    A task module without the class its file name promises raises ``ImportError`` naming that class.
    """
    if name not in TASKS:
        raise ValueError(f"name must be one of {sorted(TASKS)}, got {name!r}")
    module, cls = TASKS[name].split(":")
    task_cls = getattr(importlib.import_module(module), cls, None)
    if not inspect.isclass(task_cls):
        raise ImportError(
            f"force_envs/{name}-v0: {module} defines no task class {cls} (every force_envs/tasks/<module>.py "
            "must define <CamelModule>Task, e.g. peg_in_hole.py: PegInHoleTask)"
        )
    return task_cls


def make_task_env(name: str, **kwargs: Any) -> ForceEnv:
    """Build ``force_envs/<name>-v0``: :class:`ForceEnv` keywords go to the env, the rest to the task's constructor.

    An unknown keyword raises ``TypeError`` naming the accepted ones; a bad value, the task's or the env's error.
    """
    task_cls = task_class(name)
    module = TASKS[name].partition(":")[0]
    task_keywords = frozenset(inspect.signature(task_cls.__init__).parameters) - {"self"}
    unknown = sorted(set(kwargs) - _ENV_KEYWORDS - task_keywords)
    if unknown:
        raise TypeError(
            f"force_envs/{name}-v0: unknown keyword(s) {unknown}; env keywords: {sorted(_ENV_KEYWORDS)}, "
            f"task keywords: {sorted(task_keywords)} (see {module}'s docstring)"
        )
    env_kwargs = {k: kwargs.pop(k) for k in list(kwargs) if k in _ENV_KEYWORDS}
    return ForceEnv(task_cls(**kwargs), **env_kwargs)


def _entry_point(name: str) -> str:
    """``force_envs:make_<name>``: a module attribute (string entry points keep ``env.spec`` JSON-serialisable,
    which Minari needs to store it with each dataset)."""
    attr = f"make_{name}"
    globals()[attr] = functools.partial(make_task_env, name)
    return f"force_envs:{attr}"


for _name in TASKS:
    register(id=f"force_envs/{_name}-v0", entry_point=_entry_point(_name), disable_env_checker=False)

__all__ = ["TASKS", "ForceEnv", "env_name", "make_task_env", "task_class"]
