"""Door-v0: unlatch a door mechanism with a force the position profile alone does not give (seeds 001 and 003).

``mechanism`` chooses the paper:

``"push_bar"`` (default; seed 001 sec. 3.4, Figs. 5 and 12-15): a hinged door with a horizontal bar that "needs to be
pushed with a larger force than a standard door handle". The hand pushes the bar down, which unlocks the door, then
pushes forward and to the right along an arc to open the door wider. Scaled to a cabinet-like door the Jaco reaches
with the tool pointing down (the paper's is a full-size door in front of a Barrett WAM):

* door panel 0.34 m wide (y), 0.26 m high, 18 mm thick, 1.2 kg, its robot-side face at x = 0.50 m when closed, from
  z = 0.01 m; hinged about the vertical axis at y = -0.15 m (the robot's right), opening away from the robot
  (0-100 deg), with a door-closer spring (0.3 N m closed, +0.8 N m/rad) and damping 0.4 N m s/rad;
* the push bar: a 22 mm capsule 0.16 m long on two arms 65 mm in front of the door face at z = 0.17 m (its centre,
  the grasp point, at (0.435, 0.08, 0.17) m), hinged at the door face about a horizontal axis parallel to it;
  pressing it down turns it 0-28 deg (hard stop) against a preloaded return spring: 20 N at the bar at rest, 30 N
  at the latch angle (each +-10 % per episode, hidden);
* the latch: a joint equality holding the door shut (a stiff 4 ms constraint, as a bolt in its strike), released
  once the bar is past 22 deg, re-engaged when the bar is back up and the door shut (angle < 0.5 deg) again. The
  latch is evaluated once per control step (at 20 Hz a release may come up to 50 ms late), not inside mj_step.

The unlocking force is chosen so that a position-only replay at the stiffness the demonstrations give (seed 001
eq. 4, at most 1000 N/m, a WAM-like range) does not unlock it: the bar does not move before 20 N, its stop leaves
only 6 deg of travel past the latch, and the demonstrated path dips below the bar only for a moment, so the replay
presses 10-15 N where 30 N are needed and then pushes the still-latched door (measured: bar < 1 deg, door shut), as
the paper found ("door fails without the force profile"); the taught feed-forward force unlocks it.

``"lever_handle"`` (seed 003 sec. IV-A, Figs. 4-5, Table I): "a common door handle mechanism mounted on a rigid
structure": a 120 mm lever (22 mm capsule) on a spindle 60 mm in front of a fixed 0.30 x 0.25 m plate whose face is
at x = 0.51 m; hub at (0.45, -0.07, 0.17) m, the lever pointing +y at rest, its grasp point 90 mm out at
(0.45, 0.02, 0.17) m. It turns down about the spindle (the x axis) 0-45 deg (hard stop) against a preloaded return
spring: 0.6 N m at rest, 1.33 N m at the latch (about 7 and 15 N at the grasp point; +-10 % per episode, hidden).
Past 35 deg the latch is released (seed 003 gives no figure; a common lever unlatches at 30-45 deg). There is no
door to open: the paper's task is pulling the handle down.

Tool (both mechanisms, :data:`DOOR_HAND`): a rigid "hand" able to push and pull, like seed 003's BarrettHand in a
fixed finger configuration: a fork of two 14 mm capsule tines pointing forward (+x with the tool down) 44 mm apart
(the bar or lever fits between them with 4 mm clearance each side) joined by a vertical stem behind them, on a
passive 4000 N/m mount along the tool axis (docs/design.md: rigid tips pressing on the Jaco chatter). The upper tine
presses down, the lower one can pull up, the stem pushes forward. TCP: the centre of the fork's gap (where the
grasped bar's axis sits), 87 mm below the sensor and 22 mm in front of the stem.

Start: the TCP 6 cm behind (robot side of) the bar or lever, the tool pointing down with its x axis along the base
x axis, jittered +-1 cm per axis.

Observation: the base env's keys (see :mod:`force_envs.env`); the task has no public inputs (the papers reproduce a
fixed scene from the demonstrations without vision). With ``privileged=True``:

========================  =====  ================================================================================
``priv_mechanism_angle``  (1,)   bar (push_bar) or lever (lever_handle) angle from rest (rad)
``priv_door_angle``       (1,)   door opening angle (rad; always 0 for lever_handle, which has no door)
``priv_unlatched``        (1,)   1 while the latch is released
``priv_grasp_point``      (3,)   the point on the bar or lever the hand should hold (m, base frame)
``priv_spring_scale``     (1,)   this episode's return-spring scale (0.9-1.1)
========================  =====  ================================================================================

Action: any of the env's modes (:mod:`force_envs.control.action_modes`), with ``delta_pose``'s ``max_lead`` raised
to 35 mm (up to 52 N at its fixed 1500 N/m) so the default RL mode can press the bar.

Keywords: ``mechanism`` (str, default ``"push_bar"``): ``"push_bar"`` (seed 001 sec. 3.4, Figs. 12-15) or
``"lever_handle"`` (seed 003 sec. IV-A, Table I); anything else raises ``ValueError``. Both variants'
demonstrations: :mod:`demos.door_teacher`. The reward's plain floats (see "Reward"): ``reward_progress_weight``
(10.0), ``reward_success_weight`` (10.0), ``reward_grasp_weight`` (0.1), all >= 0 (each enters with the sign
shown), and ``reward_grasp_scale`` (0.1 m, > 0).

Reward (dense, per control step), the sum of three terms, each also in ``info`` (keyword defaults in brackets):

* ``reward_progress``: ``reward_progress_weight`` (10) x the gain of a progress potential (push_bar: bar angle /
  latch angle until unlatched, then 1 + door angle / 30 deg; lever_handle: lever angle / latch angle until
  unlatched, then 1 + how far the lever has returned toward rest);
* ``reward_success``: +``reward_success_weight`` (10) on the step the episode terminates (below);
* ``reward_grasp``: before the latch is first released, -``reward_grasp_weight`` (0.1) x min(distance of the TCP
  from the grasp point / ``reward_grasp_scale`` (0.1 m), 1); 0 after.

Terms use hidden state, as rewards may.

Episode end: push_bar terminates when the door is open >= 30 deg ("open it wider"; success); lever_handle when the
lever, once unlatched, is back below 5 deg (the handle was pulled down and let go; success is having unlatched it).
Truncated at ``max_episode_seconds`` (push_bar 10 s, lever_handle 8 s), on physics divergence or on a protective
stop (the true force on the tool above ``max_contact_force`` = 150 N; the teacher peaks at 53 N (push bar; lever
handle 27 N)).

``info`` per step: ``is_success``, ``contact_force_true`` (N: norm of the net contact force between the hand and the
mechanism, from a simulator contact sensor, never from the F/T reading), ``in_contact``, ``mechanism_angle_deg``,
``door_angle_deg``, ``unlatched``, the reward terms ``reward_progress``, ``reward_success``, ``reward_grasp`` (their
sum is the reward). Metrics at the episode end: ``mechanism_angle_max_deg``, ``door_angle_max_deg``,
``unlatched`` (the latch was released at some point), ``time_to_unlatch`` (s, NaN if never), ``peak_force`` and
``mean_force`` (N, true contact force; mean over in-contact steps), and seed 003 Table I's ``pos_rmse`` (m),
``rot_rmse_deg``, ``force_rmse_demo`` (N) against the demonstrations given as ``env.reset(options={"reference":
DemoReference})`` (:mod:`force_envs.reference`; kept until another is given; NaN without one), ``is_success``.
The reproduction log behind the RMSEs has one row per control step (the reference skips a recorded episode's reset
observation).

Version history: v0 (this file) initial.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from force_envs.checks import check_real
from force_envs.control.action_modes import ModeLimits
from force_envs.reference import DemoReference, ReproductionLog, reference_from_options
from force_envs.sim.contact import (
    BIT_ARM,
    BIT_TOOL,
    BIT_WORLD,
    RIGID_FIXTURE,
    ContactProfile,
    set_contact,
)
from force_envs.sim.rotations import frame_quat
from force_envs.sim.sensors import NetContactSensor, add_net_contact_sensor
from force_envs.sim.tool import TOOL_BODY, CompliantPad, Tool, ToolGeom
from force_envs.tasks.base import StepState, Task, reward_sum

MECHANISMS = ("push_bar", "lever_handle")

#: Painted metal of the door, bar and lever against the hand: a little friction so the fork slides along the bar as
#: the door swings, default softness (the hand's compliance lives in its mount).
MECHANISM = ContactProfile(friction=(0.4, 0.005, 0.0001), contype=BIT_WORLD, conaffinity=BIT_TOOL | BIT_ARM)
_CAP = (0.70710678, 0.0, 0.70710678, 0.0)  # a capsule's z axis turned onto x
_CAP_Y = (0.70710678, 0.70710678, 0.0, 0.0)  # ... onto y

#: The fork's tines: radius and the distance between their axes (m); the lever's radius (m). The tines lie along the
#: tool x axis, i.e. parallel to the lever's spindle when the hand holds the lever with the tool pointing down, so
#: the lever turns between them without turning the hand until its tilt in the fork reaches :data:`FORK_CLEARANCE`.
TINE_RADIUS = 0.007
TINE_SPACING = 0.044
LEVER_RADIUS = 0.011
#: Tilt (rad) of the lever relative to the fork past which it no longer fits between the tines: the distance between
#: a tine's axis and the tilted lever's axis through the gap centre is (TINE_SPACING / 2) cos(tilt), and it must stay
#: >= TINE_RADIUS + LEVER_RADIUS: cos(tilt) = 18 / 22, 35.1 deg.
FORK_CLEARANCE = float(np.arccos((TINE_RADIUS + LEVER_RADIUS) / (TINE_SPACING / 2)))

#: The fork-shaped hand (module docstring). Pad frame: z along the tool axis (down with the tool down), x forward.
DOOR_HAND = Tool(
    name="door_hand",
    geoms=(
        ToolGeom("cylinder", (0.03, 0.004), pos=(0, 0, 0.004), mass=0.05, rgba=(0.2, 0.2, 0.2, 1)),  # sensor
        ToolGeom("box", (0.02, 0.02, 0.02), pos=(0, 0, 0.028), mass=0.2),  # wrist block
    ),
    tcp=(0.022, 0.0, 0.087),
    pad=CompliantPad(
        offset=(0.0, 0.0, 0.05),
        stiffness=4000.0,
        damping=40.0,
        travel=0.015,
        preload=1.0,
        geoms=(
            ToolGeom("capsule", (0.007, 0.0255), pos=(0, 0, 0.0335), mass=0.04, rgba=(0.3, 0.3, 0.35, 1)),  # stem
            ToolGeom("capsule", (TINE_RADIUS, 0.022), pos=(0.022, 0, 0.015), quat=_CAP, mass=0.02),  # upper tine
            ToolGeom("capsule", (TINE_RADIUS, 0.022), pos=(0.022, 0, 0.059), quat=_CAP, mass=0.02),  # lower tine
        ),
    ),
)


@dataclass(frozen=True)
class Mechanism:
    """One door mechanism's parameters (m, rad, N m, N m/rad; base frame). See the module docstring.

    Attributes:
        joint: the bar's or lever's hinge. spring: its return-spring stiffness; preload: its torque at rest.
        latch_angle: release angle; stop: hard-stop angle; grasp: the grasp point at rest.
        max_seconds: default episode length (s).
    """

    joint: str
    spring: float
    preload: float
    latch_angle: float
    stop: float
    grasp: tuple[float, float, float]
    max_seconds: float


DEG = np.pi / 180.0
# Push bar: arm (bar axis to pivot) 65 mm; 20 N at rest = 1.3 N m, 30 N at 22 deg = 1.95 N m.
BAR_ARM = 0.065
PUSH_BAR = Mechanism(
    joint="door_bar",
    spring=0.65 / (22 * DEG),
    preload=1.3,
    latch_angle=22 * DEG,
    stop=28 * DEG,
    grasp=(0.435, 0.08, 0.17),
    max_seconds=10.0,
)
LEVER_GRASP_R = 0.09
LEVER_HUB = (0.45, -0.07, 0.17)
LEVER_HANDLE = Mechanism(
    joint="door_lever",
    spring=1.2,
    preload=0.6,
    latch_angle=35 * DEG,
    stop=45 * DEG,
    grasp=(LEVER_HUB[0], LEVER_HUB[1] + LEVER_GRASP_R, LEVER_HUB[2]),
    max_seconds=8.0,
)

DOOR_X, HINGE_Y, DOOR_W, DOOR_H, DOOR_T, DOOR_Z0 = 0.50, -0.15, 0.34, 0.26, 0.018, 0.01
OPEN_ANGLE = 30 * DEG  # push_bar success: "open the door wider"
RELEASE_ANGLE = 5 * DEG  # lever_handle: let go once back below this
RELATCH_DOOR = 0.5 * DEG
START_BACKOFF = 0.06
START_JITTER = 0.01
SPRING_RANGE = (0.9, 1.1)
CONTACT_SENSOR = "hand_mechanism_contact"
GRASP_SITE = "door_grasp"
LATCH = "door_latch"


_TOOL_DOWN = frame_quat(np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0]))


def tool_down_quat() -> np.ndarray:
    """The hand's start orientation: pointing down, tool x (the tines) along the base x axis."""
    return _TOOL_DOWN.copy()


