"""Evaluate a fitted task policy on seeded episodes, beside the task's teacher on the same seeds.

    force-envs evaluate --task polish --policy results/polish_lfd.npz --episodes 6 --json results/eval.json
    force-envs evaluate --task polish --policy results/polish_lfd --episodes 1 --video results/polish.mp4

Episode ``i`` uses env seed ``--seed + i`` (and the policy's evaluation reset options, e.g. Polish's held-out
paths). Success and metrics are the task's own (``info`` at each episode's end, computed from the simulator, never
shown to the policy). ``--env-kwargs`` adds ``gym.make`` keywords (a variant). Writes the README's ``evaluate``
JSON contract with ``--json``.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

import policies
from force_envs.atomic_file import write_json
from force_envs.cli.common import env_kwargs_argument, task_argument
from policies.evaluation import evaluate_policy, evaluate_teacher
from policies.tasks.card import PolicySpec
from policies.tasks.registry import get_policy


def resolve_spec(task: str, policy_file: str) -> PolicySpec:
    """The registered spec a policy file was fitted as (its label), checked against ``task``."""
    label = policies.label_of(policies.resolve_path(policy_file))
    if label is None:
        return get_policy(task)
    file_task, _, name = label.partition("/")
    if file_task != task:
        raise SystemExit(f"{policy_file} holds a {label} policy, not one of task {task!r}")
    return get_policy(task, name)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="force-envs evaluate", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    task_argument(p)
    p.add_argument("--policy", required=True, help="policy file written by `force-envs fit --out` (.npz optional)")
    p.add_argument("--episodes", type=int, default=6, help="seeded episodes to run (>= 1)")
    p.add_argument("--seed", type=int, default=100, help="env seed of the first episode (episode i: seed + i)")
    p.add_argument("--robot", choices=("jaco", "floating"), default="jaco", help="robot of the evaluation env")
    env_kwargs_argument(p)
    p.add_argument("--no-teacher", action="store_true", help="skip the teacher's run on the same seeds")
    p.add_argument("--video", default=None, help="also write the first episode as an MP4 with its F/T trace")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", default=None, help="write the result (README 'Result files' contract) to this file")
    return p


def main(argv: list[str] | None = None) -> dict[str, Any]:
    os.environ.setdefault("MPLBACKEND", "Agg")  # --video draws headless unless the user chose a backend
    args = parser().parse_args(argv)
    if args.episodes < 1:
        raise SystemExit("--episodes must be >= 1")
    spec = resolve_spec(args.task, args.policy)
    policy = policies.load(args.policy)
    ev, _ = evaluate_policy(spec, policy, args.episodes, args.seed, args.robot, args.env_kwargs, quiet=args.quiet)
    out: dict[str, Any] = {
        "task": spec.task,
        "policy": spec.name,
        "episodes": args.episodes,
        "seed": args.seed,
        "success_rate": ev.success_rate,
        "metrics": ev.metrics,
        "per_episode": ev.per_episode,
    }
    if not args.no_teacher:
        out["teacher"] = evaluate_teacher(spec, args.episodes, args.seed, args.robot, args.env_kwargs).summary()
    print(
        f"{spec.key} on {args.episodes} episodes (seed {args.seed}, {args.robot}): success "
        f"{100 * ev.success_rate:.0f} %"
        + ("" if args.no_teacher else f"   teacher {100 * out['teacher']['success_rate']:.0f} %")
    )
    width = max(len(k) for k in ev.metrics)
    print(f"{'metric':{width}s}  {'policy':>10s}  {'teacher':>10s}")
    for k, v in ev.metrics.items():
        t = out["teacher"]["metrics"].get(k, float("nan")) if "teacher" in out else float("nan")
        print(f"{k:{width}s}  {v:10.4g}  {t:10.4g}")
    if args.video:
        from force_envs.cli.video import record_video

        out["video"] = record_video(spec, policy, args.video, args.seed, args.robot, args.env_kwargs)
        print(f"video: {out['video']}")
    write_json(args.json, out)
    return out
