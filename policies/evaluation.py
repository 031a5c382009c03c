"""Evaluate a registered task policy on seeded episodes, beside the task's teacher on the same seeds.

Metrics are what the task reports in the final ``info`` of each episode (its own success rule and metrics, computed
by the env from the simulator: the policy never sees them). Episode ``i`` uses env seed ``seed + i``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from demos.teachers import record
from policies.progress import progress
from policies.protocol import Episode, Observation, TaskPolicy, rollout
from policies.tasks.card import PolicySpec


def scalar_metrics(info: Mapping[str, Any]) -> dict[str, float]:
    """The finite-or-NaN numeric scalars of ``info`` (booleans as 0/1), by key."""
    out = {}
    for k, v in info.items():
        if isinstance(v, (bool, np.bool_, int, float, np.integer, np.floating)):
            out[k] = float(v)
    return out


def mean_metrics(rows: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """Per key, the mean over the rows that have a finite value (NaN when none has)."""
    keys = sorted(set().union(*rows)) if rows else []
    out = {}
    for k in keys:
        finite = [r[k] for r in rows if k in r and math.isfinite(r[k])]
        out[k] = float(np.mean(finite)) if finite else float("nan")
    return out


@dataclass
class Evaluation:
    """``success_rate`` in [0, 1], per-key ``metrics`` means, and each episode's metrics."""

    success_rate: float
    metrics: dict[str, float]
    per_episode: list[dict[str, float]]

    @classmethod
    def of(cls, infos: Iterable[Mapping[str, Any]]) -> Evaluation:
        rows = [scalar_metrics(info) for info in infos]
        if not rows:
            raise ValueError("no episodes to evaluate")
        success = float(np.mean([bool(r.get("is_success", 0.0)) for r in rows]))
        return cls(success, mean_metrics(rows), rows)

    def summary(self) -> dict[str, Any]:
        return {"success_rate": self.success_rate, "metrics": self.metrics}


def evaluate_policy(
    spec: PolicySpec,
    policy: TaskPolicy,
    episodes: int,
    seed: int = 0,
    robot: str = "jaco",
    env_kwargs: Mapping[str, Any] | None = None,
    on_step: Callable[[Observation, dict[str, Any]], Any] | None = None,
    quiet: bool = False,
    first_episode: int = 0,
) -> tuple[Evaluation, list[Episode]]:
    """Run ``policy`` for ``episodes`` episodes: env seeds ``seed + i``, reset options
    ``spec.reset_options(first_episode + i)`` (e.g. a sweep's later cells take Polish's next held-out paths)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    env = gym.make(spec.task_env_id, **spec.gym_kwargs(robot, env_kwargs))
    done: list[Episode] = []
    try:
        bar = progress(range(episodes), desc=spec.key, quiet=quiet)
        for i in bar:
            options = spec.reset_options(first_episode + i) if spec.reset_options is not None else None
            done.append(rollout(env, policy, seed=seed + i, options=options, on_step=on_step))
            bar.set_postfix(success=f"{sum(e.success for e in done)}/{len(done)}")
    finally:
        env.close()
    return Evaluation.of(e.info for e in done), done


class _FinalInfos(gym.Wrapper):
    """Keeps the final ``info`` of every episode stepped through it; adds ``reset_options`` to every reset's options
    (the reset's own win)."""

    def __init__(self, env: gym.Env, reset_options: Mapping[str, Any] | None = None) -> None:
        super().__init__(env)
        self.finals: list[dict[str, Any]] = []
        self._options = dict(reset_options or {})

    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None):
        return self.env.reset(seed=seed, options={**self._options, **dict(options or {})} or None)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self.finals.append(dict(info))
        return obs, reward, terminated, truncated, info


def evaluate_teacher(
    spec: PolicySpec,
    episodes: int,
    seed: int = 0,
    robot: str = "jaco",
    env_kwargs: Mapping[str, Any] | None = None,
    reset_options: Mapping[str, Any] | None = None,
) -> Evaluation:
    """The task's scripted teacher on the episodes ``spec`` is evaluated on (``spec.teacher``, else
    ``demos.teachers.record``): the metrics of the demonstrations it records (two-phase teachers: the recorded
    phase). ``env_kwargs`` are the variant's ``gym.make`` keywords beyond the teacher's own; ``reset_options`` are
    added to every reset of the recorded env (seed 003's demonstration ``reference``, so the teacher's episodes get
    the RMSE against the demonstrations the policy is measured by)."""
    kwargs = {**dict(spec.env_kwargs), **dict(env_kwargs or {})}
    teach = spec.teacher if spec.teacher is not None else functools.partial(record, spec.task)
    run, env, _ = teach(robot, episodes, seed, kwargs)
    wrapped = _FinalInfos(env, reset_options)
    try:
        run(wrapped)
    finally:
        env.close()
    return Evaluation.of(wrapped.finals)
