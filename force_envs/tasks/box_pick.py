"""BoxPick-v0: find a box by touch in a 2 x 2 stack grid, pick it and place it at a fixed location (seed 004 sec. V).

Scene (base frame, m; table top z = 0): four box locations in two columns and two levels, seed 004 Fig. 8 right.
Boxes are 50 mm cubes of ``box_mass`` kg (0.25 by default: a filled card box), a bottom box on the table and a top
box on it. The columns stand side by side along the base y axis at x = 0.48, 120 mm apart (centre to centre; a
70 mm gap between the boxes leaves room for the open fingers), and a robot that explores "horizontally at the
bottom row" sweeps along -y, so it meets column 2 first:

=========  ========================  =============================================================================
name       cell                      centre when placed exactly (x, y, z)
=========  ========================  =============================================================================
``p11``    column 1, bottom          (0.48, -0.06, 0.025)
``p12``    column 1, top             (0.48, -0.06, 0.075)  (needs ``p11``)
``p21``    column 2, bottom          (0.48, +0.06, 0.025)  (column 2 is the one the sweep meets first)
``p22``    column 2, top             (0.48, +0.06, 0.075)  (needs ``p21``)
=========  ========================  =============================================================================

Naming: seed 004 writes p<column><level>. The paper does not draw the grid with its names, so we read them from
its demonstrations: in demo A (boxes p11, p21, p22) the horizontal touch of the bottom row is followed by a vertical
touch of "the upper box" and that box is picked; in demo B (p11 alone) the "residual box" is touched and picked.
Both fit only if the first index is the column (column 2 met first) and the second the level (1 = bottom), and a top
box needs the bottom box of its column: 8 valid arrangements of 1 to 4 boxes. Each box is placed as a person would,
off its cell by up to ``placement_noise`` along y (the explored direction), half that along x, and up to 2 degrees
of yaw; a top box is placed on its bottom box with the same noise.

The place location is a fixed 70 mm square marked on the table centred at (0.48, -0.22) (seed 004: "placed on a
fixed position on the table"). Boxes rest on the table (friction 1, the table's) and on each other (friction 0.8)
with contacts a little softer than the default (:data:`BOX`); untouched stacks stay put (drift < 0.1 mm in 20 s,
tested). Boxes that are absent are parked under the table with their collisions switched off.

Tool: a two-finger parallel gripper below the F/T sensor (:data:`GRIPPER_TOOL`, 0.43 kg with its palm, compensated
in the wrench as seed 004 sec. V does): 90 mm opening, 40 mm fingers with rubber-like pads, 15 N per finger. The
TCP lies between the fingertips, 5 mm above their ends. The fingers open and close along the tool y axis, which
faces the base y axis in the start pose (tool pointing down).

The task (seed 004 sec. V, what both demonstrations do): pick the top box of the column the horizontal touch of the
bottom row meets first (column 2 if it holds a box, else column 1) and place it at the place location, without
upsetting the other boxes. The robot must find that box by touch: box poses and the arrangement are never observed
(only as ``priv_*`` with ``privileged=True``).

Observation: the base env's keys (:mod:`force_envs.env`), with ``gripper`` (1,) the finger opening (m); no task
keys. With ``privileged=True``: ``priv_box_pos`` (4, 3) box centres (m; rows p11, p12, p21, p22; absent boxes at
their parking spots under the table), ``priv_box_present`` (4,) 1 where a box stands, ``priv_target`` (1,) the row
of the box to pick.

Action: the base env's mode plus one trailing gripper command in [-1, 1] (+1 open, -1 closed; seed 004's pedal).

Reward (per control step, dense, from hidden state), the sum of three terms, each also in ``info`` (keyword
defaults in brackets; d_reach is the TCP-to-target-box distance (m), d_place the target's horizontal distance from
the place location (m), g = ``reward_distance_gain`` (10 per m)). The first two are potential-based shaping (Ng et
al. 1999), each the change since the previous step of its part of a potential Phi = Phi_reach + Phi_place (both
0 on an episode's first step):

* ``reward_reach``: the change of Phi_reach = ``reward_reach_weight`` (1) x (1 - tanh(g d_reach)) until the target
  is first picked, ``reward_reach_weight`` from then on;
* ``reward_place``: the change of Phi_place = 0 until the target is first picked, ``reward_place_weight`` (3) x
  (1 - tanh(g d_place)) from then on (wherever the box is: held, dropped or placed);
* ``reward_success``: +``reward_success_weight`` (10) on the step of success.

The shaping sums to Phi's change over the episode (at most reach + place weight, 4 by default), so it cannot be
farmed and does not depend on the control rate or the episode's length. Paid per step (this reward's first form,
0.1 x (1 - tanh(g d_reach)) before the pick and 0.5 x (2 - tanh(g d_place)) while picked), holding the box over the
place location until the time limit earned 167 at 25 Hz (40 s), pressing the box top without picking it 87,
against 102 for placing it (issue 25, tests/test_reward_exploits.py).

Episode end: terminated on success; truncated at ``max_episode_seconds`` (40 s), on physics divergence or on a
protective stop (the true force on the tool above ``max_contact_force`` = 150 N; the teacher peaks at 4 N).

``info`` every step: ``is_success``; ``picked`` (the target box is held by the tool and lifted >= 10 mm off its
start height); ``placed`` (the target box rests released on the table, centre within 30 mm of the place location,
tilted < 10 degrees); ``arrangement`` (tuple of names); ``target`` (name); ``touches`` (distinct tool contacts
with the boxes or the table so far, each after >= 0.1 s free of contact: a clean demonstration has 3, the
horizontal touch, the vertical touch, and the grasp through the release); ``in_contact``; ``contact_force_true``
(N, the net contact forces of the tool on each box and on the table, magnitudes summed); ``time`` (s). At the
episode end also ``picked_ever``, ``completion_time`` (s at success, NaN without) and ``boxes_disturbed`` (another
box moved > 20 mm from its start or tipped > 10 degrees). Success (``is_success``): placed, the target's speed
< 20 mm/s and no other box disturbed; all from the simulator's state (contact sensors, body poses), never from the
F/T reading. Picking another box than the target is not success: seed 004's task picks the box its touches found.
Every step's ``info`` also holds the reward terms ``reward_reach``, ``reward_place``, ``reward_success`` (their sum
is the reward).

Constructor keywords:

* ``arrangement`` (``None``): names of the boxes present, e.g. ``("p11", "p21", "p22")`` (seed 004 demo A) or
  ``("p11",)`` (demo B); ``None`` draws a valid arrangement uniformly from the 8 at each reset. Reset option
  ``options={"arrangement": ...}`` overrides it for one episode.
* ``box_mass`` (0.25): kg per box, in [0.1, 0.6].
* ``placement_noise`` (0.004): m, see above; in [0, 0.01].
* The reward's plain floats (see "Reward"): ``reward_reach_weight`` (1.0), ``reward_place_weight`` (3.0),
  ``reward_success_weight`` (10.0), all >= 0, and ``reward_distance_gain`` (10.0 per m, > 0).

Version history: v0 (this file) initial.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import product
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from force_envs.checks import check_real
from force_envs.sim.contact import (
    BIT_ARM,
    BIT_TOOL,
    BIT_WORLD,
    VISUAL,
    ContactProfile,
    set_contact,
)
from force_envs.sim.rotations import frame_quat
from force_envs.sim.sensors import NetContactSensors, add_net_contact_sensor
from force_envs.sim.tool import TOOL_BODY, Gripper, Tool, ToolGeom
from force_envs.tasks.base import StepState, Task, reward_sum

NAMES = ("p11", "p12", "p21", "p22")
BOX_HALF = 0.025
GRID_X = 0.48
COLUMN_Y = {1: -0.06, 2: 0.06}
PLACE_XY = (0.48, -0.22)
PLACE_TOLERANCE = 0.03  # m, box centre from the place location
COS_TILT_LIMIT = float(np.cos(np.deg2rad(10.0)))
DISTURB_LIMIT = 0.02  # m
LIFT_HEIGHT = 0.01  # m above its start for "picked"
REST_SPEED = 0.02  # m/s
TOUCH_GAP = 0.1  # s
START_POS = (0.48, 0.20, 0.12)
PARK_Z = -0.3
WORLD_SENSOR = "tool_table_contact"

#: Boxes: card-like friction 0.8 (on the table the table's 1.0 applies, MuJoCo takes the larger), contacts slightly
#: softer than the default (10 ms) so stacks rest without chatter on one another.
BOX = ContactProfile(
    solref=(0.01, 1.0),
    friction=(0.8, 0.005, 0.0001),
    contype=BIT_WORLD,
    conaffinity=BIT_WORLD | BIT_TOOL | BIT_ARM,
)

#: Sensor, palm, two fingers (seed 004's Robotiq 85 with its JR3 sensor, scaled to a 50 mm box and the Jaco).
GRIPPER_TOOL = Tool(
    name="parallel_gripper",
    geoms=(
        ToolGeom("cylinder", (0.03, 0.004), pos=(0, 0, 0.004), mass=0.05, rgba=(0.2, 0.2, 0.2, 1)),  # sensor
        ToolGeom("box", (0.02, 0.05, 0.02), pos=(0, 0, 0.028), mass=0.3),  # palm, underside at tool z = 0.048
    ),
    tcp=(0.0, 0.0, 0.083),
    gripper=Gripper(z=0.048),
)


def cell_center(name: str) -> np.ndarray:
    """Centre (m, base frame) of cell ``name`` with the box placed exactly."""
    column, level = int(name[1]), int(name[2])
    return np.array([GRID_X, COLUMN_Y[column], BOX_HALF * (2 * level - 1)])


def valid_arrangements() -> list[tuple[str, ...]]:
    """The 8 arrangements of 1-4 boxes in which every top box stands on a bottom box, each sorted by name."""
    out = []
    for col1, col2 in product(range(3), repeat=2):  # boxes per column
        names = tuple(f"p1{k}" for k in range(1, col1 + 1)) + tuple(f"p2{k}" for k in range(1, col2 + 1))
        if names:
            out.append(names)
    return out


def check_arrangement(arrangement: Sequence[str]) -> tuple[str, ...]:
    """``arrangement`` sorted and validated (known names, no repeats, 1-4 boxes, top boxes supported)."""
    if isinstance(arrangement, str):
        raise ValueError(f"arrangement must be a sequence of names such as ('p11', 'p21'), got {arrangement!r}")
    names = tuple(sorted(arrangement))
    unknown = [n for n in names if n not in NAMES]
    if unknown or len(set(names)) != len(names) or not names:
        raise ValueError(f"arrangement must be 1-4 distinct names of {NAMES}, got {tuple(arrangement)}")
    for column in (1, 2):
        if f"p{column}2" in names and f"p{column}1" not in names:
            raise ValueError(f"arrangement {names}: box p{column}2 needs p{column}1 under it")
    return names


def target_of(arrangement: Sequence[str]) -> str:
    """The box the task picks: the top box of column 2 if it holds any, else of column 1."""
    column = 2 if "p21" in arrangement else 1
    return f"p{column}2" if f"p{column}2" in arrangement else f"p{column}1"


class BoxPickTask(Task):
    """See the module docstring. Keywords: ``arrangement``, ``box_mass``, ``placement_noise``, the reward's
    ``reward_*`` weights and gain."""

    paper_sensor = "jr3_85m35a3"  # seed 004 sec. V: a JR3 between the LWR4 and the gripper
    tool = GRIPPER_TOOL
    max_episode_seconds = 40.0
    reset_options = ("arrangement",)

    def __init__(
        self,
        arrangement: Sequence[str] | None = None,
        box_mass: float = 0.25,
        placement_noise: float = 0.004,
        reward_reach_weight: float = 1.0,
        reward_place_weight: float = 3.0,
        reward_success_weight: float = 10.0,
        reward_distance_gain: float = 10.0,
    ) -> None:
        box_mass = check_real("box_mass", box_mass, 0.1, 0.6, unit="kg")
        placement_noise = check_real("placement_noise", placement_noise, 0.0, 0.01, unit="m")
        self.reward_reach_weight = check_real("reward_reach_weight", reward_reach_weight, 0.0)
        self.reward_place_weight = check_real("reward_place_weight", reward_place_weight, 0.0)
        self.reward_success_weight = check_real("reward_success_weight", reward_success_weight, 0.0)
        self.reward_distance_gain = check_real(
            "reward_distance_gain", reward_distance_gain, 0.0, low_open=True, unit="per m"
        )
        self.arrangement = None if arrangement is None else check_arrangement(arrangement)
        self.box_mass = box_mass
        self.placement_noise = placement_noise
        self.current: tuple[str, ...] = ()
        self.target = NAMES[0]
        self._arrangements = valid_arrangements()

    # -- scene -----------------------------------------------------------------------------------------------
    def add_fixtures(self, spec: mujoco.MjSpec) -> None:
        # Resting boxes sleep (MuJoCo islands) until something touches them: 4 free boxes with ~16 resting contacts
        # cost ~51 us per physics step awake; with sleep a teacher episode's raw physics ran 59 -> 87 sim s/s.
        spec.option.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        world = spec.worldbody
        marker = world.add_geom(
            name="place_marker",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=(0.035, 0.035, 0.0005),
            pos=(*PLACE_XY, 0.0005),
            rgba=(0.2, 0.6, 0.3, 1),
        )
        set_contact(marker, VISUAL)
        for i, name in enumerate(NAMES):
            body = world.add_body(name=f"box_{name}", pos=self._park(i))
            body.add_freejoint(name=f"box_{name}")
            geom = body.add_geom(
                name=f"box_{name}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=(BOX_HALF,) * 3,
                rgba=(0.75, 0.55, 0.3, 1) if name[2] == "1" else (0.65, 0.45, 0.25, 1),
            )
            geom.mass = self.box_mass
            set_contact(geom, BOX)
            add_net_contact_sensor(spec, f"tool_{name}_contact", TOOL_BODY, f"box_{name}")
        add_net_contact_sensor(spec, WORLD_SENSOR, TOOL_BODY, "world")

    @staticmethod
    def _park(i: int) -> tuple[float, float, float]:
        return (0.1 + 0.1 * i, 0.5, PARK_Z)

    def bind(self, model: mujoco.MjModel) -> None:
        self._body = np.array([model.body(f"box_{n}").id for n in NAMES])
        self._geom = np.array([model.geom(f"box_{n}").id for n in NAMES])
        joints = [model.joint(f"box_{n}").id for n in NAMES]
        self._qadr = np.array([model.jnt_qposadr[j] for j in joints])
        self._vadr = np.array([model.jnt_dofadr[j] for j in joints])
        self._touch = NetContactSensors(model, [f"tool_{n}_contact" for n in NAMES] + [WORLD_SENSOR])

    # -- Task API --------------------------------------------------------------------------------------------
    def public_spaces(self) -> dict[str, spaces.Box]:
        return {}

    def privileged_spaces(self) -> dict[str, spaces.Box]:
        return {
            "priv_box_pos": spaces.Box(-np.inf, np.inf, shape=(4, 3), dtype=np.float64),
            "priv_box_present": spaces.Box(0.0, 1.0, shape=(4,), dtype=np.float64),
            "priv_target": spaces.Box(0.0, 3.0, shape=(1,), dtype=np.float64),
        }

    def reset(self, model, data, rng, options):
        chosen = options.get("arrangement", self.arrangement)
        if chosen is None:
            chosen = self._arrangements[int(rng.integers(len(self._arrangements)))]
        self.current = check_arrangement(chosen)
        self.target = target_of(self.current)
        self._target = NAMES.index(self.target)
        self._present = np.array([n in self.current for n in NAMES])
        self._others = np.array([i for i, n in enumerate(NAMES) if n in self.current and i != self._target], dtype=int)
        noise = self.placement_noise
        for i, name in enumerate(NAMES):
            present = bool(self._present[i])
            model.geom_contype[self._geom[i]] = BOX.contype if present else 0
            model.geom_conaffinity[self._geom[i]] = BOX.conaffinity if present else 0
            model.body_gravcomp[self._body[i]] = 0.0 if present else 1.0
            if present:
                below = data.qpos[self._qadr[i - 1] : self._qadr[i - 1] + 2] if name[2] == "2" else None
                base = cell_center(name)[:2] if below is None else below
                xy = base + rng.uniform(-1.0, 1.0, 2) * (0.5 * noise, noise)
                pos = np.r_[xy, cell_center(name)[2]]
                yaw = rng.uniform(-1.0, 1.0) * np.deg2rad(2.0)
                quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
            else:
                pos, quat = np.asarray(self._park(i)), np.array([1.0, 0.0, 0.0, 0.0])
            data.qpos[self._qadr[i] : self._qadr[i] + 7] = np.r_[pos, quat]
        mujoco.mj_kinematics(model, data)
        self._start = data.xpos[self._body].copy()
        self._touches = 0
        self._free_time = TOUCH_GAP
        self._in_contact = False
        self._picked_ever = False
        self._potential: tuple[float, float] | None = None  # (Phi_reach, Phi_place) of the previous step
        self._success_time = float("nan")
        self._data = data
        return np.asarray(START_POS), frame_quat(np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0]))

    def public_obs(self) -> dict[str, np.ndarray]:
        return {}

    def privileged_obs(self, state: StepState) -> dict[str, np.ndarray]:
        return {
            "priv_box_pos": state.data.xpos[self._body].copy(),
            "priv_box_present": self._present.astype(np.float64),
            "priv_target": np.array([float(self._target)]),
        }

    def _contacts(self, data: mujoco.MjData) -> tuple[np.ndarray, bool, float]:
        """(tool touches box i (4,), tool touches anything, sum over boxes and table of the net contact force
        magnitude (N)) from the contact sensors."""
        found, f = self._touch.read(data)
        return found[:4], bool(found.any()), float(np.sqrt((f * f).sum(axis=1)).sum())

    def _disturbed(self, data: mujoco.MjData) -> bool:
        """Whether a present box other than the target moved > :data:`DISTURB_LIMIT` or tipped > 10 degrees."""
        if not self._others.size:
            return False
        bodies = self._body[self._others]
        moved = np.linalg.norm(data.xpos[bodies] - self._start[self._others], axis=1) > DISTURB_LIMIT
        return bool((moved | (data.xmat[bodies, 8] < COS_TILT_LIMIT)).any())

    def after_step(self, state: StepState) -> tuple[float, bool, dict[str, Any]]:
        data, t = state.data, self._target
        touching, in_contact, force = self._contacts(data)
        if in_contact and not self._in_contact and self._free_time >= TOUCH_GAP:
            self._touches += 1
        self._free_time = 0.0 if in_contact else self._free_time + state.dt
        self._in_contact = in_contact

        bx, by, bz = data.xpos[self._body[t]]
        picked = bool(touching[t] and bz > self._start[t, 2] + LIFT_HEIGHT)
        self._picked_ever |= picked
        d_place = math.hypot(bx - PLACE_XY[0], by - PLACE_XY[1])
        placed = bool(
            self._picked_ever
            and not touching[t]
            and d_place < PLACE_TOLERANCE
            and abs(bz - BOX_HALF) < 0.005
            and data.xmat[self._body[t], 8] >= COS_TILT_LIMIT
        )
        success = False
        if placed:  # the rest only then: step() stays cheap
            vx, vy, vz = data.qvel[self._vadr[t] : self._vadr[t] + 3]
            success = math.sqrt(vx * vx + vy * vy + vz * vz) < REST_SPEED and not self._disturbed(data)
        if success:
            self._success_time = state.time
        potential = self._potential_of(state.tcp_pos, (bx, by, bz), d_place)
        last = potential if self._potential is None else self._potential
        self._potential = potential
        terms = {
            "reward_reach": potential[0] - last[0],
            "reward_place": potential[1] - last[1],
            "reward_success": self.reward_success_weight * success,
        }
        info = {
            "is_success": success,
            "picked": picked,
            "placed": placed,
            "arrangement": self.current,
            "target": self.target,
            "touches": self._touches,
            "in_contact": bool(in_contact),
            "contact_force_true": force,
            "time": state.time,
            **terms,
        }
        return reward_sum(terms), success, info

    def _potential_of(self, tcp_pos: np.ndarray, box: Sequence[float], d_place: float) -> tuple[float, float]:
        """(Phi_reach, Phi_place) of the shaping potential (module docstring): toward the target box until it is
        first picked, then the box toward the place location."""
        gain = self.reward_distance_gain
        if self._picked_ever:
            return self.reward_reach_weight, self.reward_place_weight * (1.0 - math.tanh(gain * d_place))
        px, py, pz = tcp_pos
        bx, by, bz = box
        d_reach = math.sqrt((px - bx) ** 2 + (py - by) ** 2 + (pz - bz) ** 2)
        return self.reward_reach_weight * (1.0 - math.tanh(gain * d_reach)), 0.0

    def episode_metrics(self) -> dict[str, Any]:
        return {
            "arrangement": self.current,
            "target": self.target,
            "touches": self._touches,
            "picked_ever": self._picked_ever,
            "completion_time": self._success_time,
            "boxes_disturbed": self._disturbed(self._data),
            "is_success": bool(np.isfinite(self._success_time)),
        }
