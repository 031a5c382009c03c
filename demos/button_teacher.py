"""The scripted button-pushing teacher of seed 003 sec. IV-B: simultaneous kinesthetic pose and force demonstrations.

Seed 003 sec. IV: "a human instructor grabbed the flange of the robot and moved the robot [...] The demonstrations
were provided in gravity compensation mode [...] The tool pose was recorded using joint encoders and contact forces
were recorded using the F/T sensor", at 100 Hz (the KUKA FRI rate). So one kinesthetic episode
(``control="kinesthetic"``, the action is the hand wrench of :func:`demos.person.hand_wrench`) is one
demonstration; the paper's training set has D = 4 (:data:`demos.teachers.TEACHERS` ``paper_episodes``).

The person (phases of :class:`Phase`):

1. *approach*: guides the pen from the start pose to a point ``hover`` above the button at their uneven speed
   (:func:`demos.person.speed_profile`), then lowers it slowly until they feel the touch (sensed force along the
   pressing axis above ``contact_threshold``). They see the button, so they go to where it is: with
   ``button_offset`` they meet it 2 cm earlier or later (seed 003 Conditions 4a/4b);
2. *press*: keep the tip on the cap centre (arm spring in the panel plane) and push down harder and harder
   (``push_rate`` N/s) until they feel the click, the sudden give of the snap: the sensed force drops below
   ``click_drop`` of its peak. A reaction time later they stop increasing the push and hold it for ``hold_time``
   (seed 003 Fig. 8: pushing from 4 s to 6 s);
3. *release*: let the push go over ``release_time`` s, following the cap back up;
4. *retract*: lift the pen to ``retract_height`` above the cap and stay there (the episode ends on success).

Person-like variability per demonstration (speeds, push rate, reaction and hold times, lateral aim, push noise)
comes from an RNG seeded by the episode seed, so recordings repeat bit for bit. The teacher reads where the button
is (privileged scene state, as a person sees it) and feels force only through the F/T observation.
"""

from __future__ import annotations

import enum
from collections.abc import Iterator
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from demos.person import HandParams, Variability, hand_wrench, smooth_noise, speed_profile
from demos.teaching import Recording, TeacherInfo, at_least, recording, succeeded, teacher_env
from force_envs.stepping import step_until_done
from force_envs.tasks.button import TOOL_QUAT

ENV_ID = "force_envs/Button-v0"
#: This module's entries of :data:`demos.teachers.TEACHERS` and their place there (:mod:`demos.teaching`).
ORDER = 2
TEACHERS = (
    TeacherInfo(
        "button",
        "force_envs/button/teacher-v0",
        ENV_ID,
        4,
        "seed 003 sec. IV-B push button: simultaneous kinesthetic pose and force demonstrations",
    ),
)
#: Seed 003 sec. IV: the FRI loop and the recording ran at 100 Hz.
RATE_HZ = 100.0
_DOWN = np.array([0.0, 0.0, -1.0])


class Phase(enum.IntEnum):
    APPROACH = 0
    PRESS = 1
    RELEASE = 2
    RETRACT = 3


@dataclass(frozen=True)
class ButtonTeacherParams:
    """Nominal behaviour of the person. Speeds m/s, forces N, times s, lengths m."""

    approach_speed: float = 0.03
    descend_speed: float = 0.012
    hover: float = 0.015  # above the cap top, where the slow descent starts
    contact_threshold: float = 1.0
    push_rate: float = 25.0  # N/s while pressing toward the click
    push_max: float = 40.0  # a person does not push harder than this on a button
    click_drop: float = 0.75  # click felt when the sensed force falls below this fraction of its peak
    click_min_force: float = 8.0  # ... and that peak was at least this (not a touch transient)
    reaction_time: float = 0.2
    hold_time: float = 0.8
    release_time: float = 0.3
    retract_height: float = 0.06
    retract_speed: float = 0.04
    aim_noise: float = 0.0015  # std (m) of where on the cap they aim
    hand: HandParams = HandParams()
    #: A short, practised reach: steadier than the person model's default (which gave +-0.7 s in click time).
    variability: Variability = Variability(speed=0.1, hesitation=0.25)


@dataclass
class _Person:
    """This demonstration's draws (from the episode seed) and the person's state while it runs."""

    speed: float
    push_rate: float
    reaction: float
    hold: float
    aim: np.ndarray
    profile: np.ndarray
    wander: np.ndarray
    push_noise: np.ndarray
    phase: Phase = Phase.APPROACH
    s: float = 0.0  # arc length travelled along the approach path (m)
    goal: np.ndarray | None = None
    push: float = 0.0
    peak: float = 0.0
    t_phase: float = 0.0  # when the current phase began (s)
    clicked_at: float = float("nan")  # when they felt the click (s)


def _draw(rng: np.random.Generator, params: ButtonTeacherParams, n: int, dt: float) -> _Person:
    var = params.variability
    return _Person(
        speed=params.approach_speed * max(0.5, 1.0 + rng.normal(0.0, var.speed)),
        push_rate=params.push_rate * max(0.5, 1.0 + rng.normal(0.0, var.speed)),
        reaction=params.reaction_time * max(0.5, 1.0 + rng.normal(0.0, 0.2)),
        hold=params.hold_time * max(0.5, 1.0 + rng.normal(0.0, 0.2)),
        aim=np.r_[rng.normal(0.0, params.aim_noise, 2), 0.0],
        profile=speed_profile(rng, n, dt, var),
        wander=smooth_noise(rng, n, dt, var.path_noise, 0.8),
        push_noise=smooth_noise(rng, n, dt, var.force_noise, 0.3),
    )


