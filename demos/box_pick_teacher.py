"""The scripted box-picking teacher of seed 004 sec. V: kinesthetic teaching with touches and a gripper pedal.

A person guides the gravity-compensated arm by hand (``control="kinesthetic"``, :mod:`demos.person`: a
spring-damper toward where they mean to go) and works the gripper with a foot pedal (the env's trailing action
dimension, +1 open / -1 closed: seed 004's g). The demonstration is recorded while it is taught, as in seed 004
sec. III-A. Each demonstration (seed 004 Fig. 5):

1. HE0, horizontal touch of the bottom row: from above the sweep start the person lowers the open gripper to the
   bottom-row height and sweeps it along -y, slowing down where a box may stand (they know the grid, not the
   arrangement: seed 004 starts at the bottom row "because it is guaranteed to find a box"), until the leading
   finger touches a box; they stop, note where, and back off.
2. HE1, vertical touch of that column: up to a safe height, over the column (the touch point shifted by the known
   finger-to-box-centre offset: a relative motion, seed 004 Alg. 3), then down, slowly over the possible box tops,
   until the palm touches the top box.
3. GC, pick: up 5 mm from that touch, close the gripper (pedal), lift.
4. GO, place: carry over the fixed place location, lower until the box meets the table, open (pedal), retreat.

Touches are felt only through the F/T observation (``obs["wrench_world"]``, compensated for the gripper): a touch
is a force change above the person's threshold (~1 N). The teacher never reads the arrangement: every episode is
solved by touch, so the same teacher "solves any arrangement". :func:`record` gives seed 004's two demonstrations
first (episode 0: boxes p11, p21, p22; episode 1: p11 alone) and, for more episodes, random valid arrangements
(drawn by the env from the episode seed), which is how the teacher's success over the task is measured.

Person-like variability (:class:`demos.person.Variability`) from an RNG seeded by the episode seed: speed, speed
profile, hand wander, touch threshold, reaction time, pedal timing, where on the place marker they aim.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from demos.person import HandParams, Variability, hand_wrench, smooth_noise, speed_profile
from demos.teaching import Recording, TeacherInfo, at_least, recording, succeeded, teacher_env
from force_envs.tasks.box_pick import BOX_HALF, COLUMN_Y, GRID_X, GRIPPER_TOOL, PLACE_XY, START_POS

ENV_ID = "force_envs/BoxPick-v0"
#: This module's entries of :data:`demos.teachers.TEACHERS` and their place there (:mod:`demos.teaching`).
ORDER = 6
TEACHERS = (
    TeacherInfo(
        "box_pick",
        "force_envs/box_pick/teacher-v0",
        ENV_ID,
        2,
        "seed 004 sec. V box picking by touch: two demonstrations, gripper pedal",
    ),
)
#: Teaching rate (Hz): seed 004 gives none; 125 Hz as the other teachers.
RATE_HZ = 125.0
#: s the person holds the arm still at the start, before the first motion (the start-up tare's window).
START_HOLD = 0.4
#: seed 004 sec. V: demonstration A (boxes p11, p21, p22), then B (p11 alone).
PAPER_ARRANGEMENTS = (("p11", "p21", "p22"), ("p11",))
OPEN, CLOSED = 1.0, -1.0

_G = GRIPPER_TOOL.gripper
#: Horizontal distance (m) from a box centre to the TCP when the leading finger's outer face touches the box.
FINGER_REACH = BOX_HALF + 0.5 * _G.max_opening + 2.0 * _G.finger_size[1]
#: Height (m) of the TCP below the palm's underside (the palm is what touches a box top).
TCP_BELOW_PALM = GRIPPER_TOOL.tcp[2] - _G.z


@dataclass(frozen=True)
class BoxTeacherParams:
    """Nominal behaviour of the person. Speeds m/s, forces N, times s, heights m (TCP, base frame)."""

    free_speed: float = 0.08
    touch_speed: float = 0.012  # where a contact may come
    touch_threshold: float = 1.0  # felt resistance against the motion
    feel_hz: float = 15.0
    accel: float = 0.3  # m/s^2: how fast the person speeds up and slows down
    reaction_time: float = 0.12
    backoff: float = 0.01
    sweep_z: float = 0.02  # fingertips 15 mm above the table, at the bottom boxes' sides
    clear_z: float = 0.17  # a held box clears two stacked boxes
    grasp_lift: float = 0.005  # above the vertical touch
    slow_margin: float = 0.015  # slow down this far before a possible contact
    hand: HandParams = HandParams(stiffness=600.0, damping=90.0)
    variability: Variability = Variability()


class Person:
    """Guides the robot by hand toward a moving goal and works the pedal; one instance per demonstration."""

    def __init__(self, env: gym.Env, obs: dict, rng: np.random.Generator, params: BoxTeacherParams) -> None:
        self.env, self.obs, self.params = env, obs, params
        base = env.unwrapped
        self.dt = base.dt
        var = params.variability
        n = int(round(base.max_episode_seconds / self.dt)) + 1
        self.speed_scale = max(0.6, 1.0 + rng.normal(0.0, var.speed))
        self.profile = speed_profile(rng, n, self.dt, var)
        self.wander = np.column_stack([smooth_noise(rng, n, self.dt, var.path_noise, 0.8) for _ in range(3)])
        self.threshold = params.touch_threshold * (1.0 + rng.normal(0.0, 0.1))
        self.reaction = rng.uniform(0.6, 1.4) * params.reaction_time
        self.rng = rng
        self.goal = obs["tcp_pos"].copy()
        self.quat = obs["tcp_quat"].copy()
        self.pedal = OPEN
        self.k = 0
        self.done = False
        self.info: dict = {}
        #: What the person feels: the compensated external force on the tool (N, world axes), smoothed by their
        #: hand (first order, ``feel_hz``).
        self.felt = obs["wrench_world"][:3].copy()
        self._alpha = 1.0 - np.exp(-2.0 * np.pi * params.feel_hz * self.dt)

    # -- one control step --------------------------------------------------------------------------------------
    def step(self, goal_vel: np.ndarray) -> None:
        o, p = self.obs, self.params
        goal = self.goal + self.wander[min(self.k, len(self.wander) - 1)]
        pose = (o["tcp_pos"], o["tcp_linvel"], o["tcp_quat"], o["tcp_angvel"])
        w = hand_wrench(p.hand, *pose, goal, goal_vel, self.quat, np.zeros(3))
        action = np.r_[w, self.pedal].astype(np.float32)
        self.obs, _, terminated, truncated, self.info = self.env.step(action)
        self.felt += self._alpha * (self.obs["wrench_world"][:3] - self.felt)
        self.k += 1
        self.done = bool(terminated or truncated)

    # -- motions -----------------------------------------------------------------------------------------------
    def move(self, target, speed: float | Callable[[np.ndarray], float], touch: bool = False) -> np.ndarray | None:
        """Move the goal straight to ``target`` at ``speed`` (m/s, or a function of the goal position), speeding up
        and slowing down smoothly (``accel``); with ``touch``, stop at the first felt resistance to the motion.
        Returns the TCP position at the touch, or None."""
        target = np.asarray(target, dtype=float)
        a, v = self.params.accel, 0.0
        baseline = self.felt.copy()
        while not self.done:
            delta = target - self.goal
            dist = float(np.linalg.norm(delta))
            if dist < 1e-6:
                return None
            u = delta / dist
            v_des = (speed(self.goal) if callable(speed) else speed) * self.speed_scale
            v_des *= self.profile[min(self.k, len(self.profile) - 1)]
            v = min(v_des, v + a * self.dt, np.sqrt(2.0 * a * dist)) if v <= v_des else max(v_des, v - a * self.dt)
            step = min(dist, v * self.dt)
            self.goal = self.goal + u * step
            self.step(u * step / self.dt)
            if touch and -float((self.felt - baseline) @ u) > self.threshold:
                return self.react(u, v)
        return None

    def react(self, direction: np.ndarray, speed: float) -> np.ndarray:
        """A touch was felt: keep going for the reaction time, then stop and back off; return the touch point."""
        contact = self.obs["tcp_pos"].copy()
        for _ in range(int(round(self.reaction / self.dt))):
            self.goal = self.goal + direction * speed * self.dt
            self.step(direction * speed)
        self.goal = contact - self.params.backoff * direction
        self.hold(0.3)
        return contact

    def hold(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.dt))):
            if self.done:
                return
            self.step(np.zeros(3))

    def press_pedal(self, value: float) -> None:
        """Pause a moment, then press (close) or release (open) the pedal and wait for the fingers."""
        self.hold(self.rng.uniform(0.15, 0.35))
        self.pedal = value
        self.hold(self.rng.uniform(0.5, 0.7))


def demonstrate(env: gym.Env, seed: int, options: dict | None, params: BoxTeacherParams) -> dict:
    """One demonstration on a ``control="kinesthetic"`` BoxPick env; returns the last step's ``info``."""
    obs, _ = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(seed)
    person = Person(env, obs, rng, params)
    p = params
    x = GRID_X + rng.normal(0.0, 0.002)
    # Where the leading finger meets a box in each column (TCP y); where the palm meets a top of 2 or 1 boxes.
    contact_y = [COLUMN_Y[c] + FINGER_REACH for c in (2, 1)]
    contact_z = [2 * BOX_HALF * n - TCP_BELOW_PALM for n in (2, 1)]

    def zoned(axis: int, contacts: list[float]) -> Callable[[np.ndarray], float]:
        """Speed (m/s) along ``axis``: slow within the margin before (and just past) each possible contact."""
        m = p.slow_margin
        return lambda goal: p.touch_speed if any(c - m < goal[axis] < c + m for c in contacts) else p.free_speed

    # Still for a moment first while the sensor is zeroed (seed 004's JR3 receiver resets its offsets at start-up;
    # the fit tares the recording over this hold: policies.tasks.box_pick.data).
    person.hold(START_HOLD)
    # HE0: horizontal touch of the bottom row.
    person.move((x, START_POS[1], p.sweep_z), p.free_speed)
    hit = person.move((x, contact_y[1] - 0.03, p.sweep_z), zoned(1, contact_y), True)
    if hit is None:
        person.hold(1.0)
        return person.info
    column_y = hit[1] - FINGER_REACH
    # HE1: vertical touch of that column, relative to HE0's contact point.
    person.move(person.goal + (0.0, 0.0, p.clear_z - person.goal[2]), p.free_speed)
    person.move((x, column_y, p.clear_z), p.free_speed)
    top = person.move((x, column_y, contact_z[1] - 0.02), zoned(2, contact_z), True)
    if top is None:
        person.hold(1.0)
        return person.info
    # GC: grasp relative to HE1's contact point.
    person.move(top + (0.0, 0.0, p.grasp_lift), p.touch_speed)
    person.press_pedal(CLOSED)
    # Lift and carry to the place location (fixed, seen on the table); lower until the box meets the table.
    person.move((x, column_y, p.clear_z), 0.6 * p.free_speed)
    place = np.asarray(PLACE_XY) + rng.normal(0.0, 0.002, 2)
    person.move((*place, p.clear_z), p.free_speed)
    person.hold(0.3)
    on_table = p.grasp_lift + 2 * BOX_HALF - TCP_BELOW_PALM  # TCP height when the held box stands on the table
    person.move((*place, on_table + p.slow_margin), p.free_speed)
    down = person.move((*place, on_table - 0.01), p.touch_speed, True)
    if down is not None:
        person.goal = down.copy()
    # GO: open, retreat.
    person.press_pedal(OPEN)
    person.move(person.goal + (0.0, 0.0, 0.06), p.touch_speed * 3)
    person.hold(1.0)
    return person.info


def record(
    robot: str,
    episodes: int,
    seed: int,
    env_kwargs: dict | None = None,
    paper_arrangements: bool = True,
    params: BoxTeacherParams | None = None,
) -> Recording:
    """The :mod:`demos.teaching` interface. Episode i uses env seed ``seed + i``; with ``paper_arrangements`` the
    first two are seed 004's demos A and B (boxes p11, p21, p22; p11), every other episode a random valid
    arrangement drawn by the env (unless ``env_kwargs`` fixes ``arrangement``)."""
    at_least(1, episodes=episodes)
    params = params or BoxTeacherParams()
    env = teacher_env(ENV_ID, env_kwargs, control="kinesthetic", robot=robot, control_hz=RATE_HZ)
    fixed = "arrangement" in (env_kwargs or {})

    def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
        for i in range(episodes):
            paper = paper_arrangements and not fixed and i < len(PAPER_ARRANGEMENTS)
            options = {"arrangement": PAPER_ARRANGEMENTS[i]} if paper else None
            yield succeeded(demonstrate(recording_env, seed + i, options, params))

    return recording(env, demonstrations)
