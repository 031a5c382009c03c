"""Scene assembly: world, table, robot, tool; physics options.

World frame = robot base frame: origin at the Jaco's base on the table top, z up, x toward the work area. Tasks add
their fixtures (workpieces, doors, boxes) in this frame through a callback, and the control layer adds its
actuators, before :func:`compile_scene` turns the spec into a model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco

from force_envs.sim.contact import RIGID_FIXTURE, VISUAL, set_contact
from force_envs.sim.robot import FLANGE, JointParams, RobotInfo, add_floating, add_jaco
from force_envs.sim.tool import Tool, attach_tool

#: Physics step (s). docs/design.md: 2 ms was enough for the impedance law; 1 ms changed nothing.
TIMESTEP = 0.002
TABLE_TOP_Z = 0.0
ROBOTS = ("jaco", "floating")


@dataclass(frozen=True)
class SceneInfo:
    """Handles of a built scene: the robot description and the tool it carries."""

    robot: RobotInfo
    tool: Tool


def build_scene(
    robot: str,
    tool: Tool,
    joint_params: JointParams | None = None,
    add_fixtures: Callable[[mujoco.MjSpec], None] | None = None,
) -> tuple[mujoco.MjSpec, SceneInfo]:
    """An uncompiled spec with table, lights, cameras, the robot (``"jaco"`` or ``"floating"``) and its tool.

    Args:
        robot: which arm carries the tool.
        tool: what hangs below the F/T sensor.
        joint_params: Jaco joint parameters (ignored for the floating robot); the corrected defaults if ``None``.
        add_fixtures: a task's callback adding its own bodies to the world, in the base frame (m).
    """
    if robot not in ROBOTS:
        raise ValueError(f"robot must be one of {ROBOTS}, got {robot!r}")
    spec = mujoco.MjSpec()
    spec.modelname = "force_envs"
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # Elliptic friction cones: with pyramidal ones a 10 N push on the compliant pad oscillated 10 +- 5 N.
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    # Convex collision (arm meshes near the table and workpiece) to 0.1 mm instead of 1 um: 40 % faster env steps
    # in contact with bit-identical pad forces on a polishing stroke (the pad's sphere-height-field contacts do
    # not depend on it).
    spec.option.ccd_tolerance = 1e-4
    spec.compiler.degree = False
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480

    world = spec.worldbody
    world.add_light(pos=(0.3, -0.6, 1.6), dir=(0, 0.4, -1), diffuse=(0.8, 0.8, 0.8))
    world.add_light(pos=(0.6, 0.6, 1.6), dir=(-0.2, -0.4, -1), diffuse=(0.4, 0.4, 0.4))
    table = world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=(0.6, 0.7, 0.02),
        pos=(0.35, 0.0, TABLE_TOP_Z - 0.02),
        rgba=(0.55, 0.45, 0.35, 1),
    )
    set_contact(table, RIGID_FIXTURE)
    floor = world.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=(2, 2, 0.1), pos=(0, 0, -0.75), rgba=(0.3, 0.3, 0.3, 1)
    )
    set_contact(floor, VISUAL)
    world.add_camera(name="front", pos=(1.3, 0.0, 0.75), xyaxes=(0, 1, 0, -0.5, 0, 0.87))
    world.add_camera(name="side", pos=(0.45, -1.1, 0.55), xyaxes=(1, 0, 0, 0, 0.45, 0.89))

    if robot == "jaco":
        info = add_jaco(spec, joint_params or JointParams(), base_pos=(0.0, 0.0, TABLE_TOP_Z))
    else:
        info = add_floating(spec)
    attach_tool(spec, FLANGE, tool)
    if add_fixtures is not None:
        add_fixtures(spec)
    return spec, SceneInfo(robot=info, tool=tool)


def compile_scene(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile ``spec``, turning MuJoCo's compiler errors into a ``ValueError`` that names the spec."""
    try:
        return spec.compile()
    except ValueError as exc:  # mujoco raises ValueError with the compiler message
        raise ValueError(f"scene {spec.modelname!r} failed to compile: {exc}") from exc
