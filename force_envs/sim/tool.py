"""Declarative tools and the tool mount: flange -> 6-axis F/T sensor -> tool.

A :class:`Tool` says what hangs below the sensor: rigid geoms, an optional passive compliant pad on a slide joint
(the "elastic mechanism" of seed 000 sec. 4.2, the compliant heads DESIGN.md found necessary to slide at 10 N
without chatter), and the tool centre point (TCP). :func:`attach_tool` builds it under the robot's flange.

Tool frame: origin at the sensor, +z pointing away from the flange along the tool (the flange body's -z), so with
the tool pointing down the tool z axis is world -z. The sensor site ``ft`` and the ``tcp`` site share this
orientation. MuJoCo's ``force``/``torque`` sensors on ``ft`` report the wrench the flange exerts on everything below
it, in the ``ft`` frame (DESIGN.md: a hanging 0.4 kg tool reads (0, 0, -3.92) N).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from force_envs.sim.contact import TOOL, VISUAL, set_contact

FT_SITE = "ft"
TCP_SITE = "tcp"
TOOL_BODY = "tool"
PAD_BODY = "tool_pad"
PAD_JOINT = "tool_pad_slide"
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


@dataclass(frozen=True)
class Tool:
    """What is mounted below the F/T sensor.

    Attributes:
        name: for docs and logs.
        geoms: rigid part, in the tool frame.
        tcp: tool centre point (m, tool frame): where the controller places the target pose. For a compliant tool it
            is where the pad's contact point sits when the pad is unloaded.
        pad: the compliant part, or ``None`` for a rigid tool.
    """

    name: str
    geoms: tuple[ToolGeom, ...]
    tcp: tuple[float, float, float]
    pad: CompliantPad | None = None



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


def attach_tool(spec: mujoco.MjSpec, flange: str, tool: Tool) -> None:
    """Build ``tool`` under body ``flange``: the F/T site and sensors, rigid geoms, pad on its slide, TCP site."""
    body = spec.body(flange).add_body(name=TOOL_BODY, quat=FLANGE_TO_TOOL_QUAT, gravcomp=1.0)
    body.add_site(name=FT_SITE, size=(0.006, 0, 0), rgba=(1, 0.3, 0.3, 0.5), group=4)
    body.add_site(name=TCP_SITE, pos=tool.tcp, size=(0.004, 0, 0), rgba=(0.3, 1, 0.3, 0.5), group=4)
    _add_geoms(body, tool.geoms, TOOL_BODY)
    if tool.pad is not None:
        pad = tool.pad
        pad_body = body.add_body(name=PAD_BODY, pos=pad.offset, gravcomp=1.0)
        # q > 0 moves the pad away from the flange; the spring rests beyond the travel end so the pad is preloaded.
        pad_body.add_joint(
            name=PAD_JOINT,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=(0, 0, 1),
            range=(-pad.travel, 0.0),
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            stiffness=(pad.stiffness, 0.0, 0.0),
            springref=pad.preload / pad.stiffness,
            damping=(pad.damping, 0.0, 0.0),
            armature=1e-3,
        )
        _add_geoms(pad_body, pad.geoms, PAD_BODY)
    spec.add_sensor(
        name=FORCE_SENSOR, type=mujoco.mjtSensor.mjSENS_FORCE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=FT_SITE
    )
    spec.add_sensor(
        name=TORQUE_SENSOR, type=mujoco.mjtSensor.mjSENS_TORQUE, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=FT_SITE
    )
