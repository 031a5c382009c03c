"""Scripted teachers of Door-v0's two mechanisms, each following its paper's demonstration protocol.

Push bar (seed 001 secs. 2-3, 3.4; :func:`record_push_bar`), in two phases as in the paper's Fig. 1:

1. Positional profile, kinesthetic teaching (``control="kinesthetic"``, 125 Hz: seed 001 gives no rate): a person
   guides the gravity-compensated arm (:mod:`demos.person`): lines the fork up behind the bar, slides it over the
   bar, pushes the bar down (ramping their push until it bottoms out, which releases the latch), then pushes the
   door open along its arc, forward and to the right, keeping the bar down until the door is off its latch (the
   episode ends when the door is open 30 deg).
   ``position_demos`` (5, seed 001 sec. 3.1) such demonstrations are encoded as a positional profile
   (:func:`position_profile`): the demonstrations resampled to their mean duration (the paper's implicit time
   t = -ln(s)/alpha), their mean as the attractor path and, per sample, the stiffness of seed 001 eq. 4 from the
   inverse covariance across demonstrations (eigenvalues rescaled linearly to [k_min, k_max] = [150, 1000] N/m
   over the whole profile; orientation constant, as in the paper). This is a teacher-side stand-in for the
   paper's mixture of PD systems (eqs. 1-3, which :mod:`policies.models.pd_mixture` implements; a teacher may not import
   the policy layer).
2. Force profile, haptic input during replay (``control="impedance"``): the robot replays the positional profile
   at that stiffness while the person, at a haptic device in a master-slave link, adds the force they want the
   robot to exert, relayed with seed 001's scaling beta^F = 3 (sec. 2.2; the device is an eq. 5 spring, modelled as
   a 0.08 s lag of the person's force). They wait until the hand is at the bar, push down (and a little forward:
   the correlated f_1/f_3 of seed 001 Fig. 13) harder and harder until the bar gives, then push forward until the
   door is open. The force envelope of eq. 7 belongs to the autonomous reproduction and is not applied here.

The dataset's episodes are the phase-2 episodes (``episodes`` of them, episode i seeded ``seed + i``): position
replay plus force input, so they hold both profiles (the action's target pose and stiffness, and its feed-forward
wrench = beta^F x the haptic force). The phase-1 demonstrations use seeds ``seed + 10000 + j``; they are a second
dataset (``record_demos.py --task door_push_bar_positional``, :func:`record_push_bar_positional`).

Lever handle (seed 003 sec. IV; :func:`record_lever_handle`): simultaneous pose and force demonstrations in
kinesthetic mode at 100 Hz ("a human instructor grabbed the flange of the robot and moved the robot in order to
teach the pulling down of the handle"): the person slides the fork onto the lever, turns it down about its spindle
to the stop, holds it a moment and lets it come back up under control (pushing harder while the lever lags their
intent, at ``lever_gain``). The hand translates along the lever's arc and the person keeps the tool's orientation,
turning it only by as much as the lever's tilt in the fork exceeds :data:`force_envs.tasks.door.FORK_CLEARANCE` (35
deg): the fork is not a grip (seed 003's BarrettHand "in a fixed finger configuration") and its tines lie parallel
to the spindle, so up to that tilt the lever turns between them without turning the hand, and past it the lever
would bind against the tines (held at the start orientation, it jammed at 42 deg and the person pushed 33 N). The
tool's orientation changes by 9-13 deg in each demonstration (20 recorded), mostly the pitch and yaw that the
lever's push on the tines gives the person's compliant wrist (``HandParams.rot_stiffness``; the 10 deg of roll they
intend at the stop is taken back by the lever's contact torque, which rolls the hand 3-6 deg the other way). Seed
003 Table I points to a turn of that size: with non-aligned demonstrations that differ mostly in timing, the
orientation RMSE grows with the turn, and the paper's is 1.25 deg per cm of its position RMSE (2.874 deg, 0.023 m)
where turning the hand fully with the lever (this teacher's first form: 31-38 deg of roll) gave 3.7 deg per cm;
scaled down, a turn of ~11 deg. That first form made the demonstrations differ by 5.8 deg RMS among themselves and
the reproductions by 6.6 deg; this one 1.9 and 2.4 deg (``door_handle_table1``). The recorded episodes are those
demonstrations (seed 003: D = 10).

The teachers read privileged scene state (where the bar is, how far it has turned, whether the door moves) as a
person sees the scene; they never read the simulator's contact forces: they push harder until they see the bar or
lever give. Person-like variability (speed, hesitation, wander, force level and noise) from the episode seed.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np

from demos.person import HandParams, Variability, hand_wrench, smooth_noise, speed_profile
from demos.teaching import Recording, TeacherInfo, at_least, recording, succeeded, teacher_env
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.sim.rotations import quat_mul, rotvec_to_quat
from force_envs.tasks.door import (
    DEG,
    DOOR_T,
    DOOR_X,
    FORK_CLEARANCE,
    HINGE_Y,
    LEVER_HANDLE,
    LEVER_HUB,
    PUSH_BAR,
    tool_down_quat,
)

ENV_ID = "force_envs/Door-v0"
PUSH_BAR_HZ = 125.0  # seed 001 gives no rate: the package default
LEVER_HZ = 100.0  # seed 003 sec. IV: 100 Hz
#: This module's entries of :data:`demos.teachers.TEACHERS` and their place there (:mod:`demos.teaching`).
ORDER = 3
TEACHERS = (
    TeacherInfo(
        "door_push_bar",
        "force_envs/door_push_bar/teacher-v0",
        ENV_ID,
        5,
        "seed 001 sec. 3.4 push-bar door: kinesthetic positions, then haptic force input during replay",
        function="record_push_bar",
        env_kwargs=(("mechanism", "push_bar"),),
    ),
    TeacherInfo(
        "door_push_bar_positional",
        "force_envs/door_push_bar/positional-v0",
        ENV_ID,
        5,
        "seed 001 sec. 3.4 push-bar door, phase 1 only: the kinesthetic positional demonstrations",
        function="record_push_bar_positional",
        env_kwargs=(("mechanism", "push_bar"),),
    ),
    TeacherInfo(
        "door_lever_handle",
        "force_envs/door_lever_handle/teacher-v0",
        ENV_ID,
        10,
        "seed 003 sec. IV-A door lever handle: simultaneous kinesthetic pose and force demonstrations",
        function="record_lever_handle",
        env_kwargs=(("mechanism", "lever_handle"),),
    ),
)
BETA_F = 3.0  # seed 001 sec. 2.2: robot force = 3 x haptic-device force
K_RANGE = (150.0, 1000.0)  # N/m: seed 001 eq. 4's [k_min, k_max] (a WAM-like range)
REPLAY_ROT_STIFFNESS = 30.0
PREGRASP = 0.05  # m behind the grasp point, where the person lines the fork up
_Z = np.array([0.0, 0.0, 1.0])
_HINGE = np.array([DOOR_X + DOOR_T / 2, HINGE_Y, 0.0])


@dataclass(frozen=True)
class DoorTeacherParams:
    """Nominal behaviour of the person (m/s, N, N/s, s, deg)."""

    approach_speed: float = 0.05
    press_rate: float = 60.0  # kinesthetic push build-up (N/s)
    max_push: float = 50.0
    forward_share: float = 0.3  # forward part of the downward push (seed 001 Fig. 13's f_1/f_3 correlation)
    open_speed: float = 0.08  # along the door's arc
    open_push: float = 8.0
    keep_down_deg: float = 4.0  # the bar is held down until the door has opened this far
    haptic_rate: float = 20.0  # phase 2: device force build-up (N/s at the device)
    haptic_open: float = 4.0  # phase 2: forward device force while opening (N)
    haptic_lag: float = 0.08  # s
    lever_speed: float = 50.0  # deg/s turning the lever down
    lever_return: float = 60.0  # deg/s letting it back up
    lever_push: float = 8.0  # the push the person anticipates along the lever's arc (N)
    lever_gain: float = 100.0  # and how fast they push harder while the lever lags their intent (N/(rad s))
    hold_time: float = 0.3
    hand: HandParams = HandParams()
    variability: Variability = Variability()


@dataclass
class Teaching:
    """A kinesthetic demonstration's TCP positions (T, 3) (m), one row per control step (the orientation is held
    constant, as in seed 001's experiments)."""

    pos: np.ndarray


