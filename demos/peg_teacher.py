"""The peg-in-hole teacher of seed 000 sec. 4.2.1: the robot finds the hole, then a person guides the insertion.

One ``control="impedance"`` episode per demonstration at 125 Hz (seed 000 records M and omega at 125 Hz), in the
paper's three phases (Fig. 13b-d):

1. Approach (robot program): the peg moves down at 20 mm/s over the nominal hole position (the public
   ``hole_nominal_pos``) on a stiff servo until the sensed force passes 1.5 N, then presses with a constant 8 N
   along base z (zero z stiffness, feed-forward force) for 0.3 s.
2. Spiral search (robot program): an Archimedean spiral r = b theta (3 mm pitch, 10 mm/s along the path, restarting
   past 11 mm) around the nominal position at the same constant force, "until the z axis value of the force sensor
   decreased suddenly or x and y axis force value was above a certain threshold": F_z below 40 % of the press force
   or |F_xy| 5 N above its value when the spiral began. The person watching confirms that the peg did drop into the
   hole mouth (a false alarm on the surface lets the spiral go on).
3. Collaborative insertion (person): the demonstrator "pressed the button of the end-effector to enable a free-drive
   mode" and guides the peg in. The UR's free-drive is an admittance (the robot moves as the hand's wrench asks),
   and we realise it the same way: each control step the person's intended motion becomes the target of a servo
   (1000 N/m across the peg, no stiffness along it, 30 N m/rad). A zero-stiffness free-drive with the hand wrench
   as feed-forward did not work on the Jaco: its joint friction held the arm still under torques below 0.15 N m
   and coupled a torque about x into a turn about z, so the torque the person felt never turned the peg (0 of 8
   demonstrations; the floating robot did them). The person

   * pushes along the hole axis as they see it (8 N, their level of the day and smooth noise, ``Variability``),
     with a visual error of the axis direction drawn per demonstration (1.5 deg std);
   * turns the peg by the torque they feel: omega = clip(g M_tip + k_v (z_tool x z_seen), 0.4 rad/s) + wiggle,
     where M_tip is the sensed torque moved to the peg tip (seed 000 eq. 8, the wrench transform {F} -> {E}) and
     g = 0.7 rad/s per N m (20 % spread between demonstrations). M_tip is the torque the environment exerts on the
     peg; the person yields to it, i.e. turns against the reaction torque their hand feels (seed 000 phase (iii)
     writes omega = -3 Sigma_B sign(M) in that reaction convention). Turning against the environment's torque
     about the sensor instead (tried first) runs away once the peg jams: the hand then only feels its own effort.
     The sight term aligns the peg coarsely (a person sees a 20 degree error) and is small near alignment, where
     the torque term, driven by the hole walls, does the fine alignment sight cannot; the wiggle (smooth noise,
     0.03 rad/s) is the person's unsteadiness, which also frees jams (seed 000 sec. 4.2.3: "random disturbances
     contribute to precision assembling");
   * yields sideways to the lateral force they feel (0.01 m/s per N, leading the peg by at most 2 mm).

   If the peg slips out of the hole (the tip 2 mm above the mouth or 1 mm outside it) the person lets go and the
   robot lifts the peg 10 mm and searches again (phases 1-2); without this, a peg that popped out of a jam was
   pushed on past the block (2 of 50 demonstrations).

   The teacher reads the hole axis and whether the tip is in the hole mouth (privileged, as a person sees the
   block) and feels force only through ``obs["wrench_world"]``.

``record(robot, episodes, seed)`` runs episode ``i`` on env seed ``seed + i``; the person's variability is drawn
from the same seed, so a recording repeats bit for bit.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from demos.person import Variability, smooth_noise
from demos.teaching import Recording, TeacherInfo, at_least, recording, succeeded, teacher_env
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.sim.rotations import IDENTITY, quat_mul, quat_to_mat, rotvec_to_quat

#: Teaching rate (Hz): seed 000 sec. 4.2.1 samples M and omega at 125 Hz.
RATE_HZ = 125.0
ENV_ID = "force_envs/PegInHole-v0"
#: This module's entries of :data:`demos.teachers.TEACHERS` and their place there (:mod:`demos.teaching`).
ORDER = 1
TEACHERS = (
    TeacherInfo(
        "peg_in_hole",
        "force_envs/peg_in_hole/teacher-v0",
        ENV_ID,
        20,
        "seed 000 sec. 4.2.1 peg-in-hole: spiral search, then torque-guided insertion by a person",
    ),
)
#: The person sees the peg leave the hole (tip this far above the mouth or outside it, m): the search starts over
#: from this far above.
RETRY_HEIGHT, RETRY_LATERAL, RETRY_LIFT = 0.002, 0.001, 0.010


@dataclass(frozen=True)
class RobotProgram:
    """Phases 1-2, the robot's own motions. Speeds m/s, forces N, stiffness N/m and N m/rad, lengths m."""

    approach_speed: float = 0.02
    touch_threshold: float = 1.5
    contact_force: float = 8.0
    settle_time: float = 0.3  # s
    stiffness_pos: float = 3000.0
    stiffness_rot: float = 60.0
    spiral_pitch: float = 0.003
    spiral_speed: float = 0.010
    spiral_max_radius: float = 0.011
    drop_fraction: float = 0.4  # F_z below this fraction of contact_force: the peg dropped into the hole
    lateral_threshold: float = 5.0  # N above the lateral force at the spiral's start: the peg caught in the hole


