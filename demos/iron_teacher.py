"""The scripted ironing teacher of seed 001 secs. 3.1, 3.3: kinesthetic positions, then haptic forces during replay.

Phase 1, positional profile (``control="kinesthetic"``, seed 001 sec. 3.1: "a human demonstrator is holding the arm
of the robot and manually guiding the robot"): :data:`N_POSITION_DEMOS` = 6 demonstrations (seed 001 sec. 3.1: "6
demonstrations were provided for the positional profile"). The person (:mod:`demos.person`) lowers the iron onto
the garment until they feel it touch (F/T > :data:`CONTACT_THRESHOLD`), rests it there a moment, then guides it
along the S with their arm's spring-damper in the horizontal plane, at a person's uneven speed (6 cm/s on average)
and with a lateral wander of 4 mm (std), while only resting a light 3 N on it vertically. So the demonstrations vary
more across the board than in height (seed 001 sec. 3.3.1, Fig. 10's flat covariance ellipsoids): across the 6
demos at equal normalised time the TCP spreads by 8 mm (std) along x and 4 mm along y, and by 0.1 mm in height.
They stop when they have ironed to the end of the S.

Phase 2, force profile (``control="impedance"``, seed 001 sec. 2.2 and Fig. 1 steps 4-5): the robot replays the
positional profile while the person gives the force on a haptic device linked to the robot. Our stand-in for the
learned positional profile (the LfD layer, which demos may not import, fits seed 001 eqs. 1-4 to it) is the mean of
the 6 demonstrations' strokes, resampled on a common normalised time (seed 001 sec. 2.1's time-indexed model
averages them the same way), replayed with a fixed impedance :data:`REPLAY_STIFFNESS` (2000 N/m horizontally to
hold the path against 4 N of friction; 400 N/m vertically so the requested force reaches the garment: seed 001's
F^P is small when the board is at the demonstrated height): down onto the garment at 3 cm/s, 0.4 s at rest, the
mean stroke, then on along its last direction for 1 s and a hold until the episode ends. The person watches the iron and
pushes down 20 N through the device while it moves forward and 5 N while it moves backward (seed 001 sec. 3.3),
blending over +-3 cm/s of forward speed in the turns; seeing the replayed path ahead they anticipate the turns by
0.15 s. The device is seed 001 eq. 5: the person moves the handle toward the displacement that
gives their intended force (first-order lag :data:`HANDLE_TAU`); the device reads f = kPH (x_bar - x_h) - kVH x_h_dot
and the robot receives F^F = beta^F f, beta^F = 3 (sec. 2.2), as the impedance command's feed-forward force (no
force envelope: eq. 7 is for the autonomous reproduction). The person feels nothing back from the robot (the device
is a spring).

Dataset: the phase-2 episodes (``TEACHERS["iron"].paper_episodes`` = 3, seed 001: "3 for the force profile"), each
action the impedance command of the replay plus the person's feed-forward force. Phase 2 episode i uses env seed
``seed + i``; its 6 phase-1 demos are drawn for it from the same seed (person RNG ``[seed + i, j]``, j = 0..5; the
haptic person ``[seed + i, 6]``), so ``--episodes 50`` records 50 force demos, each on its own fresh positional
profile, and recordings repeat bit for bit. The phase-1 demonstrations themselves, which seed 001 eq. 4's stiffness
needs (their spread), are a second dataset: ``record_demos.py --task iron_positional`` (:func:`record_positional`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from demos.person import HandParams, Variability, hand_wrench, smooth_noise, speed_profile
from demos.teaching import Recording, TeacherInfo, at_least, recording, succeeded, teacher_env
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.stepping import step_until_done
from force_envs.tasks.iron import IRON_QUAT, PATH_LENGTH, s_path

ENV_ID = "force_envs/Iron-v0"
#: This module's entries of :data:`demos.teachers.TEACHERS` and their place there (:mod:`demos.teaching`).
ORDER = 4
TEACHERS = (
    TeacherInfo(
        "iron",
        "force_envs/iron/teacher-v0",
        ENV_ID,
        3,
        "seed 001 secs. 3.2-3.3 ironing: 6 kinesthetic positional demos, then force demos during replay",
    ),
    TeacherInfo(
        "iron_positional",
        "force_envs/iron/positional-v0",
        ENV_ID,
        6,
        "seed 001 sec. 3.1 ironing, phase 1 only: the 6 kinesthetic positional demonstrations",
        function="record_positional",
    ),
)
#: Teaching and replay rate (Hz); seed 001 gives none, we use the package's 125 Hz.
RATE_HZ = 125.0
N_POSITION_DEMOS = 6
#: Sensed upward force (N) at which the person takes the iron to be down (the F/T reading of a tool set in motion in
#: the air is up to 0.7 N: the compensation leaves out inertia).
CONTACT_THRESHOLD = 1.0
#: Replay impedance (N/m along world x, y, z; N m/rad).
REPLAY_STIFFNESS = (2000.0, 2000.0, 400.0)
REPLAY_ROT_STIFFNESS = 60.0
#: Seed 001 sec. 2.2: haptic device gains of eq. 5 (N/m, N s/m) and the force scaling beta^F.
HAPTIC_KP, HAPTIC_KV, BETA_F = 150.0, 2.0, 3.0
HANDLE_TAU = 0.08  # s: how quickly the person's hand sets the handle where they mean
#: The person's teaching episodes may run this long (s); the task's own limit applies to the replay.
TEACH_SECONDS = 20.0
_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class IronTeacherParams:
    """Nominal behaviour of the ironing person. Speeds m/s, forces N (at the robot), times s."""

    speed: float = 0.06
    approach_speed: float = 0.03
    settle_time: float = 0.3  # phase 1: rest the iron a moment before moving off
    rest_force: float = 3.0  # phase 1: the light push that keeps the iron on the cloth
    overrun: float = 0.015  # m past the end of the S: a person irons a little beyond the mark
    forward_force: float = 20.0  # phase 2: pushing while the tip moves forward
    backward_force: float = 5.0  # and while it moves backward
    blend_speed: float = 0.03  # m/s along the tip over which the push blends between the two
    anticipation: float = 0.15  # s: the person eases off / bears down this much before the replay turns
    ramp_time: float = 0.3  # s: phase 1, the lowering speeds up over this; phase 2, the push builds up over it
    hold_time: float = 0.4  # phase 2: the replay rests this long on the garment before the stroke
    lateral_wander: float = 0.004  # m (std) across the path, correlation time 0.8 s
    hand: HandParams = HandParams()
    variability: Variability = Variability(speed=0.1, hesitation=0.2, force_level=0.08, force_noise=0.5)


@dataclass
class Stroke:
    """What one phase-1 demonstration produced: the TCP positions (m) at ``RATE_HZ`` from the moment the person
    moved off along the S to the end."""

    pos: np.ndarray


def teach(env: gym.Env, rng: np.random.Generator, params: IronTeacherParams, seed: int) -> Stroke:
    """Phase 1 on a ``control="kinesthetic"`` Iron env: set the iron down, guide it along the S by hand."""
    obs, _ = env.reset(seed=seed)
    dt = env.unwrapped.dt
    var = params.variability
    speed = params.speed * max(0.5, 1.0 + rng.normal(0.0, var.speed))
    rest = params.rest_force * max(0.3, 1.0 + rng.normal(0.0, 3 * var.force_level))
    max_steps = int(TEACH_SECONDS / dt)
    profile = speed_profile(rng, max_steps, dt, var)
    wander = smooth_noise(rng, max_steps, dt, params.lateral_wander, 0.8)
    end = PATH_LENGTH + params.overrun
    s, touching, t_touch, moved_at = 0.0, False, 0.0, None
    approach = obs["tcp_pos"].copy()
    stroke: list[np.ndarray] = []
    for k in range(max_steps):
        f_up = float(obs["wrench_world"][2])  # the garment pushes the iron up
        if not touching and f_up > CONTACT_THRESHOLD:
            touching, t_touch = True, k * dt
        if touching:
            moving = k * dt - t_touch > params.settle_time
            if moving and moved_at is None:
                moved_at = k
            v = speed * profile[k] * moving
            s = min(s + v * dt, end)
            goal, goal_vel = _guide_point(s, wander[k], v)
        else:  # lowering it, starting smoothly
            v_down = params.approach_speed * min(1.0, (k + 1) * dt / params.ramp_time)
            approach = approach - v_down * dt * _Z
            goal, goal_vel = approach, -v_down * _Z
        p, vel = obs["tcp_pos"], obs["tcp_linvel"]
        w = hand_wrench(params.hand, p, vel, obs["tcp_quat"], obs["tcp_angvel"], goal, goal_vel, IRON_QUAT, np.zeros(3))
        if touching:  # vertically the person only rests the iron on the cloth (damped by their arm)
            w[2] = -rest - params.hand.damping * vel[2]
        obs, _, terminated, truncated, _ = env.step(w.astype(np.float32))
        if moved_at is not None:
            stroke.append(obs["tcp_pos"].copy())
        if terminated or truncated or s >= end:
            break
    return Stroke(np.asarray(stroke))


def _guide_point(s: float, wander: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """The person's goal on the S at arc length ``s`` (m; past the end along the last tangent), ``wander`` (m) to
    the left of it, and its velocity at ``speed`` (m/s); at the garment height the iron rests at (z unused)."""
    xy, tangent = s_path(np.array(s))
    xy = xy + max(s - PATH_LENGTH, 0.0) * tangent + wander * np.array([-tangent[1], tangent[0]])
    return np.r_[xy, 0.0], np.r_[speed * tangent, 0.0]


def mean_stroke(strokes: list[Stroke]) -> np.ndarray:
    """The strokes resampled onto a common normalised time (their mean length) and averaged: (T, 3) (m)."""
    n = int(round(np.mean([len(st.pos) for st in strokes])))
    u = np.linspace(0.0, 1.0, n)
    resampled = [
        np.column_stack([np.interp(u, np.linspace(0.0, 1.0, len(st.pos)), st.pos[:, j]) for j in range(3)])
        for st in strokes
    ]
    return np.mean(resampled, axis=0)


def haptic_force(
    rng: np.random.Generator, params: IronTeacherParams, velocity: np.ndarray, pressing: np.ndarray, dt: float
) -> np.ndarray:
    """The feed-forward force F^F = beta^F f (T, 3) (N, world) from the person on the haptic device (eq. 5).

    Args:
        velocity: the replay's planned TCP velocity (T, 3) (m/s) the person sees ahead.
        pressing: (T,) 0 before the iron is down, ramping to 1 (the person starts pushing once it rests).
    """
    var = params.variability
    n = len(velocity)
    level = 1.0 + rng.normal(0.0, var.force_level)
    ahead = np.minimum(np.arange(n) + int(round(params.anticipation / dt)), n - 1)
    blend = np.clip(0.5 + 0.5 * velocity[ahead, 0] / params.blend_speed, 0.0, 1.0)  # the iron's tip is along +x
    push = level * (params.backward_force + (params.forward_force - params.backward_force) * blend)
    intent = np.zeros((n, 3))  # intended robot force (N): down, with a little unintended sideways push
    intent[:, 2] = -(push + smooth_noise(rng, n, dt, var.force_noise, 0.3))
    intent[:, :2] = smooth_noise(rng, 2 * n, dt, 0.1 * var.force_noise, 0.3).reshape(2, n).T
    intent *= pressing[:, None]
    # Eq. 5: the handle sits displaced by f / kPH; the person's hand gets it there with a lag.
    goal = intent / (BETA_F * HAPTIC_KP)
    offset, rate = np.zeros((n, 3)), np.zeros((n, 3))
    a = dt / HANDLE_TAU
    for k in range(1, n):
        offset[k] = offset[k - 1] + a * (goal[k] - offset[k - 1])
        rate[k] = (offset[k] - offset[k - 1]) / dt
    return BETA_F * (HAPTIC_KP * offset - HAPTIC_KV * rate)


def replay_plan(start: np.ndarray, stroke: np.ndarray, params: IronTeacherParams, dt: float):
    """(targets (T, 3), planned velocities (T, 3), pressing weight (T,)) for phase 2: down onto the garment at the
    stroke's first point at the approach speed, rest ``hold_time``, the mean stroke, then on along its last
    direction for 1 s (the stroke's end lags the person's overrun)."""
    drop = stroke[0] - start
    n_down = max(int(np.linalg.norm(drop) / (params.approach_speed * dt)), 1)
    down = start + np.outer(np.arange(1, n_down + 1) / n_down, drop)
    hold = np.repeat(stroke[:1], int(params.hold_time / dt), axis=0)
    tail_vel = (stroke[-1] - stroke[-6]) / (5 * dt)
    tail = stroke[-1] + np.outer(np.arange(1, int(1.0 / dt) + 1) * dt, tail_vel)
    targets = np.concatenate([down, hold, stroke, tail])
    velocity = np.gradient(targets, dt, axis=0)
    pressing = np.zeros(len(targets))
    ramp = np.arange(len(targets) - n_down) * dt / params.ramp_time
    pressing[n_down:] = np.clip(ramp, 0.0, 1.0)
    return targets, velocity, pressing


def replay_actions(targets: np.ndarray, force: np.ndarray) -> np.ndarray:
    """Impedance actions (T, 24): the replay target with :data:`REPLAY_STIFFNESS` plus the feed-forward force."""
    return np.asarray(
        [
            impedance_action(
                ImpedanceCommand(
                    pos=p,
                    quat=IRON_QUAT,
                    stiffness_pos=np.asarray(REPLAY_STIFFNESS),
                    stiffness_rot=np.full(3, REPLAY_ROT_STIFFNESS),
                    wrench=np.r_[f, 0.0, 0.0, 0.0],
                )
            )
            for p, f in zip(targets, force, strict=True)
        ],
        dtype=np.float32,
    )


def _make(robot: str, env_kwargs: dict | None, control: str) -> gym.Env:
    """An Iron env at :data:`RATE_HZ`: ``"kinesthetic"`` (phase 1, up to :data:`TEACH_SECONDS`) or ``"impedance"``."""
    teaching = {"max_episode_seconds": TEACH_SECONDS} if control == "kinesthetic" else {}
    return teacher_env(ENV_ID, {**(env_kwargs or {}), **teaching}, control=control, robot=robot, control_hz=RATE_HZ)


def record(
    robot: str,
    episodes: int,
    seed: int,
    env_kwargs: dict | None = None,
    params: IronTeacherParams | None = None,
) -> Recording:
    """The :mod:`demos.teaching` interface: ``episodes`` phase-2 (force) demonstrations, each replaying the mean of
    its own 6 phase-1 (positional) demonstrations (see the module docstring for seeds)."""
    at_least(1, episodes=episodes)
    params = params or IronTeacherParams()
    kin = _make(robot, env_kwargs, "kinesthetic")
    rep = _make(robot, env_kwargs, "impedance")

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        for i in range(episodes):
            s = seed + i
            strokes = [teach(kin, np.random.default_rng([s, j]), params, seed=s) for j in range(N_POSITION_DEMOS)]
            obs, _ = recording_env.reset(seed=s)
            dt = recording_env.unwrapped.dt
            targets, velocity, pressing = replay_plan(obs["tcp_pos"], mean_stroke(strokes), params, dt)
            force = haptic_force(np.random.default_rng([s, N_POSITION_DEMOS]), params, velocity, pressing, dt)
            actions = replay_actions(targets, force)
            hold = itertools.chain(actions, itertools.repeat(actions[-1]))  # hold the last command until the end
            yield succeeded(step_until_done(recording_env, hold)[1])

    return recording(rep, demonstrations)


def record_positional(
    robot: str,
    episodes: int,
    seed: int,
    env_kwargs: dict | None = None,
    params: IronTeacherParams | None = None,
) -> Recording:
    """The :mod:`demos.teaching` interface for ``iron_positional``: ``episodes`` phase-1 (kinesthetic positional)
    demonstrations, demo j with env seed ``seed`` and person RNG ``[seed, j]``, so the 6 of the paper's protocol are
    the ones :func:`record`'s episode 0 replays. A demo succeeds when it ironed the S to its end (the task's
    ``progress`` >= 0.95; it presses only 3 N, so the garment is not pressed)."""
    at_least(1, episodes=episodes)
    params = params or IronTeacherParams()
    kin = _make(robot, env_kwargs, "kinesthetic")

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        for j in range(episodes):
            teach(recording_env, np.random.default_rng([seed, j]), params, seed=seed)
            yield recording_env.unwrapped.task.episode_metrics()["progress"] >= 0.95

    return recording(kin, demonstrations)
