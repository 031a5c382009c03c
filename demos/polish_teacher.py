"""The scripted polishing teacher of seed 000 sec. 4.1.1: kinesthetic teaching, then replay and record.

Phase 1, teaching (``control="kinesthetic"``): a person guides the polishing head along the path by hand
(:mod:`demos.person`: a spring-damper toward the point they mean to reach, moving at a person's uneven speed with a
little lateral wander) while pushing along the surface normal with the force they know the surface needs, F*(x)
times their force level of the day. They regulate that push on what they feel with a PI law, the force-unit analogue
of seed 000 eq. 11c (the paper's robot turns the force error into a normal velocity through K_p^D, K_i^D; our
compliant robot is driven by the hand wrench directly, so the PI acts on the push). The teacher may read
privileged state (where the path is, F*) as a person sees the workpiece; it feels force only through the sensor.

Phase 2, replay (``control="impedance"``): "the robot replays previous movement trajectory without human guidance"
with a stiff position servo (:data:`REPLAY_STIFFNESS`) and the recorder logs position, velocity and the sensed
normal force at 125 Hz (seed 000 Fig. 8b). The replay episode is the demonstration.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from demos.person import HandParams, Variability, force_noise, hand_wrench, smooth_noise, speed_profile, touch_threshold
from demos.teaching import Recording, TeacherInfo, at_least, recording, succeeded, teacher_env
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.sim.rotations import quat_to_mat
from force_envs.stepping import step_until_done
from force_envs.tasks.polish import sensed_normal_force, tool_quat

ENV_ID = "force_envs/Polish-v0"
#: This module's entries of :data:`demos.teachers.TEACHERS` and their place there (:mod:`demos.teaching`).
ORDER = 0
TEACHERS = (
    TeacherInfo(
        "polish",
        "force_envs/polish/teacher-v0",
        ENV_ID,
        5,
        "seed 000 sec. 4.1 polishing: kinesthetic teaching, replay recorded (episodes = demos per path)",
    ),
)
#: Teaching and replay rate (Hz): seed 000 records at 125 Hz.
RATE_HZ = 125.0
#: Stiffness (N/m, N m/rad) of the replay servo: stiff, like the UR's position control in the paper. In series with
#: the 2000 N/m pad, 50 kN/m replays a taught stroke 0.43 N (4 %) softer than taught, rms 0.44 N; 200 kN/m pressed
#: 0.47 N harder with rms 0.79 N (measured on the Jaco, path 10 deg, seed 6), so the stiffer servo is not better.
REPLAY_STIFFNESS = 50000.0
REPLAY_ROT_STIFFNESS = 60.0
#: N: the sensed normal force the person feels as "touching", and the standard deviations of the sensor's force
#: noise it keeps above (below that they cannot tell a touch from what they feel in the air; Glue's person alike).
CONTACT_THRESHOLD, TOUCH_NOISE_FACTOR = 0.5, 4.0
_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PolishTeacherParams:
    """Nominal behaviour of the polishing worker. Speeds m/s, gains per N of force error."""

    speed: float = 0.03
    approach_speed: float = 0.02
    settle_time: float = 0.4  # s: a person presses for a moment before sliding off
    ramp_time: float = 0.15  # s: and builds up the push over this time
    force_kp: float = 0.3  # extra push per N of error
    force_ki: float = 2.0  # per N s
    hand: HandParams = HandParams()
    variability: Variability = Variability()


@dataclass
class Teaching:
    """What phase 1 produced: the TCP trajectory (positions m, quaternions) at ``RATE_HZ``."""

    pos: np.ndarray
    quat: np.ndarray


def teach(
    env: gym.Env, rng: np.random.Generator, params: PolishTeacherParams, seed: int, path_angle: float
) -> Teaching:
    """Phase 1 on a ``control="kinesthetic"`` Polish env: guide the head along the path by hand."""
    obs, _ = env.reset(seed=seed, options={"path_angle": path_angle})
    task = env.unwrapped.task
    dt = env.unwrapped.dt
    var = params.variability
    pts, normals = task.path(path_angle, n=400)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    arc = np.r_[0.0, np.cumsum(seg)]
    speed = params.speed * max(0.5, 1.0 + rng.normal(0.0, var.speed))
    level = 1.0 + rng.normal(0.0, var.force_level)
    max_steps = int(env.unwrapped.max_episode_seconds / dt)
    profile = speed_profile(rng, max_steps, dt, var)
    wander = smooth_noise(rng, max_steps, dt, var.path_noise, 0.8)
    push_noise = smooth_noise(rng, max_steps, dt, var.force_noise, 0.3)
    direction = pts[-1] - pts[0]

    contact_threshold = touch_threshold(force_noise(env), CONTACT_THRESHOLD, TOUCH_NOISE_FACTOR)  # above its noise
    # The pad is a sphere: to touch the surface at p the TCP (the sphere's lowest point) sits at p + r (n - z).
    radius = task.pad_radius
    s, integral, touching, t_touch = 0.0, 0.0, False, 0.0
    approach = obs["tcp_pos"].copy()  # the env starts the TCP above the path start
    traj_pos, traj_quat = [obs["tcp_pos"].copy()], [obs["tcp_quat"].copy()]
    for k in range(max_steps):
        i = min(int(np.searchsorted(arc, s)), len(arc) - 1)
        normal = normals[i]
        lateral = np.cross(normal, direction / np.linalg.norm(direction))
        f_n = sensed_normal_force(obs["wrench_world"], normal)
        if not touching and f_n > contact_threshold:
            touching, t_touch = True, k * dt
        if touching:
            since = k * dt - t_touch
            tangent = pts[min(i + 1, len(pts) - 1)] - pts[max(i - 1, 0)]
            tangent /= np.linalg.norm(tangent)
            moving = since > params.settle_time
            goal_vel = speed * profile[k] * tangent * moving
            s = min(s + speed * profile[k] * dt * moving, arc[-1])
            goal = pts[i] + wander[k] * lateral + radius * (normal - _Z)
            ramp = min(1.0, since / params.ramp_time)
            # The force the person means at the point the pad is touching now (they see the tool).
            f_goal = ramp * (level * float(task.force_target(obs["tcp_pos"][:2])) + push_noise[k])
            err = f_goal - f_n
            integral = float(np.clip(integral + err * dt, -5.0, 5.0))
            push_mag = f_goal + params.force_kp * err + params.force_ki * integral
        else:
            approach = approach - params.approach_speed * dt * normal
            goal, goal_vel, push_mag = approach, -params.approach_speed * normal, 0.0
        goal_quat = tool_quat(normal)
        # The person's arm spring acts in the tangent plane; along the normal they push.
        p, v = obs["tcp_pos"], obs["tcp_linvel"]
        w = hand_wrench(params.hand, p, v, obs["tcp_quat"], obs["tcp_angvel"], goal, goal_vel, goal_quat, np.zeros(3))
        if touching:
            w[:3] -= np.dot(w[:3], normal) * normal
            w[:3] += -push_mag * normal - params.hand.damping * np.dot(v, normal) * normal
        obs, _, terminated, truncated, _ = env.step(w.astype(np.float32))
        traj_pos.append(obs["tcp_pos"].copy())
        traj_quat.append(obs["tcp_quat"].copy())
        if terminated or truncated:
            break
    return Teaching(np.asarray(traj_pos), np.asarray(traj_quat))


def replay_actions(teaching: Teaching, hold_steps: int = 190, overrun: float = 0.004) -> np.ndarray:
    """Phase 2 actions (T + hold_steps, 24) for a ``control="impedance"`` env: a stiff servo along the taught
    trajectory, then ``overrun`` (m) further along its last direction and a hold (1.5 s at 125 Hz): the person's
    stroke ends a little past the path end, which the replay's contact point lags by about a millimetre."""
    actions = [
        impedance_action(
            ImpedanceCommand(
                pos=p,
                quat=q,
                stiffness_pos=np.full(3, REPLAY_STIFFNESS),
                stiffness_rot=np.full(3, REPLAY_ROT_STIFFNESS),
                damping_ratio=1.0,
            )
        )
        for p, q in zip(teaching.pos[1:], teaching.quat[1:], strict=True)
    ]
    direction = teaching.pos[-1] - teaching.pos[-30]
    tool_z = quat_to_mat(teaching.quat[-1])[:, 2]
    direction -= np.dot(direction, tool_z) * tool_z
    end = impedance_action(
        ImpedanceCommand(
            pos=teaching.pos[-1] + overrun * direction / max(np.linalg.norm(direction), 1e-9),
            quat=teaching.quat[-1],
            stiffness_pos=np.full(3, REPLAY_STIFFNESS),
            stiffness_rot=np.full(3, REPLAY_ROT_STIFFNESS),
        )
    )
    return np.asarray(actions + [end] * hold_steps, dtype=np.float32)