def _geom(body: mujoco.MjsBody, profile: ContactProfile, **kw: Any) -> mujoco.MjsGeom:
    return set_contact(body.add_geom(**kw), profile)


def _box(body: mujoco.MjsBody, lo: tuple[float, ...], hi: tuple[float, ...], profile: ContactProfile, **kw: Any):
    """An axis-aligned box from corner ``lo`` to ``hi`` (m, body frame)."""
    lo_, hi_ = np.asarray(lo), np.asarray(hi)
    return _geom(body, profile, type=mujoco.mjtGeom.mjGEOM_BOX, pos=(lo_ + hi_) / 2, size=(hi_ - lo_) / 2, **kw)


def _spring_joint(body: mujoco.MjsBody, name: str, axis: tuple[float, ...], mech: Mechanism) -> None:
    """A hinge resting on its lower limit (0) with the mechanism's preload, stopped at ``mech.stop``."""
    joint = body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=axis,
        range=(0.0, mech.stop),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        stiffness=(mech.spring, 0.0, 0.0),
        springref=-mech.preload / mech.spring,
        damping=(0.02, 0.0, 0.0),
        armature=1e-4,
    )
    # A stiff rest stop: with the default limit softness the preload sinks the bar 1.6 deg past its rest.
    joint.solref_limit = (0.004, 1.0)


