"""Speed figures: env steps per second, simulated seconds per wall second, and the ratio to raw ``mj_step``.

    python scripts/bench.py --task polish [--steps 2000] [--json out.json]

For each robot (Jaco, floating) and control rate, the env runs a polishing stroke in contact (impedance mode,
pushing 10 N while sliding), then the same model runs raw ``mj_step`` for the same number of physics steps from the
same state. ratio = env wall time / raw wall time (target <= 1.25; >= 150 simulated s per wall s with the Jaco).
Run on an idle machine; figures are for one core.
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
from force_envs.control.action_modes import Impedance  # noqa: E402
from force_envs.control.command import ImpedanceCommand  # noqa: E402
from scripts._common import write_json  # noqa: E402


def bench_polish(robot: str, control_hz: float, steps: int) -> dict:
    env = gym.make("force_envs/Polish-v0", robot=robot, control="impedance", control_hz=control_hz,
                   max_episode_seconds=1e6)
    base = env.unwrapped
    obs, _ = env.reset(seed=0, options={"path_angle": 0.0})
    pts, normals = obs["path_points"], obs["path_normals"]
    actions = []
    for k in range(steps):
        p = pts[0] + (pts[-1] - pts[0]) * min(1.0, k / steps)
        actions.append(Impedance.pack(ImpedanceCommand(
            pos=p - 0.003 * normals[0], quat=obs["tcp_quat"], stiffness_pos=[1500, 1500, 1500],
            wrench=np.r_[-5.0 * normals[0], 0, 0, 0])))
    for a in actions[: steps // 10]:  # settle into contact
        env.step(a)
    state = np.empty(mujoco.mj_stateSize(base.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(base.model, base.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    env_wall = time.perf_counter() - t0
    in_contact = bool(base.task.true_contact(base.data)[0])
    mujoco.mj_setState(base.model, base.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    n_phys = steps * base.n_substeps
    t0 = time.perf_counter()
    mujoco.mj_step(base.model, base.data, nstep=n_phys)
    raw_wall = time.perf_counter() - t0
    sim_s = steps * base.dt
    return {
        "robot": robot, "control_hz": control_hz, "env_steps_per_s": steps / env_wall,
        "sim_s_per_wall_s": sim_s / env_wall, "raw_sim_s_per_wall_s": sim_s / raw_wall,
        "raw_mj_steps_per_s": n_phys / raw_wall, "ratio_env_to_raw": env_wall / raw_wall,
        "in_contact_at_end": in_contact,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=("polish",), default="polish")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    rows = [bench_polish(r, hz, args.steps) for r in ("jaco", "floating") for hz in (20.0, 125.0)]
    print(f"{'robot':9s} {'Hz':>5s} {'env steps/s':>12s} {'sim s/wall s':>13s} {'raw sim s/s':>12s} {'ratio':>6s}")
    for r in rows:
        print(f"{r['robot']:9s} {r['control_hz']:5.0f} {r['env_steps_per_s']:12.0f} {r['sim_s_per_wall_s']:13.1f} "
              f"{r['raw_sim_s_per_wall_s']:12.1f} {r['ratio_env_to_raw']:6.2f}")
    figures = {"task": args.task, "rows": rows}
    write_json(args.json, figures)
    return figures


if __name__ == "__main__":
    main()