@dataclass
class Profile:
    """Seed 001's positional profile, sampled at the control rate: attractor path, eq. 4 stiffness V diag(D) V^T."""

    pos: np.ndarray  # (T, 3) m
    stiffness: np.ndarray  # (T, 3) N/m, the eigenvalues D
    frame: np.ndarray  # (T, 4) quaternions of the eigenvectors V


class _Person:
    """Per-episode variability of one demonstrator, drawn from the episode seed."""

    def __init__(self, rng: np.random.Generator, params: DoorTeacherParams, n: int, dt: float) -> None:
        var = params.variability
        self.speed = max(0.5, 1.0 + rng.normal(0.0, var.speed))
        self.level = 1.0 + rng.normal(0.0, var.force_level)
        self.profile = speed_profile(rng, n, dt, var)
        self.wander = np.column_stack([smooth_noise(rng, n, dt, var.path_noise, 0.8) for _ in range(3)])
        self.push_noise = smooth_noise(rng, n, dt, var.force_noise, 0.3)


def _approach_goal(goal: np.ndarray, grasp: np.ndarray, lined_up: bool, step: float) -> tuple[np.ndarray, bool]:
    """Move the hand's goal by ``step`` (m) toward the pre-grasp point, then (once there) onto the grasp point."""
    aim = grasp if lined_up else grasp - [PREGRASP, 0.0, 0.0]
    d = aim - goal
    n = float(np.linalg.norm(d))
    return (aim, True) if n <= step else (goal + d * (step / n), lined_up)


