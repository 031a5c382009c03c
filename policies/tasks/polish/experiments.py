"""``polish_fig12``: seed 000 sec. 4.1.3 / Fig. 12 on held-out paths, the LfD policy beside a constant-force baseline
and the teacher.

Protocol (the default job): the teacher demonstrates 5 times on each of 18 paths spread evenly over 360 degrees (the
paper: 36 paths x 5), the policy is fitted, and the LfD policy, the constant-force baseline and the teacher run on
6 held-out paths halfway between demonstrated ones. Metrics come from the simulator's true contact force (the
experiment's ``on_step`` reads ``info``; the policies never see it):

* ``in_3sigma_fraction``: as the paper measures it, the fraction of in-contact steps whose force lies inside the
  model's 3-sigma band around its planned ``F_hat`` (the teacher has no model: not reported for it);
* ``force_in_band_fraction``: the task's ``force_in_band``, in-contact steps within +-1.5 N of the hidden F*;
* ``force_rmse_n``: RMSE of the contact force against F* (the paper's RMSE is against the demonstrated force);
* ``success_rate``: the task's own rule (progress >= 0.95 and force in band >= 80 %).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from demos.polish_teacher import record_polish_demos
from policies.evaluation import Evaluation, evaluate_policy, evaluate_teacher
from policies.experiments import Context, Experiment, Row
from policies.tasks.polish import figures
from policies.tasks.polish.data import demos_from_episodes
from policies.tasks.polish.fit import fit_polish_policy
from policies.tasks.polish.policy import PolishPolicy

PAPER = {"in_3sigma_fraction": 0.903, "force_rmse_n": 1.58}
#: Polish-v0's metrics: result key -> the env's episode metric (the card's mapping; Fig. 12's rows report them).
METRICS = {"force_rmse_n": "force_rmse", "force_in_band_fraction": "force_in_band"}


def held_out_angles(paths: int, count: int) -> list[float]:
    """``count`` path angles (deg) halfway between ``paths`` demonstrated ones (spread evenly from 0), spaced as
    widely as the count allows and all distinct while ``count <= paths``."""
    step = 360.0 / paths
    stride = max(1, paths // count)
    slots = [(i * stride) % paths + (i * stride) // paths for i in range(count)]
    return [(k * step + step / 2) % 360.0 for k in slots]


def _tracking(policy: PolishPolicy) -> Any:
    """An ``on_step`` logging (time, true force, F*, planned F_hat, sigma_F) of in-contact steps."""

    def on_step(obs: dict, info: dict) -> tuple[float, ...] | None:
        if not info["in_contact"]:
            return None
        plan = policy.plan(obs["path_points"], obs["path_normals"])
        s, _ = plan.path.project(np.asarray(obs["tcp_pos"], dtype=float))
        _, f_hat, sigma = plan.at(s)
        return (float(obs["time"][0]), info["contact_force_true"], info["force_target"], f_hat, sigma)

    return on_step


def _row(ctx: Context, label: str, ev: Evaluation, traces: list[list[tuple]] | None, episodes: int, paper: dict) -> Row:
    ours = {key: ev.metrics[source] for key, source in METRICS.items()} | {"success_rate": ev.success_rate}
    if traces is not None:
        bands = [np.mean(np.abs(t[:, 1] - t[:, 3]) <= 3 * t[:, 4]) for t in map(np.asarray, traces) if len(t)]
        ours = {"in_3sigma_fraction": float(np.mean(bands)) if bands else float("nan"), **ours}
    return Row(label, ctx.variant(), episodes, ours, paper)


def run_fig12(ctx: Context) -> list[Row]:
    """Record (cached), fit, evaluate the three rows of Fig. 12's comparison."""
    from policies.tasks.registry import get_policy

    paths, per_path, held_out = (4, 2, 2) if ctx.quick else (18, 5, 6)
    ds = ctx.dataset("polish", per_path, paths=paths)
    demos = demos_from_episodes(ds.iterate_episodes())
    lfd, fitted = fit_polish_policy(demos, random_state=ctx.seed)
    angles = held_out_angles(paths, held_out)
    spec = dataclasses.replace(
        get_policy("polish", "lfd"),
        reset_options=lambda i: {"path_angle": angles[i]},
        teacher=lambda robot, n, seed, kw: record_polish_demos(robot, angles[:n], 1, seed, env_kwargs=kw),
    )
    seed = 100 + ctx.seed
    rows = []
    for label, policy in (("lfd", lfd), ("constant_force", lfd.as_constant_force())):
        ev, episodes = evaluate_policy(
            spec, policy, held_out, seed, ctx.robot, ctx.variant(), on_step=_tracking(policy), quiet=ctx.quiet
        )
        rows.append(_row(ctx, label, ev, [e.trace for e in episodes], held_out, PAPER if label == "lfd" else {}))
        if label == "lfd" and (out := ctx.plot("polish_force_tracking.png")) is not None and episodes[0].trace:
            figures.force_tracking(np.asarray(episodes[0].trace), out)
    teacher = evaluate_teacher(spec, held_out, seed, ctx.robot, ctx.variant())
    rows.append(_row(ctx, "teacher", teacher, None, held_out, {}))
    if (out := ctx.plot("polish_force_map.png")) is not None:
        figures.force_map(lfd, out)
    if (out := ctx.plot("polish_gmm_gmr.png")) is not None:
        figures.gmm_gmr(fitted.path_models[0], out)
    return rows


EXPERIMENT = Experiment(
    name="polish_fig12",
    task="polish",
    seed_paper="000",
    source="sec. 4.1.3, Fig. 12",
    description="polishing held-out paths: LfD (GMR + GP map + adaptive PI) vs constant force vs teacher",
    run=run_fig12,
)
