"""force_envs: Gymnasium environments for force-relevant manipulation with a wrist F/T sensor.

``import force_envs`` registers the envs; then ``gym.make("force_envs/Polish-v0", robot="jaco", control=...)``.
"""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import register

from force_envs.env import ForceEnv

__version__ = "0.1.0"


def make_polish(**kwargs: Any) -> ForceEnv:
    """Entry point of ``force_envs/Polish-v0``: task keywords go to the task, the rest to :class:`ForceEnv`."""
    from force_envs.tasks.polish import PolishTask

    task_kwargs = {k: kwargs.pop(k) for k in ("workpiece",) if k in kwargs}
    return ForceEnv(PolishTask(**task_kwargs), **kwargs)


register(id="force_envs/Polish-v0", entry_point="force_envs:make_polish", disable_env_checker=False)

__all__ = ["ForceEnv", "make_polish"]
