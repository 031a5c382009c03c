"""Train an RL baseline (stable-baselines3 SAC) on a task, optionally warm-started from teacher demonstrations.

    python scripts/train.py --task polish --steps 20000 --control-hz 125 --demos datasets --out results/sac_polish
    python scripts/train.py --task door_lever_handle --steps 20000   # any key of demos.teachers.TEACHERS

With ``--demos``, the replay buffer is seeded with the recorded demonstrations re-expressed in the agent's action
mode (``policies.rl``); use ``--control-hz`` equal to the rate they were recorded at (125 Hz for most tasks).
Needs the ``rl`` extra (torch, stable-baselines3). Prints the evaluation metrics of the trained agent
(deterministic, held-out seeds): every scalar the task reports at the episode end.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import force_envs  # noqa: E402,F401
from demos.recorder import load_dataset  # noqa: E402
from demos.teachers import TEACHERS  # noqa: E402
from policies.rl import demo_transitions, seed_replay_buffer  # noqa: E402
from scripts._common import write_json  # noqa: E402


def evaluate(model, env: gym.Env, episodes: int, seed: int) -> dict[str, float]:
    """Mean over ``episodes`` held-out episodes of every scalar the task reports at the episode end."""
    rows: list[dict[str, float]] = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                rows.append({k: float(v) for k, v in info.items() if np.isscalar(v) and not isinstance(v, str)})
                break
    means = {}
    for k in sorted(set().union(*rows)):
        finite = [r[k] for r in rows if np.isfinite(r.get(k, np.nan))]
        means[k] = float(np.mean(finite)) if finite else float("nan")
    return means


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=sorted(TEACHERS), default="polish")
    parser.add_argument("--robot", choices=("jaco", "floating"), default="floating")
    parser.add_argument("--control", choices=("delta_pose", "variable_impedance"), default="delta_pose")
    parser.add_argument("--control-hz", type=float, default=20.0)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--demos", default=None, help="datasets root with the task's teacher demos")
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="results/sac_polish")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    from stable_baselines3 import SAC

    info = TEACHERS[args.task]
    make = lambda: gym.make(  # noqa: E731
        info.env_id, robot=args.robot, control=args.control, control_hz=args.control_hz, **dict(info.env_kwargs)
    )
    env = make()
    model = SAC(
        "MultiInputPolicy",
        env,
        buffer_size=max(100_000, args.steps),
        learning_starts=min(1000, args.steps),
        seed=args.seed,
        verbose=0,
    )
    seeded = 0
    if args.demos:
        ds = load_dataset(info.dataset_id, args.demos)
        rate = ds.recover_environment().unwrapped.metadata["render_fps"]
        if abs(rate - args.control_hz) > 1e-6:
            raise SystemExit(f"demos were recorded at {rate} Hz; train with --control-hz {rate} to use them")
        seeded = seed_replay_buffer(model.replay_buffer, demo_transitions(ds.iterate_episodes(), args.control))
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    train_s = time.perf_counter() - t0
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(path)
    metrics = evaluate(model, make(), args.eval_episodes, seed=10_000 + args.seed)
    figures = {
        "task": args.task,
        "control": args.control,
        "control_hz": args.control_hz,
        "steps": args.steps,
        "demo_transitions": seeded,
        "train_s": train_s,
        "model": str(path) + ".zip",
        **metrics,
    }
    print(
        f"SAC {args.steps} steps ({train_s:.0f} s, {seeded} demo transitions seeded): "
        + ", ".join(f"{k} {v:.3f}" for k, v in metrics.items())
    )
    write_json(args.json, figures)
    return figures


if __name__ == "__main__":
    main()
