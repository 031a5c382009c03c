"""Speed figures: env steps per second, simulated seconds per wall second, and the ratio to raw ``mj_step``.

    python scripts/bench.py --task polish [--steps 2000] [--json out.json]
    python scripts/bench.py --section lfd      # per-step and fit times of the LfD models (policies.benchmark)

For each robot (Jaco, floating) and control rate, the env runs a polishing stroke in contact (impedance mode,
~11 N while sliding along the path). "raw" is the time spent inside ``mj_step`` during that same run (same model,
substeps and trajectory), so ratio = env wall time / raw wall time is the cost of everything the env adds
(target <= 1.25; >= 150 simulated s per wall s with the Jaco). Run on an idle machine; figures are for one core.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import force_envs  # noqa: E402,F401
import force_envs.env as env_module  # noqa: E402
from force_envs.control.action_modes import Impedance  # noqa: E402
from force_envs.control.command import ImpedanceCommand  # noqa: E402
from scripts._common import write_json  # noqa: E402


def bench_polish(robot: str, control_hz: float, steps: int) -> dict:
    """Time ``steps`` env steps of a stroke in contact, and the ``mj_step`` calls inside them."""
    env = gym.make(
        "force_envs/Polish-v0", robot=robot, control="impedance", control_hz=control_hz, max_episode_seconds=1e6
    )
    base = env.unwrapped
    obs, _ = env.reset(seed=0, options={"path_angle": 0.0})
    task = base.task
    pts, normals = task.path(0.0, n=steps)
    up = np.array([0.0, 0.0, 1.0])
    # TCP targets 4 mm into the surface (sphere pad: TCP = p + r (n - z) touches at p), plus a 5 N push.
    actions = [
        Impedance.pack(
            ImpedanceCommand(
                pos=p + task.pad_radius * (n - up) - 0.004 * n,
                quat=obs["tcp_quat"],
                stiffness_pos=[1500, 1500, 1500],
                wrench=np.r_[-5.0 * n, 0, 0, 0],
            )
        )
        for p, n in zip(pts, normals, strict=True)
    ]
    for _ in range(int(control_hz)):  # one second to settle into contact at the path start
        env.step(actions[0])
    inside = [0.0]
    mj_step = mujoco.mj_step

    def timed(m, d, nstep=1):
        t = time.perf_counter()
        mj_step(m, d, nstep=nstep)
        inside[0] += time.perf_counter() - t

    env_module.mujoco.mj_step = timed
    contact = 0
    try:
        t0 = time.perf_counter()
        for a in actions:
            info = env.step(a)[4]
            contact += info["in_contact"]
        env_wall = time.perf_counter() - t0
    finally:
        env_module.mujoco.mj_step = mj_step
    sim_s = steps * base.dt
    return {
        "robot": robot,
        "control_hz": control_hz,
        "env_steps_per_s": steps / env_wall,
        "sim_s_per_wall_s": sim_s / env_wall,
        "raw_sim_s_per_wall_s": sim_s / inside[0],
        "raw_mj_steps_per_s": steps * base.n_substeps / inside[0],
        "ratio_env_to_raw": env_wall / inside[0],
        "contact_fraction": contact / steps,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=("polish",), default="polish")
    parser.add_argument("--section", choices=("env", "lfd"), default="env")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    if args.section == "lfd":
        from policies.benchmark import lfd_timings

        timings = lfd_timings()
        for key, value in timings.items():
            unit = "us per step" if key.endswith("_us") else "s"
            print(f"{key:28s} {value:10.2f} {unit}")
        write_json(args.json, {"section": "lfd", "timings": timings})
        return timings
    rows = [bench_polish(r, hz, args.steps) for r in ("jaco", "floating") for hz in (20.0, 125.0)]
    print(
        f"{'robot':9s} {'Hz':>5s} {'env steps/s':>12s} {'sim s/wall s':>13s} {'raw sim s/s':>12s} {'ratio':>6s}"
        f" {'contact':>8s}"
    )
    for r in rows:
        print(
            f"{r['robot']:9s} {r['control_hz']:5.0f} {r['env_steps_per_s']:12.0f} {r['sim_s_per_wall_s']:13.1f} "
            f"{r['raw_sim_s_per_wall_s']:12.1f} {r['ratio_env_to_raw']:6.2f} {100 * r['contact_fraction']:7.0f}%"
        )
    figures = {"task": args.task, "rows": rows}
    write_json(args.json, figures)
    return figures


if __name__ == "__main__":
    main()
