"""Speed figures: env steps per second, simulated seconds per wall second, and the ratio to raw ``mj_step``.

    force-envs bench --task polish [--steps 2000] [--json out.json]
    force-envs bench --task peg_in_hole [--demos 2]   # any key of demos.teachers.TEACHERS
    force-envs bench --all [--demos 1] [--vector-steps 300] --json out.json   # every task, one table
    force-envs bench --section lfd      # per-step and fit times of the LfD models (force_envs/cli/lfd_timings.py)

What runs comes from each task's card (``bench`` settings, :class:`policies.tasks.card.BenchSettings`). Polish:
for each robot (Jaco, floating) and control rate (20 Hz, and the teacher's 125 Hz), its card's workload, a
polishing stroke in contact (impedance mode, ~11 N while sliding along the path). Other tasks, for each robot:
"teacher", the task's scripted teacher runs ``--demos`` demonstrations (the env it records, at the teacher's rate;
the teacher's own Python is not counted); "replay", the first of them replayed at 20 Hz in impedance mode (its TCP
path and sensed force as feed-forward), the policy rate the speed target is set for. Every figure comes from the
env's own timing hook (:mod:`force_envs.timing`: the wall time of each ``step`` and of the ``mj_step`` inside it);
"raw" is the time inside ``mj_step`` during that same run (same model, substeps and trajectory), so ratio = env
wall time / raw wall time is the cost of everything the env adds (targets: <= 1.15 at 20 Hz, <= 1.8 at the
teacher's rate, <= 2.5 for Glue's 500 Hz). Figures are for one core; on a shared machine quote them with the load
(``uptime``).

``--all`` also times vector envs ("vector" rows): Polish at 20 Hz in delta-pose mode, each env pressing its pad
into the workpiece, stepped as one env, as Gymnasium's ``AsyncVectorEnv`` (what ``gym.make_vec(...,
vectorization_mode="async")`` builds) and as SB3's ``SubprocVecEnv`` with ``--num-envs`` workers, each also with
its workers pinned to one CPU each (``*_pinned``, :func:`force_envs.vector.env_fns`), all on the same path, each
mode ``--vector-repeats`` times with the modes interleaved; rows give medians, speedup = vector steps/s (all envs)
/ one env's steps/s. The "independent" row runs ``--num-envs`` processes that each step their own env with no
communication: the machine's ceiling for any vector env (1.8-2.4x on the 2-core machine; the vector rows lose the
difference to their pipes and the main process's share of each step).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import force_envs  # noqa: F401
from demos.teachers import TEACHERS
from force_envs.atomic_file import write_json
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.timing import StepTiming
from policies.tasks.card import BenchSettings, Workload
from policies.tasks.registry import card, cards


def _timed(env: gym.Env) -> StepTiming:
    """Start timing ``env``'s steps through its timing hook (:mod:`force_envs.timing`); returns the accumulator."""
    timing = env.unwrapped.timing = StepTiming()
    return timing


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
    timer = _timed(env)
    run(tape)
    row = {
        "task": task,
        "robot": robot,
        "control_hz": 1.0 / env.unwrapped.dt,
        "workload": "teacher",
        "steps": timer.steps,
        **timer.figures(),
        "teacher_success": float(np.mean(successes)),
    }
    return row, tape


def bench_replay(task: str, tape: _Tape, control_hz: float) -> dict:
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
    timer = _timed(env)
    for a in actions:
        env.step(a)
    robot = spec.kwargs.get("robot", "jaco")
    return {
        "task": task,
        "robot": robot,
        "control_hz": control_hz,
        "workload": "replay",
        "steps": timer.steps,
        **timer.figures(),
    }


def bench_workload(task: str, workload: Workload, robot: str, control_hz: float, steps: int) -> dict:
    """Time ``steps`` env steps of a card's scripted ``workload`` (and the ``mj_step`` calls inside them)."""
    env, actions = workload(robot, control_hz, steps)
    contact = 0
    timer = _timed(env)
    for a in actions:
        contact += bool(env.step(a)[4].get("in_contact", False))
    env.close()
    return {
        "task": task,
        "robot": robot,
        "control_hz": control_hz,
        "workload": "stroke",
        "steps": timer.steps,
        **timer.figures(),
        "contact_fraction": contact / len(actions),
    }


