"""The base Gymnasium env: owns the loop, the robot, the controller and the sensor model; a :class:`Task` owns the rest.

Observation (a ``Dict``; all base frame, SI units):

==================  =========  =================================================================================
key                 shape      meaning
==================  =========  =================================================================================
``tcp_pos``         (3,)       tool centre point position (m)
``tcp_quat``        (4,)       TCP orientation (w, x, y, z); the tool z axis points away from the flange
``tcp_linvel``      (3,)       TCP linear velocity (m/s)
``tcp_angvel``      (3,)       TCP angular velocity (rad/s)
``wrench``          (6,)       sensed external wrench on the tool, gravity-compensated, sensor frame (N, N m)
``wrench_world``    (6,)       the same in the base frame
``wrench_raw``      (6,)       raw sensor reading (flange on tool, sensor frame, weight included)
``joint_pos``       (10,)/(7,) Jaco: (sin, cos) of continuous joints 1, 4, 5, 6 then joints 2, 3 (rad);
                               floating: free-joint position (3) and quaternion (4)
``joint_vel``       (6,)       joint velocities (rad/s; floating: linear then angular velocity)
``time``            (1,)       elapsed episode time (s)
``gripper``         (1,)       only with a gripper tool: opening between the finger pads (m)
task keys                      the task's public inputs (see the task's docstring)
``priv_*``                     hidden task state, only with ``privileged=True``
==================  =========  =================================================================================

Action: see :mod:`force_envs.control.action_modes` (``control=`` keyword). When the task's tool has a
:class:`~force_envs.sim.tool.Gripper`, every mode's action gets one more trailing dimension in [-1, 1], the gripper
command (seed 004's pedal: +1 open, -1 closed, see :meth:`Gripper.finger_target`); the gravity compensation of the
wrench then includes the fingers' mass (they hang below the sensor). Without a gripper nothing changes.

``info`` always has ``is_success``, ``physics_diverged``, ``ft_saturated`` and ``protective_stop``; every step the
task scores also has the task's reward terms, ``reward_<term>``, which sum to the reward (a diverged step is not
scored: reward 0, no terms); the task's metrics are added when the episode ends (terminated or truncated), with
``energy`` (J): seed 000 eq. 10 with the joint mechanical power sum_i |tau_i qdot_i| standing in for U_i I_i,
sampled once per control step (hinge joints; for the floating robot its free joint's generalised forces).

Faults (checked once per control step on arrays the step computes anyway):

- ``ft_saturated``: a channel of the F/T sensor's raw sample reached its range (``ft_range``, default the sensor
  profile's, an ATI Mini45's for the ideal sensor, :data:`force_envs.ft_sensor.MINI45_RANGE`); the reading is
  clipped there, as a real sensor's is.
- ``protective_stop``: the true external force on the tool (noise-free, unsaturated, the simulator's) exceeded the
  task's :attr:`~force_envs.tasks.base.Task.max_contact_force`, as a real arm's protective stop does; the episode is
  truncated. ``protective_stop=False`` disables it (the flag then stays ``False``).
- ``physics_diverged``: MuJoCo raised a bad-qacc/qvel/qpos warning in any substep (it then resets the state
  silently), or the TCP left the plausible region before that: faster than :data:`MAX_TCP_SPEED` (m/s) or
  :data:`MAX_TCP_ANGULAR_SPEED` (rad/s), farther than :data:`MAX_TCP_DISTANCE` (m) from the base, or more than
  :data:`MAX_TABLE_PENETRATION` (m) below the table top. The episode is truncated, the task does not score that
  step (reward 0), ``is_success`` is ``False`` and every numeric metric is NaN (a diverged run measured nothing).

Dynamics randomisation (``randomize_dynamics``; FORGE, Noseworthy et al. 2024, trains with it and transfers
zero-shot): each reset draws dimensionless factors from the env's RNG and scales the compiled model's nominal values
(:mod:`force_envs.randomization` has each factor's reason and exactly what it touches). The documented set
(``randomize_dynamics=True``, :data:`~force_envs.randomization.DEFAULT_DYNAMICS`):

==============  ============  =====================================================================================
factor          range         scales
==============  ============  =====================================================================================
``friction``    0.8-1.2       friction of every colliding geom but the arm's links, the tool's contact geoms
                              included (MuJoCo takes the larger geom's or the priority geom's friction), and of
                              contact pairs: every contact's friction scales by the factor (+-20 %: one material
                              pair's spread, e.g. a soleplate on cotton)
``stiffness``   0.9-1.1       springs of joints outside the robot and tool (button, door closer, bar, lever) and
                              mechanism force actuators (the button's detent): a spring's rate tolerance, +-10 %;
                              not the tool's pad (the robot's own, calibrated tool)
``damping``     0.8-1.25      viscous damping of those joints (hinges, closers, switches: loosely specified)
``mass``        0.8-1.2       mass and inertia of moving scene bodies (boxes, door panel, bar, lever, button cap):
                              an object's mass tolerance; not the tool (the F/T compensation keeps its nominal mass,
                              as a robot's payload setting)
``gain``        0.85-1.15     two factors, realised / commanded translational and rotational Cartesian stiffness,
                              damping derived from the realised stiffness (a real arm's ~5-15 %)
``joints``      on            the Jaco's armature and friction (:class:`JointParams`), as ``randomize_joints``
==============  ============  =====================================================================================

Off by default: then nothing is drawn or written (physics bit-identical to an env without the keyword). The drawn
factors are hidden state, not observed: ``env.unwrapped.priv_dynamics`` (a :class:`DynamicsFactors`, ``None`` when
off) holds the episode's draw; ``env.unwrapped.dynamics_targets`` what they touch.

MuJoCo's own warnings go to the ``logging`` logger ``"force_envs.mujoco"`` (not to a ``MUJOCO_LOG.TXT`` file in the
working directory).

Timing: set ``env.unwrapped.timing = StepTiming()`` (:mod:`force_envs.timing`) and each ``step()`` adds its wall time,
and that of the ``mujoco.mj_step`` call inside it, to that object; ``None`` (the default) times nothing.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from force_envs.checks import check_bool, check_options, check_real, check_vector
from force_envs.control.action_modes import make_mode
from force_envs.control.impedance import ImpedanceController, add_impedance_actuators, as_slice
from force_envs.ft_sensor import MINI45_RANGE, FTNoise, FTSensor
from force_envs.randomization import (
    DynamicsFactors,
    DynamicsRandomization,
    DynamicsScaler,
    DynamicsTargets,
    as_dynamics_randomization,
)
from force_envs.sensor_profiles import IDEAL, profile
from force_envs.sim.kinematics import solve_site_ik
from force_envs.sim.robot import FLANGE, JACO_HOME, JointParams
from force_envs.sim.rotations import CONJ, quat_mul
from force_envs.sim.scene import TABLE_TOP_Z, build_scene, compile_scene
from force_envs.sim.tool import FLANGE_TO_TOOL_QUAT, GRIPPER_FINGERS, TCP_SITE, TOOL_BODY
from force_envs.tasks.base import StepState, Task
from force_envs.timing import StepTiming

#: MuJoCo resets the simulation silently when one of these fires (docs/design.md); we end the episode with a flag.
_DIVERGENCE = [
    int(w)
    for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQPOS)
]
#: Divergence bounds on the TCP (see the module docstring). The teachers peak at 0.39 m/s and 1.4 rad/s (Door, both
#: robots); a diverging simulation passes these bounds steps before MuJoCo's own warning fires.
MAX_TCP_SPEED = 5.0  # m/s
MAX_TCP_ANGULAR_SPEED = 30.0  # rad/s
MAX_TCP_DISTANCE = 1.5  # m from the base origin
MAX_TABLE_PENETRATION = 0.05  # m below the table top (the table is 4 cm thick)

#: Control periods per time constant of the impedance set-point filter (:mod:`force_envs.control.impedance`): tau =
#: dt / 4 (s). A new target is then 98 % (1 - e^-4) reached within the control period that commands it, so the
#: servos track the commanded path with under 2 % of a step's lag, while the step is still spread over the period
#: instead of landing as a jump (an unfiltered 5 cm jump gives a 14.7 N inertial transient, docs/design.md).
SETPOINT_FILTER_PERIODS = 4.0

# Start-pose inverse kinematics of the Jaco (ForceEnv._place_robot). The IK is local and restarts are cheap, so it
# restarts from several seeds: the home pose with the last joint turned by each of IK_YAW_SEEDS (rad; a tool yaw near
# 180 degrees is where a local IK stalls), then again in IK_ROUNDS - 1 more rounds with each joint j (1-6) perturbed
# by IK_PERTURBATION * round * sin(j (k + IK_PHASE)) rad at restart k. IK_PHASE is an arbitrary offset that makes the
# six perturbations differ from restart to restart without a random draw: a reset's start pose does not consume the
# env's RNG (and changing any of these constants changes Jaco start poses, hence every recorded demonstration).
IK_YAW_SEEDS = (0.0, np.pi, np.pi / 2, -np.pi / 2)  # rad
IK_ROUNDS = 4  # 4 x 4 = 16 restarts; the rounds perturb by up to 0, 0.15, 0.30, 0.45 rad per joint
IK_PERTURBATION = 0.15  # rad per round
IK_PHASE = 1.3  # dimensionless
#: IK residual (m, position error + 0.1 m/rad x orientation error, :func:`force_envs.sim.kinematics.solve_site_ik`)
#: that ends the restarts: 0.1 mm, far below the tasks' start jitter (5-10 mm).
IK_GOOD = 1e-4
#: The largest IK residual (m) a start pose is accepted with; beyond it the pose counts as unreachable.
IK_ACCEPT = 1e-3

_LOG = logging.getLogger("force_envs.mujoco")


def _log_mujoco_warning(message: str) -> None:
    """MuJoCo's warning handler: to Python logging instead of ``MUJOCO_LOG.TXT`` in the working directory."""
    _LOG.warning("MuJoCo: %s", message)