@dataclass(frozen=True)
class InsertionPerson:
    """Phase 3, the person guiding the free-drive. Forces N, gains rad/s per N m, times s."""

    push: float = 8.0
    torque_gain: float = 0.7
    torque_gain_spread: float = 0.2  # relative std of the gain between people / days
    sight_gain: float = 1.0  # rad/s per unit sine of the seen misalignment
    sight_error: float = 1.5  # deg, std of the seen hole-axis direction
    max_rate: float = 0.4  # rad/s
    wiggle: float = 0.03  # rad/s
    wiggle_time: float = 0.3
    lateral_admittance: float = 0.01  # m/s per N
    max_lateral_offset: float = 0.002  # m: how far across the peg the hand leads it
    perception_time: float = 0.05  # s, low-pass of what they feel
    stiffness_lateral: float = 1000.0
    stiffness_rot: float = 30.0
    variability: Variability = Variability()


def command_action(
    pos: np.ndarray,
    quat: np.ndarray,
    k_pos: np.ndarray,
    k_rot: float,
    wrench: np.ndarray | None = None,
    frame: np.ndarray = IDENTITY,
) -> np.ndarray:
    """The 24-D impedance action for a target pose, stiffness ``k_pos`` (N/m) along the axes of ``frame``, rotational
    stiffness ``k_rot`` (N m/rad) and feed-forward wrench (N, N m, world); the peg policy acts through it too."""
    return impedance_action(
        ImpedanceCommand(
            pos=pos,
            quat=quat,
            stiffness_pos=k_pos,
            stiffness_frame=frame,
            stiffness_rot=np.full(3, k_rot),
            wrench=np.zeros(6) if wrench is None else wrench,
        )
    )


def spiral_point(center: np.ndarray, s: float, pitch: float) -> tuple[np.ndarray, float]:
    """Point (2,) near arc length ``s`` (m; s ~ b theta^2 / 2) on the spiral r = b theta, b = pitch / 2 pi; r (m)."""
    b = pitch / (2 * np.pi)
    theta = np.sqrt(2 * s / b)
    r = b * theta
    return center + r * np.array([np.cos(theta), np.sin(theta)]), r


class _Person:
    """The demonstrator of phase 3, with this demonstration's variability (drawn from ``rng``)."""

    def __init__(self, params: InsertionPerson, rng: np.random.Generator, n: int, dt: float, hole_quat: np.ndarray):
        var = params.variability
        self.p, self.dt = params, dt
        level = params.push * (1.0 + rng.normal(0.0, var.force_level))
        self.push = level + smooth_noise(rng, n, dt, var.force_noise, 0.3)
        self.gain = params.torque_gain * max(0.3, 1.0 + rng.normal(0.0, params.torque_gain_spread))
        self.wiggle = np.column_stack([smooth_noise(rng, n, dt, params.wiggle, params.wiggle_time) for _ in range(3)])
        seen_error = rng.normal(0.0, np.deg2rad(params.sight_error), 2)
        self.seen_axis = quat_to_mat(quat_mul(rotvec_to_quat(np.r_[seen_error, 0.0]), hole_quat))[:, 2]
        self.torque = np.zeros(3)

    def start(self, tcp_pos: np.ndarray, tcp_quat: np.ndarray) -> None:
        """Take over the free-drive where the robot is."""
        self.target_pos, self.target_quat = tcp_pos.copy(), tcp_quat.copy()

    def act(self, k: int, obs: dict[str, np.ndarray], tcp_offset: float) -> np.ndarray:
        """The impedance action realising the person's intent at step ``k`` (free-drive as an admittance)."""
        p = self.p
        tool_z = quat_to_mat(obs["tcp_quat"])[:, 2]
        force, torque = obs["wrench_world"][:3], obs["wrench_world"][3:]
        # Seed 000 eq. 8: the torque about the peg tip (TCP) from the wrench about the sensor, tcp_offset above it.
        tip_torque = torque + np.cross(-tcp_offset * tool_z, force)
        self.torque += min(1.0, self.dt / p.perception_time) * (tip_torque - self.torque)
        sight = np.cross(tool_z, -self.seen_axis)
        omega = np.clip(self.gain * self.torque + p.sight_gain * sight, -p.max_rate, p.max_rate) + self.wiggle[k]
        omega -= (omega @ tool_z) * tool_z  # no twist about the peg
        self.target_quat = quat_mul(rotvec_to_quat(omega * self.dt), self.target_quat)
        lateral = force - (force @ tool_z) * tool_z
        offset = self.target_pos - obs["tcp_pos"] + p.lateral_admittance * self.dt * lateral
        axial = (offset @ tool_z) * tool_z
        across = offset - axial
        norm = float(np.sqrt(across @ across))
        self.target_pos = obs["tcp_pos"] + axial + across * min(1.0, p.max_lateral_offset / max(norm, 1e-12))
        # No stiffness along the peg (the stiffness frame is the peg's): the push alone sets the axial force. The target
        # does not follow the peg along its axis, since the controller feeds the target's velocity forward.
        k_pos = np.array([p.stiffness_lateral, p.stiffness_lateral, 0.0])
        push = np.r_[-self.push[k] * self.seen_axis, np.zeros(3)]
        return command_action(self.target_pos, self.target_quat, k_pos, p.stiffness_rot, push, frame=obs["tcp_quat"])