def _add_push_bar_door(spec: mujoco.MjSpec) -> str:
    """The door, its frame posts and the push bar (module docstring); returns the body whose subtree is touched."""
    world = spec.worldbody
    grey, wood = (0.5, 0.5, 0.55, 1), (0.75, 0.6, 0.4, 1)
    for y0 in (HINGE_Y - 0.035, HINGE_Y + DOOR_W + 0.005):  # frame posts (the door swings between them)
        _box(world, (DOOR_X, y0, 0.0), (DOOR_X + DOOR_T, y0 + 0.03, DOOR_H + 0.02), RIGID_FIXTURE, rgba=grey)
    door = world.add_body(name="door", pos=(DOOR_X + DOOR_T / 2, HINGE_Y, 0.0))
    door.add_joint(
        name="door_hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=(0, 0, -1),  # positive opens away from the robot
        range=(0.0, 100 * DEG),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        stiffness=(0.8, 0.0, 0.0),
        springref=-0.3 / 0.8,
        damping=(0.4, 0.0, 0.0),
        armature=1e-3,
    )
    panel = _box(door, (-DOOR_T / 2, 0.002, DOOR_Z0), (DOOR_T / 2, DOOR_W, DOOR_Z0 + DOOR_H), MECHANISM, rgba=wood)
    panel.mass = 1.2
    # The bar pivots at the door face; its body frame is at the pivot, the bar BAR_ARM in front (toward the robot).
    bar_y = PUSH_BAR.grasp[1] - HINGE_Y
    pivot = (-DOOR_T / 2, bar_y, PUSH_BAR.grasp[2])
    bar = door.add_body(name="door_bar", pos=pivot)
    _spring_joint(bar, PUSH_BAR.joint, (0, -1, 0), PUSH_BAR)  # positive turns the bar down
    _geom(
        bar,
        MECHANISM,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        size=(0.011, 0.08, 0),
        pos=(-BAR_ARM, 0, 0),
        quat=_CAP_Y,
        rgba=(0.8, 0.8, 0.82, 1),
        mass=0.15,
    )
    for dy in (-0.07, 0.07):
        _box(bar, (-BAR_ARM, dy - 0.006, -0.006), (0.0, dy + 0.006, 0.006), MECHANISM, rgba=grey, mass=0.03)
    bar.add_site(name=GRASP_SITE, pos=(-BAR_ARM, 0, 0), size=(0.005, 0, 0), group=4)
    # The latch: the door held at 0 while the bar is up (toggled in DoorTask.after_step).
    spec.add_equality(
        name=LATCH,
        type=mujoco.mjtEq.mjEQ_JOINT,
        objtype=mujoco.mjtObj.mjOBJ_JOINT,
        name1="door_hinge",
        solref=(0.004, 1.0),
    )
    return "door"


