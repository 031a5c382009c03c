"""Dynamics randomisation: one documented keyword set of per-episode scale factors (``randomize_dynamics``).

FORGE (Noseworthy et al. 2024, "FORGE: Force-Guided Exploration for Robust Contact-Rich Manipulation under
Uncertainty") trains with dynamics randomisation (friction, object mass, controller gains) and transfers zero-shot.
This is that set for these scenes, each factor drawn uniformly from its range at every reset from the env's RNG
(so ``reset(seed=s)`` replays bit for bit) and applied to the nominal values the compiled model holds. Ranges are
real spreads, narrower than FORGE's (Isaac Lab's FORGE configuration: the fixed part's static friction 0.25-1.25
absolute, the held part's mass +-5 g, the proportional gains x(1 + U(0, 0.41)) or its reciprocal per axis); a wider
set is a dict away.

==============  =============  ======================================================================================
factor          documented     what it scales (found in the compiled model, see :class:`DynamicsTargets`); reason
==============  =============  ======================================================================================
``friction``    (0.8, 1.2)     the friction coefficients (sliding, torsional, rolling) of every colliding geom but the
                               arm's links: table, workpieces, fixtures, the garment, boxes, handles, *and* the tool's
                               contact geoms (pads, tips, fingers), and of explicit contact pairs without an arm
                               geom (a pair overrides its geoms' friction and ignores their contype). One
                               material pair's measured coefficient spreads by about +-20 % with finish, humidity,
                               wear and dirt (a steel soleplate on cotton, felt on lacquer, rubber on card; assumed).
                               The tool's geoms are scaled too because MuJoCo takes a contact's friction from the
                               larger of its two geoms (or from the higher-priority one outright): scaling one side
                               only is masked where the other is as large (the polishing felt, 0.3, on the 0.3
                               workpiece: x0.8 would change nothing) or has priority (the gripper fingers, the
                               garment, the button cap). Scaled on both sides, every contact's friction is exactly
                               the factor times its nominal value.
``stiffness``   (0.9, 1.1)     ``jnt_stiffness`` of every sprung joint outside the robot and its tool (the button's
                               return spring, the door closer, the push bar's and lever's return springs; the preload
                               a ``springref`` gives scales with it: the same spring, installed alike), and the force
                               of an actuator used as a mechanism force element on such a joint (the button's detent
                               muscle: its peak force), so the button's whole force-travel curve scales by one
                               factor. A stock spring's rate is specified to about +-10 % (a typical catalogue
                               tolerance; assumed). Not the tool's compliant
                               pad: it is part of the robot's own tool, which a real cell calibrates once. Door's own
                               hidden +-10 % spring draw (its ``priv_spring_scale``) composes: the factor multiplies
                               what the task wrote.
``damping``     (0.8, 1.25)    ``dof_damping`` of the same joints' degrees of freedom (door hinge, bar, lever,
                               button). Viscous damping of hinges, closers and switches is loosely specified and moves
                               with grease and temperature: a log-symmetric +-25 % (1 / 1.25 = 0.8; assumed).
``mass``        (0.8, 1.2)     ``body_mass`` and ``body_inertia`` (one factor: same shape, another density) of every
                               body that moves (on a joint of its own or welded to one) and is neither the robot's
                               nor the tool's: BoxPick's boxes, the door panel with its bar or lever, the button cap.
                               Object masses are known to about +-20 % (a filled card box's contents, a board's
                               density; assumed). The tool's mass is not scaled:
                               the F/T gravity compensation uses the mass calibrated at build time, as a real
                               robot's payload setting, and that setting comes from identifying the real tool. The
                               model's derived constants (subtree masses, the contact solver's inverse weights, the
                               mean inertia) are recomputed with ``mj_setConst``, as if compiled with these masses.
``gain``        (0.85, 1.15)   two draws: the realised translational and rotational Cartesian stiffness of the
                               impedance controller, each axis group one factor times the commanded stiffness
                               (:meth:`~force_envs.control.impedance.ImpedanceController.set_gain_error`), with the
                               damping derived from the realised stiffness at the commanded damping ratio. On a real
                               torque-controlled arm the realised stiffness differs from the commanded one by
                               ~5-15 % (joint friction, torque-sensing calibration, model errors; assumed). The
                               feed-forward wrench is not scaled.
``joints``      True           the Jaco's joint armature and friction, drawn from the ranges of
                               :class:`~force_envs.sim.robot.JointParams` as ``randomize_joints=True`` does (either
                               keyword turns that one draw on; the floating robot has no such joints). The design
                               brief's prototype measured these ranges on the Jaco under torque control.
==============  =============  ======================================================================================

A range ``(1.0, 1.0)`` keeps that quantity nominal (its draw still happens, so the other factors of a seed stay the
same). The factors are hidden state: not in the observation; the env keeps the episode's draw as
``env.unwrapped.priv_dynamics`` (:class:`DynamicsFactors`).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from typing import Any

import mujoco
import numpy as np

from force_envs.checks import check_bool

#: The quantities with a scale-factor range, in the order :meth:`DynamicsRandomization.sample` draws them (``gain``
#: twice: translational, then rotational).
RANGE_FIELDS = ("friction", "stiffness", "damping", "mass", "gain")
#: Index of a muscle actuator's peak force in ``actuator_gainprm`` / ``actuator_biasprm`` (MuJoCo's muscle layout).
MUSCLE_FORCE = 2


def _check_range(name: str, value: Any) -> tuple[float, float]:
    """``value`` as ``(low, high)`` floats if it is two finite real numbers with 0 < low <= high, else an error."""
    wanted = f"{name} must be a range (low, high) of scale factors with 0 < low <= high, both finite"
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise TypeError(f"{wanted}, got {value!r}")
    if any(isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real) for x in value):
        raise TypeError(f"{wanted}, got {value!r}")
    low, high = float(value[0]), float(value[1])
    if not (math.isfinite(high) and 0.0 < low <= high):  # NaN fails
        raise ValueError(f"{wanted}, got {value!r}")
    return low, high


@dataclass(frozen=True)
class DynamicsFactors:
    """One episode's draw: dimensionless multipliers of the nominal values (see the module docstring)."""

    friction: float
    stiffness: float
    damping: float
    mass: float
    gain_pos: float
    gain_rot: float


