"""Reproduce one paper table or figure end to end and print ours beside the paper's numbers.

    force-envs reproduce polish_fig12 --json results/polish_fig12.json --plots results
    force-envs reproduce polish_fig12 --quick          # small version (tests, smoke runs)
    force-envs reproduce --list                        # every registered experiment
    force-envs reproduce peg_table2 --ft-noise paper   # under the paper's F/T sensor (recordings included)
    force-envs reproduce robustness --json results/robustness.json   # every task under four sensing conditions
    force-envs reproduce robustness --tasks glue,button              # only these task cards

Records the teacher datasets an experiment needs when they are not cached under ``--data`` (each setting in its own
folder), fits the policies, evaluates them and writes the README's ``reproduce`` JSON contract with ``--json``.

A sensing condition (``--ft-noise``, ``--ft-noise-scale``, ``--randomize-dynamics``: docs/design.md "Sensing and
randomisation") applies to every env the experiment builds, the teachers' recordings included (recorded and cached
apart from the ideal ones), and appears in every row's ``variant``. ``--ft-noise ideal`` alone is the default.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path
from typing import Any

from force_envs.atomic_file import write_json
from force_envs.sensor_profiles import PROFILES
from policies.experiments import Context, format_table, result
from policies.tasks.registry import experiments

#: ``--ft-noise``'s names: the sensor profiles and ``paper`` (each task's own paper's sensor).
SENSORS = (*PROFILES, "paper")


def _sensor(value: str) -> str:
    if value not in SENSORS:
        raise argparse.ArgumentTypeError(
            f"{value!r} is not a sensor: give a profile ({', '.join(PROFILES)}) or 'paper' (each task's own paper's)"
        )
    return value


def _scale(value: str) -> float:
    try:
        scale = float(value)
    except ValueError:
        scale = math.nan
    if not math.isfinite(scale) or scale < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0 (a factor on the sensor's noise): {value!r}")
    return scale


def condition(args: argparse.Namespace) -> dict[str, Any]:
    """The sensing condition's ``gym.make`` keywords from the parsed flags (``--ft-noise ideal`` alone: none,
    the default sensor); ``SystemExit`` on a scale without a sensor to scale."""
    out: dict[str, Any] = {}
    if args.ft_noise not in (None, "ideal"):
        out["ft_noise"] = args.ft_noise
    if args.ft_noise_scale is not None:
        if "ft_noise" not in out:
            raise SystemExit(
                "--ft-noise-scale scales a sensor's noise: name a noisy sensor with --ft-noise "
                "(a profile or 'paper'; the ideal sensor has none)"
            )
        out["ft_noise_scale"] = args.ft_noise_scale
    if args.randomize_dynamics:
        out["randomize_dynamics"] = True
    return out


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="force-envs reproduce", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("experiment", nargs="?", help="experiment name (see --list)")
    p.add_argument("--list", action="store_true", help="list the registered experiments and exit")
    p.add_argument("--quick", action="store_true", help="small version: few demos and episodes (minutes)")
    p.add_argument("--data", default="datasets", help="datasets root: teacher recordings cached there")
    p.add_argument("--plots", default=None, help="folder for the experiment's figures (none when omitted)")
    p.add_argument("--robot", choices=("jaco", "floating"), default="jaco", help="robot of recordings and runs")
    p.add_argument("--seed", type=int, default=0, help="base seed of recordings and evaluations")
    p.add_argument("--quiet", action="store_true", help="no progress bars or recording messages")
    p.add_argument(
        "--tasks",
        default=None,
        metavar="A,B",
        help="comma-separated task cards a cross-task experiment (robustness) runs (default: every card)",
    )
    p.add_argument("--json", default=None, help="write the result (README 'Result files' contract) to this file")
    p.add_argument(
        "--ft-noise",
        type=_sensor,
        default=None,
        metavar="NAME",
        help=f"run under this F/T sensor: {', '.join(SENSORS)} ('paper': each task's own paper's)",
    )
    p.add_argument(
        "--ft-noise-scale",
        type=_scale,
        default=None,
        metavar="X",
        help="factor on that sensor's noise, bias and drift (with --ft-noise)",
    )
    p.add_argument(
        "--randomize-dynamics",
        action="store_true",
        help="dynamics randomisation each reset (randomize_dynamics=True: FORGE's documented set)",
    )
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
    env_kwargs = condition(args)
    if env_kwargs and not exp.takes_condition:
        raise SystemExit(
            f"{exp.name} runs its own sensing conditions: drop --ft-noise, --ft-noise-scale and --randomize-dynamics"
        )
    tasks = None if args.tasks is None else tuple(t.strip() for t in args.tasks.split(",") if t.strip())
    if tasks is not None and exp.task != "all":
        raise SystemExit(f"--tasks narrows a cross-task experiment; {exp.name} is {exp.task}'s alone")
    ctx = Context(
        quick=args.quick,
        data_root=Path(args.data),
        plots_dir=None if args.plots is None else Path(args.plots),
        robot=args.robot,
        seed=args.seed,
        quiet=args.quiet,
        env_kwargs=env_kwargs,
        tasks=tasks,
    )
    t0 = time.perf_counter()
    rows = exp.run(ctx)
    out = result(exp, rows, ctx, time.perf_counter() - t0)
    if env_kwargs:
        print("condition: " + ", ".join(f"{k}={v}" for k, v in env_kwargs.items()))
    print(format_table(exp, rows))
    if ctx.plots:
        print("plots:", ", ".join(ctx.plots))
    print(f"({out['wall_s']:.0f} s{', quick' if args.quick else ''})")
    write_json(args.json, out)
    return out
