"""Record scripted-human teacher demonstrations to a Minari dataset.

    python scripts/record_demos.py --task polish --paths 18 --episodes 5 --robot jaco --out datasets

``--episodes`` is the number of demonstrations per path (seed 000 uses 5); ``--paths`` paths are spread evenly over
360 degrees starting at 0 (seed 000 uses 36, 10 degrees apart). Prints teacher success and episode lengths.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import force_envs  # noqa: E402,F401
from demos.polish_teacher import record_polish_demos  # noqa: E402
from demos.recorder import write_dataset  # noqa: E402
from scripts._common import write_json  # noqa: E402

DATASET_IDS = {"polish": "force_envs/polish/teacher-v0"}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=sorted(DATASET_IDS), default="polish")
    parser.add_argument("--robot", choices=("jaco", "floating"), default="jaco")
    parser.add_argument("--paths", type=int, default=18, help="number of demonstrated paths (seed 000: 36)")
    parser.add_argument("--episodes", type=int, default=5, help="demonstrations per path (seed 000: 5)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="datasets", help="datasets root folder (like MINARI_DATASETS_PATH)")
    parser.add_argument("--json", default=None, help="write the printed figures to this JSON file")
    args = parser.parse_args(argv)
    if args.paths < 1 or args.episodes < 1:
        parser.error("--paths and --episodes must be >= 1")

    angles = list(np.arange(args.paths) * 360.0 / args.paths)
    t0 = time.perf_counter()
    run, env, successes = record_polish_demos(args.robot, angles, args.episodes, seed=args.seed)
    ds = write_dataset(
        env,
        run,
        DATASET_IDS[args.task],
        args.out,
        description=f"seed 000 sec. 4.1 polishing demos: {args.paths} paths x {args.episodes} demos, {args.robot}",
        overwrite=True,
    )
    lengths = [len(ep.rewards) for ep in ds.iterate_episodes()]
    figures = {
        "task": args.task,
        "robot": args.robot,
        "dataset_id": DATASET_IDS[args.task],
        "root": str(args.out),
        "episodes": ds.total_episodes,
        "steps": ds.total_steps,
        "teacher_success": float(np.mean(successes)),
        "episode_length_mean": float(np.mean(lengths)),
        "episode_length_min": int(np.min(lengths)),
        "episode_length_max": int(np.max(lengths)),
        "wall_s": time.perf_counter() - t0,
    }
    print(f"recorded {figures['episodes']} demos ({figures['steps']} steps) to {args.out}/{DATASET_IDS[args.task]}")
    print(
        f"teacher success {100 * figures['teacher_success']:.1f} %   episode length "
        f"{figures['episode_length_mean']:.0f} steps [{figures['episode_length_min']}, "
        f"{figures['episode_length_max']}] at 125 Hz   ({figures['wall_s']:.1f} s)"
    )
    write_json(args.json, figures)
    return figures


if __name__ == "__main__":
    main()
