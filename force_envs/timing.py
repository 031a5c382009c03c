"""The env's timing hook: wall-clock time of each :meth:`ForceEnv.step` and of the ``mujoco.mj_step`` inside it.

    env.unwrapped.timing = timing = StepTiming()
    ...  # step the env (directly, through wrappers, from a teacher)
    timing.figures()  # {"env_steps_per_s", "sim_s_per_wall_s", "raw_sim_s_per_wall_s", "ratio_env_to_raw"}

``force-envs bench`` reports these figures (docs/design.md, ``bench.py --json``). While ``timing`` is ``None`` (the
default) a step costs one attribute check more than an untimed loop would.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco


@dataclass
class StepTiming:
    """Accumulators of the steps timed so far (wall-clock seconds by ``time.perf_counter``).

    Attributes:
        env_s: wall time inside :meth:`ForceEnv.step`, everything the env does included (s).
        physics_s: wall time inside ``mujoco.mj_step`` during those steps, the raw physics (s).
        steps: control steps timed.
        sim_s: simulated time those steps advanced (s).
    """

    env_s: float = 0.0
    physics_s: float = 0.0
    steps: int = 0
    sim_s: float = 0.0

    def mj_step(self, model: mujoco.MjModel, data: mujoco.MjData, nstep: int) -> None:
        """``mujoco.mj_step(model, data, nstep=nstep)``, its wall time added to :attr:`physics_s`."""
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=nstep)
        self.physics_s += time.perf_counter() - start

    def add_step(self, start: float, dt: float) -> None:
        """Count one control step of ``dt`` simulated seconds that began at ``time.perf_counter() == start``."""
        self.env_s += time.perf_counter() - start
        self.steps += 1
        self.sim_s += dt

    def figures(self) -> dict[str, float]:
        """Env steps per wall second, simulated seconds per wall second of the env and of ``mj_step`` alone
        ("raw"), and their ratio (env wall time / raw wall time: the cost of everything the env adds)."""
        if self.steps == 0 or self.physics_s <= 0.0:
            raise ValueError("StepTiming.figures: no step timed yet (set env.unwrapped.timing, then step the env)")
        return {
            "env_steps_per_s": self.steps / self.env_s,
            "sim_s_per_wall_s": self.sim_s / self.env_s,
            "raw_sim_s_per_wall_s": self.sim_s / self.physics_s,
            "ratio_env_to_raw": self.env_s / self.physics_s,
        }
