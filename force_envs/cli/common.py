"""Shared command-line plumbing of the verbs: ``--task`` of a registered policy task, ``--json PATH`` output."""

from __future__ import annotations

import argparse
import json
from typing import Any

import gymnasium as gym
from tqdm.auto import tqdm


def policy_task(value: str) -> str:
    """argparse ``type`` of ``--task``: a task with registered policies, else an error naming them."""
    from demos.teachers import TEACHERS
    from policies.tasks.registry import registered_tasks

    tasks = registered_tasks()
    if value in tasks:
        return value
    known = "a teacher task without policies yet" if value in TEACHERS else "not a task"
    raise argparse.ArgumentTypeError(f"{value!r} is {known}; tasks with registered policies: {', '.join(tasks)}")


def task_argument(parser: argparse.ArgumentParser, default: str | None = "polish") -> None:
    """Add ``--task`` (a key of ``demos.teachers.TEACHERS`` with registered policies)."""
    parser.add_argument(
        "--task",
        type=policy_task,
        default=default,
        required=default is None,
        help="task with registered policies (a key of demos.teachers.TEACHERS), e.g. polish",
    )


def _json_object(text: str) -> dict[str, Any]:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not valid JSON ({exc}): {text!r}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object of gym.make keywords, got {text!r}")
    return value


def env_kwargs_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--env-kwargs JSON`` (extra ``gym.make`` keywords: a task variant)."""
    parser.add_argument(
        "--env-kwargs",
        type=_json_object,
        default={},
        help="JSON object of extra gym.make keywords (a variant), e.g. '{\"button_offset\": 0.02}'",
    )


class EpisodeProgress(gym.Wrapper):
    """A tqdm bar over the episodes stepped through this wrapper (episodes done, success so far, ETA); silent
    under ``quiet`` or off a terminal."""

    def __init__(self, env: gym.Env, total: int, desc: str, quiet: bool = False) -> None:
        super().__init__(env)
        self.bar = tqdm(total=total, desc=desc, disable=True if quiet else None, dynamic_ncols=True)
        self.successes = 0

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self.successes += bool(info.get("is_success", False))
            self.bar.update()
            self.bar.set_postfix(success=f"{self.successes}/{self.bar.n}")
            if self.bar.n >= self.bar.total:
                self.bar.close()
        return obs, reward, terminated, truncated, info
