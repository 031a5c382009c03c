"""The scripted gluing teacher of seed 002: one kinesthetic demonstration through the adaptive admittance controller.

Protocol (seed 002 sec. 3, Fig. 2, sec. 4.1): a person takes the dispenser by hand, moves it through free air to
above the path start, brings it down onto the workpiece, presses with the process force while guiding the tip
along the glue path, and lifts it off. The robot runs the paper's teaching controller
(:class:`force_envs.control.admittance.TeachingController`, seed 002 Fig. 3): CUSUM contact detection (eq. 8), the
surface-normal estimator (eqs. 6-7) and the admittance law (eq. 1) with force-dependent damping (eqs. 9-10) whose
eigen-axes turn to the estimated normal in contact, and a damping boost on impact.

How it is realised here: on the UR10e the operator's hand wrench reaches the admittance through the wrist F/T sensor
together with the contact wrench, and the admittance output goes to the robot's position servo at 500 Hz. Our
F/T sensor sits above the tool and measures only the tool's contact with the workpiece (``obs["wrench_world"]``), so
the teacher adds the person model's hand wrench (:func:`demos.person.hand_wrench`, known to it) to the sensed
contact wrench, both about the tool tip; the admittance turns the sum into a compliant reference pose that the env
tracks in ``control="impedance"`` mode with a stiff servo (:data:`SERVO_STIFFNESS`). The hand wrench is not
applied to the robot physically: against the stiff servo it would only load it, as on the UR. The episode is the
demonstration (nothing is replayed): ``Recording.env`` is the impedance env the teacher drives, at the paper's
500 Hz (:data:`RATE_HZ`).

The person (:mod:`demos.person`): an arm spring-damper toward where they mean the tip to be. In free air they reach
(minimum jerk) to just above the path start and lower the tip at ~1 cm/s until they feel the contact (sensed normal
force above :attr:`GlueTeacherParams.contact_feel`, or above the sensor's noise floor on a noisy sensor). Then their arm
spring acts only in the tangent plane and along the normal they push with their force level of the day times the set
process force (public input) plus smooth noise, built up after a short settle and held by feel with a PI law (as the
polishing worker); they move along the path at a person's uneven speed (``speed_profile``) with lateral wander, slowing
into corners, and correct what they see: they lead their hand ahead of the trailing tip along the path and back toward
the drawn line across it (integral corrections, :attr:`GlueTeacherParams.correction_time`). At the path end they hold,
let the push go and lift the dispenser off (minimum jerk, 40 mm). They see the scene (the teacher reads the path and the
surface normal from ``env.unwrapped.task``, as a person sees the workpiece) and feel force only through the sensor."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from demos.person import HandParams, Variability, force_noise, hand_wrench, smooth_noise, speed_profile, touch_threshold
from demos.teaching import Recording, TeacherInfo, at_least, recording, succeeded, teacher_env
from force_envs.control.admittance import AdmittanceParams, ContactDetector, TeachingController
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.sim.rotations import quat_to_mat
from force_envs.tasks.glue import tool_quat

ENV_ID = "force_envs/Glue-v0"
#: This module's entries of :data:`demos.teachers.TEACHERS` and their place there (:mod:`demos.teaching`).
ORDER = 5
TEACHERS = (
    TeacherInfo(
        "glue",
        "force_envs/glue/teacher-v0",
        ENV_ID,
        1,
        "seed 002 gluing: one kinesthetic demonstration through the adaptive admittance controller",
    ),
)
#: Teaching rate (Hz): seed 002 sec. 5 runs its controller and the UR's at 500 Hz.
RATE_HZ = 500.0
#: The stiff servo that tracks the admittance reference (N/m, N m/rad): 10x the dispenser mount.
SERVO_STIFFNESS = 100000.0
SERVO_ROT_STIFFNESS = 150.0
#: Attempts a person makes at one demonstration before giving up (they repeat one that visibly failed).
ATTEMPTS = 3
#: Env seed offset between attempts at the same demonstration (far from the next demonstrations' seeds).
RETRY_SEED_STRIDE = 100_000


@dataclass(frozen=True)
class GlueTeacherParams:
    """Nominal behaviour of the person teaching the gluing path. Speeds m/s, times s, forces N, lengths m."""

    speed: float = 0.025  # along the path
    transfer_speed: float = 0.04  # free-air move to above the path start
    approach_speed: float = 0.01  # the final descent onto the surface
    hover: float = 0.006  # where the descent starts, above the path start
    contact_feel: float = 0.4  # sensed normal force at which they notice the contact (at least touch_noise_factor
    # standard deviations of the sensor's force noise: below that they cannot tell a touch from what they feel in air)
    touch_noise_factor: float = 4.0
    settle_time: float = 0.3  # they rest on the surface for a moment...
    ramp_time: float = 0.5  # ...then build up the push over this time
    end_hold: float = 0.2  # hold at the path end, then
    unload_time: float = 0.25  # let the push go over this time and
    lift: float = 0.04  # lift the tip this far along the normal
    corner_speed: float = 0.4  # relative speed at a corner of the path...
    corner_zone: float = 0.01  # ...slowing down within this distance of it
    correction_time: float = 0.25  # they aim ahead of where the tip lags, correcting what they see over this time
    force_kp: float = 0.3  # extra push per N of felt force error
    force_ki: float = 2.0  # per N s
    hand: HandParams = HandParams()
    variability: Variability = Variability()
    admittance: AdmittanceParams = field(default_factory=AdmittanceParams)


class MinJerk:
    """A person's point-to-point reach (Flash & Hogan 1985): minimum-jerk from ``start`` to ``end`` (m) with peak
    speed ``speed`` (m/s); calling it at time t (s) gives (position, velocity)."""

    def __init__(self, start: np.ndarray, end: np.ndarray, speed: float) -> None:
        self.start, self.delta = np.array(start, dtype=float), np.asarray(end, dtype=float) - start
        self.duration = max(1.875 * float(np.linalg.norm(self.delta)) / speed, 1e-3)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        x = min(max(t / self.duration, 0.0), 1.0)
        pos = self.start + self.delta * (10 * x**3 - 15 * x**4 + 6 * x**5)
        return pos, self.delta * (30 * x**2 - 60 * x**3 + 30 * x**4) / self.duration


def _corner_factor(arc: np.ndarray, corners: np.ndarray, params: GlueTeacherParams) -> np.ndarray:
    """Relative speed (n,) at arc lengths ``arc`` (m): ``corner_speed`` at a corner, 1 beyond ``corner_zone``."""
    if len(corners) == 0:
        return np.ones_like(arc)
    d = np.abs(arc[:, None] - corners[None, :]).min(axis=1)
    return params.corner_speed + (1.0 - params.corner_speed) * np.clip(d / params.corner_zone, 0.0, 1.0)


def teach(
    env: gym.Env, rng: np.random.Generator, params: GlueTeacherParams, seed: int, trace: list | None = None
) -> dict:
    """One demonstration on a ``control="impedance"`` Glue env; returns the episode's final ``info``.

    ``trace``: if given, one ``(phase, controller in contact, gain-frame damping (3,) N s/m, true normal contact
    force N, normal estimate (3,) or None)`` tuple per step is appended (for tests and plots)."""
    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    task, dt = base.task, base.dt
    var = params.variability
    pts, normals = task.path(n=400)
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    corners = arc[[int(np.argmin(np.linalg.norm(pts - c, axis=1))) for c in task.corners()]]
    slow = _corner_factor(arc, corners, params)
    max_steps = int(round(base.max_episode_seconds / dt))
    speed = params.speed * max(0.5, 1.0 + rng.normal(0.0, var.speed))
    approach_speed = params.approach_speed * max(0.5, 1.0 + rng.normal(0.0, var.speed))
    level = 1.0 + rng.normal(0.0, var.force_level)
    profile = speed_profile(rng, max_steps, dt, var)
    wander = smooth_noise(rng, max_steps, dt, var.path_noise, 0.8)
    push_noise = smooth_noise(rng, max_steps, dt, var.force_noise, 0.3)
    f_set = task.process_force
    tcp_offset = task.tool.tcp[2]

    # The teaching set-up is designed for its sensor (its data sheet's noise: privileged, as a teacher may read):
    # the controller's CUSUM and release (ContactDetector.for_noise), the person's touch threshold. The ideal
    # sensor keeps both defaults, bit for bit.
    noise = force_noise(base)
    contact_feel = touch_threshold(noise, params.contact_feel, params.touch_noise_factor)
    controller = TeachingController(dt, params.admittance, detector=ContactDetector.for_noise(noise))
    controller.reset(obs["tcp_pos"], obs["tcp_quat"])
    goal_quat = tool_quat()
    transfer = MinJerk(obs["tcp_pos"], pts[0] + params.hover * normals[0], params.transfer_speed)
    lift = transfer  # replaced by the lift-off reach at the end of the hold
    goal = obs["tcp_pos"].copy()
    phase, t_phase, s, info = "transfer", 0.0, 0.0, {}
    lead_along, lead_across = 0.0, np.zeros(3)  # the person's visual corrections of their aim (m)
    f_integral = 0.0  # N s
    tangent = (pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0])
    zero3 = np.zeros(3)
    for k in range(max_steps):
        p, v = obs["tcp_pos"], obs["tcp_linvel"]
        normal = task.surface_normal(p[:2])
        f_env = obs["wrench_world"][:3]
        felt = float(f_env @ normal)
        t_phase += dt
        push = 0.0
        if phase == "transfer":
            goal, goal_vel = transfer(t_phase)
            if t_phase >= transfer.duration:
                phase, t_phase = "descend", 0.0
        elif phase == "descend":
            goal_vel = -min(1.0, t_phase / 0.2) * approach_speed * normals[0]
            goal = goal + goal_vel * dt
            if felt > contact_feel:
                phase, t_phase, goal, goal_vel = "press", 0.0, pts[0].copy(), zero3
        elif phase == "press":
            goal_vel = zero3
            ramp = np.clip((t_phase - params.settle_time) / params.ramp_time, 0.0, 1.0)
            push = contact_feel + ramp * (level * f_set + push_noise[k] - contact_feel)
            if ramp >= 1.0:
                phase, t_phase = "glide", 0.0
        elif phase == "glide":
            i = min(int(np.searchsorted(arc, s)), len(arc) - 1)
            tangent = pts[min(i + 1, len(pts) - 1)] - pts[max(i - 1, 0)]
            tangent = tangent / np.linalg.norm(tangent)
            rate = speed * profile[k] * slow[i]
            goal_vel = rate * tangent
            s = min(s + rate * dt, arc[-1])
            goal = pts[i] + wander[k] * np.cross(normals[i], tangent)
            push = level * f_set + push_noise[k]
            if s >= arc[-1]:
                phase, t_phase = "hold", 0.0
        elif phase == "hold":
            goal_vel = zero3
            unload = np.clip((t_phase - params.end_hold) / params.unload_time, 0.0, 1.0)
            push = (1.0 - unload) * (level * f_set + push_noise[k])
            if unload >= 1.0:
                phase, t_phase = "lift", 0.0
                lift = MinJerk(p, pts[-1] + params.lift * normals[-1], params.transfer_speed)
        else:  # lift
            goal, goal_vel = lift(t_phase)
        pressing = phase in ("press", "glide", "hold")
        if pressing:
            # They see the tip trail the goal (friction, damping) and lead their hand ahead of it along the path,
            # and see it off the drawn path and lead it back across: integral corrections of what they see.
            j = int(np.argmin(((pts - p) ** 2).sum(axis=1)))
            off = pts[j] - p
            off -= (off @ normal) * normal
            lead_along = float(np.clip(lead_along + dt / params.correction_time * ((goal - p) @ tangent), -0.02, 0.02))
            lead_across = np.clip(lead_across + dt / params.correction_time * off, -0.01, 0.01)
            # and hold the force they mean on what they feel, with a PI law (as the polishing worker).
            f_error = push - felt
            f_integral = float(np.clip(f_integral + f_error * dt, -3.0, 3.0))
            push += params.force_kp * f_error + params.force_ki * f_integral
        aim = lead_along * tangent + lead_across if pressing else zero3
        w = hand_wrench(params.hand, p, v, obs["tcp_quat"], obs["tcp_angvel"], goal + aim, goal_vel, goal_quat, zero3)
        if pressing:
            # The arm spring acts in the tangent plane; along the normal the person pushes.
            w[:3] -= (w[:3] @ normal) * normal
            w[:3] += -(push + params.hand.damping * float(v @ normal)) * normal
        # Everything acting on the tool, about the tip: the hand's wrench plus the sensed contact wrench.
        lever = quat_to_mat(obs["tcp_quat"])[:, 2] * tcp_offset  # sensor -> TCP (m)
        total = w + np.r_[f_env, obs["wrench_world"][3:] - np.cross(lever, f_env)]
        controller.step(total, v, f_env)
        adm = controller.admittance
        action = impedance_action(
            ImpedanceCommand(
                pos=adm.pos,
                quat=adm.quat,
                stiffness_pos=np.full(3, SERVO_STIFFNESS),
                stiffness_rot=np.full(3, SERVO_ROT_STIFFNESS),
            )
        )
        obs, _, terminated, truncated, info = env.step(action)
        if trace is not None:
            estimate = None if controller.normal is None else controller.normal.copy()
            trace.append((phase, controller.in_contact, adm.damping_pos.copy(), info["contact_force_true"], estimate))
        if terminated or truncated:
            break
    return info


def record(robot: str, episodes: int, seed: int, env_kwargs: dict | None = None) -> Recording:
    """The :mod:`demos.teaching` interface: ``episodes`` single demonstrations (seed 002 teaches from one), episode
    ``i`` with env seed ``seed + i`` and the person's variability drawn from the same seed.

    Seed 002 teaches from one demonstration that worked: a person who sees a gap or a blob in the bead teaches
    again, up to :data:`ATTEMPTS` times, attempt ``k`` with env seed ``seed + i + k *`` :data:`RETRY_SEED_STRIDE`.
    Every attempt is recorded (a robot's log keeps them all; the fit takes the first one the teacher got right,
    :func:`policies.tasks.glue.fit.fit`), so a dataset holds ``episodes`` demonstrations plus the failed attempts.
    On the ideal sensor every first attempt succeeds (50/50), so nothing is repeated there."""
    at_least(1, episodes=episodes)
    params = GlueTeacherParams()
    env = teacher_env(ENV_ID, env_kwargs, robot=robot, control="impedance", control_hz=RATE_HZ)

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        for i in range(episodes):
            for attempt in range(ATTEMPTS):
                s = seed + i + attempt * RETRY_SEED_STRIDE
                ok = succeeded(teach(recording_env, np.random.default_rng(s), params, seed=s))
                yield ok
                if ok:
                    break

    return recording(env, demonstrations)
