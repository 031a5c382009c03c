"""Speed figures: env steps per second, simulated seconds per wall second, and the ratio to raw ``mj_step``.

    python scripts/bench.py --task polish [--steps 2000] [--json out.json]
    python scripts/bench.py --task peg_in_hole [--episodes 2]   # any key of demos.teachers.TEACHERS
    python scripts/bench.py --section lfd      # per-step and fit times of the LfD models (policies.benchmark)

Polish: for each robot (Jaco, floating) and control rate (20, 125 Hz), the env runs a polishing stroke in contact
(impedance mode, ~11 N while sliding along the path). Other tasks: for each robot, the task's scripted teacher
runs ``--episodes`` demonstrations (every env it steps, at the teacher's rate; the teacher's own Python is not
counted). "raw" is the time spent inside ``mj_step`` during that same run (same model, substeps and trajectory), so
ratio = env wall time / raw wall time is the cost of everything the env adds (target <= 1.25; >= 150 simulated s
per wall s with the Jaco). Run on an idle machine; figures are for one core.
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
from demos.teachers import TEACHERS  # noqa: E402
from force_envs.control.action_modes import Impedance  # noqa: E402
from force_envs.control.command import ImpedanceCommand  # noqa: E402
from scripts._common import write_json  # noqa: E402


class _StepTimer:
    """Times every ``ForceEnv.step`` and every ``mj_step`` inside it while active (patches, restored on exit)."""

    def __enter__(self) -> _StepTimer:
        self.env_s = self.mj_s = 0.0
        self.steps = 0
        self.sim_s = 0.0
        self._mj_step, self._env_step = mujoco.mj_step, env_module.ForceEnv.step
        timer = self

        def mj_step(m, d, nstep=1):
            t = time.perf_counter()
            timer._mj_step(m, d, nstep=nstep)
            timer.mj_s += time.perf_counter() - t

        def env_step(env, action):
            t = time.perf_counter()
            out = timer._env_step(env, action)
            timer.env_s += time.perf_counter() - t
            timer.steps += 1
            timer.sim_s += env.dt
            return out

        env_module.mujoco.mj_step = mj_step
        env_module.ForceEnv.step = env_step
        return self

    def __exit__(self, *exc) -> None:
        env_module.mujoco.mj_step = self._mj_step
        env_module.ForceEnv.step = self._env_step

    def figures(self) -> dict:
        return {
            "env_steps_per_s": self.steps / self.env_s,
            "sim_s_per_wall_s": self.sim_s / self.env_s,
            "raw_sim_s_per_wall_s": self.sim_s / self.mj_s,
            "ratio_env_to_raw": self.env_s / self.mj_s,
        }


def bench_teacher(task: str, robot: str, episodes: int) -> dict:
    """Time the env steps of ``episodes`` teacher demonstrations of ``task`` on ``robot`` (seed 0)."""
    from demos.teachers import record

    run, env, successes = record(task, robot, episodes, seed=0)
    with _StepTimer() as timer:
        run(env)
    return {
        "robot": robot,
        "control_hz": float(env.unwrapped.metadata["render_fps"]),
        "steps": timer.steps,
        **timer.figures(),
        "teacher_success": float(np.mean(successes)),
    }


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
    contact = 0
    with _StepTimer() as timer:
        for a in actions:
            contact += env.step(a)[4]["in_contact"]
    return {
        "robot": robot,
        "control_hz": control_hz,
        "steps": timer.steps,
        **timer.figures(),
        "contact_fraction": contact / steps,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=sorted(TEACHERS), default="polish")
    parser.add_argument("--section", choices=("env", "lfd"), default="env")
    parser.add_argument("--steps", type=int, default=2000, help="polish: env steps per row")
    parser.add_argument("--episodes", type=int, default=2, help="other tasks: teacher demonstrations per robot")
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
    if args.task == "polish":
        rows = [bench_polish(r, hz, args.steps) for r in ("jaco", "floating") for hz in (20.0, 125.0)]
        extra, unit = "contact_fraction", "contact"
    else:
        rows = [bench_teacher(args.task, r, args.episodes) for r in ("jaco", "floating")]
        extra, unit = "teacher_success", "success"
    print(
        f"{'robot':9s} {'Hz':>5s} {'env steps/s':>12s} {'sim s/wall s':>13s} {'raw sim s/s':>12s} {'ratio':>6s}"
        f" {unit:>8s}"
    )
    for r in rows:
        print(
            f"{r['robot']:9s} {r['control_hz']:5.0f} {r['env_steps_per_s']:12.0f} {r['sim_s_per_wall_s']:13.1f} "
            f"{r['raw_sim_s_per_wall_s']:12.1f} {r['ratio_env_to_raw']:6.2f} {100 * r[extra]:7.0f}%"
        )
    figures = {"task": args.task, "rows": rows}
    write_json(args.json, figures)
    return figures


if __name__ == "__main__":
    main()