mujoco.set_mju_user_warning(_log_mujoco_warning)


#: ``ft_range``'s default: the range of the sensor profile ``ft_noise`` names (the Mini45's otherwise).
PROFILE_RANGE = "profile"


def _ft_noise(value: FTNoise | dict | str | None, task: Task) -> tuple[FTNoise, tuple[float, ...]]:
    """``ft_noise`` as an :class:`FTNoise` and the range (N, N m) that goes with it: a profile's own, the Mini45's
    for ``None`` and for a custom :class:`FTNoise` or dict of its fields (what ``EnvSpec.to_json`` stores)."""
    if value is None:
        value = IDEAL.name
    if isinstance(value, str):
        name = task.paper_sensor if value == "paper" else value
        if name is None:
            raise ValueError(f"ft_noise='paper': {type(task).__name__} names no paper sensor (Task.paper_sensor)")
        try:
            sensor = profile(name)
        except ValueError as exc:
            raise ValueError(f"ft_noise: {exc}, or 'paper' (the task's paper's sensor)") from exc
        return sensor.noise, sensor.wrench_range
    if isinstance(value, FTNoise):
        return value, MINI45_RANGE
    if isinstance(value, dict):
        try:
            return FTNoise.from_dict(value), MINI45_RANGE
        except TypeError as exc:
            raise TypeError(f"ft_noise: {exc}") from exc
    raise TypeError(
        "ft_noise must be None, a sensor profile name (force_envs.sensor_profiles.PROFILES), 'paper', an FTNoise or "
        f"a dict of its fields, got {value!r}"
    )


