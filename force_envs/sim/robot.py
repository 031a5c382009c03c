"""The arm that carries the tool: dm-control's Kinova Jaco 6-DOF, or a floating 6-DOF flange for fast experiments.

Both robots end in a body named :data:`FLANGE` whose frame has -z out of the flange, so tools attach the same way
and the controller (``force_envs.control``) drives either through site actuators. Joint parameters of the Jaco are
corrected as measured in docs/design.md: dm-control ships armature 4 / 2 and frictionloss 2 / 1, which make the arm feel
~100 kg at the tool and friction-stuck by 11-17 mm under torque control; we use armature ~0.1 / 0.05 and
frictionloss 0-0.2 / 0-0.1, randomisable within :class:`JointParams`' ranges.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import mujoco
import numpy as np

from force_envs.sim.contact import ARM, set_contact

#: Name of the body a tool is attached to (prefixed names are resolved by the builders).
FLANGE = "flange"
JACO_PREFIX = "jaco/"
JACO_JOINTS = tuple(f"{JACO_PREFIX}joint_{i}" for i in range(1, 7))
#: Joints without limits, observed as sin/cos (docs/design.md): 1, 4, 5, 6.
JACO_CONTINUOUS = (True, False, False, True, True, True)
#: Peak joint torques (N m) of the Jaco 2 actuators: K75+ for joints 1-3, K58 for joints 4-6.
JACO_TORQUE_LIMITS = (30.5, 30.5, 30.5, 6.8, 6.8, 6.8)
#: Elbow-up configuration with the tool pointing down, TCP at (0.42, 0, 0.10) m: the seed for inverse kinematics.
JACO_HOME = (2.989, 4.067, 1.253, 6.187, 0.379, 6.035)


def jaco_xml_path() -> str:
    """Path of ``jaco_arm.xml`` inside the installed dm-control package (no download)."""
    import dm_control

    path = os.path.join(os.path.dirname(dm_control.__file__), "third_party", "kinova", "jaco_arm.xml")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"dm-control's Jaco model is missing at {path}; reinstall dm-control")
    return path


@dataclass(frozen=True)
class JointParams:
    """Per-joint passive parameters of the Jaco and the ranges they are drawn from when randomised.

    Attributes:
        armature_large, armature_small: rotor inertia (kg m^2) of joints 1-3 and 4-6.
        frictionloss_large, frictionloss_small: dry friction (N m) of joints 1-3 and 4-6.
        damping: viscous joint damping (N m s / rad), all joints.
        *_range: (low, high) of the uniform draw used by :meth:`sample`.
    """

    armature_large: float = 0.1
    armature_small: float = 0.05
    frictionloss_large: float = 0.1
    frictionloss_small: float = 0.05
    damping: float = 0.01
    armature_large_range: tuple[float, float] = (0.08, 0.12)
    armature_small_range: tuple[float, float] = (0.04, 0.06)
    frictionloss_large_range: tuple[float, float] = (0.0, 0.2)
    frictionloss_small_range: tuple[float, float] = (0.0, 0.1)

    def sample(self, rng: np.random.Generator) -> JointParams:
        """A copy with armature and friction drawn uniformly from the ranges."""
        u = rng.uniform
        return JointParams(
            armature_large=u(*self.armature_large_range),
            armature_small=u(*self.armature_small_range),
            frictionloss_large=u(*self.frictionloss_large_range),
            frictionloss_small=u(*self.frictionloss_small_range),
            damping=self.damping,
            armature_large_range=self.armature_large_range,
            armature_small_range=self.armature_small_range,
            frictionloss_large_range=self.frictionloss_large_range,
            frictionloss_small_range=self.frictionloss_small_range,
        )

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(armature, frictionloss, damping), each (6,), in joint order 1..6."""
        arm = np.array([self.armature_large] * 3 + [self.armature_small] * 3)
        fric = np.array([self.frictionloss_large] * 3 + [self.frictionloss_small] * 3)
        return arm, fric, np.full(6, self.damping)


@dataclass(frozen=True)
class RobotInfo:
    """What the env and controller need to know about the robot that was built.

    Attributes:
        name: ``"jaco"`` or ``"floating"``.
        joint_names: names of the robot's joints in the compiled model (the floating robot's free joint is one).
        continuous: per joint in ``joint_names`` (hinges only), whether it is unlimited and observed as sin/cos.
    """

    name: str
    joint_names: tuple[str, ...]
    continuous: tuple[bool, ...] = field(default=())


def add_jaco(spec: mujoco.MjSpec, params: JointParams, base_pos: tuple[float, float, float]) -> RobotInfo:
    """Attach the Jaco to ``spec``'s world at ``base_pos`` (m), with corrected joints and gravity compensation.

    Gravity compensation is ``body.gravcomp = 1`` on every arm and tool body with ``joint.actgravcomp`` on the arm
    joints, so it is carried by the joint actuators, counts against their torque limits, and the F/T sensor still
    feels the tool's weight (MuJoCo's ``cfrc_int`` is unaffected by generalised forces).
    """
    arm = mujoco.MjSpec.from_file(jaco_xml_path())
    frame = spec.worldbody.add_frame(pos=base_pos)
    spec.attach(arm, prefix=JACO_PREFIX, frame=frame)
    armature, friction, damping = params.arrays()
    for i, name in enumerate(JACO_JOINTS):
        joint = spec.joint(name)
        joint.armature = armature[i]
        joint.frictionloss = friction[i]
        joint.damping = (damping[i], 0.0, 0.0)
        joint.actgravcomp = 1
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.actfrcrange = (-JACO_TORQUE_LIMITS[i], JACO_TORQUE_LIMITS[i])
    for body in spec.bodies:
        if body.name.startswith(JACO_PREFIX):
            body.gravcomp = 1.0
    for geom in spec.geoms:
        if geom.name.startswith(JACO_PREFIX):
            set_contact(geom, ARM)
    # The flange frame is b_6's frame: -z points out of the flange.
    flange = spec.body(f"{JACO_PREFIX}b_6").add_body(name=FLANGE)
    flange.gravcomp = 1.0
    return RobotInfo("jaco", JACO_JOINTS, JACO_CONTINUOUS)


def add_floating(spec: mujoco.MjSpec, mass: float = 1.5, inertia: float = 0.01) -> RobotInfo:
    """Add a free-floating flange body (``mass`` kg, ``inertia`` kg m^2 about each axis, gravity-compensated)
    driven by the same site actuators.

    The defaults are of the order of the Jaco's apparent mass and inertia at the tool. A much lighter flange
    (0.5 kg, 3e-4 kg m^2) rocks on a compliant pad under hand guidance: measured 15 % of steps out of contact.

    Its frame, like the Jaco's flange, points -z at the tool. The body starts at the world origin; the env places
    it at the task's start pose through the free joint's qpos.
    """
    flange = spec.worldbody.add_body(name=FLANGE, gravcomp=1.0)
    flange.add_freejoint(name="floating/free")
    flange.mass = mass
    flange.inertia = (inertia, inertia, inertia)
    flange.explicitinertial = True
    return RobotInfo("floating", ("floating/free",))