def _opening_direction(point: np.ndarray) -> np.ndarray:
    """Unit horizontal direction a point on the door moves in as the door opens (about the hinge's -z axis)."""
    r = point - _HINGE
    d = np.array([r[1], -r[0], 0.0])  # (-z) x r
    return d / np.sqrt(d @ d)


def _guide(env: gym.Env, obs: dict, goal, goal_vel, goal_quat, push, params: DoorTeacherParams):
    """One kinesthetic step: the person's hand wrench toward ``goal`` plus ``push`` (N)."""
    w = hand_wrench(
        params.hand,
        obs["tcp_pos"],
        obs["tcp_linvel"],
        obs["tcp_quat"],
        obs["tcp_angvel"],
        goal,
        goal_vel,
        goal_quat,
        push,
    )
    return env.step(w.astype(np.float32))


# -- push bar, phase 1 -----------------------------------------------------------------------------------------
def teach_push_bar(env: gym.Env, seed: int, params: DoorTeacherParams) -> tuple[Teaching, bool]:
    """Phase 1 on a ``control="kinesthetic"`` push-bar env: (the TCP trajectory, whether the door opened)."""
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    task, data, dt = base.task, base.data, base.dt
    n = int(base.max_episode_seconds / dt)
    person = _Person(np.random.default_rng(seed), params, n, dt)
    quat = tool_down_quat()
    goal, lined_up, phase, push_mag, t_phase = obs["tcp_pos"].copy(), False, "approach", 0.0, 0.0
    pos, info = [obs["tcp_pos"].copy()], {}
    for k in range(n):
        grasp = task.grasp_point(data)
        angle, door = task.angles(data)
        fwd = _opening_direction(grasp)
        speed = person.speed * person.profile[k]
        goal_vel, push = np.zeros(3), np.zeros(3)
        if phase == "approach":
            goal, lined_up = _approach_goal(goal, grasp, lined_up, params.approach_speed * speed * dt)
            if lined_up and np.linalg.norm(obs["tcp_pos"] - grasp) < 0.003:
                phase = "press"
        elif phase == "press":
            goal = grasp + person.wander[k]
            push_mag = min(push_mag + params.press_rate * person.level * dt, params.max_push)
            push = push_mag * (params.forward_share * fwd - _Z) + person.push_noise[k] * fwd
            if angle >= PUSH_BAR.stop - 2 * DEG:
                phase, t_phase = "open", k * dt
        else:  # push the door open along its arc, the bar held down until the door is off the latch
            goal_vel = params.open_speed * speed * fwd
            goal = grasp + 0.02 * fwd + person.wander[k]
            down = push_mag if door < params.keep_down_deg * DEG else 3.0
            ramp = min(1.0, (k * dt - t_phase) / 0.3)
            push = params.open_push * person.level * ramp * fwd - down * _Z + person.push_noise[k] * fwd
        obs, _, terminated, truncated, info = _guide(env, obs, goal, goal_vel, quat, push, params)
        pos.append(obs["tcp_pos"].copy())
        if terminated or truncated:
            break
    return Teaching(np.asarray(pos)), bool(info.get("is_success", False))


