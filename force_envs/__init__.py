"""force_envs: Gymnasium environments for force-relevant manipulation with a wrist F/T sensor.

``import force_envs`` registers the envs; then ``gym.make("force_envs/Polish-v0", robot="jaco", control=...)``.
Keywords of :class:`ForceEnv` (robot, control, control_hz, privileged, ...) go to the env, every other keyword to
the task (``gym.make("force_envs/Door-v0", mechanism="lever_handle")``); each task file documents its own.
"""

from __future__ import annotations

import functools
import importlib
import inspect
from typing import Any

from gymnasium.envs.registration import register

from force_envs.env import ForceEnv

__version__ = "0.1.0"

#: Registered env name -> the task class behind it ("module:Class").
TASKS = {
    "Polish": "force_envs.tasks.polish:PolishTask",
    "PegInHole": "force_envs.tasks.peg_in_hole:PegInHoleTask",
    "Button": "force_envs.tasks.button:ButtonTask",
    "Door": "force_envs.tasks.door:DoorTask",
    "Iron": "force_envs.tasks.iron:IronTask",
    "Glue": "force_envs.tasks.glue:GlueTask",
    "BoxPick": "force_envs.tasks.box_pick:BoxPickTask",
}

_ENV_KEYWORDS = frozenset(inspect.signature(ForceEnv.__init__).parameters) - {"self", "task"}


def make_task_env(name: str, **kwargs: Any) -> ForceEnv:
    """Build ``force_envs/<name>-v0``: :class:`ForceEnv` keywords go to the env, the rest to the task's constructor.

    An unknown keyword raises ``TypeError`` naming the accepted ones; a bad value, the task's or the env's error.
    """
    if name not in TASKS:
        raise ValueError(f"name must be one of {sorted(TASKS)}, got {name!r}")
    module, cls = TASKS[name].split(":")
    task_cls = getattr(importlib.import_module(module), cls)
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

__all__ = ["TASKS", "ForceEnv", "make_task_env"]
