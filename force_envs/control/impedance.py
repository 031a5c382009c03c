"""Native Cartesian impedance control: MuJoCo actuators realise :class:`ImpedanceCommand` inside ``mj_step``.

Actuators added by :func:`add_impedance_actuators` (docs/design.md, "native Cartesian impedance"):

* ``imp_pos{0,1,2}``: translational position servos on the ``tcp`` site, measured in the frame of the mocap
  site ``imp_stiffness_frame`` (fixed at the base origin, rotated to the stiffness frame V). Their set-points go
  through a first-order filter (``dyntype="filterexact"``, time constant ``setpoint_tau``), so a target that moves
  once per control step is smoothed inside the physics loop: no per-physics-step Python, and no inertial spike
  (docs/design.md measured 14.7 N for an unfiltered 5 cm jump).
* ``imp_rot{0,1,2}``: rotational servos on ``tcp`` relative to the mocap site ``imp_target_rot`` (the target
  orientation). MuJoCo measures a rotational site length as the exponential-map coordinate of the relative rotation,
  so these realise tau = -diag(k_rot) log(R_target^T R_tcp) about the target axes, i.e. an anisotropic geodesic
  spring.
* ``imp_ff{0..5}``: motors applying the feed-forward wrench at ``tcp`` along the world axes (refsite
  ``world_ref``).
* ``hand{0..5}``: motors applying a person's hand wrench at the flange, above the F/T sensor, along the world axes
  (kinesthetic teaching as in seeds 003-004: the sensor measures only tool-environment interaction).

Gains are rewritten in ``actuator_gainprm`` / ``actuator_biasprm`` once per control step. MuJoCo's position servo
damps the absolute velocity (-kv v); the controller adds kv v_d along the stiffness axes to the feed-forward motors,
with v_d the target's velocity over the last control step, so the law is the impedance D (v_d - v) of
:class:`ImpedanceCommand`. Without it a stiff servo lags a moving target: replaying a taught polishing stroke at
200 kN/m pressed 0.7 N harder than the teaching (the normal velocity on the slopes is ~6 mm/s, kv ~1200 N s/m).
Damping is kv = 2 zeta sqrt(max(k, k_floor) m_eff) per axis, with m_eff the apparent mass (or inertia) of the arm
at the TCP along that axis, from the operational-space inertia (J M^-1 J^T)^-1 at the current configuration.
The floor k_floor keeps a compliant (k = 0) arm damped, which kinesthetic mode needs to be stable.

Gain error (dynamics randomisation, :mod:`force_envs.randomization`): :meth:`ImpedanceController.set_gain_error`
makes the realised stiffness differ from the commanded one, as on a real arm: the servos get k_real = e k with one
factor e for the translational and one for the rotational axes, and the damping follows the realised stiffness,
kv = 2 zeta sqrt(max(e k, k_floor) m_eff), so the commanded damping ratio holds. The default e = 1 writes the
commanded gains exactly.
"""

from __future__ import annotations

import mujoco
import numpy as np

from force_envs.control.command import ImpedanceCommand
from force_envs.sim.robot import FLANGE
from force_envs.sim.rotations import quat_to_mat
from force_envs.sim.tool import TCP_SITE

STIFFNESS_FRAME_BODY = "imp_stiffness_frame"
TARGET_ROT_BODY = "imp_target_rot"
WORLD_REF_SITE = "world_ref"
FLANGE_SITE = "flange_site"
#: Stiffness below which damping is computed as if the axis had this stiffness (N/m, N m/rad).
K_FLOOR_POS = 200.0
K_FLOOR_ROT = 2.0
#: TCP displacement (m) after which the apparent inertia used for damping is recomputed.
INERTIA_REFRESH = 0.005


