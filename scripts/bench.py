"""Speed figures: env steps per second, simulated seconds per wall second, and the ratio to raw ``mj_step``.

    force-envs bench --task polish [--steps 2000] [--json out.json]
    force-envs bench --task peg_in_hole [--episodes 2]   # any key of demos.teachers.TEACHERS
    force-envs bench --section lfd      # per-step and fit times of the LfD models (scripts/lfd_timings.py)

Polish: for each robot (Jaco, floating) and control rate (20, 125 Hz), the env runs a polishing stroke in contact
(impedance mode, ~11 N while sliding along the path). Other tasks, for each robot: "teacher", the task's scripted
teacher runs ``--episodes`` demonstrations (every env it steps, at the teacher's rate; the teacher's own Python is
not counted); "replay", the first of them replayed at 20 Hz in impedance mode (its TCP path and sensed force as
feed-forward), the policy rate the speed target is set for. "raw" is the time spent inside ``mj_step`` during
that same run (same model, substeps and trajectory), so ratio = env wall time / raw wall time is the cost of
everything the env adds (target <= 1.25; >= 150 simulated s per wall s with the Jaco). Run on an idle machine;
figures are for one core.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import force_envs  # noqa: F401
import force_envs.env as env_module
from demos.teachers import TEACHERS
from force_envs.control.command import ImpedanceCommand, impedance_action
from scripts._common import write_json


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


class _Tape(gym.Wrapper):
    """Keeps the first episode run through it: the reset keywords, the observations after each step, the actions."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.reset_kwargs: dict | None = None
        self.obs: list[dict] = []
        self.actions: list[np.ndarray] = []

    def reset(self, **kwargs):
        self._recording = self.reset_kwargs is None
        if self._recording:
            self.reset_kwargs = kwargs
        return self.env.reset(**kwargs)

    def step(self, action):
        out = self.env.step(action)
        if self._recording:
            self.obs.append(out[0])
            self.actions.append(np.asarray(action))
        return out


def bench_teacher(task: str, robot: str, episodes: int) -> tuple[dict, _Tape]:
    """Time the env steps of ``episodes`` teacher demonstrations of ``task`` on ``robot`` (seed 0); also return the
    first recorded episode."""
    from demos.teachers import record

    run, env, successes = record(task, robot, episodes, seed=0)
    tape = _Tape(env)
    with _StepTimer() as timer:
        run(tape)
    row = {
        "robot": robot,
        "control_hz": 1.0 / env.unwrapped.dt,
        "workload": "teacher",
        "steps": timer.steps,
        **timer.figures(),
        "teacher_success": float(np.mean(successes)),
    }
    return row, tape


def bench_replay(tape: _Tape, control_hz: float) -> dict:
    """Time a ``control_hz`` impedance-mode replay of a taped episode: its TCP path (2000 N/m, 60 N m/rad) and its
    sensed contact force as feed-forward, so the replay touches what the teacher touched at the policy rate."""
    spec = tape.env.spec
    kwargs = {**spec.kwargs, "control": "impedance", "control_hz": control_hz, "max_episode_seconds": 1e6}
    env = gym.make(spec.id, **kwargs)
    env.reset(**tape.reset_kwargs)
    rate = 1.0 / tape.env.unwrapped.dt
    gripper = env.unwrapped.gripper is not None
    actions = []
    for k in range(int(len(tape.obs) * control_hz / rate)):
        i = min(round(k * rate / control_hz), len(tape.obs) - 1)
        o = tape.obs[i]
        command = ImpedanceCommand(
            pos=o["tcp_pos"],
            quat=o["tcp_quat"],
            stiffness_pos=[2000.0] * 3,
            stiffness_rot=[60.0] * 3,
            wrench=np.r_[-o["wrench_world"][:3], 0.0, 0.0, 0.0],
        )
        a = impedance_action(command)
        actions.append(np.r_[a, tape.actions[i][-1]].astype(np.float32) if gripper else a)
    with _StepTimer() as timer:
        for a in actions:
            env.step(a)
    robot = spec.kwargs.get("robot", "jaco")
    return {"robot": robot, "control_hz": control_hz, "workload": "replay", "steps": timer.steps, **timer.figures()}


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
        impedance_action(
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
    parser = argparse.ArgumentParser(prog="force-envs bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=sorted(TEACHERS), default="polish", help="task whose env is timed")
    parser.add_argument("--section", choices=("env", "lfd"), default="env",
                        help="env: the env's speed; lfd: per-step and fit times of the LfD models")
    parser.add_argument("--steps", type=int, default=2000, help="polish: env steps per row")
    parser.add_argument("--episodes", type=int, default=2, help="other tasks: teacher demonstrations per robot")
    parser.add_argument("--json", default=None, help="write the figures (README 'Result files' contract) here")
    args = parser.parse_args(argv)
    if args.section == "lfd":
        from scripts.lfd_timings import lfd_timings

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
        rows = []
        for robot in ("jaco", "floating"):
            row, tape = bench_teacher(args.task, robot, args.episodes)
            rows += [row, bench_replay(tape, 20.0)]
        extra, unit = "teacher_success", "success"
    print(
        f"{'robot':9s} {'Hz':>5s} {'workload':>9s} {'env steps/s':>12s} {'sim s/wall s':>13s} {'raw sim s/s':>12s}"
        f" {'ratio':>6s} {unit:>8s}"
    )
    for r in rows:
        last = f"{100 * r[extra]:7.0f}%" if extra in r else f"{'-':>8s}"
        print(
            f"{r['robot']:9s} {r['control_hz']:5.0f} {r.get('workload', 'stroke'):>9s} {r['env_steps_per_s']:12.0f} "
            f"{r['sim_s_per_wall_s']:13.1f} {r['raw_sim_s_per_wall_s']:12.1f} {r['ratio_env_to_raw']:6.2f} {last}"
        )
    figures = {"task": args.task, "rows": rows}
    write_json(args.json, figures)
    return figures


if __name__ == "__main__":
    main()
