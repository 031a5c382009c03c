"""What RL needs to know about a task: its residual base policy, its main metrics, and the reset options its
evaluation needs. Everything else (env id, datasets, held-out evaluation episodes) comes from the task's registered
LfD policy (:mod:`policies.tasks.registry`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from force_envs.reference import DemoReference, reference_from_episodes
from policies.rl.demos import agent_env_kwargs
from policies.rl.resample import agent_stride
from policies.tasks.registry import PolicySpec, get_policy


def demo_reference(dataset: Any, control_hz: float) -> dict[str, Any]:
    """Seed 003 Table II's reference (the demos) sampled at ``control_hz`` as Button's / Door's reset option.

    A reference row ``k`` is the state after control step ``k + 1`` (:mod:`force_envs.reference`); at ``r`` demo
    steps per control step that is demo row ``(k + 1) r - 1``.
    """
    full = reference_from_episodes(dataset.iterate_episodes())
    r = agent_stride(1.0 / dataset.recover_environment().unwrapped.dt, control_hz)
    pick = lambda arrays: tuple(a[r - 1 :: r] for a in arrays)  # noqa: E731
    return {"reference": DemoReference(pick(full.pos), pick(full.quat), pick(full.force))}


@dataclass(frozen=True)
class RLTask:
    """RL settings of one task.

    Attributes:
        task: the ``demos.teachers.TEACHERS`` key.
        base: the registered LfD policy a residual agent corrects (and the LfD line of the learning curves).
        metrics: curve / JSON key (snake_case with unit) -> the task's ``info`` key at the episode end.
        reset_options: ``(dataset, control_hz) -> options`` every episode of this task needs (given once at the
            first reset; the tasks keep them), or ``None``.
    """

    task: str
    base: str
    metrics: Mapping[str, str]
    reset_options: Callable[[Any, float], dict[str, Any]] | None = field(default=None, compare=False)

    @property
    def spec(self) -> PolicySpec:
        return get_policy(self.task, self.base)

    def fit_base(self, dataset: Any, seed: int = 0) -> Any:
        """The base LfD policy fitted on ``dataset`` with its registered fit."""
        return self.spec.fit({key: dataset for key in self.spec.datasets}, seed=seed)

    def make_env(self, dataset: Any, control: str, control_hz: float) -> gym.Env:
        """The task's env as the demos were recorded (robot, variant), in ``control`` mode at ``control_hz``, with
        the task's reset options applied (the task keeps them across resets)."""
        env = gym.make(self.spec.task_env_id, **agent_env_kwargs(dataset, control, control_hz))
        if self.reset_options is not None:
            env.reset(options=self.reset_options(dataset, control_hz))
        return env


RL_TASKS: dict[str, RLTask] = {
    t.task: t
    for t in (
        RLTask("polish", "lfd", {"force_rmse_n": "force_rmse", "force_in_band_fraction": "force_in_band"}),
        RLTask("peg_in_hole", "C", {"completion_time_s": "completion_time"}),
        RLTask("button", "condition_3", {"force_rmse_n": "force_rmse_demo"}, demo_reference),
        RLTask("door_lever_handle", "hsmm", {"force_rmse_n": "force_rmse_demo"}, demo_reference),
    )
}


def rl_task(task: str) -> RLTask:
    """The RL settings of ``task``; a ``ValueError`` naming the supported tasks otherwise."""
    if task not in RL_TASKS:
        raise ValueError(f"RL warm starts are set up for {sorted(RL_TASKS)}, not {task!r}")
    return RL_TASKS[task]