VECTOR_ID = "force_envs/Polish-v0"
#: delta_pose action leading the target down into the workpiece (the pad presses ~30 N at the lead limit).
_PRESS = np.array([0.0, 0.0, -0.3, 0.0, 0.0, 0.0], dtype=np.float32)
_VECTOR_KW = {"control": "delta_pose", "control_hz": 20.0, "max_episode_seconds": 1e6}


def bench_task(task: str, steps: int, demos: int) -> list[dict]:
    """The rows of one task, for each robot: its card's workload at each of its rates (Polish: a stroke at 20 Hz
    and 125 Hz), or its teacher at its own rate and the first demonstration replayed at the card's replay rate
    (20 Hz; a teacher key without a card: 20 Hz)."""
    bench = card(task).bench if task in cards() else BenchSettings()
    robots = ("jaco", "floating")
    if bench.workload is not None:
        return [bench_workload(task, bench.workload, r, hz, steps) for r in robots for hz in bench.workload_rates]
    rows = []
    for robot in robots:
        row, tape = bench_teacher(task, robot, demos)
        rows += [row, bench_replay(task, tape, bench.replay_hz)]
    return rows


def _make_polish() -> gym.Env:
    """One vector-bench env."""
    return gym.make(VECTOR_ID, **_VECTOR_KW)


#: Every vector-bench env runs the same path, so each row times the same workload (seeds only draw the path).
_VECTOR_OPTIONS = {"path_angle": 0.0}


def _steps_per_s(step, reset, num_envs: int, steps: int) -> float:
    """Env steps per wall second (all ``num_envs`` envs) of ``steps`` calls of ``step()`` after ``reset()`` and a
    one-second settle into contact."""
    reset()
    for _ in range(20):
        step()
    t = time.perf_counter()
    for _ in range(steps):
        step()
    return num_envs * steps / (time.perf_counter() - t)


def _one_env_rate(steps: int) -> float:
    """One env's steps/s, in this process (a pool worker's task for the ceiling row)."""
    env = _make_polish()
    rate = _steps_per_s(lambda: env.step(_PRESS), lambda: env.reset(seed=0, options=_VECTOR_OPTIONS), 1, steps)
    env.close()
    return rate


def _vector_rate(vec: Any, reset: Callable[[Any], Any], num_envs: int, steps: int) -> float:
    """:func:`_steps_per_s` of a vector env (Gymnasium's or SB3's) pressing every env, then closed."""
    batch = np.repeat(_PRESS[None], num_envs, axis=0)
    try:
        return _steps_per_s(lambda: vec.step(batch), lambda: reset(vec), num_envs, steps)
    finally:
        vec.close()


#: Vector-bench modes after "single", in the order of their rows.
VECTOR_MODES = ("independent", "async", "sb3_subproc", "async_pinned", "sb3_subproc_pinned")


def _vector_mode_rate(mode: str, num_envs: int, steps: int) -> float:
    """Steps/s (all envs) of one vector-bench ``mode`` (:data:`VECTOR_MODES` or ``"single"``)."""
    import multiprocessing

    from stable_baselines3.common.vec_env import SubprocVecEnv

    from force_envs.vector import env_fns

    if mode == "single":
        return _one_env_rate(steps)
    if mode == "independent":
        with multiprocessing.get_context("spawn").Pool(num_envs) as pool:
            return sum(pool.map(_one_env_rate, [steps] * num_envs))
    fns = env_fns(VECTOR_ID, num_envs, pin_cpus=mode.endswith("_pinned"), **_VECTOR_KW)
    if mode.startswith("async"):
        reset = lambda vec: vec.reset(seed=0, options=_VECTOR_OPTIONS)  # noqa: E731
        return _vector_rate(gym.vector.AsyncVectorEnv(fns), reset, num_envs, steps)
    sb3 = SubprocVecEnv(fns)
    sb3.seed(0)
    sb3.set_options(_VECTOR_OPTIONS)
    return _vector_rate(sb3, lambda vec: vec.reset(), num_envs, steps)