def record(robot: str, episodes: int, seed: int, env_kwargs: dict | None = None, paths: int = 18) -> Recording:
    """The :mod:`demos.teaching` interface: ``episodes`` demos on each of ``paths`` paths spread evenly over 360
    degrees from 0 (seed 000: 36 paths x 5 demos)."""
    at_least(1, paths=paths, episodes=episodes)
    return record_polish_demos(robot, list(np.arange(paths) * 360.0 / paths), episodes, seed, env_kwargs=env_kwargs)


def record_polish_demos(
    robot: str,
    path_angles: list[float],
    demos_per_path: int,
    seed: int,
    params: PolishTeacherParams | None = None,
    env_kwargs: dict | None = None,
) -> Recording:
    """(episode runner for :func:`demos.recorder.write_dataset`, the replay env it records, per-demo success).

    Demo j of path a uses env seed ``seed + 1000 * a_index + j`` and the teacher's variability from the same seed.
    """
    params = params or PolishTeacherParams()
    kin = teacher_env(ENV_ID, env_kwargs, control="kinesthetic", robot=robot, control_hz=RATE_HZ)
    rep = teacher_env(ENV_ID, env_kwargs, control="impedance", robot=robot, control_hz=RATE_HZ)

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        for ai, angle in enumerate(path_angles):
            for j in range(demos_per_path):
                s = seed + 1000 * ai + j
                taught = teach(kin, np.random.default_rng(s), params, seed=s, path_angle=angle)
                recording_env.reset(seed=s, options={"path_angle": angle})
                yield succeeded(step_until_done(recording_env, replay_actions(taught))[1])

    return recording(rep, demonstrations)
