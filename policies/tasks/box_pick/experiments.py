"""``box_pick_generalisation``: seed 004 sec. V, two demonstrations generalise to every box arrangement by touch.

Protocol (the default job): the teacher gives seed 004's two demonstrations (demo A: boxes p11, p21, p22; demo B:
p11 alone), the skill tree is learned from them (:func:`policies.tasks.box_pick.fit.learn`), printed and drawn
(Fig. 3 with Fig. 8 left's relation distances; Fig. 7's exploration paths), and the policy runs on every one of the
8 valid arrangements, ``EPISODES`` seeded episodes each with the env's placement noise on; the two demonstrated
arrangements are marked ``"seen"``. Fig. 9 is drawn for the first episode of the unseen arrangement {p11, p12, p21}.
Robustness rows the paper does not test (default job only, ``ROBUSTNESS_EPISODES`` per arrangement to keep the run
within ~15 minutes on one core): ``box_mass`` 0.1 and 0.6 kg and ``placement_noise`` at its maximum 0.01 m, with the
same policy (fitted on the default demos).

Metrics per row (``on_step`` reads ``info`` for them; the policy never sees it):

* ``success_rate``: the task's rule (target box placed, at rest, no other box disturbed);
* ``touches_mean``: the task's count of distinct tool contacts with boxes or table (a clean run has 3);
* ``completion_time_s``: mean time of success over the successful episodes (NaN without any);
* ``peak_force_n``: mean over episodes of the largest true contact force (simulator contact sensors);
* ``disturbed_rate``: fraction of episodes in which another box moved > 20 mm or tipped > 10 degrees.

Row fields beyond the contract's: ``seen`` (demonstrated arrangement), ``paper_claim`` (seed 004 prints no number:
its video shows every seen and unseen arrangement succeed) and ``failures`` (for failed episodes, where the policy
ended: ``"<skill> <phase>"``, e.g. ``"HE1 aborted"`` for an exploration that found nothing). Variant rows are
labelled ``<arrangement>|<keyword>=<value>``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from typing import Any

import numpy as np

from demos.box_pick_teacher import PAPER_ARRANGEMENTS
from force_envs.tasks.box_pick import valid_arrangements
from policies.evaluation import evaluate_policy
from policies.experiments import Context, Experiment, Row
from policies.protocol import Episode, Observation
from policies.tasks.box_pick import figures
from policies.tasks.box_pick.data import load_episodes
from policies.tasks.box_pick.fit import TASK, learn
from policies.tasks.box_pick.policy import BoxPickPolicy, Execution

EPISODES = 10
ROBUSTNESS_EPISODES = 3
ROBUSTNESS = ({"box_mass": 0.1}, {"box_mass": 0.6}, {"placement_noise": 0.01})
#: seed 004 Fig. 9's unseen arrangement.
FIG9_ARRANGEMENT = ("p11", "p12", "p21")

#: BoxPick-v0's metrics: result key -> the env's episode metric (the card's mapping).
METRICS = {"completion_time_s": "completion_time", "touches_mean": "touches", "disturbed_rate": "boxes_disturbed"}


class TrackedPolicy:
    """Delegates to a :class:`BoxPickPolicy` and keeps each episode's final :class:`Execution` (for the failure
    notes and Fig. 9); the experiment reads it, the policy does not change."""

    def __init__(self, policy: BoxPickPolicy) -> None:
        self.policy = policy
        self.control, self.control_hz = policy.control, policy.control_hz
        self.finished: list[Execution] = []
        self._state: Execution | None = None

    def reset(self, seed: int | None = None) -> None:
        if self._state is not None:
            self.finished.append(self._state)
        self._state = None
        self.policy.reset(seed)

    def predict(
        self, observation: Observation, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Execution]:
        action, self._state = self.policy.predict(observation, state, episode_start, deterministic)
        return action, self._state

    def close(self) -> list[Execution]:
        """The final states of all episodes run so far."""
        self.reset()
        return self.finished

    def to_arrays(self) -> dict[str, np.ndarray]:
        return self.policy.to_arrays()


def label_of(arrangement: tuple[str, ...], variant: Mapping[str, Any] | None = None) -> str:
    """``p11+p21+p22`` (docs/design.md), ``p11+p21+p22|box_mass=0.1`` for a variant row."""
    label = "+".join(arrangement)
    return label + "".join(f"|{k}={v}" for k, v in (variant or {}).items())


def _step_record(obs: Observation, info: dict[str, Any]) -> tuple[float, np.ndarray, np.ndarray, float]:
    """``on_step``: (time s, TCP position m, sensed force N (public observations, for Fig. 9), true contact force N
    (``info``, for ``peak_force_n``))."""
    return float(obs["time"][0]), obs["tcp_pos"].copy(), obs["wrench_world"][:3].copy(), info["contact_force_true"]


def evaluate_arrangement(
    ctx: Context,
    policy: BoxPickPolicy,
    arrangement: tuple[str, ...],
    episodes: int,
    seed: int,
    variant: Mapping[str, Any] | None = None,
) -> tuple[Row, list[Episode], list[Execution]]:
    """One row: ``episodes`` seeded episodes (seeds ``seed + i``) of ``arrangement`` under ``variant`` and the
    run's condition; also the episodes (their traces from :func:`_step_record`) and the policy's final states."""
    from policies.tasks.registry import get_policy

    tracked = TrackedPolicy(policy)
    kwargs = ctx.variant(arrangement=arrangement, **dict(variant or {}))
    ev, done = evaluate_policy(
        get_policy(TASK, "skill_tree"), tracked, episodes, seed, ctx.robot, kwargs, _step_record, quiet=True
    )
    states = tracked.close()
    names = figures.skill_names(policy.tree)
    failures = Counter(
        f"{names[min(s.skill, len(names) - 1)]} {s.phase}" for s, e in zip(states, done, strict=True) if not e.success
    )
    ours = {
        "success_rate": ev.success_rate,
        **{key: ev.metrics[source] for key, source in METRICS.items()},
        "peak_force_n": float(np.mean([max(step[3] for step in e.trace) for e in done])),
    }
    extra = {
        "seen": arrangement in PAPER_ARRANGEMENTS,
        "paper_claim": "success (seed 004 video)",
        "failures": dict(failures),
    }
    row = Row(label_of(arrangement, variant), {**kwargs, "arrangement": list(arrangement)}, episodes, ours, {}, extra)
    if not ctx.quiet:
        print(
            f"{row.label:34s} success {ev.success_rate:.2f}  touches {ours['touches_mean']:.1f}  "
            f"time {ours['completion_time_s']:.1f} s  peak {ours['peak_force_n']:.1f} N  "
            f"disturbed {ours['disturbed_rate']:.2f}  {dict(failures) or ''}",
            flush=True,
        )
    return row, done, states


def draw_fig9(ctx: Context, policy: BoxPickPolicy, episode: Episode, state: Execution) -> None:
    """Fig. 9: an episode of the unseen arrangement {p11, p12, p21}: position and sensed force with the skill
    boundaries."""
    path = ctx.plot("box_pick_fig9_execution.png")
    if path is None:
        return
    t, p, f = (np.array([step[k] for step in episode.trace]) for k in range(3))
    title = f"unseen arrangement {{{', '.join(FIG9_ARRANGEMENT)}}}: success {episode.success}"
    figures.execution(t, p, f, state.log, figures.skill_names(policy.tree), title, path)


def run_generalisation(ctx: Context) -> list[Row]:
    """Record (cached) the two demos, learn, print and draw the tree, evaluate every arrangement."""
    dataset = ctx.dataset(TASK, len(PAPER_ARRANGEMENTS))
    learned = learn(load_episodes(dataset, len(PAPER_ARRANGEMENTS)))
    policy = learned.policy
    if not ctx.quiet:
        print("learned relation tree (seed 004 Fig. 3):\n" + figures.format_tree(learned.tree), flush=True)
        print(
            f"contact thresholds (N, N m): {learned.thresholds.round(4).tolist()}; exploration speed "
            f"{learned.exploration_speed * 1e3:.1f} mm/s",
            flush=True,
        )
    for name, draw in (
        ("box_pick_fig3_relation_tree.png", figures.relation_tree),
        ("box_pick_fig7_exploration.png", figures.exploration_paths),
    ):
        path = ctx.plot(name)
        if path is not None:
            draw(learned, path)
    arrangements = valid_arrangements()
    if ctx.quick:
        arrangements = [a for a in arrangements if a in PAPER_ARRANGEMENTS or a == FIG9_ARRANGEMENT]
    episodes = 1 if ctx.quick else EPISODES
    rows = []
    for k, arrangement in enumerate(arrangements):
        row, done, states = evaluate_arrangement(ctx, policy, arrangement, episodes, ctx.seed + 1000 * (k + 1))
        rows.append(row)
        if arrangement == FIG9_ARRANGEMENT:
            draw_fig9(ctx, policy, done[0], states[0])
    if not ctx.quick:
        for v, variant in enumerate(ROBUSTNESS):
            for k, arrangement in enumerate(arrangements):
                seed = ctx.seed + 1000 * (k + 1) + 100 * (v + 1)
                rows.append(evaluate_arrangement(ctx, policy, arrangement, ROBUSTNESS_EPISODES, seed, variant)[0])
    return rows


GENERALISATION = Experiment(
    name="box_pick_generalisation",
    task=TASK,
    seed_paper="004",
    source="sec. V, Figs. 3, 7, 9",
    description="two demonstrations, skill tree by touch, every seen and unseen box arrangement",
    run=run_generalisation,
)

EXPERIMENTS = (GENERALISATION,)
