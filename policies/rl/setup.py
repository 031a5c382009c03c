"""What RL needs of a task, from its card (:mod:`policies.tasks.card`): the residual's base policy, the metrics of
the learning curves, the reset options every episode needs, the env as the demos were recorded."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from policies.rl.demos import agent_env_kwargs
from policies.tasks.card import PolicySpec, TaskCard
from policies.tasks.registry import cards


@dataclass(frozen=True)
class RLTask:
    """A task's card seen by RL (its ``rl`` settings are set)."""

    card: TaskCard

    @property
    def task(self) -> str:
        """The task key."""
        return self.card.key

    @property
    def metrics(self) -> Mapping[str, str]:
        """Curve / JSON key (with its unit) -> the task's ``info`` key at the episode end; the first is the main one."""
        return self.card.metrics

    @property
    def spec(self) -> PolicySpec:
        """The registered LfD policy a residual agent corrects (and the LfD line of the learning curves)."""
        return self.card.policy(self.card.rl.base)

    def reset_options(self, dataset: Any, control_hz: float) -> dict[str, Any] | None:
        """The options every episode of this task needs (given once at the first reset; the tasks keep them)."""
        make = self.card.rl.reset_options
        return None if make is None else make(dataset, control_hz)

    def fit_base(self, datasets: Mapping[str, Any], seed: int = 0) -> Any:
        """The base LfD policy fitted with its registered fit on ``datasets``, by teacher key: every key of the
        spec's ``datasets`` (Iron's and the push-bar Door's fits read a positional and a force recording); a
        ``ValueError`` naming the missing ones otherwise."""
        missing = [key for key in self.spec.datasets if key not in datasets]
        if missing:
            raise ValueError(f"{self.spec.key}'s fit reads the datasets {list(self.spec.datasets)}; missing {missing}")
        return self.spec.fit({key: datasets[key] for key in self.spec.datasets}, seed=seed)

    def make_env(self, dataset: Any, control: str, control_hz: float) -> gym.Env:
        """The task's env as the demos were recorded (robot, variant), in ``control`` mode at ``control_hz``, with
        the task's reset options applied (the task keeps them across resets)."""
        env = gym.make(self.spec.task_env_id, **agent_env_kwargs(dataset, control, control_hz))
        options = self.reset_options(dataset, control_hz)
        if options is not None:
            env.reset(options=options)
        return env


def rl_tasks() -> list[str]:
    """The task keys whose card has RL settings."""
    return [key for key, c in cards().items() if c.rl is not None]


def rl_task(task: str) -> RLTask:
    """The RL view of ``task``'s card; a ``ValueError`` naming the tasks set up for RL otherwise."""
    every = cards()
    if task not in every or every[task].rl is None:
        raise ValueError(f"RL warm starts are set up for {rl_tasks()}, not {task!r}")
    return RLTask(every[task])