def position_profile(teachings: list[Teaching], k_range: tuple[float, float] = K_RANGE) -> Profile:
    """Seed 001 sec. 2.1 on the teacher's side: mean path over demonstrations resampled to their mean length, and
    eq. 4 stiffness from the inverse covariance across them (eigenvalues rescaled to ``k_range`` over the profile).

    The per-sample covariance is averaged over +-0.1 s (five demonstrations alone give a noisy estimate) and
    regularised by (1 mm)^2 so a sample where all demonstrations agree gets k_max rather than a singular matrix.
    """
    length = int(round(np.mean([len(t.pos) for t in teachings])))
    u = np.linspace(0.0, 1.0, length)
    demos = np.stack(
        [
            np.column_stack([np.interp(u, np.linspace(0, 1, len(t.pos)), t.pos[:, i]) for i in range(3)])
            for t in teachings
        ]
    )  # (M, T, 3)
    mean = demos.mean(axis=0)
    dev = demos - mean
    cov = np.einsum("mti,mtj->tij", dev, dev) / len(teachings)
    half = max(1, length // 80)
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    cov = np.apply_along_axis(lambda c: np.convolve(np.pad(c, half, mode="edge"), kernel, "valid"), 0, cov)
    lam, vec = np.linalg.eigh(np.linalg.inv(cov + 1e-6 * np.eye(3)))
    lo, hi = lam.min(), lam.max()
    stiffness = k_range[0] + (k_range[1] - k_range[0]) * (lam - lo) / max(hi - lo, 1e-12)
    vec[np.linalg.det(vec) < 0, :, 0] *= -1.0  # proper rotations
    frames = np.empty((length, 4))
    for i, v in enumerate(vec):
        mujoco.mju_mat2Quat(frames[i], v.ravel())
    return Profile(mean, stiffness, frames)


# -- push bar, phase 2 -----------------------------------------------------------------------------------------
def replay_command(profile: Profile, i: int, wrench: np.ndarray) -> np.ndarray:
    """The impedance action replaying sample ``i`` of ``profile`` (held at its end) with a feed-forward ``wrench``."""
    j = min(i, len(profile.pos) - 1)
    return impedance_action(
        ImpedanceCommand(
            pos=profile.pos[j],
            quat=tool_down_quat(),
            stiffness_pos=profile.stiffness[j],
            stiffness_frame=profile.frame[j],
            stiffness_rot=np.full(3, REPLAY_ROT_STIFFNESS),
            wrench=wrench,
        )
    )


def replay_with_haptic_input(
    env: gym.Env, profile: Profile, seed: int, params: DoorTeacherParams, haptic: bool = True
) -> dict:
    """Phase 2 on a ``control="impedance"`` push-bar env: replay ``profile`` (then hold its end) while the person
    adds beta^F x their haptic force (none with ``haptic=False``: the position-only replay). Returns the last info."""
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    task, data, dt = base.task, base.data, base.dt
    n = int(base.max_episode_seconds / dt)
    person = _Person(np.random.default_rng(seed + 5000), params, n, dt)
    device, phase, down = np.zeros(3), "wait", 0.0
    lag = dt / (params.haptic_lag + dt)
    info: dict = {}
    for k in range(n):
        grasp = task.grasp_point(data)
        angle, door = task.angles(data)
        fwd = _opening_direction(grasp)
        if phase == "wait" and np.linalg.norm(obs["tcp_pos"] - grasp) < 0.008:
            phase = "press"
        if phase == "press":
            down = min(down + params.haptic_rate * person.level * dt, params.max_push / BETA_F)
            if angle >= PUSH_BAR.stop - 2 * DEG:
                phase = "open"
        elif phase == "open":
            down = down * (1.0 - dt / 0.2) if door >= params.keep_down_deg * DEG else down
        intent = down * (params.forward_share * fwd - _Z)
        if phase == "open":
            intent = intent + params.haptic_open * person.level * fwd
        intent = intent + person.push_noise[k] / BETA_F * fwd * (phase != "wait")
        device += lag * (intent - device)
        wrench = np.r_[BETA_F * device, 0.0, 0.0, 0.0] if haptic else np.zeros(6)
        obs, _, terminated, truncated, info = env.step(replay_command(profile, k, wrench))
        if terminated or truncated:
            break
    return info


def _push_bar_env(robot: str, env_kwargs: dict | None, control: str) -> gym.Env:
    """A push-bar Door env at :data:`PUSH_BAR_HZ`: ``"kinesthetic"`` (phase 1) or ``"impedance"`` (the replay)."""
    return teacher_env(ENV_ID, env_kwargs, control=control, robot=robot, control_hz=PUSH_BAR_HZ, mechanism="push_bar")


def record_push_bar(
    robot: str,
    episodes: int,
    seed: int,
    env_kwargs: dict | None = None,
    position_demos: int = 5,
    params: DoorTeacherParams | None = None,
) -> Recording:
    """The :mod:`demos.teaching` interface for ``door_push_bar`` (module docstring): ``position_demos`` kinesthetic
    demonstrations, then ``episodes`` recorded force demonstrations during replay."""
    at_least(1, episodes=episodes)
    at_least(2, position_demos=position_demos)
    params = params or DoorTeacherParams()
    kin = _push_bar_env(robot, env_kwargs, "kinesthetic")
    rep = _push_bar_env(robot, env_kwargs, "impedance")

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        teachings = [teach_push_bar(kin, seed + 10000 + j, params)[0] for j in range(position_demos)]
        profile = position_profile(teachings)
        for i in range(episodes):
            yield succeeded(replay_with_haptic_input(recording_env, profile, seed + i, params))

    return recording(rep, demonstrations)


# -- lever handle ----------------------------------------------------------------------------------------------
def record_push_bar_positional(
    robot: str,
    episodes: int,
    seed: int,
    env_kwargs: dict | None = None,
    params: DoorTeacherParams | None = None,
) -> Recording:
    """The :mod:`demos.teaching` interface for ``door_push_bar_positional``: ``episodes`` phase-1 kinesthetic
    demonstrations, demo j with seed ``seed + 10000 + j``: the ones :func:`record_push_bar` with the same seed builds
    its position profile from. A demo succeeds when the person opened the door."""
    at_least(1, episodes=episodes)
    params = params or DoorTeacherParams()
    kin = _push_bar_env(robot, env_kwargs, "kinesthetic")

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        for j in range(episodes):
            yield teach_push_bar(recording_env, seed + 10000 + j, params)[1]

    return recording(kin, demonstrations)


def lever_point(angle: float) -> np.ndarray:
    """The lever's grasp point (m) when turned down by ``angle`` (rad)."""
    r = LEVER_HANDLE.grasp[1] - LEVER_HUB[1]
    return np.asarray(LEVER_HUB) + r * np.array([0.0, np.cos(angle), -np.sin(angle)])


def teach_lever_handle(env: gym.Env, seed: int, params: DoorTeacherParams) -> dict:
    """One simultaneous pose-and-force demonstration on a ``control="kinesthetic"`` lever env; returns the last
    info."""
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    task, data, dt = base.task, base.data, base.dt
    n = int(base.max_episode_seconds / dt)
    person = _Person(np.random.default_rng(seed), params, n, dt)
    down_quat = tool_down_quat()
    target = LEVER_HANDLE.stop - 1.5 * DEG
    goal, lined_up, phase, goal_angle, t_hold = obs["tcp_pos"].copy(), False, "approach", 0.0, 0.0
    extra, info = 0.0, {}
    for k in range(n):
        angle, _ = task.angles(data)
        speed = person.speed * person.profile[k]
        goal_vel, push, quat = np.zeros(3), np.zeros(3), down_quat
        if phase == "approach":
            goal, lined_up = _approach_goal(goal, task.grasp_point(data), lined_up, params.approach_speed * speed * dt)
            if lined_up and np.linalg.norm(obs["tcp_pos"] - goal) < 0.003:
                phase = "press"
        else:
            if phase == "press":
                goal_angle = min(goal_angle + params.lever_speed * DEG * speed * dt, target)
                if angle >= target - 1.0 * DEG:
                    phase, t_hold = "hold", k * dt
            elif phase == "hold" and k * dt - t_hold > params.hold_time:
                phase = "release"
            elif phase == "release":
                goal_angle = max(goal_angle - params.lever_return * DEG * speed * dt, 0.0)
            tangent = np.array([0.0, -np.sin(goal_angle), -np.cos(goal_angle)])
            goal = lever_point(goal_angle) + person.wander[k]
            if phase == "press":
                extra = min(extra + params.lever_gain * max(goal_angle - angle, 0.0) * dt, params.max_push)
            share = goal_angle / target if phase == "release" else 1.0
            push = ((params.lever_push * person.level + extra) * share + person.push_noise[k]) * tangent
            # The lever turns between the tines; the person turns the hand only by the tilt the fork cannot take.
            quat = quat_mul(rotvec_to_quat(np.array([-max(angle - FORK_CLEARANCE, 0.0), 0.0, 0.0])), down_quat)
        obs, _, terminated, truncated, info = _guide(env, obs, goal, goal_vel, quat, push, params)
        if terminated or truncated:
            break
    return info


def record_lever_handle(
    robot: str, episodes: int, seed: int, env_kwargs: dict | None = None, params: DoorTeacherParams | None = None
) -> Recording:
    """The :mod:`demos.teaching` interface for ``door_lever_handle``: ``episodes`` kinesthetic demonstrations at
    100 Hz, episode i seeded ``seed + i``, recorded as they are taught."""
    at_least(1, episodes=episodes)
    params = params or DoorTeacherParams()
    kin = teacher_env(
        ENV_ID, env_kwargs, control="kinesthetic", robot=robot, control_hz=LEVER_HZ, mechanism="lever_handle"
    )

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        for i in range(episodes):
            yield succeeded(teach_lever_handle(recording_env, seed + i, params))

    return recording(kin, demonstrations)