def _add_lever_handle(spec: mujoco.MjSpec) -> str:
    """The fixed plate, rose, spindle and lever (module docstring); returns the lever's body name."""
    world = spec.worldbody
    grey, brass = (0.5, 0.5, 0.55, 1), (0.8, 0.7, 0.4, 1)
    hx, hy, hz = LEVER_HUB
    plate_x = 0.51
    _box(world, (plate_x, -0.15, 0.05), (plate_x + 0.02, 0.15, 0.30), RIGID_FIXTURE, rgba=(0.7, 0.7, 0.68, 1))
    _box(world, (plate_x, -0.05, 0.0), (plate_x + 0.06, 0.05, 0.05), RIGID_FIXTURE, rgba=grey)  # stand
    _geom(
        world,
        RIGID_FIXTURE,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=(0.025, 0.006, 0),
        pos=(plate_x - 0.006, hy, hz),
        quat=_CAP,
        rgba=brass,
    )  # rose
    lever = world.add_body(name="door_lever", pos=LEVER_HUB)
    _spring_joint(lever, LEVER_HANDLE.joint, (-1, 0, 0), LEVER_HANDLE)  # positive turns the lever down
    _geom(
        lever,
        MECHANISM,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=(0.009, (plate_x - 0.012 - hx) / 2, 0),
        pos=((plate_x - 0.012 - hx) / 2, 0, 0),
        quat=_CAP,
        rgba=brass,
        mass=0.05,
    )  # spindle
    _geom(
        lever,
        MECHANISM,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        size=(LEVER_RADIUS, 0.06, 0),
        pos=(0, 0.06, 0),
        quat=_CAP_Y,
        rgba=brass,
        mass=0.12,
    )
    lever.add_site(name=GRASP_SITE, pos=(0, LEVER_GRASP_R, 0), size=(0.005, 0, 0), group=4)
    return "door_lever"