def _nan_metrics(info: dict[str, Any]) -> dict[str, float]:
    """NaN for every numeric entry of ``info`` (bools, such as the fault flags, are kept): a diverged run measured
    nothing, and its numbers would look like results."""
    return {
        k: float("nan")
        for k, v in info.items()
        if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
    }


def _ik_seed(k: int) -> np.ndarray:
    """Jaco joint angles (6,) (rad) the start-pose IK begins restart ``k`` from (see :data:`IK_YAW_SEEDS`)."""
    seed = np.asarray(JACO_HOME, dtype=float).copy()
    seed[5] += IK_YAW_SEEDS[k % len(IK_YAW_SEEDS)]
    return seed + IK_PERTURBATION * (k // len(IK_YAW_SEEDS)) * np.sin(np.arange(1, 7) * (k + IK_PHASE))


def _box(shape: tuple[int, ...]) -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, shape=shape, dtype=np.float64)


def _with_gripper_dim(space: spaces.Box) -> spaces.Box:
    """``space`` with one more trailing dimension in [-1, 1] (the gripper command)."""
    low, high = np.r_[space.low, -1.0], np.r_[space.high, 1.0]
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


class ForceEnv(gym.Env):
    """A torque-controlled arm with a wrist F/T sensor doing one :class:`Task`.

    Args:
        task: the task instance (its file documents its own keywords).
        robot: ``"jaco"`` (default, dm-control's Kinova Jaco) or ``"floating"`` (a 6-DOF floating flange).
        control: action mode, see :mod:`force_envs.control.action_modes`.
        control_hz: policy rate (Hz); physics runs at 500 Hz, so ``500 / control_hz`` must be an integer.
        privileged: add the task's hidden state (``priv_*`` keys) to the observation.
        ft_noise: the F/T sensor's imperfections (:mod:`force_envs.ft_sensor`: white noise, per-episode bias,
            drift, internal low-pass filter, output step), driven by the env's RNG: ``None`` or ``"ideal"``
            (default: none), a profile name of :data:`force_envs.sensor_profiles.PROFILES` (``"optoforce_hex70"``
            seed 000, ``"ati_mini45"`` seeds 001 and 003, ``"ur10e"`` seed 002, ``"jr3_85m35a3"`` seed 004,
            ``"lwr4_joint_torque"``), ``"paper"`` (the task's own paper's sensor,
            :attr:`~force_envs.tasks.base.Task.paper_sensor`), an :class:`FTNoise` or a dict of its fields.
        ft_noise_scale: factor (>= 0) on ``ft_noise``'s white noise, bias and drift (filter, steps and range
            kept): ``ft_noise="paper", ft_noise_scale=2.0`` is twice the paper sensor's noise and bias.
        ft_range: the sensor's measuring range per channel (6: N, N, N, N m, N m, N m); ``"profile"`` (default):
            the profile's range, the ATI Mini45's (580, 580, 1160 N, 20, 20, 20 N m) for ``None`` and a custom
            ``FTNoise``; ``None``: unlimited.
        protective_stop: truncate the episode when the true external force on the tool exceeds the task's
            ``max_contact_force`` (N).
        randomize_joints: draw the Jaco's armature and friction from :class:`JointParams` ranges each reset.
        randomize_dynamics: dynamics randomisation each reset (module docstring, :mod:`force_envs.randomization`):
            ``False`` (default, off), ``True`` (the documented set), a :class:`DynamicsRandomization` or a dict of
            its fields (ranges of scale factors). Its ``joints`` and ``randomize_joints`` turn on the same single
            joint-parameter draw (either suffices; ``joints=False`` does not undo ``randomize_joints=True``).
        max_episode_seconds: override the task's episode length (s, > 0); ``None`` keeps the task's.
        render_mode: ``None`` or ``"rgb_array"`` (offscreen; set ``MUJOCO_GL=egl`` or ``osmesa`` headless).
        width, height, camera: render size (px) and camera name (``"front"`` or ``"side"``).

    Attributes:
        timing: ``None``, or a :class:`~force_envs.timing.StepTiming` that each :meth:`step` adds its wall time to.
        dynamics: the ``randomize_dynamics`` set, ``None`` when off.
        dynamics_targets: what it scales (:class:`DynamicsTargets`), ``None`` when off.
        priv_dynamics: this episode's factors (:class:`DynamicsFactors`), ``None`` when off (hidden state).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}
    timing: StepTiming | None = None

    def __init__(
        self,
        task: Task,
        robot: str = "jaco",
        control: str = "delta_pose",
        control_hz: float = 20.0,
        privileged: bool = False,
        ft_noise: FTNoise | dict | str | None = None,
        ft_noise_scale: float = 1.0,
        ft_range: tuple[float, ...] | str | None = PROFILE_RANGE,
        protective_stop: bool = True,
        randomize_joints: bool = False,
        randomize_dynamics: bool | dict | DynamicsRandomization = False,
        max_episode_seconds: float | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        camera: str = "front",
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        control_hz = check_real("control_hz", control_hz, 0.0, low_open=True, unit="Hz")
        self.task = task
        self.privileged = check_bool("privileged", privileged)
        self.randomize_joints = check_bool("randomize_joints", randomize_joints)
        self.dynamics = as_dynamics_randomization(randomize_dynamics)
        self.protective_stop = check_bool("protective_stop", protective_stop)
        noise, profile_range = _ft_noise(ft_noise, task)
        noise = noise.scaled(check_real("ft_noise_scale", ft_noise_scale, 0.0))
        wanted_range = f"6 positive limits (N, N m), {PROFILE_RANGE!r} (the sensor profile's) or None"
        if isinstance(ft_range, str):
            if ft_range != PROFILE_RANGE:
                raise ValueError(f"ft_range must be {wanted_range}, got {ft_range!r}")
            ft_range = profile_range
        ft_limit = np.full(6, np.inf) if ft_range is None else check_vector("ft_range", ft_range, 6, unit="N, N m")
        if not (ft_limit > 0).all():
            raise ValueError(f"ft_range must be {wanted_range}, got {ft_range!r}")
        if max_episode_seconds is not None:
            max_episode_seconds = check_real("max_episode_seconds", max_episode_seconds, 0.0, low_open=True, unit="s")
        self.render_mode = render_mode
        spec, self.scene = build_scene(robot, task.tool, add_fixtures=task.add_fixtures)
        physics_dt = spec.option.timestep
        n_sub = round(1.0 / (control_hz * physics_dt))
        if n_sub < 1 or abs(n_sub * physics_dt * control_hz - 1.0) > 1e-9:
            raise ValueError(f"control_hz={control_hz} must divide the physics rate {1 / physics_dt:.0f} Hz")
        self.n_substeps = n_sub
        self.dt = n_sub * physics_dt
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        add_impedance_actuators(spec, setpoint_tau=self.dt / SETPOINT_FILTER_PERIODS)
        self.model = compile_scene(spec)
        self.data = mujoco.MjData(self.model)
        task.bind(self.model)

        self.mode = make_mode(control, self.dt, task.limits)
        self.gripper = task.tool.gripper
        self.action_space = self.mode.space if self.gripper is None else _with_gripper_dim(self.mode.space)
        if self.gripper is not None:
            m = self.model
            self._grip_ctrl = np.array([m.actuator_ctrladr[m.actuator(n).id] for n in GRIPPER_FINGERS])
            self._grip_q = np.array([m.jnt_qposadr[m.joint(n).id] for n in GRIPPER_FINGERS])
        self._act_low = self.action_space.low.astype(np.float64)
        self._act_high = self.action_space.high.astype(np.float64)
        self._warning_number = self.data.warning.number
        self.controller = ImpedanceController(self.model, self.dt)
        self.sensor = FTSensor(self.model, self.data, noise, self.dt, ft_limit)
        self.max_episode_seconds = task.max_episode_seconds if max_episode_seconds is None else max_episode_seconds
        self._max_steps = int(round(self.max_episode_seconds / self.dt))
        if self._max_steps < 1:
            raise ValueError(
                f"max_episode_seconds={max_episode_seconds} is shorter than one control period {self.dt} s"
            )

        robot_info = self.scene.robot
        jids = [self.model.joint(n).id for n in robot_info.joint_names]
        self._qadr = np.array([self.model.jnt_qposadr[j] for j in jids])
        ndof = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3}
        self._dofs = np.concatenate(
            [
                np.arange(self.model.jnt_dofadr[j], self.model.jnt_dofadr[j] + ndof.get(self.model.jnt_type[j], 1))
                for j in jids
            ]
        )
        self._continuous = np.array(robot_info.continuous, dtype=bool)
        self._qadr_continuous = self._qadr[self._continuous]
        self._qadr_other = self._qadr[~self._continuous]
        self._dof_index = as_slice(self._dofs)  # a slice reads qvel / qfrc faster than fancy indexing
        self._is_jaco = robot == "jaco"
        self._tcp = self.model.site(TCP_SITE).id
        self._vel = np.zeros(6)
        self._base_joint_params = JointParams()
        self._draw_joints = self.randomize_joints or (self.dynamics is not None and self.dynamics.joints)
        self.dynamics_targets: DynamicsTargets | None = None
        self._dynamics_scaler: DynamicsScaler | None = None
        self.priv_dynamics: DynamicsFactors | None = None
        if self.dynamics is not None:
            self.dynamics_targets = DynamicsTargets.find(self.model, robot_info.joint_names[0], TOOL_BODY)
            self._dynamics_scaler = DynamicsScaler(self.model, self.dynamics_targets)
        nq_obs = 2 * int(self._continuous.sum()) + int((~self._continuous).sum()) if self._is_jaco else 7

        obs = {
            "tcp_pos": _box((3,)),
            "tcp_quat": _box((4,)),
            "tcp_linvel": _box((3,)),
            "tcp_angvel": _box((3,)),
            "wrench": _box((6,)),
            "wrench_world": _box((6,)),
            "wrench_raw": _box((6,)),
            "joint_pos": _box((nq_obs,)),
            "joint_vel": _box((6,)),
            "time": _box((1,)),
        }
        if self.gripper is not None:
            obs["gripper"] = _box((1,))
        obs.update(task.public_spaces())
        if privileged:
            obs.update(task.privileged_spaces())
        self.observation_space = spaces.Dict(obs)
        self._renderer: mujoco.Renderer | None = None
        self._render_size = (height, width)
        self._camera = camera
        self._steps = 0
        self._state: StepState | None = None

    # ------------------------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        if self._is_jaco:
            params = self._base_joint_params.sample(self.np_random) if self._draw_joints else self._base_joint_params
            armature, friction, _ = params.arrays()
            m.dof_armature[self._dofs] = armature
            m.dof_frictionloss[self._dofs] = friction
        if self._dynamics_scaler is not None:  # draw before the task's draws, restore before it writes
            self.priv_dynamics = self.dynamics.sample(self.np_random)
            self._dynamics_scaler.restore(m)
        options = dict(options or {})
        check_options(type(self.task).__name__, options, self.task.reset_options)
        pos, quat = self.task.reset(m, d, self.np_random, options)
        if self._dynamics_scaler is not None:  # scale what the task left (Door writes its spring)
            self._dynamics_scaler.scale(m, self.priv_dynamics)
            self.controller.set_gain_error(self.priv_dynamics.gain_pos, self.priv_dynamics.gain_rot)
        if not (np.isfinite(pos).all() and np.isfinite(quat).all()):
            raise ValueError(f"{type(self.task).__name__}: the task start pose is not finite ({pos}, {quat})")
        self._place_robot(pos, quat)
        command = self.mode.reset(*self.controller.tcp_pose(d))
        self.controller.reset(d, command)
        self.controller.apply_hand_wrench(d, np.zeros(6))
        if self.gripper is not None:
            d.ctrl[self._grip_ctrl] = self.gripper.finger_target(1.0)  # open
        mujoco.mj_forward(m, d)
        self.sensor.reset(d, self.np_random)
        self._steps = 0
        self._warnings = self._divergence_count()
        self._energy = 0.0
        self._state = self._step_state()
        info = {"is_success": False, "physics_diverged": False, "ft_saturated": False, "protective_stop": False}
        return self._observation(), info

    def _place_robot(self, pos: np.ndarray, quat: np.ndarray) -> None:
        m, d = self.model, self.data
        if self._is_jaco:
            residual = np.inf
            for k in range(IK_ROUNDS * len(IK_YAW_SEEDS)):
                d.qpos[self._qadr] = _ik_seed(k)
                residual = solve_site_ik(m, d, TCP_SITE, pos, quat, self._dofs)
                if residual <= IK_GOOD:
                    break
            if not residual <= IK_ACCEPT:  # NaN included
                raise RuntimeError(f"the Jaco cannot reach the task start pose {pos} (IK residual {residual:.4f})")
        else:
            # Free joint: flange pose such that the TCP lands on (pos, quat).
            flange_quat = quat_mul(quat, np.asarray(FLANGE_TO_TOOL_QUAT) * CONJ)
            d.qpos[self._qadr[0] : self._qadr[0] + 7] = np.r_[np.zeros(3), flange_quat]
            mujoco.mj_kinematics(m, d)
            offset = d.site_xpos[self._tcp] - d.xpos[m.body(FLANGE).id]
            d.qpos[self._qadr[0] : self._qadr[0] + 3] = pos - offset
            mujoco.mj_forward(m, d)

    def step(self, action):
        timing = self.timing  # None unless someone times the env (force_envs.timing)
        start = time.perf_counter() if timing is not None else 0.0
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a}")
        a = np.minimum(np.maximum(a, self._act_low), self._act_high)  # np.clip costs 3x as much
        m, d = self.model, self.data
        state = self._state
        arm = a if self.gripper is None else a[:-1]
        command = self.mode.command(arm, state.tcp_pos, state.tcp_quat)
        self.controller.apply(d, command, track_velocity=not self.mode.kinesthetic)
        if self.mode.kinesthetic:
            self.controller.apply_hand_wrench(d, arm)
        if self.gripper is not None:
            d.ctrl[self._grip_ctrl] = self.gripper.finger_target(float(a[-1]))
        if timing is None:
            mujoco.mj_step(m, d, nstep=self.n_substeps)
        else:
            timing.mj_step(m, d, self.n_substeps)
        self._steps += 1
        self.sensor.update(d, self.np_random)
        self._state = state = self._step_state()
        diverged = self._diverged(state)
        stopped = (
            self.protective_stop and not diverged and self.sensor.true_force_exceeds(d, self.task.max_contact_force)
        )
        self._energy += state.joint_power * self.dt
        if diverged:  # the state is garbage: the task does not score it
            reward, terminated, info = 0.0, False, {}
        else:
            reward, terminated, info = self.task.after_step(state)
        truncated = diverged or stopped or self._steps >= self._max_steps
        if terminated or truncated:
            info.update(self.task.episode_metrics())
            info["energy"] = self._energy
        if diverged:
            info.update(_nan_metrics(info), is_success=False)
        info["physics_diverged"] = diverged
        info["ft_saturated"] = self.sensor.saturated
        info["protective_stop"] = stopped
        obs = self._observation()
        if timing is not None:
            timing.add_step(start, self.dt)
        return obs, float(reward), bool(terminated), bool(truncated), info

    def _divergence_count(self) -> int:
        w = self._warning_number  # a view into MjData (reading data.warning builds a wrapper each time)
        return int(w[_DIVERGENCE[0]]) + int(w[_DIVERGENCE[1]]) + int(w[_DIVERGENCE[2]])

    def _diverged(self, state: StepState) -> bool:
        """MuJoCo warned in a substep, or the TCP left the plausible region (module docstring); NaN counts."""
        if self._divergence_count() > self._warnings:
            return True
        px, py, pz = state.tcp_pos.tolist()  # Python floats: several times faster than numpy on 3-vectors
        vx, vy, vz = state.tcp_linvel.tolist()
        wx, wy, wz = state.tcp_angvel.tolist()
        return not (
            vx * vx + vy * vy + vz * vz <= MAX_TCP_SPEED**2
            and wx * wx + wy * wy + wz * wz <= MAX_TCP_ANGULAR_SPEED**2
            and px * px + py * py + pz * pz <= MAX_TCP_DISTANCE**2
            and pz >= TABLE_TOP_Z - MAX_TABLE_PENETRATION
        )

    # ------------------------------------------------------------------------------------------------------------
    def _step_state(self) -> StepState:
        m, d = self.model, self.data
        pos, quat = self.controller.tcp_pose(d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._tcp, self._vel, 0)
        power = float(np.abs(d.qfrc_actuator[self._dof_index] * d.qvel[self._dof_index]).sum())
        return StepState(
            model=m,
            data=d,
            time=self._steps * self.dt,
            dt=self.dt,
            tcp_pos=pos,
            tcp_quat=quat,
            tcp_linvel=self._vel[3:].copy(),
            tcp_angvel=self._vel[:3].copy(),
            wrench=self.sensor.sensor,
            wrench_world=self.sensor.world,
            joint_power=power,
        )

    def _observation(self) -> dict[str, np.ndarray]:
        d, s = self.data, self._state
        if self._is_jaco:
            qc = d.qpos[self._qadr_continuous]
            joint_pos = np.concatenate([np.sin(qc), np.cos(qc), d.qpos[self._qadr_other]])
        else:
            joint_pos = d.qpos[self._qadr[0] : self._qadr[0] + 7].copy()
        obs = {
            "tcp_pos": s.tcp_pos,
            "tcp_quat": s.tcp_quat,
            "tcp_linvel": s.tcp_linvel,
            "tcp_angvel": s.tcp_angvel,
            "wrench": s.wrench,
            "wrench_world": s.wrench_world,
            "wrench_raw": self.sensor.raw,
            "joint_pos": joint_pos,
            "joint_vel": d.qvel[self._dof_index].copy(),
            "time": np.array([s.time]),
        }
        if self.gripper is not None:
            obs["gripper"] = np.array([self.gripper.opening(*d.qpos[self._grip_q])])
        obs.update(self.task.public_obs())
        if self.privileged:
            obs.update(self.task.privileged_obs(s))
        return obs

    @property
    def step_state(self) -> StepState:
        """The latest :class:`StepState` (teachers may read privileged scene state through it)."""
        if self._state is None:
            raise RuntimeError("call reset() first")
        return self._state

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, *self._render_size)
        self._renderer.update_scene(self.data, camera=self._camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
