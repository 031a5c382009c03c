"""Declarative tools and the tool mount: flange -> 6-axis F/T sensor -> tool.

A :class:`Tool` says what hangs below the sensor: rigid geoms, an optional passive compliant pad on a slide joint
(the "elastic mechanism" of seed 000 sec. 4.2, the compliant heads docs/design.md found necessary to slide at 10 N
without chatter), and the tool centre point (TCP). :func:`attach_tool` builds it under the robot's flange.

Tool frame: origin at the sensor, +z pointing away from the flange along the tool (the flange body's -z), so with
the tool pointing down the tool z axis is world -z. The sensor site ``ft`` and the ``tcp`` site share this
orientation. MuJoCo's ``force``/``torque`` sensors on ``ft`` report the wrench the flange exerts on everything below
it, in the ``ft`` frame (docs/design.md: a hanging 0.4 kg tool reads (0, 0, -3.92) N).

A tool may carry a :class:`Gripper` (seed 004 sec. V: a two-finger gripper below the F/T sensor): two fingers on
slide joints along the tool y axis, each driven by a force-limited position servo. The fingers are part of the
sensor's subtree, so the F/T calibration (mass, centre of mass) includes them and their actuator forces are
internal: the sensor feels only what the fingers touch.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from force_envs.sim.contact import BIT_TOOL, BIT_WORLD, TOOL, VISUAL, ContactProfile, set_contact

FT_SITE = "ft"
TCP_SITE = "tcp"
TOOL_BODY = "tool"
PAD_BODY = "tool_pad"
PAD_JOINT = "tool_pad_slide"
GRIPPER_FINGERS = ("gripper_left", "gripper_right")  # finger bodies, their slide joints and servos share names
FORCE_SENSOR = "ft_force"
TORQUE_SENSOR = "ft_torque"
#: Flange frame -> tool frame: a half turn about x, so tool +z = flange -z.
FLANGE_TO_TOOL_QUAT = (0.0, 1.0, 0.0, 0.0)


@dataclass(frozen=True)
class ToolGeom:
    """One primitive of a tool, in the frame of the body it belongs to (tool frame, or pad frame for pad geoms).

    Attributes:
        type: ``"sphere" | "capsule" | "cylinder" | "box" | "ellipsoid"``.
        size: MuJoCo size parameters (m), e.g. (radius,) for a sphere, (radius, half-length) for a cylinder.
        pos: centre (m). quat: orientation (w, x, y, z).
        mass: kg. collides: whether it touches the world (tool contact profile) or is visual only.
        rgba: colour.
    """

    type: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    mass: float = 0.05
    collides: bool = True
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.65, 1.0)


@dataclass(frozen=True)
class CompliantPad:
    """A passive spring-damper mount along the tool z axis (a polishing felt, a sprung peg, a soft pen tip).

    The pad body sits at ``offset`` (m, tool frame) and slides along tool z with stiffness (N/m), damping (N s/m)
    and travel (m) toward the flange; it rests at the end of its travel away from the flange with ``preload`` (N).
    """

    offset: tuple[float, float, float]
    geoms: tuple[ToolGeom, ...]
    stiffness: float = 5000.0
    damping: float = 30.0
    travel: float = 0.015
    preload: float = 0.5


#: Gripper finger pads: rubber-like (friction 1, torsional friction so a held box does not spin about the grip axis),
#: stiff (4 ms, impedance 0.95-0.99) and heavily damped (damping ratio 5). With the default softness a 0.25 kg box
#: held at 15 N per finger crept down the fingers at 1.5 mm/s: the squeezed finger-box contact rings in a limit
#: cycle (contacts lost every 36 ms) and the box ratchets down; damping ratios 1 / 3 / 5 gave 1.5 / 0.34 / 0.21 mm/s
#: (impratio 10-100, grip force 30 N, geom margins or other pad shapes changed nothing). The finger geoms get contact
#: priority 1 so these parameters, not the touched object's, govern the grasp.
FINGER = ContactProfile(
    solref=(0.004, 5.0),
    solimp=(0.95, 0.99, 0.001, 0.5, 2.0),
    friction=(1.0, 0.01, 0.0001),
    condim=4,
    contype=BIT_TOOL,
    conaffinity=BIT_WORLD,
)


@dataclass(frozen=True)
class Gripper:
    """A parallel two-finger gripper (seed 004 sec. V's Robotiq 85, scaled to the Jaco's payload).

    Each finger is a box of half sizes ``finger_size`` (m: x width, y thickness, z length) whose top lies at tool
    z = ``z`` (the palm's underside) and whose inner face is ``max_opening / 2`` from the tool z axis when open. It
    slides inward along tool y on joint ``gripper_left`` (+y finger) / ``gripper_right`` (-y finger), q in
    [0, max_opening / 2] m, q = 0 open, driven by a position servo (``stiffness`` N/m) whose force is limited to
    ``force`` N: on an object the fingers squeeze with ``force`` each. ``damping`` (N s/m, passive) sets the free
    closing speed, ``force / damping`` (0.15 m/s by default: ~0.3 s to close).

    Command (the env's trailing action dimension) in [-1, 1], seed 004 sec. III-A's gripper state
    g: +1 open, -1 closed; values between command proportional finger positions (a pedal half pressed).
    """

    z: float
    finger_size: tuple[float, float, float] = (0.011, 0.005, 0.02)
    max_opening: float = 0.09
    force: float = 15.0
    stiffness: float = 1000.0
    damping: float = 100.0
    finger_mass: float = 0.04
    rgba: tuple[float, float, float, float] = (0.25, 0.25, 0.3, 1.0)

    def finger_target(self, command: float) -> float:
        """Joint position (m, inward travel of each finger) for ``command`` in [-1, 1] (+1 open, -1 closed)."""
        return 0.25 * self.max_opening * (1.0 - command)

    def opening(self, q_left: float, q_right: float) -> float:
        """Distance (m) between the fingers' inner faces at joint positions ``q_left``, ``q_right`` (m)."""
        return self.max_opening - q_left - q_right


@dataclass(frozen=True)
class Tool:
    """What is mounted below the F/T sensor.

    Attributes:
        name: for docs and logs.
        geoms: rigid part, in the tool frame.
        tcp: tool centre point (m, tool frame): where the controller places the target pose. For a compliant tool it
            is where the pad's contact point sits when the pad is unloaded.
        pad: the compliant part, or ``None`` for a rigid tool.
        gripper: two fingers below the rigid part, or ``None`` (the env then adds the gripper action dimension and
            the ``gripper`` observation, see :mod:`force_envs.env`).
    """

    name: str
    geoms: tuple[ToolGeom, ...]
    tcp: tuple[float, float, float]
    pad: CompliantPad | None = None
    gripper: Gripper | None = None


_GEOM_TYPES = {
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
}

#: Seed 000 sec. 4.1: a polishing head (0.35 kg spindle housing) with a hemispherical felt pad on a 2000 N/m mount
#: (5000 N/m turns the 10 mm height-field facets into +-0.7 N of force ripple, see force_envs.sim.heightfield).
POLISHING_HEAD = Tool(
    name="polishing_head",
    geoms=(
        ToolGeom("cylinder", (0.03, 0.004), pos=(0, 0, 0.004), mass=0.05, rgba=(0.2, 0.2, 0.2, 1)),  # sensor
        ToolGeom("cylinder", (0.022, 0.03), pos=(0, 0, 0.038), mass=0.25),  # spindle housing
    ),
    tcp=(0.0, 0.0, 0.1),
    pad=CompliantPad(
        stiffness=2000.0,
        damping=20.0,
        offset=(0.0, 0.0, 0.076),
        geoms=(
            ToolGeom("cylinder", (0.012, 0.006), pos=(0, 0, 0.006), mass=0.03, collides=False),
            ToolGeom("sphere", (0.012,), pos=(0, 0, 0.012), mass=0.02, rgba=(0.9, 0.85, 0.6, 1)),  # felt
        ),
    ),
)


def _add_geoms(body: mujoco.MjsBody, geoms: tuple[ToolGeom, ...], prefix: str) -> None:
    for i, g in enumerate(geoms):
        if g.type not in _GEOM_TYPES:
            raise ValueError(f"tool geom type {g.type!r} is not one of {sorted(_GEOM_TYPES)}")
        size = np.zeros(3)
        size[: len(g.size)] = g.size
        geom = body.add_geom(
            name=f"{prefix}_{i}", type=_GEOM_TYPES[g.type], size=size, pos=g.pos, quat=g.quat, rgba=g.rgba
        )
        geom.mass = g.mass
        set_contact(geom, TOOL if g.collides else VISUAL)


def add_preloaded_slide(
    body: mujoco.MjsBody,
    name: str,
    stiffness: float,
    preload: float,
    travel: float,
    damping: float,
    armature: float,
    **limit: object,
) -> mujoco.MjsJoint:
    """A spring-loaded slide along the body's z axis: q in [-travel, 0] (m), the spring resting beyond q = 0 so the
    body sits at q = 0 pushed with ``preload`` (N); ``stiffness`` N/m, ``damping`` N s/m, ``armature`` kg.
    ``limit``: extra joint fields (e.g. ``solref_limit``) for the end stops. Pads and push buttons use it."""
    return body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=(0, 0, 1),
        range=(-travel, 0.0),
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        stiffness=(stiffness, 0.0, 0.0),
        springref=preload / stiffness,
        damping=(damping, 0.0, 0.0),
        armature=armature,
        **limit,
    )


def attach_tool(spec: mujoco.MjSpec, flange: str, tool: Tool) -> None:
    """Build ``tool`` under body ``flange``: the F/T site and sensors, rigid geoms, pad on its slide, TCP site."""
    body = spec.body(flange).add_body(name=TOOL_BODY, quat=FLANGE_TO_TOOL_QUAT, gravcomp=1.0)
    body.add_site(name=FT_SITE, size=(0.006, 0, 0), rgba=(1, 0.3, 0.3, 0.5), group=4)
    body.add_site(name=TCP_SITE, pos=tool.tcp, size=(0.004, 0, 0), rgba=(0.3, 1, 0.3, 0.5), group=4)
    _add_geoms(body, tool.geoms, TOOL_BODY)
    if tool.pad is not None:
        pad = tool.pad
        pad_body = body.add_body(name=PAD_BODY, pos=pad.offset, gravcomp=1.0)
        add_preloaded_slide(pad_body, PAD_JOINT, pad.stiffness, pad.preload, pad.travel, pad.damping, armature=1e-3)
        _add_geoms(pad_body, pad.geoms, PAD_BODY)
    if tool.gripper is not None:
        _add_gripper(spec, body, tool.gripper)
    spec.add_sensor(
        name=FORCE_SENSOR, type=mujoco.mjtSensor.mjSENS_FORCE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=FT_SITE
    )
    spec.add_sensor(
        name=TORQUE_SENSOR, type=mujoco.mjtSensor.mjSENS_TORQUE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=FT_SITE
    )


def _add_gripper(spec: mujoco.MjSpec, tool_body: mujoco.MjsBody, gripper: Gripper) -> None:
    """The two finger bodies, their slide joints and force-limited position servos (see :class:`Gripper`)."""
    half = 0.5 * gripper.max_opening
    hx, hy, hz = gripper.finger_size
    for name, side in zip(GRIPPER_FINGERS, (1.0, -1.0), strict=True):
        finger = tool_body.add_body(name=name, pos=(0.0, side * half, gripper.z), gravcomp=1.0)
        finger.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=(0.0, -side, 0.0),
            range=(0.0, half),
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=(gripper.damping, 0.0, 0.0),
            armature=1e-3,
        )
        geom = finger.add_geom(
            name=f"{name}_pad", type=mujoco.mjtGeom.mjGEOM_BOX, size=(hx, hy, hz), pos=(0.0, side * hy, hz)
        )
        geom.rgba = gripper.rgba
        geom.mass = gripper.finger_mass
        set_contact(geom, FINGER)
        geom.priority = 1
        act = spec.add_actuator(name=name, trntype=mujoco.mjtTrn.mjTRN_JOINT, target=name)
        act.set_to_position(kp=gripper.stiffness)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = (0.0, half)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = (-gripper.force, gripper.force)