def demonstrate(
    env: gym.Env, seed: int, params: ButtonTeacherParams | None = None, options: dict | None = None
) -> dict:
    """One kinesthetic demonstration on a ``control="kinesthetic"`` Button env, reset with ``seed`` and ``options``
    (e.g. a ``"reference"`` to measure it against); the person's draws come from ``seed`` too. Returns the final
    ``info`` (with the episode metrics)."""
    params = params or ButtonTeacherParams()
    obs, info = env.reset(seed=seed, options=options)
    base = env.unwrapped
    dt = base.dt
    n = int(round(base.max_episode_seconds / dt))
    person = _draw(np.random.default_rng(seed), params, n, dt)
    cap = base.task.cap_top + person.aim  # they see where the button is
    start = obs["tcp_pos"].copy()
    hover = cap + np.array([0.0, 0.0, params.hover])
    person.goal = start.copy()
    _, info, _ = step_until_done(env, lambda k, o: _act(params, person, o, k, dt, start, hover, cap), obs)
    return info


def _act(
    params: ButtonTeacherParams,
    p: _Person,
    obs: dict,
    k: int,
    dt: float,
    start: np.ndarray,
    hover: np.ndarray,
    cap: np.ndarray,
) -> np.ndarray:
    """The person's hand wrench (6,) at step ``k`` (control period ``dt`` s), advancing their phase on what they
    see and feel."""
    t = k * dt
    f_press = float(obs["wrench_world"][2])  # the cap pushes the pen up
    pos, vel = obs["tcp_pos"], obs["tcp_linvel"]
    hand = params.hand
    goal_vel = np.zeros(3)
    pushing = 0.0
    if p.phase == Phase.APPROACH:
        leg = hover - start
        length = float(np.linalg.norm(leg))
        step = p.speed * p.profile[k] * dt
        if p.s < length:
            p.s = min(p.s + step, length)
            p.goal = start + leg * (p.s / length)
            goal_vel = leg / length * p.speed * p.profile[k]
        else:  # the slow last centimetres down onto the cap
            p.goal = p.goal + params.descend_speed * dt * _DOWN
            goal_vel = params.descend_speed * _DOWN
        lateral = np.array([0.0, p.wander[k], 0.0])
        if f_press > params.contact_threshold:
            p.phase, p.t_phase = Phase.PRESS, t
        goal = p.goal + lateral
    elif p.phase == Phase.PRESS:
        since_click = t - p.clicked_at
        if not since_click >= p.reaction:  # NaN (no click yet) compares False: keep pushing harder
            p.push = min(p.push + p.push_rate * dt, params.push_max)
        p.peak = max(p.peak, f_press)
        if np.isnan(p.clicked_at) and p.peak >= params.click_min_force and f_press < params.click_drop * p.peak:
            p.clicked_at = t
        if since_click >= p.reaction + p.hold:
            p.phase, p.t_phase = Phase.RELEASE, t
        goal, pushing = cap, p.push
    elif p.phase == Phase.RELEASE:
        frac = 1.0 - (t - p.t_phase) / params.release_time
        pushing = p.push * max(frac, 0.0)
        goal = cap
        if frac <= 0.0:
            p.phase, p.t_phase = Phase.RETRACT, t
            p.goal = np.array([cap[0], cap[1], pos[2]])
    else:
        top = cap[2] + params.retract_height
        p.goal = p.goal.copy()
        if p.goal[2] < top:
            p.goal[2] = min(p.goal[2] + params.retract_speed * dt, top)
            goal_vel = -params.retract_speed * _DOWN
        goal = p.goal
    w = hand_wrench(hand, pos, vel, obs["tcp_quat"], obs["tcp_angvel"], goal, goal_vel, TOOL_QUAT, np.zeros(3))
    if p.phase in (Phase.PRESS, Phase.RELEASE):
        # In contact the person's arm spring acts in the panel plane; along the pressing axis they push.
        w[2] = -(pushing + p.push_noise[k] * (pushing > 0)) - hand.damping * vel[2]
    return w.astype(np.float32)


def record(
    robot: str, episodes: int, seed: int, env_kwargs: dict | None = None, params: ButtonTeacherParams | None = None
) -> Recording:
    """The :mod:`demos.teaching` interface: ``episodes`` kinesthetic demonstrations at 100 Hz, episode ``i`` seeded
    ``seed + i`` (env and person). The kinesthetic episodes themselves are the recording (seed 003: pose and force
    demonstrated together)."""
    at_least(1, episodes=episodes)
    env = teacher_env(ENV_ID, env_kwargs, control="kinesthetic", robot=robot, control_hz=RATE_HZ)

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        for i in range(episodes):
            yield succeeded(demonstrate(recording_env, seed + i, params))

    return recording(env, demonstrations)
