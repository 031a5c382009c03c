"""Train an RL agent (stable-baselines3 SAC) on a task, from scratch or warm-started from the teacher's demos.

    force-envs train --task button --method residual --data D --steps 30000 --seed 0 --json r.json --out ckpt/r
    force-envs train --task polish --method bc --data D --steps 30000 --eval-every 5000

Methods (``policies.rl.training``): ``scratch`` (stock SAC), ``bc`` (behaviour-cloned actor, demos kept in the
replay buffer, critic burn-in), ``demo_replay`` (RLPD-style: symmetric demo sampling, LayerNorm critics),
``residual`` (SAC adding a bounded correction to the task's LfD policy, fitted from the demos unless ``--base``
names a fitted ``.npz``, with a deviation penalty toward the base in the actor's loss) and ``residual_nopenalty``
(the same without the penalty: the ablation). The demos' dataset (under ``--data``, a datasets root written by
``force-envs record``) fixes the robot and the task variant for every method; the agent acts at ``--agent-hz``
(25 Hz, which divides every teacher's rate) in ``delta_pose`` mode, the demos resampled to it. Prints the learning
curve (deterministic evaluations every ``--eval-every`` env steps on held-out seeds) and writes train.py's JSON
contract (docs/design.md "Result files"). Needs the ``rl`` extra (torch, stable-baselines3).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from demos.recorder import load_dataset
from demos.teachers import TEACHERS
from force_envs.atomic_file import write_json
from policies.rl.resample import AGENT_HZ
from policies.rl.setup import rl_task, rl_tasks
from policies.rl.training import METHODS, RESIDUAL_METHODS, train_agent


def format_curve(result: dict) -> str:
    """The learning curve as aligned text rows: env steps, success, the task's metrics, training success."""
    rows = result["curve"]
    keys = [k for k in rows[0] if k != "env_steps"]
    lines = ["env_steps  " + "  ".join(f"{k:>22}" for k in keys)]
    lines += [f"{r['env_steps']:>9}  " + "  ".join(f"{r[k]:>22.3f}" for k in keys) for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        prog="force-envs train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", choices=rl_tasks(), required=True, help="task (its teacher's key)")
    parser.add_argument("--method", choices=METHODS, required=True, help="scratch, or a warm start")
    parser.add_argument(
        "--data",
        default="datasets",
        help="datasets root holding the task's teacher demos (fixes the robot and variant)",
    )
    parser.add_argument(
        "--base", default=None, help="residual methods only: a fitted LfD policy (.npz); default: fit it"
    )
    parser.add_argument("--steps", type=int, default=30000, help="env steps (agent steps) of training")
    parser.add_argument("--seed", type=int, default=0, help="seed of SAC and the training env")
    parser.add_argument("--eval-every", type=int, default=5000, help="env steps between learning-curve points")
    parser.add_argument("--eval-episodes", type=int, default=5, help="deterministic evaluation episodes per point")
    parser.add_argument("--agent-hz", type=float, default=AGENT_HZ, help="the agent's rate (Hz)")
    parser.add_argument("--out", default=None, help="save the SB3 model here (.zip); refuses to overwrite")
    parser.add_argument("--overwrite", action="store_true", help="replace --out and --json if they exist")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", default=None, help="write train.py's JSON contract to this file")
    args = parser.parse_args(argv)

    for path in (args.out and Path(args.out).with_suffix(".zip"), args.json and Path(args.json)):
        if path and path.exists() and not args.overwrite:
            raise SystemExit(f"{path} exists; pass --overwrite to replace it")
    rl = rl_task(args.task)
    dataset = load_dataset(TEACHERS[rl.task].dataset_id, args.data)
    base = None
    if args.base:
        if args.method not in RESIDUAL_METHODS:
            raise SystemExit(f"--base is for the residual methods {list(RESIDUAL_METHODS)}")
        import policies

        base = policies.load(args.base)
    elif args.method in RESIDUAL_METHODS:  # the base from every recording its fit reads, all under --data
        base = rl.fit_base({key: load_dataset(TEACHERS[key].dataset_id, args.data) for key in rl.spec.datasets})
    result = train_agent(
        rl,
        args.method,
        dataset,
        args.steps,
        seed=args.seed,
        eval_every=args.eval_every,
        eval_episodes=args.eval_episodes,
        agent_hz=args.agent_hz,
        base=base,
        checkpoint=Path(args.out) if args.out else None,
        quiet=args.quiet,
    ).to_json()
    print(f"{args.task} {args.method} seed {args.seed}: {args.steps} steps in {result['wall_s']:.0f} s")
    print(format_curve(result))
    write_json(args.json, result)
    return result
