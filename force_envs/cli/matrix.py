"""Run every (task, policy, condition, seed) cell: record (cached), fit each policy once per condition, evaluate each
seed.

    force-envs matrix --tasks polish --seeds 3 --episodes 2 --workers 2 --json results/matrix.json
    force-envs matrix --tasks polish --policies lfd constant_force --seeds 2 --ray              # local Ray
    force-envs matrix --tasks polish --seeds 10 --ray ray://head:10001                          # a cluster
    force-envs matrix --tasks button --conditions ideal paper_sensor double_noise               # sensing axis

Writes the README's ``matrix`` JSON contract with ``--json`` and the same cells as a markdown table beside it
(``.md``). Local workers and Ray give identical cells for the same arguments (every job is seeded).
``--conditions`` (default ``ideal``) are the sensing conditions of ``force-envs reproduce robustness``
(:data:`policies.robustness.CONDITIONS`): each one's ``gym.make`` keywords reach every env of its cells, the
teacher's recording included.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from force_envs.atomic_file import write_json, write_text
from force_envs.cli.common import policy_task
from policies.matrix import LocalBackend, RayBackend, Sweep, markdown_table, run_sweep
from policies.robustness import CONDITIONS


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="force-envs matrix", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--tasks", nargs="+", type=policy_task, required=True, help="tasks with registered policies")
    p.add_argument("--policies", nargs="+", default=None, help="policy names (default: every registered one)")
    p.add_argument(
        "--conditions",
        nargs="+",
        choices=list(CONDITIONS),
        default=["ideal"],
        metavar="NAME",
        help=f"sensing conditions, an axis of the sweep: {', '.join(CONDITIONS)} (default: ideal)",
    )
    p.add_argument("--seeds", type=int, default=3, help="evaluation seeds per (task, policy): 0 .. N-1")
    p.add_argument("--episodes", type=int, default=2, help="episodes per cell (env seeds seed*1000 + i)")
    p.add_argument("--robot", choices=("jaco", "floating"), default="jaco", help="robot of recordings and runs")
    p.add_argument("--quick", action="store_true", help="fit from the policies' small quick datasets")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (ignored with --ray)")
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run the cells as Ray tasks; no ADDRESS starts a local Ray (needs the [scale] extra)",
    )
    p.add_argument("--data", default="datasets", help="datasets root: teacher recordings cached there")
    p.add_argument("--work", default="results/matrix", help="folder for the fitted policy files")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--json", default=None, help="write the cells (README 'Result files' contract); also .md")
    return p


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = parser().parse_args(argv)
    if args.seeds < 1 or args.episodes < 1:
        raise SystemExit("--seeds and --episodes must be >= 1")
    sweep = Sweep(
        tuple(args.tasks),
        None if args.policies is None else tuple(args.policies),
        args.seeds,
        args.episodes,
        args.robot,
        Path(args.data),
        Path(args.work),
        args.quick,
        tuple(args.conditions),
    )
    backend = LocalBackend(args.workers) if args.ray is None else RayBackend(args.ray or None)
    try:
        cells = run_sweep(sweep, backend, args.quiet)
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    finally:
        backend.close()
    out = {"cells": cells, "backend": backend.name}
    table = markdown_table(cells)
    print(table, end="")
    write_json(args.json, out)
    if args.json:
        write_text(Path(args.json).with_suffix(".md"), table)
    return out
