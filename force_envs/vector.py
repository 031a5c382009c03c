"""Env factories for subprocess vector envs, optionally pinning each worker process to one CPU.

    from force_envs.vector import env_fns

    fns = env_fns("force_envs/Polish-v0", 2, pin_cpus=True, control="delta_pose")
    envs = gymnasium.vector.AsyncVectorEnv(fns)        # or stable_baselines3's SubprocVecEnv(fns)

Why pin: on the 2-core machine the scheduler moves the two workers and the main process between the cores; in a
worker the same 20 Hz Polish step took 2.4-2.9 ms of CPU where one env in a busy loop took 1.6-1.9 ms. With worker
``i`` pinned to CPU ``i mod n`` (``n`` the CPUs this process may use) the async vector env ran 1.06-1.30x one env's
steps/s where unpinned it ran 0.77-1.07x, and SB3's ``SubprocVecEnv`` 0.98-1.25x against 0.68-1.01x (medians of 3-4
interleaved repetitions, four sessions; a single sequential pass once showed no gain, 0.82x pinned against 0.86x:
the host's speed drifts by up to 2x within a minute). ``force-envs bench --all`` has the rows. The 1.8x of two
independent processes is not reached either way: each step still waits on the pipes and the main process. Leave it
off where the workers outnumber the CPUs or other jobs share them: a pinned worker cannot move to an idle core.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
from collections.abc import Callable
from typing import Any

import gymnasium as gym


def env_fns(env_id: str, num_envs: int, *, pin_cpus: bool = False, **kwargs: Any) -> list[Callable[[], gym.Env]]:
    """``num_envs`` picklable factories of ``gym.make(env_id, **kwargs)`` for a subprocess vector env.

    ``pin_cpus``: factory ``i`` first pins the process it runs in to CPU ``i mod n`` of the CPUs this process may use
    now (Linux only), when that process is a ``multiprocessing`` child; in the main process it builds the env
    unpinned (Gymnasium's ``AsyncVectorEnv`` builds one env there to read the spaces, ``SyncVectorEnv`` all of
    them), so the caller is never pinned.
    """
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
    gym.spec(env_id)  # unknown ids fail here, not in a worker
    cpus: list[int | None] = [None] * num_envs
    if pin_cpus:
        if not hasattr(os, "sched_setaffinity"):
            raise OSError("pin_cpus needs os.sched_setaffinity (Linux)")
        allowed = sorted(os.sched_getaffinity(0))
        cpus = [allowed[i % len(allowed)] for i in range(num_envs)]
    return [functools.partial(_make, env_id, cpu, kwargs) for cpu in cpus]


def _make(env_id: str, cpu: int | None, kwargs: dict[str, Any]) -> gym.Env:
    if cpu is not None and multiprocessing.parent_process() is not None:
        os.sched_setaffinity(0, {cpu})
    return gym.make(env_id, **kwargs)
