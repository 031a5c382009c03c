"""What a task file provides to the base env (dm-control's ``Task`` pattern: the loop lives in :mod:`force_envs.env`).

A task owns its scene fixtures, its per-episode randomisation (through the RNG it is handed), its public and
privileged observations, its reward, termination and metrics, and nothing else.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from force_envs.control.action_modes import ModeLimits
from force_envs.sim.tool import Tool


@dataclass
class StepState:
    """What the env knows after a control step, handed to the task (all base frame, SI units).

    Attributes:
        model, data: the simulation (tasks may read privileged state here for rewards and metrics).
        time: elapsed episode time (s).
        dt: control period (s).
        tcp_pos, tcp_quat, tcp_linvel, tcp_angvel: measured TCP pose and twist.
        wrench: sensed, gravity-compensated external wrench on the tool, sensor frame (N, N m).
        wrench_world: the same in the base frame.
        joint_power: sum_i |tau_i qdot_i| over the arm joints (W), for seed 000 eq. 10 energy.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    time: float
    dt: float
    tcp_pos: np.ndarray
    tcp_quat: np.ndarray
    tcp_linvel: np.ndarray
    tcp_angvel: np.ndarray
    wrench: np.ndarray
    wrench_world: np.ndarray
    joint_power: float


class Task(ABC):
    """Base class of a task; see ``force_envs/tasks/polish.py`` for the model to copy."""

    #: The tool mounted below the F/T sensor.
    tool: Tool
    #: Default episode length (s); the env truncates after it.
    max_episode_seconds: float = 10.0
    #: Workspace and action limits for this task's action modes.
    limits: ModeLimits = ModeLimits()
    #: The keys :meth:`reset` reads from ``options``; the env refuses any other key, naming these.
    reset_options: tuple[str, ...] = ()
    #: Protective-stop limit (N): the env truncates the episode when the true external force on the tool exceeds
    #: it, as a real arm's protective stop does (150 N is Universal Robots' default force limit). Each task
    #: documents its value next to its teacher's peak force, which must stay well below it.
    max_contact_force: float = 150.0
    #: The F/T sensor of the task's seed paper, a key of :data:`force_envs.sensor_profiles.PROFILES`: what
    #: ``gym.make(..., ft_noise="paper")`` models. ``None``: the task names none (``"paper"`` is then refused).
    paper_sensor: str | None = None

    @abstractmethod
    def add_fixtures(self, spec: mujoco.MjSpec) -> None:
        """Add the task's bodies to the world (base frame, m), with explicit contact parameters."""

    def bind(self, model: mujoco.MjModel) -> None:  # noqa: B027 - optional hook
        """Look up ids in the compiled model (called once after compilation)."""

    @abstractmethod
    def public_spaces(self) -> dict[str, spaces.Box]:
        """Spaces of the task inputs a robot is given (e.g. the path to polish)."""

    @abstractmethod
    def privileged_spaces(self) -> dict[str, spaces.Box]:
        """Spaces of hidden state exposed only with ``privileged=True`` (keys start with ``priv_``)."""

    @abstractmethod
    def reset(
        self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator, options: dict[str, Any]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Draw a new episode (scene state in ``data``/``model``) and return the TCP start pose (pos, quat).

        ``options`` holds only keys of :attr:`reset_options` (the env checked); bad values raise ``ValueError``.
        """

    @abstractmethod
    def public_obs(self) -> dict[str, np.ndarray]:
        """Current values of :meth:`public_spaces`."""

    @abstractmethod
    def privileged_obs(self, state: StepState) -> dict[str, np.ndarray]:
        """Current values of :meth:`privileged_spaces`."""

    @abstractmethod
    def after_step(self, state: StepState) -> tuple[float, bool, dict[str, Any]]:
        """Score the control step the env just ran: (reward, terminated, per-step info including ``is_success``
        and each reward term as ``reward_<term>``, see :func:`reward_sum`)."""

    @abstractmethod
    def episode_metrics(self) -> dict[str, Any]:
        """The task's metrics over the episode so far (added to ``info`` when the episode ends)."""


def reward_sum(terms: Mapping[str, float]) -> float:
    """The step reward from its terms, which the task also puts into ``info`` under their keys ``reward_<term>``
    (Gymnasium's v5 convention, as ``reacher_v5``).

    The terms are added left to right in ``terms``' order, starting from the first. A task lists them in the order
    its reward formula adds them (a subtracted penalty as a negative term: ``a - b`` is ``a + (-b)`` exactly), so its
    reward keeps its floating-point operations, and ``sum(terms.values()) == reward`` holds exactly.
    """
    values = iter(terms.values())
    total = next(values)
    for value in values:
        total = total + value
    return float(total)