def add_impedance_actuators(spec: mujoco.MjSpec, setpoint_tau: float) -> None:
    """Add the mocap reference frames and the 18 actuators described in the module docstring.

    Args:
        spec: a scene from :func:`force_envs.sim.scene.build_scene` (it has the ``tcp`` site and the flange).
        setpoint_tau: time constant (s) of the translational set-point filter, typically a quarter of the
            control period.
    """
    if setpoint_tau <= 0:
        raise ValueError(f"setpoint_tau must be > 0, got {setpoint_tau}")
    world = spec.worldbody
    world.add_site(name=WORLD_REF_SITE, group=5)
    world.add_body(name=STIFFNESS_FRAME_BODY, mocap=True).add_site(name=STIFFNESS_FRAME_BODY, group=5)
    world.add_body(name=TARGET_ROT_BODY, mocap=True).add_site(name=TARGET_ROT_BODY, group=5)
    spec.body(FLANGE).add_site(name=FLANGE_SITE, group=5)
    site = mujoco.mjtTrn.mjTRN_SITE
    servos = (
        # name, first gear index, reference frame, set-point dynamics (translation filtered, rotation direct)
        ("imp_pos", 0, STIFFNESS_FRAME_BODY, mujoco.mjtDyn.mjDYN_FILTEREXACT),
        ("imp_rot", 3, TARGET_ROT_BODY, mujoco.mjtDyn.mjDYN_NONE),
    )
    for name, first, refsite, dyntype in servos:
        for k in range(3):
            gear = np.zeros(6)
            gear[first + k] = 1.0
            spec.add_actuator(
                name=f"{name}{k}",
                trntype=site,
                target=TCP_SITE,
                refsite=refsite,
                gear=gear,
                dyntype=dyntype,
                dynprm=[setpoint_tau] + [0] * 9,
                gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            )
    for prefix, target in (("imp_ff", TCP_SITE), ("hand", FLANGE_SITE)):
        for k in range(6):
            gear = np.zeros(6)
            gear[k] = 1.0
            spec.add_actuator(name=f"{prefix}{k}", trntype=site, target=target, refsite=WORLD_REF_SITE, gear=gear)


