"""The one "step until the episode ends" loop, for teachers, replays and policy rollouts."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import gymnasium as gym
import numpy as np


def step_until_done(
    env: gym.Env,
    actions: Iterable[np.ndarray] | Callable[[int, dict[str, np.ndarray]], np.ndarray],
    obs: dict[str, np.ndarray] | None = None,
    on_step: Callable[[dict[str, np.ndarray], dict[str, Any]], None] | None = None,
) -> tuple[dict[str, np.ndarray] | None, dict[str, Any], int]:
    """Step ``env`` (already reset, its last observation ``obs``) until ``terminated or truncated`` or the actions
    run out; returns ``(last observation, last info, steps)``.

    ``actions`` is an iterable of actions (a replay; an infinite one such as ``itertools.repeat`` holds the last
    command until the episode ends) or ``act(k, obs) -> action`` called with the step index and the latest
    observation (a controller), which runs until the episode ends. ``on_step(obs, info)`` sees every step's result.
    """
    act = actions if callable(actions) else None
    source = None if act is not None else iter(actions)
    info: dict[str, Any] = {}
    k = 0
    while True:
        if act is not None:
            action = act(k, obs)
        else:
            action = next(source, None)
            if action is None:
                return obs, info, k
        obs, _, terminated, truncated, info = env.step(action)
        k += 1
        if on_step is not None:
            on_step(obs, info)
        if terminated or truncated:
            return obs, info, k
