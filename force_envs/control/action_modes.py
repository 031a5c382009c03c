"""Action modes: how an env action becomes an :class:`ImpedanceCommand` (or a hand wrench), with rate limits.

=====================  ======  ===================================================================================
mode                   dim     action
=====================  ======  ===================================================================================
``delta_pose``         6       [-1, 1]: displacement (x max_speed * dt, m) and rotation vector
                               (x max_angular_speed * dt, rad) of the target pose, world axes. The target moves
                               from where it was, kept within ``max_lead`` / ``max_angular_lead`` of the TCP, so
                               an agent presses by leading the target into a surface (up to k * max_lead = 30 N).
                               Fixed stiffness. The RL default.
``variable_impedance`` 12      ``delta_pose`` + 6 normalised log-stiffnesses in [-1, 1] mapping to
                               [k_min, k_max] per axis (translational world axes, rotational target axes): VICES
                               (Martin-Martin et al. 2019).
``impedance``          24      SI units, absolute: target position (3, m), target quaternion (4), translational
                               stiffness (3, N/m), stiffness-frame quaternion (4), rotational stiffness (3,
                               N m/rad), damping ratio (1, in [min_damping_ratio = 0.3, 2]: below 0.2 the
                               servos diverge at high stiffness), feed-forward wrench (6, N and N m, world
                               axes). The target is rate-limited to max_speed / max_angular_speed.
``kinesthetic``        6       hand wrench (N, N m; world axes) a person applies at the flange of the
                               gravity-compensated, zero-stiffness, damped arm.
=====================  ======  ===================================================================================

Values outside the box are clipped (as Gymnasium's ``ClipAction`` would); NaN, inf and wrong shapes raise
``ValueError`` in the env before reaching a mode.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from force_envs.control.command import IMPEDANCE_LAYOUT, ImpedanceCommand, impedance_action
from force_envs.sim.rotations import IDENTITY, quat_mul, rotation_between, rotvec_to_quat


@dataclass(frozen=True)
class ModeLimits:
    """Limits shared by the modes. Units: m/s, rad/s, N/m, N m/rad, N, N m; workspace in the base frame (m)."""

    max_speed: float = 0.15
    max_angular_speed: float = 0.8
    max_lead: float = 0.02  # m: how far a delta-mode target may run ahead of the TCP
    max_angular_lead: float = 0.3  # rad
    stiffness_pos: float = 1500.0  # fixed stiffness of delta_pose
    stiffness_rot: float = 40.0
    k_pos_range: tuple[float, float] = (50.0, 5000.0)
    k_rot_range: tuple[float, float] = (2.0, 150.0)
    max_stiffness_pos: float = 200000.0  # impedance mode: up to a stiff position servo
    max_stiffness_rot: float = 300.0
    max_force: float = 60.0
    max_torque: float = 6.0
    #: Impedance mode's lowest damping ratio. Random impedance actions at 20 Hz (600 steps, stiffness at its
    #: maximum) diverged 32 times on the floating robot at 0 and 4 times on the Jaco at 0, once at 0.1, never at 0.2.
    min_damping_ratio: float = 0.3
    workspace_low: tuple[float, float, float] = (0.05, -0.45, 0.0)
    workspace_high: tuple[float, float, float] = (0.75, 0.45, 0.6)


def _unit_or(q: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """``q`` normalised, or ``fallback`` when ``q`` is (nearly) zero."""
    n = float(np.sqrt(q @ q))
    return q / n if n > 1e-9 else fallback


def _clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.sqrt(v @ v))
    return v if n <= limit else v * (limit / n)


class ActionMode(ABC):
    """Maps actions to robot commands. One instance per env; ``dt`` is the control period (s)."""

    name: str
    kinesthetic: bool = False

    def __init__(self, dt: float, limits: ModeLimits) -> None:
        self.dt = dt
        self.limits = limits
        self._low = np.asarray(limits.workspace_low)
        self._high = np.asarray(limits.workspace_high)
        self._k_pos = np.full(3, limits.stiffness_pos)
        self._k_rot = np.full(3, limits.stiffness_rot)
        self._zeros3 = np.zeros(3)
        self.space = self._make_space()

    @abstractmethod
    def _make_space(self) -> spaces.Box: ...

    def reset(self, tcp_pos: np.ndarray, tcp_quat: np.ndarray) -> ImpedanceCommand:
        """The command that holds the robot where it is at the start of an episode."""
        self.target_pos = tcp_pos.copy()
        self.target_quat = tcp_quat.copy()
        return self.hold(tcp_pos, tcp_quat)

    def hold(self, pos: np.ndarray, quat: np.ndarray) -> ImpedanceCommand:
        """Stiff hold at ``pos``/``quat`` with the mode's default stiffness."""
        return ImpedanceCommand.trusted(pos, quat, self._k_pos, self._k_rot)

    @abstractmethod
    def command(self, action: np.ndarray, tcp_pos: np.ndarray, tcp_quat: np.ndarray) -> ImpedanceCommand:
        """The command for a validated ``action`` given the current TCP pose (base frame)."""

    def _delta_target(self, delta: np.ndarray, tcp_pos: np.ndarray, tcp_quat: np.ndarray) -> None:
        """Move the target by ``delta`` from where it was, then pull it back within the lead limits of the TCP.

        A target relative to the current TCP (robosuite's OSC convention) bounds the contact force by
        k * max_speed * dt: 1.8 N at 125 Hz with the default stiffness, too little to polish at 10 N.
        """
        lim = self.limits
        pos = self.target_pos + delta[:3] * (lim.max_speed * self.dt)
        lead = tcp_pos + _clip_norm(pos - tcp_pos, lim.max_lead)
        self.target_pos = np.minimum(np.maximum(lead, self._low), self._high)  # np.clip costs 3x as much
        quat = quat_mul(rotvec_to_quat(delta[3:] * (lim.max_angular_speed * self.dt)), self.target_quat)
        lead = _clip_norm(rotation_between(quat, tcp_quat), lim.max_angular_lead)
        self.target_quat = quat_mul(rotvec_to_quat(lead), tcp_quat)

    def encode_delta(self, from_pos: np.ndarray, from_quat: np.ndarray, to_pos: np.ndarray, to_quat: np.ndarray):
        """The ``delta_pose`` action (6,) moving the target from one pose to the next, clipped to [-1, 1].

        Used by the recorder to store teachers' motions in the RL action space (BC / replay-buffer seeding).
        """
        lim = self.limits
        rot = rotation_between(to_quat, from_quat)
        a = np.concatenate([(to_pos - from_pos) / (lim.max_speed * self.dt), rot / (lim.max_angular_speed * self.dt)])
        return np.clip(a, -1.0, 1.0)