def as_slice(ids: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive ids (faster numpy reads and writes), else the ids themselves."""
    if np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    return ids


def _exceeds(a: list[float], b: list[float], tol: float) -> bool:
    """Whether any |a_i - b_i| > ``tol`` (NaN never does, as numpy's ``abs(a - b).max() > tol``)."""
    return any(abs(x - y) > tol for x, y in zip(a, b, strict=True))


class ImpedanceController:
    """Writes an :class:`ImpedanceCommand` (or a hand wrench) into a model built with the impedance actuators."""

    def __init__(self, model: mujoco.MjModel, dt: float) -> None:
        """``dt``: the control period (s), over which target velocities are taken."""
        self.model = model
        self.dt = dt
        self._prev_target: np.ndarray | None = None
        self._inertia_at: list[float] | None = None  # TCP position (m) at the last inertia computation
        self._inertia_key = [0.0] * 8  # stiffness frame and target quaternions then
        self._m_eff = np.ones(6)
        self._gain_key: tuple[bytes, bytes, float] | None = None  # (k_pos, k_rot bytes, damping ratio) written
        self._kv_pos = np.zeros(3)
        self._gain_error = np.ones(6)  # realised / commanded stiffness per servo (set_gain_error)
        self._k_floor = np.array([K_FLOOR_POS] * 3 + [K_FLOOR_ROT] * 3)
        aid = lambda name: model.actuator(name).id  # noqa: E731
        self._pos = np.array([aid(f"imp_pos{k}") for k in range(3)])
        self._rot = np.array([aid(f"imp_rot{k}") for k in range(3)])
        self._ff = np.array([aid(f"imp_ff{k}") for k in range(6)])
        self._hand = np.array([aid(f"hand{k}") for k in range(6)])
        adr = model.actuator_ctrladr
        self._servos = as_slice(np.concatenate([self._pos, self._rot]))
        self._pos_ctrl = as_slice(adr[self._pos])
        self._ff_ctrl = as_slice(adr[self._ff])
        self._hand_ctrl = as_slice(adr[self._hand])
        self._pos_act = model.actuator_actadr[self._pos]
        self._frame_mocap = model.body_mocapid[model.body(STIFFNESS_FRAME_BODY).id]
        self._rot_mocap = model.body_mocapid[model.body(TARGET_ROT_BODY).id]
        self._tcp = model.site(TCP_SITE).id
        self._jac = np.zeros((6, model.nv))
        self._minv_jt = np.zeros((6, model.nv))
        self._frame_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._frame = np.eye(3)  # the stiffness frame's rotation matrix, recomputed only when it changes

    # -- state -----------------------------------------------------------------------------------------------
    def tcp_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Current TCP position (m) and orientation quaternion, base frame."""
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[self._tcp])
        return data.site_xpos[self._tcp].copy(), quat

    def apparent_inertia(self, data: mujoco.MjData) -> np.ndarray:
        """Operational-space inverse inertia J M^-1 J^T (6x6) of the TCP: [lin; ang] rows, world axes."""
        mujoco.mj_jacSite(self.model, data, self._jac[:3], self._jac[3:], self._tcp)
        mujoco.mj_solveM(self.model, data, self._minv_jt, self._jac)
        return self._jac @ self._minv_jt.T

    # -- commands --------------------------------------------------------------------------------------------
    def reset(self, data: mujoco.MjData, command: ImpedanceCommand) -> None:
        """Apply ``command`` with the set-point filter state already at its target (no start-up transient)."""
        self._prev_target = None
        self._inertia_at = None
        self._gain_key = None
        self.apply(data, command)
        v = quat_to_mat(command.stiffness_frame)
        data.act[self._pos_act] = v.T @ command.pos

    def set_gain_error(self, pos: float, rot: float) -> None:
        """Realise ``pos`` times the commanded translational and ``rot`` times the commanded rotational stiffness
        (dimensionless, > 0; module docstring) from the next :meth:`apply` on; 1, 1 is the exact command."""
        if not (pos > 0 and rot > 0 and np.isfinite(pos) and np.isfinite(rot)):  # NaN fails
            raise ValueError(f"gain errors must be finite and > 0, got pos={pos!r}, rot={rot!r}")
        self._gain_error = np.array([pos] * 3 + [rot] * 3, dtype=float)
        self._gain_key = None

    def apply(self, data: mujoco.MjData, command: ImpedanceCommand, track_velocity: bool = True) -> None:
        """Write ``command`` into mocap poses, servo gains and motor controls (call once per control step).

        ``track_velocity``: add the kv v_d feed-forward of the target's velocity (module docstring). Kinesthetic
        mode passes False: its target follows the TCP, so v_d is the arm's own velocity and the feed-forward
        would cancel the floor damping (a 2 N push reached 0.98 m/s after 1 s on the floating robot).
        """
        if (command.stiffness_frame != self._frame_quat).any():
            # Re-express the filtered set-point in the new frame so a frame change does not jerk the target.
            old, self._frame = self._frame, quat_to_mat(command.stiffness_frame)
            data.act[self._pos_act] = self._frame.T @ (old @ data.act[self._pos_act])
            self._frame_quat = command.stiffness_frame.copy()
        v = self._frame
        data.mocap_quat[self._frame_mocap] = command.stiffness_frame
        data.mocap_quat[self._rot_mocap] = command.quat
        data.mocap_pos[self._rot_mocap] = command.pos
        data.ctrl[self._pos_ctrl] = v.T @ command.pos

        kv_pos = self._gains(data, command, v)
        wrench = command.wrench
        if track_velocity and self._prev_target is not None:
            v_target = (command.pos - self._prev_target) / self.dt
            wrench = wrench.copy()
            wrench[:3] += v @ (kv_pos * (v.T @ v_target))
        self._prev_target = command.pos.copy()
        data.ctrl[self._ff_ctrl] = wrench

    def _gains(self, data: mujoco.MjData, command: ImpedanceCommand, v: np.ndarray) -> np.ndarray:
        """Write the servos' stiffness and damping (kv = 2 zeta sqrt(max(k, k_floor) m_eff) per axis, k the realised
        stiffness: the commanded one times the gain error); return kv_pos (3,).

        The apparent masses m_eff (1 / (a^T J M^-1 J^T a) along each stiffness axis a) are recomputed when the
        TCP has moved more than :data:`INERTIA_REFRESH` (m) since the last computation, or the stiffness frame or
        target orientation changed by more than ~3 degrees; the arm's inertia changes little over that. The gains
        are rewritten only when the stiffness, the damping ratio or m_eff changed (most steps hold them).
        """
        tcp = data.site_xpos[self._tcp].tolist()  # Python floats: the tests below cost less than numpy's
        key = command.stiffness_frame.tolist() + command.quat.tolist()
        if (
            self._inertia_at is None
            or _exceeds(tcp, self._inertia_at, INERTIA_REFRESH)
            or _exceeds(key, self._inertia_key, 0.025)
        ):
            lam_inv = self.apparent_inertia(data)
            r = quat_to_mat(command.quat)
            m_pos = 1.0 / np.maximum(((lam_inv[:3, :3] @ v) * v).sum(axis=0), 1e-9)
            m_rot = 1.0 / np.maximum(((lam_inv[3:, 3:] @ r) * r).sum(axis=0), 1e-9)
            self._m_eff = np.concatenate([m_pos, m_rot])
            self._inertia_at, self._inertia_key = tcp, key
            self._gain_key = None
        # bit-exact key (-0.0 and 0.0 differ)
        gain_key = (command.stiffness_pos.tobytes(), command.stiffness_rot.tobytes(), command.damping_ratio)
        if gain_key != self._gain_key:
            m = self.model
            k = np.concatenate([command.stiffness_pos, command.stiffness_rot]) * self._gain_error
            m.actuator_gainprm[self._servos, 0] = k
            m.actuator_biasprm[self._servos, 1] = -k
            kv = 2.0 * command.damping_ratio * np.sqrt(np.maximum(k, self._k_floor) * self._m_eff)
            m.actuator_biasprm[self._servos, 2] = -kv
            self._kv_pos, self._gain_key = kv[:3], gain_key
        return self._kv_pos

    def apply_hand_wrench(self, data: mujoco.MjData, wrench: np.ndarray) -> None:
        """Set the hand wrench (force N, torque N m; world axes) a person applies at the flange."""
        data.ctrl[self._hand_ctrl] = wrench