@dataclass(frozen=True)
class DynamicsRandomization:
    """Ranges ``(low, high)`` of the per-episode scale factors (0 < low <= high, finite) and the joint-parameter
    switch. The defaults are the documented set (module docstring); ``dataclasses.asdict`` / :meth:`from_dict` carry
    it through ``EnvSpec.to_json``."""

    friction: tuple[float, float] = (0.8, 1.2)
    stiffness: tuple[float, float] = (0.9, 1.1)
    damping: tuple[float, float] = (0.8, 1.25)
    mass: tuple[float, float] = (0.8, 1.2)
    gain: tuple[float, float] = (0.85, 1.15)
    joints: bool = True

    def __post_init__(self) -> None:
        for name in RANGE_FIELDS:
            object.__setattr__(self, name, _check_range(f"DynamicsRandomization.{name}", getattr(self, name)))
        object.__setattr__(self, "joints", check_bool("DynamicsRandomization.joints", self.joints))

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> DynamicsRandomization:
        """The inverse of ``dataclasses.asdict`` (JSON turns the tuples into lists); fields left out keep the
        documented values. Unknown keys raise ``TypeError`` naming the fields."""
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise TypeError(f"unknown DynamicsRandomization field(s) {unknown}; fields: {names}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})

    def sample(self, rng: np.random.Generator) -> DynamicsFactors:
        """This episode's factors, uniform in the ranges: six draws from ``rng`` in the order of
        :class:`DynamicsFactors`, whatever the ranges."""
        ranges = [self.friction, self.stiffness, self.damping, self.mass, self.gain, self.gain]
        low, high = np.array(ranges).T
        return DynamicsFactors(*(float(x) for x in rng.uniform(low, high)))


#: The documented set (``randomize_dynamics=True``).
DEFAULT_DYNAMICS = DynamicsRandomization()


def as_dynamics_randomization(value: Any) -> DynamicsRandomization | None:
    """The env's ``randomize_dynamics`` keyword: ``False`` -> ``None`` (off), ``True`` -> :data:`DEFAULT_DYNAMICS`,
    a dict of fields (what ``EnvSpec.to_json`` stores) -> :meth:`DynamicsRandomization.from_dict`, an instance ->
    itself; anything else ``TypeError``."""
    if isinstance(value, (bool, np.bool_)):
        return DEFAULT_DYNAMICS if value else None
    if isinstance(value, DynamicsRandomization):
        return value
    if isinstance(value, dict):
        try:
            return DynamicsRandomization.from_dict(value)
        except TypeError as exc:
            raise TypeError(f"randomize_dynamics: {exc}") from exc
    raise TypeError(
        f"randomize_dynamics must be True, False, a DynamicsRandomization or a dict of its fields, got {value!r}"
    )


def _subtree(model: mujoco.MjModel, root: int) -> np.ndarray:
    """Mask (nbody,) of body ``root`` and its descendants (bodies are numbered parents first)."""
    inside = np.zeros(model.nbody, dtype=bool)
    inside[root] = True
    for b in range(root + 1, model.nbody):
        inside[b] = inside[model.body_parentid[b]]
    return inside


@dataclass(frozen=True, eq=False)  # arrays: compared by identity
class DynamicsTargets:
    """Ids of what each factor scales in a compiled model (module docstring). Arrays of ids, sorted."""

    geoms: np.ndarray  # friction: colliding geoms that are not the arm's links
    pairs: np.ndarray  # friction: explicit contact pairs of which neither geom is the arm's
    joints: np.ndarray  # stiffness: sprung joints outside the robot (with its tool)
    dofs: np.ndarray  # damping: damped degrees of freedom of the joints outside the robot
    actuators: np.ndarray  # stiffness: actuators on those joints (mechanism force elements)
    bodies: np.ndarray  # mass: moving bodies with mass outside the robot

    @classmethod
    def find(cls, model: mujoco.MjModel, robot_joint: str, tool_body: str) -> DynamicsTargets:
        """Search ``model``: the robot is the kinematic tree holding joint ``robot_joint`` (the tool hangs in it),
        the tool the subtree of body ``tool_body``; everything else is the scene."""
        robot = model.body_rootid == model.body_rootid[model.jnt_bodyid[model.joint(robot_joint).id]]
        arm = robot & ~_subtree(model, model.body(tool_body).id)
        colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        not_arm = ~arm[model.geom_bodyid]
        geoms = np.flatnonzero(colliding & not_arm)
        pairs = np.flatnonzero(not_arm[model.pair_geom1] & not_arm[model.pair_geom2])  # pairs bypass contype
        scene_joint = ~robot[model.jnt_bodyid]
        joints = np.flatnonzero(scene_joint & (model.jnt_stiffness != 0))
        dofs = np.flatnonzero(scene_joint[model.dof_jntid] & (model.dof_damping != 0))
        on_joint = np.isin(model.actuator_trntype, [mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtTrn.mjTRN_JOINTINPARENT])
        actuators = np.array([a for a in np.flatnonzero(on_joint) if scene_joint[model.actuator_trnid[a, 0]]], int)
        moving = (model.body_weldid != 0) & (model.body_mocapid < 0) & ~robot & (model.body_mass > 0)
        return cls(geoms, pairs, joints, dofs, actuators, np.flatnonzero(moving))

    def names(self, model: mujoco.MjModel) -> dict[str, list[str]]:
        """The targets by name (``"#<id>"`` for an unnamed one), per model field (for documentation and tests)."""
        name = lambda kind, ids: [mujoco.mj_id2name(model, kind, int(i)) or f"#{i}" for i in ids]  # noqa: E731
        obj = mujoco.mjtObj
        return {
            "geom_friction": name(obj.mjOBJ_GEOM, self.geoms),
            "pair_friction": name(obj.mjOBJ_PAIR, self.pairs),
            "jnt_stiffness": name(obj.mjOBJ_JOINT, self.joints),
            "dof_damping": name(obj.mjOBJ_JOINT, model.dof_jntid[self.dofs]),
            "actuator_force": name(obj.mjOBJ_ACTUATOR, self.actuators),
            "body_mass": name(obj.mjOBJ_BODY, self.bodies),
        }


class DynamicsScaler:
    """Holds the nominal values of a :class:`DynamicsTargets`' fields (read once, at build time) and writes them
    back scaled. Each reset: :meth:`restore` (nominal), the task's own reset (it may write some of them, e.g. Door's
    spring), then :meth:`scale` multiplies what is there, so scaling never compounds across resets."""

    def __init__(self, model: mujoco.MjModel, targets: DynamicsTargets) -> None:
        self.targets = t = targets
        self._scratch = mujoco.MjData(model)  # for mj_setConst, which works at qpos0 and must not touch the env's
        self._friction = model.geom_friction[t.geoms].copy()
        self._pair_friction = model.pair_friction[t.pairs].copy()
        self._stiffness = model.jnt_stiffness[t.joints].copy()
        self._damping = model.dof_damping[t.dofs].copy()
        self._gainprm = model.actuator_gainprm[t.actuators].copy()
        self._biasprm = model.actuator_biasprm[t.actuators].copy()
        self._mass = model.body_mass[t.bodies].copy()
        self._inertia = model.body_inertia[t.bodies].copy()
        # Which gain/bias parameters are forces: a muscle's peak force only; every parameter of a fixed/affine
        # element (force = gain * ctrl + bias is linear in them).
        muscle = model.actuator_gaintype[t.actuators] == mujoco.mjtGain.mjGAIN_MUSCLE
        self._force_prm = np.where(muscle[:, None], np.arange(self._gainprm.shape[1]) == MUSCLE_FORCE, True)

    def restore(self, model: mujoco.MjModel) -> None:
        """Write the nominal values back."""
        t = self.targets
        model.geom_friction[t.geoms] = self._friction
        model.pair_friction[t.pairs] = self._pair_friction
        model.jnt_stiffness[t.joints] = self._stiffness
        model.dof_damping[t.dofs] = self._damping
        model.actuator_gainprm[t.actuators] = self._gainprm
        model.actuator_biasprm[t.actuators] = self._biasprm
        model.body_mass[t.bodies] = self._mass
        model.body_inertia[t.bodies] = self._inertia

    def scale(self, model: mujoco.MjModel, factors: DynamicsFactors) -> None:
        """Multiply the current values by ``factors`` (after :meth:`restore`) and recompute the model's constants."""
        t = self.targets
        model.geom_friction[t.geoms] *= factors.friction
        model.pair_friction[t.pairs] *= factors.friction
        model.jnt_stiffness[t.joints] *= factors.stiffness
        model.dof_damping[t.dofs] *= factors.damping
        gain = np.where(self._force_prm, factors.stiffness, 1.0)
        model.actuator_gainprm[t.actuators] *= gain
        model.actuator_biasprm[t.actuators] *= gain
        model.body_mass[t.bodies] *= factors.mass
        model.body_inertia[t.bodies] *= factors.mass
        mujoco.mj_setConst(model, self._scratch)
