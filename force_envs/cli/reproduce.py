"""Reproduce one paper table or figure end to end and print ours beside the paper's numbers.

    force-envs reproduce polish_fig12 --json results/polish_fig12.json --plots results
    force-envs reproduce polish_fig12 --quick          # small version (tests, smoke runs)
    force-envs reproduce --list                        # every registered experiment

Records the teacher datasets an experiment needs when they are not cached under ``--data`` (each setting in its own
folder), fits the policies, evaluates them and writes the README's ``reproduce`` JSON contract with ``--json``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

from force_envs.atomic_file import write_json
from policies.experiments import Context, format_table, result
from policies.tasks.registry import experiments


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="force-envs reproduce", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("experiment", nargs="?", help="experiment name (see --list)")
    p.add_argument("--list", action="store_true", help="list the registered experiments and exit")
    p.add_argument("--quick", action="store_true", help="small version: few demos and episodes (minutes)")
    p.add_argument("--data", default="datasets", help="datasets root: teacher recordings cached there")
    p.add_argument("--plots", default=None, help="folder for the experiment's figures (none when omitted)")
    p.add_argument("--robot", choices=("jaco", "floating"), default="jaco", help="robot of recordings and runs")
    p.add_argument("--seed", type=int, default=0, help="base seed of recordings and evaluations")
    p.add_argument("--quiet", action="store_true", help="no progress bars or recording messages")
    p.add_argument("--json", default=None, help="write the result (README 'Result files' contract) to this file")
    return p


def main(argv: list[str] | None = None) -> dict[str, Any]:
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures headless unless the user chose a backend
    args = parser().parse_args(argv)
    registered = experiments()
    if args.list:
        for name, exp in sorted(registered.items()):
            print(f"{name:26s} seed {exp.seed_paper} {exp.source}: {exp.description}")
        return {"experiments": sorted(registered)}
    if args.experiment not in registered:
        raise SystemExit(f"unknown experiment {args.experiment!r}; registered: {', '.join(sorted(registered))}")
    exp = registered[args.experiment]
    ctx = Context(quick=args.quick, data_root=Path(args.data), plots_dir=None if args.plots is None else
                  Path(args.plots), robot=args.robot, seed=args.seed, quiet=args.quiet)
    t0 = time.perf_counter()
    rows = exp.run(ctx)
    out = result(exp, rows, ctx, time.perf_counter() - t0)
    print(format_table(exp, rows))
    if ctx.plots:
        print("plots:", ", ".join(ctx.plots))
    print(f"({out['wall_s']:.0f} s{', quick' if args.quick else ''})")
    write_json(args.json, out)
    return out
