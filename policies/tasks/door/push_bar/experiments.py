"""Seed 001 sec. 3.4: the push-bar door opened with and without the force profile, beside the teacher.

The paper: without ``f^F`` in eq. 9 "the variable stiffness gains extracted during the first phase of the
demonstration do not allow to open the door ... it makes the robot pause during the movement when it reaches the
bar, and delays it until enough force is accumulated due to the increasing positional error, after which the rest
of the motion is performed hastily to catch up"; with the force profile the door opens.

Metrics, per episode, then averaged (``unlatch_time_s`` over the episodes that unlatched, NaN if none did):
``success_rate`` (the task's own: door open >= 30 deg), ``unlatch_time_s`` (s from the reset to the latch's
release), ``peak_force_n`` (peak true contact force between hand and door, N) and ``stall_fraction``: the fraction of
the episode's control steps in which the hand touches the door or its bar while moving slower than
:data:`STALL_SPEED` (it stands at the bar pushing). Privileged data, for metrics and the figure only: the
simulator's contact flag and force, the bar and door angles and the latch (``info``); the policies read only
public observations.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from demos.teachers import record
from policies.evaluation import evaluate_policy
from policies.experiments import Context, Experiment, Row

TASK = "door_push_bar"
#: The push-bar door's metrics: result key -> the env's episode metric (the card's mapping).
METRICS = {"unlatch_time_s": "time_to_unlatch", "peak_force_n": "peak_force"}
STALL_SPEED = 0.01  # m/s
EVAL_SEED = 100  # evaluation episodes use env seeds context.seed + EVAL_SEED + i, never a demonstration's


def step_record(obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> tuple[float, ...]:
    """One step's (time s, TCP speed m/s, in contact 0/1, bar angle deg, door angle deg) (``on_step`` hook)."""
    speed = float(np.linalg.norm(obs["tcp_linvel"]))
    return (
        float(obs["time"][0]),
        speed,
        float(info["in_contact"]),
        float(info["mechanism_angle_deg"]),
        float(info["door_angle_deg"]),
    )


class _StepTrace(gym.Wrapper):
    """Collects :func:`step_record` of every step and the final ``info`` of every episode run through it."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.traces: list[list[tuple[float, ...]]] = []
        self.finals: list[dict[str, Any]] = []

    def reset(self, **kwargs):
        self.traces.append([])
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.traces[-1].append(step_record(obs, info))
        if terminated or truncated:
            self.finals.append(dict(info))
        return obs, reward, terminated, truncated, info


def door_metrics(finals: Sequence[Mapping[str, Any]], traces: Sequence[Sequence[tuple[float, ...]]]) -> dict:
    """The four metrics of the module docstring over episodes (final infos and per-step records)."""
    unlatch = [float(f[METRICS["unlatch_time_s"]]) for f in finals if np.isfinite(f[METRICS["unlatch_time_s"]])]
    stall = []
    for trace in traces:
        a = np.asarray(trace)
        stall.append(float(np.mean((a[:, 2] > 0) & (a[:, 1] < STALL_SPEED))))
    return {
        "success_rate": float(np.mean([bool(f["is_success"]) for f in finals])),
        "unlatch_time_s": float(np.mean(unlatch)) if unlatch else float("nan"),
        "peak_force_n": float(np.mean([f[METRICS["peak_force_n"]] for f in finals])),
        "stall_fraction": float(np.mean(stall)),
    }


def run_door(context: Context) -> list[Row]:
    """Fit both policies (5 kinesthetic and 5 force demonstrations, seed 001 sec. 3.1; quick: 3 and 2), run each
    and the teacher on the same seeded episodes (20 each; quick: 1)."""
    n_pos, n_force = (3, 2) if context.quick else (5, 5)
    datasets = {
        "door_push_bar_positional": context.dataset("door_push_bar_positional", n_pos),
        "door_push_bar": context.dataset("door_push_bar", n_force),
    }
    episodes = 1 if context.quick else 20
    seed = context.seed + EVAL_SEED
    variant = context.variant(mechanism="push_bar")
    rows, curves = [], {}
    from policies.tasks.registry import card

    for spec in card(TASK).policies:
        policy = spec.fit_from(datasets, seed=context.seed)
        _, done = evaluate_policy(
            spec, policy, episodes, seed, context.robot, context.variant(), on_step=step_record, quiet=context.quiet
        )
        traces = [e.trace for e in done]
        curves[spec.name] = traces[0]
        rows.append(Row(spec.name, variant, episodes, door_metrics([e.info for e in done], traces)))
    run, env, _ = record(TASK, context.robot, episodes, seed, context.variant())
    wrapped = _StepTrace(env)
    try:
        run(wrapped)
    finally:
        env.close()
    curves["teacher"] = wrapped.traces[0]
    rows.append(Row("teacher", variant, episodes, door_metrics(wrapped.finals, wrapped.traces)))
    claims = {
        "position_force": "the force profile opens the door (Fig. 15)",
        "position_only": "fails: pauses at the bar until the positional error builds up, then catches up hastily",
        "teacher": "",
    }
    rows = [Row(r.label, r.variant, r.episodes, r.ours, {}, {"paper_claim": claims[r.label]}) for r in rows]
    _plot(context, curves)
    return rows


def _plot(context: Context, curves: Mapping[str, Sequence[tuple[float, ...]]]) -> None:
    path = context.plot("door_push_bar.png")
    if path is None:
        return
    import matplotlib.pyplot as plt

    fig, (speed_ax, angle_ax) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for (name, trace), colour in zip(curves.items(), ("tab:green", "tab:red", "k"), strict=True):
        a = np.asarray(trace)
        speed_ax.plot(a[:, 0], a[:, 1], color=colour, label=name)
        angle_ax.plot(a[:, 0], a[:, 3], color=colour, label=f"{name}: bar")
        angle_ax.plot(a[:, 0], a[:, 4], color=colour, ls="--", label=f"{name}: door")
    speed_ax.set_ylabel("TCP speed (m/s)")
    angle_ax.set_ylabel("angle (deg)")
    angle_ax.set_xlabel("t (s)")
    speed_ax.legend(fontsize=8)
    angle_ax.legend(fontsize=7, ncol=3)
    fig.suptitle("seed 001 sec. 3.4: push-bar door, first evaluation episode")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


DOOR_PUSH_BAR = Experiment(
    "door_push_bar",
    TASK,
    "001",
    "sec. 3.4, Figs. 12-15",
    "push-bar door with and without the force profile, beside the teacher",
    run_door,
)
