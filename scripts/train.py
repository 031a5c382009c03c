"""Train an RL baseline (stable-baselines3 SAC) on a task, optionally warm-started from teacher demonstrations.

    force-envs train --task polish --steps 20000 --control-hz 125 --demos datasets --out results/sac_polish
    force-envs train --task door_lever_handle --steps 20000   # any key of demos.teachers.TEACHERS

With ``--demos``, the replay buffer is seeded with the recorded demonstrations re-expressed in the agent's action
mode (``policies.rl``); use ``--control-hz`` equal to the rate they were recorded at (125 Hz for most tasks).
Needs the ``rl`` extra (torch, stable-baselines3). Prints the evaluation metrics of the trained agent
(deterministic, held-out seeds): every scalar the task reports at the episode end.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import gymnasium as gym
from tqdm.auto import tqdm

import force_envs  # noqa: F401
from demos.recorder import load_dataset
from demos.teachers import TEACHERS
from policies.evaluation import Evaluation
from policies.protocol import rollout
from policies.rl import demo_transitions, seed_replay_buffer
from scripts._common import write_json


def evaluate(model, env: gym.Env, episodes: int, seed: int) -> dict[str, float]:
    """Mean over ``episodes`` held-out episodes (seeds ``seed + i``) of every scalar the task reports at the end."""
    return Evaluation.of(rollout(env, model, seed=seed + i).info for i in range(episodes)).metrics


def progress_callback(total: int, quiet: bool):
    """An SB3 callback showing a tqdm bar over the training steps (ETA), silent under ``quiet`` or off a terminal
    (SB3's own ``progress_bar`` needs ``rich``)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.bar = tqdm(total=total, desc="train", disable=True if quiet else None, dynamic_ncols=True)

        def _on_step(self) -> bool:
            self.bar.update(1)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return Progress()


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="force-envs train", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=sorted(TEACHERS), default="polish", help="task (its env and variant)")
    parser.add_argument("--robot", choices=("jaco", "floating"), default="floating", help="robot of the env")
    parser.add_argument("--control", choices=("delta_pose", "variable_impedance"), default="delta_pose",
                        help="the agent's action mode")
    parser.add_argument("--control-hz", type=float, default=20.0, help="the agent's rate (Hz)")
    parser.add_argument("--steps", type=int, default=20000, help="environment steps of training")
    parser.add_argument("--demos", default=None, help="datasets root with the task's teacher demos")
    parser.add_argument("--eval-episodes", type=int, default=5, help="deterministic evaluation episodes")
    parser.add_argument("--seed", type=int, default=0, help="seed of SAC and the env")
    parser.add_argument("--out", default="results/sac_polish", help="where to save the SB3 model (.zip)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", default=None, help="write the printed figures to this JSON file")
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
        rate = 1.0 / ds.recover_environment().unwrapped.dt
        if abs(rate - args.control_hz) > 1e-6:
            raise SystemExit(f"demos were recorded at {rate} Hz; train with --control-hz {rate} to use them")
        seeded = seed_replay_buffer(model.replay_buffer, demo_transitions(ds.iterate_episodes(), args.control))
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=progress_callback(args.steps, args.quiet))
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