class DoorTask(Task):
    """See the module docstring. Keywords: ``mechanism`` (``"push_bar"`` seed 001 sec. 3.4, default, or
    ``"lever_handle"`` seed 003 sec. IV-A), the reward's ``reward_*`` weights and scale."""

    paper_sensor = "ati_mini45"  # push bar seed 001 sec. 3.2, lever handle seed 003 sec. IV: both ATI Mini45
    tool = DOOR_HAND
    reset_options = ("reference",)
    #: delta_pose's target may lead the TCP by 35 mm (52 N at its 1500 N/m) instead of 20 mm (30 N): the bar needs
    #: up to 33 N, and a default-mode agent should be able to press it.
    limits = ModeLimits(max_lead=0.035)

    def __init__(
        self,
        mechanism: str = "push_bar",
        reward_progress_weight: float = 10.0,
        reward_success_weight: float = 10.0,
        reward_grasp_weight: float = 0.1,
        reward_grasp_scale: float = 0.1,
    ) -> None:
        if mechanism not in MECHANISMS:
            raise ValueError(f"mechanism must be one of {MECHANISMS}, got {mechanism!r}")
        self.reward_progress_weight = check_real("reward_progress_weight", reward_progress_weight, 0.0)
        self.reward_success_weight = check_real("reward_success_weight", reward_success_weight, 0.0)
        self.reward_grasp_weight = check_real("reward_grasp_weight", reward_grasp_weight, 0.0)
        self.reward_grasp_scale = check_real("reward_grasp_scale", reward_grasp_scale, 0.0, low_open=True, unit="m")
        self.mechanism = mechanism
        self.mech = PUSH_BAR if mechanism == "push_bar" else LEVER_HANDLE
        self.max_episode_seconds = self.mech.max_seconds
        self.reference: DemoReference | None = None
        self.log = ReproductionLog(capacity=int(self.mech.max_seconds * 125) + 1)
        self.spring_scale = 1.0

    # -- scene -----------------------------------------------------------------------------------------------
    def add_fixtures(self, spec: mujoco.MjSpec) -> None:
        touched = _add_push_bar_door(spec) if self.mechanism == "push_bar" else _add_lever_handle(spec)
        add_net_contact_sensor(spec, CONTACT_SENSOR, subtree1=TOOL_BODY, body2=touched)
        spec.sensor(CONTACT_SENSOR).reftype = mujoco.mjtObj.mjOBJ_XBODY  # the whole door with its bar

    def bind(self, model: mujoco.MjModel) -> None:
        self._contact = NetContactSensor(model, CONTACT_SENSOR)
        joint = model.joint(self.mech.joint)
        self._mech_qadr = joint.qposadr[0]
        self._mech_jnt = joint.id
        self._grasp = model.site(GRASP_SITE).id
        push_bar = self.mechanism == "push_bar"
        self._door_qadr = model.joint("door_hinge").qposadr[0] if push_bar else None
        self._latch = model.equality(LATCH).id if push_bar else None

    # -- Task API --------------------------------------------------------------------------------------------
    def public_spaces(self) -> dict[str, spaces.Box]:
        return {}

    def privileged_spaces(self) -> dict[str, spaces.Box]:
        one = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float64)
        return {
            "priv_mechanism_angle": one,
            "priv_door_angle": one,
            "priv_unlatched": one,
            "priv_grasp_point": spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64),
            "priv_spring_scale": one,
        }

    def reset(self, model, data, rng, options):
        self.reference = reference_from_options(options, self.reference)
        self.spring_scale = float(rng.uniform(*SPRING_RANGE))
        model.jnt_stiffness[self._mech_jnt] = self.mech.spring * self.spring_scale
        self.unlatched = self.unlatched_ever = False
        self.time_to_unlatch = float("nan")
        self._max_angle = self._max_door = 0.0
        self._peak = self._force_sum = 0.0
        self._n_contact = 0
        self._phi = 0.0
        self._last = (0.0, 0.0, 0.0, False)  # (mechanism angle, door angle, force, in contact)
        start = np.asarray(self.mech.grasp) + (-START_BACKOFF, 0.0, 0.0) + rng.uniform(-1, 1, 3) * START_JITTER
        self._start = (start, tool_down_quat())
        self.log.reset()
        return self._start

    def public_obs(self) -> dict[str, np.ndarray]:
        return {}

    def privileged_obs(self, state: StepState) -> dict[str, np.ndarray]:
        angle, door, _, _ = self._last
        return {
            "priv_mechanism_angle": np.array([angle]),
            "priv_door_angle": np.array([door]),
            "priv_unlatched": np.array([float(self.unlatched)]),
            "priv_grasp_point": state.data.site_xpos[self._grasp].copy(),
            "priv_spring_scale": np.array([self.spring_scale]),
        }

    # -- mechanism state -------------------------------------------------------------------------------------
    def angles(self, data: mujoco.MjData) -> tuple[float, float]:
        """(bar or lever angle, door angle) (rad) from the simulator; the door angle is 0 for the lever."""
        door = float(data.qpos[self._door_qadr]) if self._door_qadr is not None else 0.0
        return float(data.qpos[self._mech_qadr]), door

    def grasp_point(self, data: mujoco.MjData) -> np.ndarray:
        """Where the hand should hold the bar or lever now (m, base frame)."""
        return data.site_xpos[self._grasp].copy()

    def true_contact(self, data: mujoco.MjData) -> tuple[bool, float]:
        """(in contact, norm of the net contact force between hand and mechanism (N)) from the simulator."""
        fx, fy, fz = self._contact.force(data)
        return self._contact.in_contact(data), float(np.sqrt(fx**2 + fy**2 + fz**2))

    def _update_latch(self, data: mujoco.MjData, angle: float, door: float, t: float) -> None:
        released = angle >= self.mech.latch_angle
        if self._latch is None:  # lever: the latch is released while the lever is past its angle
            self.unlatched = released
        elif released and not self.unlatched:
            self.unlatched = True
            data.eq_active[self._latch] = 0
        elif self.unlatched and not released and door < RELATCH_DOOR:
            self.unlatched = False  # the bolt snaps back into the strike
            data.eq_active[self._latch] = 1
        if self.unlatched and not self.unlatched_ever:
            self.unlatched_ever, self.time_to_unlatch = True, t

    def _potential(self, angle: float, door: float) -> float:
        if not self.unlatched_ever:
            return min(angle / self.mech.latch_angle, 1.0)
        if self._latch is not None:
            return 1.0 + min(door / OPEN_ANGLE, 1.0)
        span = self.mech.latch_angle - RELEASE_ANGLE
        return 1.0 + float(np.clip((self.mech.latch_angle - angle) / span, 0.0, 1.0))

    def _done(self, angle: float, door: float) -> bool:
        if self._latch is not None:
            return door >= OPEN_ANGLE
        return self.unlatched_ever and angle < RELEASE_ANGLE

    def after_step(self, state: StepState) -> tuple[float, bool, dict[str, Any]]:
        data = state.data
        angle, door = self.angles(data)
        self._update_latch(data, angle, door, state.time)
        in_contact, force = self.true_contact(data)
        self._max_angle, self._max_door = max(self._max_angle, angle), max(self._max_door, door)
        self._peak = max(self._peak, force)
        if in_contact:
            self._force_sum += force
            self._n_contact += 1
        self._last = (angle, door, force, in_contact)
        self.log.append(state.tcp_pos, state.tcp_quat, state.wrench_world[:3])
        done = self._done(angle, door)
        phi = self._potential(angle, door)
        terms = {
            "reward_progress": self.reward_progress_weight * (phi - self._phi),
            "reward_success": self.reward_success_weight * done,
            "reward_grasp": 0.0 if self.unlatched_ever else self._grasp_term(state),
        }
        self._phi = phi
        info = {
            "is_success": self._success(done),
            "contact_force_true": force,
            "in_contact": in_contact,
            "mechanism_angle_deg": angle / DEG,
            "door_angle_deg": door / DEG,
            "unlatched": self.unlatched,
            **terms,
        }
        return reward_sum(terms), done, info

    def _grasp_term(self, state: StepState) -> float:
        """The (negative) reward term for the TCP's distance (m) from the grasp point."""
        d = state.tcp_pos - state.data.site_xpos[self._grasp]
        dist = float(np.sqrt(d @ d))
        return -self.reward_grasp_weight * min(dist / self.reward_grasp_scale, 1.0)

    def _success(self, done: bool) -> bool:
        return bool(done) if self._latch is not None else self.unlatched_ever

    def episode_metrics(self) -> dict[str, Any]:
        angle, door, _, _ = self._last
        return {
            "mechanism_angle_max_deg": self._max_angle / DEG,
            "door_angle_max_deg": self._max_door / DEG,
            "unlatched": self.unlatched_ever,
            "time_to_unlatch": self.time_to_unlatch,
            "peak_force": self._peak,
            "mean_force": self._force_sum / self._n_contact if self._n_contact else 0.0,
            **self.log.rmse(self.reference),
            "is_success": self._success(self._done(angle, door)),
        }
