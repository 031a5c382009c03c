"""SAC from scratch against the warm starts on one task: methods x seeds, learning curves, the LfD policy and the
teacher beside them.

    force-envs rl-compare --task button --seeds 3 --steps 30000 --workers 2 --json results/rl_button.json \\
        --plots results
    force-envs rl-compare --task polish --quick          # a few hundred steps, one seed: a smoke run
    force-envs rl-compare --task peg_in_hole --ray       # the same runs as Ray tasks (extra [scale])

Records the task's teacher demos into ``--data`` if they are not there (``--demos`` episodes, default the paper's
number), fits the task's LfD policy once (the residual's base), and trains each (method, seed) in its own worker
process with one torch / BLAS thread (``--workers``, default 2: one per core); each run's checkpoint and JSON object
land in ``--out`` as it finishes. It resumes where it stopped: run again with the same arguments, it reads the
finished runs back from ``--out`` and trains only the missing ones (more methods or seeds: only the new runs); the
run files of a comparison with other settings, or an existing ``--json``, make it refuse unless ``--overwrite``
(which trains every run again). Prints per method the success at 0 / 10k / 20k / 30k env steps (the learning
curve), the success and main metrics of the kept model (each run keeps its validation-best model,
``policies.rl.training``) and the env steps it was kept at, the env steps to 80 % of the teacher's success and the
wall time; writes rl_compare.py's JSON contract (docs/design.md "Result files")
and the curves (``rl_<task>.png`` in ``--plots``).
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

from demos.teachers import TEACHERS
from force_envs.atomic_file import write_json
from policies.matrix import LocalBackend, RayBackend
from policies.rl.compare import Comparison, compare, plot_curves, summary_rows
from policies.rl.resample import AGENT_HZ
from policies.rl.setup import rl_tasks
from policies.rl.training import METHODS


def format_summary(rows: list[dict], lfd: dict, teacher: dict) -> str:
    """The summary rows as aligned text, the LfD policy and the teacher below them."""
    keys = [k for k in rows[0] if k != "method"]
    lines = [f"{'method':<12}" + "".join(f"{k:>24}" for k in keys)]
    for r in rows:
        cells = "".join(f"{'> budget' if math.isinf(r[k]) else format(r[k], '.3g'):>24}" for k in keys)
        lines.append(f"{r['method']:<12}" + cells)
    for name, line in (("lfd", lfd), ("teacher", teacher)):
        lines.append(f"{name:<12}" + ", ".join(f"{k} {v:.3g}" for k, v in line.items() if isinstance(v, float)))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    os.environ.setdefault("MPLBACKEND", "Agg")  # the curves headless unless the user chose a backend
    parser = argparse.ArgumentParser(
        prog="force-envs rl-compare", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", choices=rl_tasks(), required=True, help="task (its teacher's key)")
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS), help="methods to run")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per method (0 .. N-1)")
    parser.add_argument("--steps", type=int, default=30000, help="env steps of training per run")
    parser.add_argument("--eval-every", type=int, default=2500, help="env steps between learning-curve points")
    parser.add_argument("--eval-episodes", type=int, default=5, help="deterministic evaluation episodes per point")
    parser.add_argument("--demos", type=int, default=None, help="teacher demos to record (default: the paper's)")
    parser.add_argument("--robot", choices=("jaco", "floating"), default="jaco", help="robot of the demos and agents")
    parser.add_argument("--agent-hz", type=float, default=AGENT_HZ, help="the agents' rate (Hz)")
    parser.add_argument("--data", default="datasets", help="datasets root (the demos are recorded there if missing)")
    parser.add_argument("--out", default="results/rl", help="folder for the fitted base policy and SB3 checkpoints")
    parser.add_argument("--workers", type=int, default=2, help="local worker processes")
    parser.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run the runs as Ray tasks (no address: a local Ray)",
    )
    parser.add_argument("--quick", action="store_true", help="smoke run: 1 seed, 300 steps, 1 episode a point")
    parser.add_argument("--json", default=None, help="write rl_compare.py's JSON contract here")
    parser.add_argument("--plots", default=None, help="folder for the learning-curve figure")
    parser.add_argument(
        "--overwrite", action="store_true", help="train every run again, replacing the run files in --out and --json"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)
    if args.quick:
        args.seeds, args.steps, args.eval_every, args.eval_episodes = 1, 300, 150, 1
    if min(args.seeds, args.steps, args.eval_every, args.eval_episodes, args.workers) < 1:
        raise SystemExit("--seeds, --steps, --eval-every, --eval-episodes and --workers must be >= 1")
    demos = args.demos or (2 if args.quick else TEACHERS[args.task].paper_episodes)
    comparison = Comparison(
        args.task,
        tuple(args.methods),
        args.seeds,
        args.steps,
        args.eval_every,
        args.eval_episodes,
        demos,
        args.robot,
        Path(args.data),
        Path(args.out),
        args.agent_hz,
    )
    backend = RayBackend(args.ray or None) if args.ray is not None else LocalBackend(args.workers)
    t0 = time.perf_counter()
    if args.json and Path(args.json).exists() and not args.overwrite:
        raise SystemExit(f"{args.json} exists; pass --overwrite to replace it")
    try:
        result = compare(comparison, backend, quiet=args.quiet, overwrite=args.overwrite)
    except FileExistsError as exc:
        raise SystemExit(f"{exc} (--overwrite)") from exc
    finally:
        backend.close()
    at = [s for s in (0, 10_000, 20_000, 30_000) if s <= args.steps] or [0, args.steps]
    rows = summary_rows(result, at)
    result["summary"] = rows
    result["wall_s"] = time.perf_counter() - t0
    if args.plots:
        result["plots"] = [plot_curves(result, Path(args.plots) / f"rl_{args.task}.png")]
    print(f"{args.task}: {len(result['runs'])} runs in {result['wall_s']:.0f} s ({backend.name})")
    print(format_summary(rows, result["lfd"], result["teacher"]))
    write_json(args.json, result)
    return result
