"""Record scripted-human teacher demonstrations to a Minari dataset.

    force-envs record --task polish --paths 18 --demos 5 --robot jaco --data datasets
    force-envs record --task peg_in_hole --demos 50 --seed 0 --env-kwargs '{"fit": "peg1_hole1"}'

Tasks and datasets: :data:`demos.teachers.TEACHERS` (``--demos`` defaults to the paper's number of demos;
for polish it is the number per path and ``--paths`` paths are spread evenly over 360 degrees). ``--env-kwargs`` is
a JSON object of extra ``gym.make`` keywords (task variants). Prints teacher success and episode lengths.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import force_envs  # noqa: F401
from demos.recorder import write_dataset
from demos.teachers import TEACHERS, record
from force_envs.atomic_file import write_json
from force_envs.cli.common import EpisodeProgress, env_kwargs_argument

DATASET_IDS = {task: info.dataset_id for task, info in TEACHERS.items()}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        prog="force-envs record", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", choices=sorted(TEACHERS), default="polish", help="teacher task to record")
    parser.add_argument("--robot", choices=("jaco", "floating"), default="jaco", help="robot of the recording")
    parser.add_argument("--paths", type=int, default=None, help="polish only: demonstrated paths (seed 000: 36)")
    parser.add_argument(
        "--demos", type=int, default=None, help="demonstrations (default: the paper's number; polish: per path)"
    )
    parser.add_argument("--seed", type=int, default=0, help="env seed of the first demonstration")
    env_kwargs_argument(parser)
    parser.add_argument("--data", default="datasets", help="datasets root folder (like MINARI_DATASETS_PATH)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset of this task")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", default=None, help="write the printed figures to this JSON file")
    args = parser.parse_args(argv)
    info = TEACHERS[args.task]
    episodes = info.paper_episodes if args.demos is None else args.demos
    if episodes < 1:
        parser.error("--demos must be >= 1")
    options = {}
    if args.task == "polish":
        options["paths"] = 18 if args.paths is None else args.paths
    elif args.paths is not None:
        parser.error("--paths applies to --task polish only")

    t0 = time.perf_counter()
    run, env, successes = record(args.task, args.robot, episodes, args.seed, args.env_kwargs, **options)
    total = episodes * options.get("paths", 1)
    ds = write_dataset(
        env,
        lambda recording_env: run(EpisodeProgress(recording_env, total, args.task, args.quiet)),
        info.dataset_id,
        args.data,
        description=f"{info.description}; {episodes} demos, robot {args.robot}, seed {args.seed}, {options}",
        overwrite=args.overwrite,
    )
    lengths = [len(ep.rewards) for ep in ds.iterate_episodes()]
    rate = 1.0 / env.unwrapped.dt
    figures = {
        "task": args.task,
        "robot": args.robot,
        "env_kwargs": args.env_kwargs,
        "dataset_id": info.dataset_id,
        "root": str(args.data),
        "episodes": ds.total_episodes,
        "steps": ds.total_steps,
        "control_hz": rate,
        "teacher_success": float(np.mean(successes)),
        "episode_length_mean": float(np.mean(lengths)),
        "episode_length_min": int(np.min(lengths)),
        "episode_length_max": int(np.max(lengths)),
        "wall_s": time.perf_counter() - t0,
    }
    print(f"recorded {figures['episodes']} demos ({figures['steps']} steps) to {args.data}/{info.dataset_id}")
    print(
        f"teacher success {100 * figures['teacher_success']:.1f} % ({sum(successes)}/{len(successes)})   "
        f"episode length {figures['episode_length_mean']:.0f} steps [{figures['episode_length_min']}, "
        f"{figures['episode_length_max']}] at {rate} Hz   ({figures['wall_s']:.1f} s)"
    )
    write_json(args.json, figures)
    return figures