class DeltaPose(ActionMode):
    name = "delta_pose"

    def _make_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)

    def command(self, action, tcp_pos, tcp_quat):
        self._delta_target(action, tcp_pos, tcp_quat)
        return self.hold(self.target_pos, self.target_quat)


class VariableImpedance(ActionMode):
    name = "variable_impedance"

    def __init__(self, dt: float, limits: ModeLimits) -> None:
        super().__init__(dt, limits)
        self._log_k_pos, self._log_k_rot = np.log(limits.k_pos_range), np.log(limits.k_rot_range)

    def _make_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(12,), dtype=np.float32)

    def stiffness(self, normalised: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised log-stiffness in [-1, 1] (6,) -> (k_pos (3,) N/m, k_rot (3,) N m/rad)."""
        u = (np.minimum(np.maximum(normalised, -1.0), 1.0) + 1.0) / 2.0  # np.clip costs 3x as much
        lp, lr = self._log_k_pos, self._log_k_rot
        return np.exp(lp[0] + u[:3] * (lp[1] - lp[0])), np.exp(lr[0] + u[3:] * (lr[1] - lr[0]))

    def normalise(self, k_pos: np.ndarray, k_rot: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`stiffness` (clipped to the ranges)."""
        lp, lr = np.log(self.limits.k_pos_range), np.log(self.limits.k_rot_range)
        up = (np.log(np.clip(k_pos, *self.limits.k_pos_range)) - lp[0]) / (lp[1] - lp[0])
        ur = (np.log(np.clip(k_rot, *self.limits.k_rot_range)) - lr[0]) / (lr[1] - lr[0])
        return np.concatenate([up, ur]) * 2.0 - 1.0

    def command(self, action, tcp_pos, tcp_quat):
        self._delta_target(action[:6], tcp_pos, tcp_quat)
        k_pos, k_rot = self.stiffness(action[6:])
        return ImpedanceCommand.trusted(self.target_pos, self.target_quat, k_pos, k_rot)


class Impedance(ActionMode):
    name = "impedance"

    def _make_space(self) -> spaces.Box:
        """The box whose corners are the commands of every field's bounds, packed by ``impedance_action``."""
        lim = self.limits
        low = ImpedanceCommand.trusted(
            pos=self._low,
            quat=-np.ones(4),
            stiffness_pos=np.zeros(3),
            stiffness_rot=np.zeros(3),
            stiffness_frame=-np.ones(4),
            damping_ratio=lim.min_damping_ratio,
            wrench=np.r_[[-lim.max_force] * 3, [-lim.max_torque] * 3],
        )
        high = ImpedanceCommand.trusted(
            pos=self._high,
            quat=np.ones(4),
            stiffness_pos=np.full(3, lim.max_stiffness_pos),
            stiffness_rot=np.full(3, lim.max_stiffness_rot),
            stiffness_frame=np.ones(4),
            damping_ratio=2.0,
            wrench=np.r_[[lim.max_force] * 3, [lim.max_torque] * 3],
        )
        return spaces.Box(impedance_action(low), impedance_action(high), dtype=np.float32)

    def command(self, action, tcp_pos, tcp_quat):
        lim, at = self.limits, IMPEDANCE_LAYOUT
        a = np.asarray(action, dtype=np.float64)
        step = _clip_norm(a[at.pos] - self.target_pos, lim.max_speed * self.dt)
        self.target_pos = self.target_pos + step
        goal = _unit_or(a[at.quat], self.target_quat)
        rot = _clip_norm(rotation_between(goal, self.target_quat), lim.max_angular_speed * self.dt)
        self.target_quat = quat_mul(rotvec_to_quat(rot), self.target_quat)
        frame = _unit_or(a[at.stiffness_frame], IDENTITY)
        return ImpedanceCommand.trusted(
            self.target_pos,
            self.target_quat,
            a[at.stiffness_pos],
            a[at.stiffness_rot],
            frame,
            float(a[at.damping_ratio]),
            a[at.wrench],
        )


class Kinesthetic(ActionMode):
    name = "kinesthetic"
    kinesthetic = True

    def _make_space(self) -> spaces.Box:
        f, t = self.limits.max_force, self.limits.max_torque
        high = np.array([f] * 3 + [t] * 3, dtype=np.float32)
        return spaces.Box(-high, high, dtype=np.float32)

    def reset(self, tcp_pos, tcp_quat):
        super().reset(tcp_pos, tcp_quat)
        return self.command(np.zeros(6), tcp_pos, tcp_quat)

    def command(self, action, tcp_pos, tcp_quat):
        """Zero stiffness, damped (see ``impedance.K_FLOOR_*``); the action itself is the hand wrench."""
        return ImpedanceCommand.trusted(tcp_pos, tcp_quat, self._zeros3, self._zeros3)


MODES: dict[str, type[ActionMode]] = {m.name: m for m in (DeltaPose, VariableImpedance, Impedance, Kinesthetic)}


def make_mode(name: str, dt: float, limits: ModeLimits | None = None) -> ActionMode:
    """Instantiate the action mode called ``name`` for control period ``dt`` (s)."""
    if name not in MODES:
        raise ValueError(f"control must be one of {sorted(MODES)}, got {name!r}")
    return MODES[name](dt, limits or ModeLimits())