def demonstrate(env: gym.Env, seed: int, program: RobotProgram, person: InsertionPerson) -> dict:
    """One demonstration on a ``control="impedance"`` PegInHole env (or a wrapper of one); the final ``info``."""
    obs, info = env.reset(seed=seed)
    base = env.unwrapped
    task = base.task
    dt = base.dt
    n = int(round(base.max_episode_seconds / dt)) + 1
    human = _Person(person, np.random.default_rng(seed), n, dt, task.hole_quat)
    tcp_offset = task.tool.tcp[2]
    center = obs["hole_nominal_pos"][:2]
    quat = obs["tcp_quat"].copy()
    pos = obs["tcp_pos"].copy()
    k_stiff = np.full(3, program.stiffness_pos)
    k_force = np.array([program.stiffness_pos, program.stiffness_pos, 0.0])
    press = np.array([0.0, 0.0, -program.contact_force, 0.0, 0.0, 0.0])
    phase, t_press, s, lateral0 = "approach", 0.0, 0.0, 0.0
    for k in range(n):
        t = k * dt
        f = obs["wrench_world"]
        lateral = float(np.hypot(f[0], f[1]))
        if phase == "approach":
            pos = pos + np.array([0.0, 0.0, -program.approach_speed * dt])
            action = command_action(pos, quat, k_stiff, program.stiffness_rot)
            if f[2] > program.touch_threshold:
                phase, t_press, pos = "press", t, obs["tcp_pos"].copy()
        elif phase in ("press", "spiral"):
            if phase == "press" and t - t_press > program.settle_time:
                phase, lateral0 = "spiral", lateral
            elif phase == "spiral":
                s += program.spiral_speed * dt
                xy, r = spiral_point(center, s, program.spiral_pitch)
                if r > program.spiral_max_radius:
                    s = 0.0
                pos = np.r_[xy, pos[2]]
                dropped = f[2] < program.drop_fraction * program.contact_force
                caught = lateral - lateral0 > program.lateral_threshold
                depth, tip_lateral = task.insertion(base.data)
                if (dropped or caught) and depth > 0.0 and tip_lateral < task.hole_radius:
                    phase = "insert"
                    human.start(obs["tcp_pos"], obs["tcp_quat"])
            action = command_action(pos, quat, k_force, program.stiffness_rot, press)
        else:
            depth, tip_lateral = task.insertion(base.data)
            if depth < -RETRY_HEIGHT or tip_lateral > task.hole_radius + RETRY_LATERAL:
                # The peg slipped out of the hole: the person lets go, the robot lifts it and searches again.
                phase, s, pos = "approach", 0.0, obs["tcp_pos"] + np.array([0.0, 0.0, RETRY_LIFT])
                action = command_action(pos, quat, k_stiff, program.stiffness_rot)
            else:
                action = human.act(k, obs, tcp_offset)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return info


def record(
    robot: str,
    episodes: int,
    seed: int,
    env_kwargs: dict | None = None,
    program: RobotProgram | None = None,
    person: InsertionPerson | None = None,
) -> Recording:
    """The :mod:`demos.teaching` interface: ``episodes`` demonstrations (seed 000: 20), episode ``i`` on env seed
    ``seed + i``, recorded at :data:`RATE_HZ` in impedance mode."""
    at_least(1, episodes=episodes)
    program, person = program or RobotProgram(), person or InsertionPerson()
    env = teacher_env(ENV_ID, env_kwargs, robot=robot, control="impedance", control_hz=RATE_HZ)

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        for i in range(episodes):
            yield succeeded(demonstrate(recording_env, seed + i, program, person))

    return recording(env, demonstrations)