def bench_vector(num_envs: int, steps: int, repeats: int = 3) -> list[dict]:
    """Vector rows: one env, ``num_envs`` independent processes each stepping its own env (no communication: the
    machine's ceiling for any vector env), Gymnasium's async vector env and SB3's ``SubprocVecEnv``, each also with
    its workers pinned to one CPU each (:mod:`force_envs.vector`), every env pressing into the Polish workpiece along
    the same path at 20 Hz (delta pose). Each mode runs ``repeats`` times, the modes interleaved (the 2-core host's
    speed drifts by up to 2x within a minute); rows give the median steps/s and its ratio to one env's median."""
    modes = ("single", *VECTOR_MODES)
    rates: dict[str, list[float]] = {m: [] for m in modes}
    for _ in range(repeats):
        for m in modes:
            rates[m].append(_vector_mode_rate(m, num_envs, steps))
    median = {m: float(np.median(r)) for m, r in rates.items()}
    row = lambda m: {"task": "polish", "num_envs": 1 if m == "single" else num_envs, "mode": m}  # noqa: E731
    return [{**row(m), "steps_per_s": median[m], "speedup": median[m] / median["single"]} for m in modes]


def print_table(rows: list[dict], vector: list[dict]) -> None:
    """One table of the env rows (and the vector rows, when there are any)."""
    print(
        f"{'task':18s} {'robot':9s} {'Hz':>5s} {'workload':>9s} {'env steps/s':>12s} {'sim s/wall s':>13s}"
        f" {'raw sim s/s':>12s} {'ratio':>6s} {'contact/success':>16s}"
    )
    for r in rows:
        extra = r.get("contact_fraction", r.get("teacher_success"))
        last = f"{100 * extra:15.0f}%" if extra is not None else f"{'-':>16s}"
        print(
            f"{r['task']:18s} {r['robot']:9s} {r['control_hz']:5.0f} {r['workload']:>9s} {r['env_steps_per_s']:12.0f}"
            f" {r['sim_s_per_wall_s']:13.1f} {r['raw_sim_s_per_wall_s']:12.1f} {r['ratio_env_to_raw']:6.2f} {last}"
        )
    if vector:
        print(f"\n{'vector (polish, 20 Hz)':24s} {'num_envs':>8s} {'steps/s':>9s} {'speedup':>8s}")
        for v in vector:
            print(f"{v['mode']:24s} {v['num_envs']:8d} {v['steps_per_s']:9.0f} {v['speedup']:8.2f}")


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        prog="force-envs bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", choices=sorted(TEACHERS), default="polish", help="task whose env is timed")
    parser.add_argument(
        "--all", action="store_true", help="time every task with a card (policies.tasks) and the vector envs, one table"
    )
    parser.add_argument(
        "--section",
        choices=("env", "lfd"),
        default="env",
        help="env: the env's speed; lfd: per-step and fit times of the LfD models",
    )
    parser.add_argument("--steps", type=int, default=2000, help="polish: env steps per row")
    parser.add_argument("--demos", type=int, default=2, help="other tasks: teacher demonstrations per robot")
    parser.add_argument("--num-envs", type=int, default=2, help="--all: envs per vector env")
    parser.add_argument("--vector-steps", type=int, default=300, help="--all: vector steps timed per mode")
    parser.add_argument("--vector-repeats", type=int, default=3, help="--all: interleaved repetitions per mode")
    parser.add_argument("--json", default=None, help="write the figures (DESIGN.md 'Result files' contract) here")
    args = parser.parse_args(argv)
    if args.section == "lfd":
        from force_envs.cli.lfd_timings import lfd_timings

        timings = lfd_timings()
        for key, value in timings.items():
            unit = "us per step" if key.endswith("_us") else "s"
            print(f"{key:28s} {value:10.2f} {unit}")
        write_json(args.json, {"section": "lfd", "timings": timings})
        return timings
    if args.num_envs < 2:
        raise SystemExit(f"--num-envs must be >= 2, got {args.num_envs}")
    if args.vector_repeats < 1:
        raise SystemExit(f"--vector-repeats must be >= 1, got {args.vector_repeats}")
    tasks = list(cards()) if args.all else [args.task]
    rows = [row for task in tasks for row in bench_task(task, args.steps, args.demos)]
    vector = bench_vector(args.num_envs, args.vector_steps, args.vector_repeats) if args.all else []
    print_table(rows, vector)
    figures = {"rows": rows, "vector": vector}
    write_json(args.json, figures)
    return figures
