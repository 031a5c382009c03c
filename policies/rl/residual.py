"""Residual RL on a task policy (Johannink et al. 2019, "Residual Reinforcement Learning for Robot Control";
Silver et al. 2018, "Residual Policy Learning"): the agent adds a bounded correction to an LfD policy's command.

:class:`ResidualWrapper` wraps an ``impedance``-mode env running at the base policy's own rate. One agent step
(``agent_hz``, default 25 Hz) runs ``r = base.control_hz / agent_hz`` env steps; at each the base policy commands
from the current observation and the agent's residual, held over the ``r`` steps, is added to that command
(``u = pi_base(s) + f_theta(s)``, Johannink et al. eq. 1). The residual (10 numbers in [-1, 1], scaled by
:class:`ResidualBounds`; base-frame axes):

======  ==========================================================  ================================
dims    what                                                        bound (default)
======  ==========================================================  ================================
0-2     TCP target offset                                           +-3 mm per axis
3-5     target rotation offset, a rotation vector (left-multiplied)  +-0.03 rad (1.7 deg) per axis
6-8     feed-forward force offset                                   +-2 N per axis
9       translational stiffness scale ``exp(a * 0.3)``              x 0.74 to x 1.35
======  ==========================================================  ================================

The bounds are what a correction of a demonstrated skill needs (the demos' own spread: a few mm, a few N); wider
ones let early exploration wreck the base. The env still rate-limits the target (``max_speed``), so a 3 mm offset
takes effect over a few steps. With a zero residual every command is the base's own, bit for bit
(``tests/test_rl.py``). The agent observes the env's public observation plus ``base_command`` (19 floats, + the
gripper's 1 where there is one): the base's target relative to the TCP (3, m), its quaternion (4), ``log1p`` of its
translational and rotational stiffness (3 + 3), its feed-forward wrench (6, N and N m). The reward is the sum of the
env's rewards over the ``r`` steps minus ``cost * mean(a^2)``, a prior toward the base (a KL-style regulariser, as
in KL-regularised RL toward a behaviour policy): with none, SAC's actor climbed the critic's extrapolation away
from zero and Button's success fell from 1.0 to 0.4-0.8 within 10k steps. That cost reaches the actor only through
the critic's estimate; the ``residual`` method also penalises the residual in the actor's loss
(:mod:`policies.rl.regularized_sac`). ``info`` is the last step's plus ``residual_cost``. The base policy sees only
public observations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from force_envs.control.command import IMPEDANCE_LAYOUT
from force_envs.sim.rotations import quat_mul, rotvec_to_quat
from policies.protocol import TaskPolicy, public_observation
from policies.rl.resample import AGENT_HZ, agent_stride

RESIDUAL_DIM = 10
#: The base command's features the agent observes (module docstring), without the gripper's.
BASE_COMMAND_DIM = 19


@dataclass(frozen=True)
class ResidualBounds:
    """What a residual action of 1 means, per axis: ``pos_m`` (m), ``rot_rad`` (rad), ``force_n`` (N),
    ``log_stiffness`` (natural log of the translational stiffness scale)."""

    pos_m: float = 0.003
    rot_rad: float = 0.03
    force_n: float = 2.0
    log_stiffness: float = 0.3

    def __post_init__(self) -> None:
        for name in ("pos_m", "rot_rad", "force_n", "log_stiffness"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value >= 0.0):
                raise ValueError(f"ResidualBounds.{name} must be a finite number >= 0, got {value!r}")


class ResidualWrapper(gym.Wrapper):
    """An agent-rate env whose actions are residuals on ``base``'s impedance commands (see the module docstring).

    Args:
        env: an ``impedance``-mode env at ``base.control_hz``.
        base: the task policy (protocol :class:`policies.protocol.TaskPolicy`).
        agent_hz: the agent's rate (Hz); must divide ``base.control_hz``.
        bounds: the residual's scale.
        cost: reward cost of a residual, per agent step, times the mean of its squared (normalised) components.
    """

    def __init__(
        self,
        env: gym.Env,
        base: TaskPolicy,
        agent_hz: float = AGENT_HZ,
        bounds: ResidualBounds | None = None,
        cost: float = 0.05,
    ) -> None:
        super().__init__(env)
        inner = env.unwrapped
        if base.control != "impedance" or inner.mode.name != "impedance":
            raise ValueError(
                f"residual RL needs an impedance base policy on an impedance env, got base "
                f"{base.control!r} on env {inner.mode.name!r}"
            )
        if abs(inner.dt * base.control_hz - 1.0) > 1e-9:
            raise ValueError(f"the env runs at {1 / inner.dt:g} Hz, the base policy at {base.control_hz:g} Hz")
        if not (np.isfinite(cost) and cost >= 0.0):
            raise ValueError(f"cost must be a finite number >= 0, got {cost!r}")
        self.base = base
        self.cost = float(cost)
        self.bounds = bounds or ResidualBounds()
        self.stride = agent_stride(base.control_hz, agent_hz)
        gripper = env.action_space.shape[0] - IMPEDANCE_LAYOUT.size
        public = {k: s for k, s in env.observation_space.spaces.items() if not k.startswith("priv_")}
        command = spaces.Box(-np.inf, np.inf, (BASE_COMMAND_DIM + gripper,), np.float64)
        self.observation_space = spaces.Dict({**public, "base_command": command})
        self.action_space = spaces.Box(-1.0, 1.0, (RESIDUAL_DIM,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.base.reset(seed)
        self._state: Any = None
        self._k = 0
        self._obs = public_observation(obs)
        self._command = self._base_command()
        return self._agent_observation(), info

    def step(self, action: np.ndarray):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (RESIDUAL_DIM,) or not np.all(np.isfinite(a)):
            raise ValueError(f"a residual action is {RESIDUAL_DIM} finite numbers, got {a!r}")
        a = np.clip(a, -1.0, 1.0)
        total = 0.0
        for i in range(self.stride):
            if i:
                self._command = self._base_command()
            obs, reward, terminated, truncated, info = self.env.step(self.corrected(self._command, a))
            self._obs = public_observation(obs)
            total += float(reward)
            if terminated or truncated:
                break
        self._command = self._base_command()
        penalty = self.cost * float(np.mean(a**2))
        return self._agent_observation(), total - penalty, terminated, truncated, {**info, "residual_cost": penalty}

    def corrected(self, command: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """The base's impedance ``command`` (24/25,) plus a clipped ``residual`` (10,) scaled by the bounds."""
        b, at = self.bounds, IMPEDANCE_LAYOUT
        out = np.array(command, dtype=np.float32)
        out[at.pos] = command[at.pos] + residual[0:3] * b.pos_m
        quat = np.asarray(command[at.quat], dtype=np.float64)
        out[at.quat] = quat_mul(rotvec_to_quat(residual[3:6] * b.rot_rad), quat)
        out[at.stiffness_pos] = command[at.stiffness_pos] * np.exp(residual[9] * b.log_stiffness)
        out[at.force] = command[at.force] + residual[6:9] * b.force_n
        return out

    def _base_command(self) -> np.ndarray:
        action, self._state = self.base.predict(self._obs, state=self._state, episode_start=self._k == 0)
        self._k += 1
        return np.asarray(action, dtype=np.float32)

    def _agent_observation(self) -> dict[str, np.ndarray]:
        c, at = self._command, IMPEDANCE_LAYOUT
        features = [
            c[at.pos] - self._obs["tcp_pos"],
            c[at.quat],
            np.log1p(c[at.stiffness_pos]),
            np.log1p(c[at.stiffness_rot]),
            c[at.wrench],
            c[at.size :],
        ]  # the gripper's, where there is one
        return {**self._obs, "base_command": np.concatenate(features).astype(np.float64)}
