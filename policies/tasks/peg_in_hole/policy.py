"""Seed 000's peg-in-hole execution (sec. 4.2.3): four phases, torque controllers A/B/C/D, eq. 12, gamma(alpha).

Phases (:class:`Phase`), all driven by the observation only:

1. ``APPROACH`` (Fig. 14a): the peg moves down over the public ``hole_nominal_pos`` until the sensed force passes
   a threshold, then ``PRESS`` holds a constant contact force for a moment.
2. ``SPIRAL`` (Fig. 14b-c): an Archimedean spiral at constant contact force "until the z axis value of the force
   sensor decreased suddenly or x and y axis force value was above a certain threshold". Phases 1-2 are the robot
   program the demonstrations used too (:class:`demos.peg_teacher.RobotProgram`, same parameters).
3. ``MACRO`` orientation adjustment: ``omega = 3 Sigma_B sign(M)`` until ``|M| < M0 = 0.1 N m``.
4. ``MICRO`` adjustment (Fig. 14e-g) with the controller under test: ``omega~ = |gamma(alpha) omega^| sign(M)``,
   ``gamma(alpha) = (1 - alpha^2) exp(-alpha^2)`` (:func:`gamma`), ``alpha`` the completion rate.

In phases 3-4 the orientation target follows eq. 12, ``R(t + dt) = (dt S(omega) + I) R(t)`` with ``dt = 8 ms``
(:func:`rotate_eq12`), and the position follows the PI force controller with ``F_d = [0, 0, F_z^0]``.

The four torque controllers (:data:`CONTROLLERS`), each drawing through the policy's own generator:

* ``A``: ``omega^ ~ U(0, sigma)`` per axis, ``sigma = [sigma_x, sigma_y]`` the standard deviations of omega in the
  GMM (the mixture's total covariance of its omega block);
* ``B``: ``omega^ ~ N(0, Sigma_B)``, ``Sigma_B = diag(0.1, 0.1)`` (rad/s)^2;
* ``C``: ``omega^ ~ p(omega | M)`` (eq. 5a, the LfD controller);
* ``D``: ``omega^ = E{p(omega | M)}`` (eq. 7, GMR; deterministic).

Choices where the paper is silent or does not transfer (deliberate):

* Sign convention. ``M`` is the external torque the block exerts on the peg about its tip (seed 000 eq. 8 moved to
  {E}, :func:`policies.tasks.peg_in_hole.data.tip_torque`), and the peg turns *with* it (yields), in both phases.
  The paper writes phase 3 as ``-3 Sigma_B sign(M)`` and phase 4 as ``+sign(M)``: the two only agree if phase 3's
  ``M`` is the reaction torque the sensor feels, which is how we read it (the teacher's person, too, aligns the
  peg by yielding to the external torque, :mod:`demos.peg_teacher`).
* ``M`` is low-pass filtered (first order, ``torque_filter_time`` = 50 ms, like the person's perception) before
  the phase-3 threshold and the controllers read it. With the raw 125 Hz torque, ``sign(M)`` flipped every control
  step on the Jaco: a period-2 limit cycle rocking the peg between the walls (+-11 N across) that left it stuck
  15 deg misaligned 4.6 mm deep (seed 100 of the tests' trace, 30 s); filtered, the same start inserts in 12 s.
* ``Sigma_B = [0.1, 0.1]`` is read as the diagonal of B's covariance (the paper's symbol), so B's standard
  deviation is 0.32 rad/s; phase 3 turns at ``3 * 0.1 = 0.3`` rad/s per axis.
* ``alpha``: the insertion depth is not observed; the policy estimates it from the TCP height below the nominal
  mouth height (the fixture's drawing, ``hole_nominal_pos``) along the peg axis, divided by the nominal depth
  (``hole_nominal_size[1]``), clipped to [0, 1]. The mount's compression (a few mm) is ignored.
* Force control, in the end-effector frame {E} (the peg's; eq. 8 gives the wrench there). Seed 000's UR is
  position controlled: ``X_c = X_d + K_p dF + k_i int dF dt`` with ``K_p^a = diag(5, 5, 8) 1e-5`` m/N and ``k_i^a
  = diag(2, 2, 3) 1e-5`` m/N per 8 ms step. Our arm is torque controlled through an impedance, so the axial force
  is exact by construction: zero stiffness along the peg and a feed-forward ``F_z^0`` along it (its value is
  learned: the demonstrations' mean axial push; the paper prints none). Across the peg, ``X_d`` is where the hole
  was found and the target is ``X_d + K_p F + k_i sum F dt`` with the paper's x/y gains (``k_i`` per second: 2e-5 /
  0.008 = 2.5e-3 m/(N s)) on a 1000 N/m servo in the peg frame, ``F`` the external force on the peg (the peg
  yields to it, which diminishes it), the target kept within ``max_lead`` (2 mm) of the TCP by clamping the
  integral (anti-windup). Pushing straight down the base z axis instead (the paper's hole is upright, ours is
  tilted to hide the error) left the same seed-100 start wedged with 11 N across.
* Orientation servo: the integrated target is held by a 30 N m/rad rotational spring (as the teachers' free-drive)
  and kept within ``max_angular_lead`` (1 rad, a safety bound only; with the unfiltered torque 0.15 and 1 rad
  left the start above equally stuck) of the TCP orientation.
* The spiral's stop test reads the sensed force low-pass filtered (``search_filter_time`` = 25 ms): the peg on its
  sprung mount chatters on the block face at ~40 Hz, and the raw F_z's troughs read as the "sudden decrease".
* If the peg leaves the hole in phases 3-4 (the TCP more than ``retry_height`` above the nominal mouth, or deeper
  than the hole's nominal depth: it slid off the block, or ``retry_slide`` hole diameters across the peg axis from
  ``X_d``: it slides over the block face) the policy retreats (``RETREAT``: up, then across, at ``retreat_speed``)
  to ``retry_lift`` above the nominal mouth and searches again, as the teacher's person hands back to the robot
  program.

Sensing (docs/design.md, "Sensing and randomisation"; seed 000 sec. 4 reads an OptoForce sensor on a UR, and its
eq. 8, "with inertia force ignored", presumes a zeroed one; it prints no tare):

* Tare. Each search starts in ``TARE``: the peg is held still in free space (its start pose, or ``retry_lift``
  above the nominal mouth after a retreat) for ``tare_time`` (0.3 s, its first ``tare_settle`` = 0.1 s left out:
  the reset's and the retreat's transients), and the mean sensor-frame ``wrench`` over that window
  (:class:`policies.models.tare.Tare`) is the offset subtracted from every later reading. The sensor frame is
  tared because an offset turns with the peg, which phases 3-4 tilt by up to 20 deg; the search's base-frame force
  is the tared force rotated by ``tcp_quat`` (the sensor and the TCP share the tool's axes). Untared, an
  OptoForce-sized offset (2 N) reads as 0.25 N m about the tip, 2.5 times ``M0``, and as a lateral force the PI
  loop would follow off the hole.
* Contact limits from the tare's noise (:class:`ContactLimits`, :meth:`PegInHolePolicy.contact_limits`): the
  robot program's touch threshold, spiral drop level and lateral threshold, and ``M0``, each kept ``noise_factor``
  (4) standard deviations of the noise its test reads away from the quiet reading (raw F_z; F_z and the lateral
  force behind the spiral's filter; ``M`` behind the torque filter, the force noise acting on the lever
  ``sensor_to_tip``; :func:`policies.models.tare.noise_threshold`). Where the noise is smaller, as for an ideal or
  an OptoForce sensor, the program's values stand.

Units: m, s, N, N m, rad; base frame unless stated. The policy reads only :data:`POLICY_KEYS`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from demos.peg_teacher import RobotProgram, command_action, spiral_point
from policies.models import quaternion
from policies.models.gmr import GaussianMixtureModel, gmr_from_weights
from policies.models.serialization import nest, register, unnest
from policies.models.tare import Tare, lowpass_noise_gain, noise_threshold
from policies.tasks.peg_in_hole.data import SENSOR_TO_TIP, tip_torque

#: Observation keys the policy reads (never ``priv_*``).
POLICY_KEYS = ("time", "tcp_pos", "tcp_quat", "wrench", "hole_nominal_pos", "hole_nominal_size")
#: Seed 000's control rate (Hz) and eq. 12's time step (s).
CONTROL_HZ = 125.0
DT = 1.0 / CONTROL_HZ
#: The torque controllers of seed 000 sec. 4.2.3.
CONTROLLERS = ("A", "B", "C", "D")
_M_IDX, _W_IDX = (0, 1), (2, 3)


class Phase(IntEnum):
    """Execution phases of seed 000 sec. 4.2.3 (phase 1 split into the approach and the settling press), the
    retreat above the nominal mouth after the peg left the hole, and the tare before each search (the start and
    the end of each retreat)."""

    APPROACH = 0
    PRESS = 1
    SPIRAL = 2
    MACRO = 3
    MICRO = 4
    RETREAT = 5
    TARE = 6


def gamma(alpha: np.ndarray | float) -> np.ndarray | float:
    """Seed 000 sec. 4.2.3's decreasing gain ``gamma(alpha) = (1 - alpha^2) exp(-alpha^2)``, alpha in [0, 1]."""
    a2 = np.square(alpha)
    return (1.0 - a2) * np.exp(-a2)


def skew(w: np.ndarray) -> np.ndarray:
    """Seed 000 eq. 12b: the skew-symmetric matrix ``S(omega)`` of ``omega (3,)``."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotate_eq12(R: np.ndarray, omega: np.ndarray, dt: float = DT) -> np.ndarray:
    """Seed 000 eq. 12a: ``R(t + dt) = (dt S(omega) + I) R(t)`` for base-frame ``omega (3,)`` (rad/s).

    Eq. 12a is first order and leaves SO(3) by O(dt^2 |omega|^2) per step; the result is projected back onto the
    nearest rotation (polar decomposition via SVD) so that it stays a valid orientation target.
    """
    U, _, Vt = np.linalg.svd((dt * skew(omega) + np.eye(3)) @ R)
    out = U @ Vt
    if np.linalg.det(out) < 0:  # cannot happen for small dt |omega|, kept as a guard against reflections
        out = U @ np.diag([1.0, 1.0, -1.0]) @ Vt
    return out


@dataclass(frozen=True)
class InsertionParams:
    """Phases 3-4 (seed 000 sec. 4.2.3) and the sensing around them. Torques N m, rates rad/s, gains m/N and
    m/(N s), stiffness N/m, N m/rad, times s."""

    m0: float = 0.1  # phase 3 -> 4 threshold on |M|
    sigma_b: float = 0.1  # Sigma_B diagonal (B's covariance; phase 3 turns at macro_gain * sigma_b)
    macro_gain: float = 3.0
    kp_lateral: float = 5e-5  # K_p^a x, y
    ki_lateral: float = 2e-5 / DT  # k_i^a x, y per step -> per second
    stiffness_lateral: float = 1000.0
    stiffness_rot: float = 30.0
    max_lead: float = 0.002  # m
    max_angular_lead: float = 1.0  # rad
    torque_filter_time: float = 0.05  # s, first-order low-pass of M before the controllers read it
    retry_height: float = 0.004  # m above the nominal mouth (or below the nominal hole floor): the peg left the hole
    retry_slide: float = 1.0  # nominal hole diameters the TCP moved across from X_d: the peg left the hole
    retry_lift: float = 0.010  # m above the nominal mouth, where the search starts again
    retreat_speed: float = 0.02  # m/s, of the retreat's target
    search_filter_time: float = 0.025  # s, first-order low-pass of the force the spiral's stop test reads
    tare_time: float = 0.3  # s held still in free space while the sensor is tared, before each search
    tare_settle: float = 0.1  # s at the start of the tare left out of it (the reset's or the retreat's transient)
    noise_factor: float = 4.0  # standard deviations of the tared noise each contact threshold keeps above it


@dataclass(frozen=True)
class ContactLimits:
    """One search's contact thresholds: the robot program's, or above the noise the tare measured (module
    docstring). ``touch`` N on the raw base-frame F_z (approach); ``drop`` N, the filtered F_z below which the peg
    dropped into the mouth; ``lateral`` N, the rise of the filtered lateral force that caught it; ``m0`` N m, the
    phase 3 -> 4 bound on the filtered tip torque."""

    touch: float
    drop: float
    lateral: float
    m0: float


@dataclass(frozen=True)
class PegState:
    """The policy's recurrent state. ``phase``; ``pos``/``quat`` the commanded target pose; ``home_quat`` the robot
    program's orientation (the start's); ``t_phase`` when the phase began (s); ``s`` the spiral's arc length (m);
    ``lateral0`` the lateral force at the spiral's start (N); ``force`` (3,) the low-pass filtered base-frame force
    of phases 1-2 (N); ``anchor`` ``X_d`` (3,) where the hole was found; ``integral`` (2,) the lateral force integral
    (N s); ``torque`` (2,) the low-pass filtered tip torque of phases 3-4 (N m); ``tare`` the sensor's offset and
    noise (sensor-frame ``wrench``) from the latest tare; ``limits`` the contact thresholds derived from it (None
    before the first tare has ended)."""

    phase: Phase
    pos: np.ndarray
    quat: np.ndarray
    home_quat: np.ndarray
    t_phase: float = 0.0
    s: float = 0.0
    lateral0: float = 0.0
    force: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    anchor: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    integral: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    torque: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    tare: Tare = dataclasses.field(default_factory=Tare)
    limits: ContactLimits | None = None


def omega_std(gmm: GaussianMixtureModel) -> np.ndarray:
    """``[sigma_x, sigma_y]`` (rad/s): standard deviations of omega under the GMM (controller A's bound ``b``).

    The mixture's total covariance of the omega block, ``sum_k pi_k (Sigma_k + mu_k mu_k^T) - mu mu^T``.
    """
    w = list(_W_IDX)
    _, cov = gmr_from_weights(gmm.weights, gmm.means[:, w], gmm.covariances[:, w][:, :, w])
    return np.sqrt(np.diag(cov))


def _clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.sqrt(v @ v))
    return v if n <= limit else v * (limit / n)


@register("peg_in_hole_policy")
class PegInHolePolicy:
    """Seed 000's peg-in-hole skill with torque controller ``controller`` (``"A"``-``"D"``; see the module).

    Args:
        gmm: the GMM over ``xi = [Mx, My, wx, wy]`` (N m, rad/s; tool frame) fitted with K by BIC (sec. 4.2.2).
        controller: which of seed 000's four torque controllers runs phase 4.
        push: ``F_z^0`` (N), the constant pressing force of phases 3-4.
        program: phases 1-2, the robot program of the demonstrations (default :class:`RobotProgram`).
        params: phases 3-4 (default :class:`InsertionParams`).
        sensor_to_tip: the F/T sensor's distance above the peg tip (m, tool drawing) for eq. 8.
    """

    control = "impedance"
    control_hz = CONTROL_HZ

    def __init__(
        self,
        gmm: GaussianMixtureModel,
        controller: str,
        push: float,
        program: RobotProgram | None = None,
        params: InsertionParams | None = None,
        sensor_to_tip: float = SENSOR_TO_TIP,
    ) -> None:
        if controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
        if not push > 0:
            raise ValueError(f"push must be > 0 N, got {push}")
        self.gmm = gmm
        self.controller = controller
        self.push = float(push)
        self.program = program or RobotProgram()
        self.params = params or InsertionParams()
        self.sensor_to_tip = float(sensor_to_tip)
        self.sigma = omega_std(gmm)
        self._rng = np.random.default_rng(0)

    # -- TaskPolicy ----------------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Reseed the generator controllers A-C draw from (``None``: fresh entropy)."""
        self._rng = np.random.default_rng(seed)

    def predict(
        self,
        observation: Mapping[str, np.ndarray],
        state: PegState | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, PegState]:
        """One 125 Hz step: the impedance action of the current phase and the next state.

        ``deterministic`` does not switch the controllers' sampling off: drawing omega^ is the controller itself
        (seed 000's A-C); the draws are reproducible through :meth:`reset`'s seed.
        """
        tcp_pos = np.asarray(observation["tcp_pos"], dtype=float)
        tcp_quat = np.asarray(observation["tcp_quat"], dtype=float)
        if state is None or bool(np.any(episode_start)):
            t = float(np.asarray(observation["time"]).reshape(-1)[0])
            state = PegState(Phase.TARE, tcp_pos.copy(), tcp_quat.copy(), tcp_quat.copy(), t)
        if state.phase in (Phase.TARE, Phase.APPROACH, Phase.PRESS, Phase.SPIRAL, Phase.RETREAT):
            return self._search(observation, state, tcp_pos)
        return self._insert(observation, state, tcp_pos, tcp_quat)

    # -- phases 1-2: the robot program -------------------------------------------------------------------------
    def _search(self, obs: Mapping[str, np.ndarray], st: PegState, tcp_pos: np.ndarray) -> tuple[np.ndarray, PegState]:
        """Approach, press and Archimedean spiral search (seed 000 sec. 4.2.3 phases i-ii, Fig. 14a-c), and the
        retreat to the start of the search.

        The spiral stops "when the z axis value of the force sensor decreased suddenly or x and y axis force value
        was above a certain threshold" (:class:`demos.peg_teacher.RobotProgram`'s thresholds), tested on the force
        low-pass filtered with ``search_filter_time``: pressed on the block face the peg on its sprung mount chatters
        at about 40 Hz (F_z 2.6-11 N at 8 N mean for the 8 mm peg; 5-10 N for the heavier 10 mm one), and the raw
        F_z's troughs crossed 40 % of the press force on the face: a false "drop" within 0.3 s of the spiral's start
        on 8 of hole 5's 3 x 3 grid starts (all but the centred one; 7 then failed) and on 1 of hole 1's.
        """
        prog = self.program
        t = float(np.asarray(obs["time"]).reshape(-1)[0])
        k_rot, k_stiff = prog.stiffness_rot, np.full(3, prog.stiffness_pos)
        if st.phase == Phase.TARE:
            return self._tare(obs, st, t)
        R_tcp = quaternion.to_matrix(np.asarray(obs["tcp_quat"], dtype=float))
        f_raw = R_tcp @ st.tare.remove(obs["wrench"])[:3]  # tared, base frame
        f = st.force + min(1.0, DT / self.params.search_filter_time) * (f_raw - st.force)
        st = dataclasses.replace(st, force=f)
        lateral = float(np.hypot(f[0], f[1]))
        if st.phase == Phase.RETREAT:
            return self._retreat(obs, st, tcp_pos)
        limits = st.limits
        if st.phase == Phase.APPROACH:
            pos = st.pos + np.array([0.0, 0.0, -prog.approach_speed * DT])
            action = command_action(pos, st.quat, k_stiff, k_rot)
            if f_raw[2] > limits.touch:
                return action, dataclasses.replace(st, phase=Phase.PRESS, pos=tcp_pos.copy(), t_phase=t)
            return action, dataclasses.replace(st, pos=pos)
        press = np.array([0.0, 0.0, -prog.contact_force, 0.0, 0.0, 0.0])
        k_force = np.array([prog.stiffness_pos, prog.stiffness_pos, 0.0])
        if st.phase == Phase.PRESS:
            if t - st.t_phase > prog.settle_time:
                st = dataclasses.replace(st, phase=Phase.SPIRAL, lateral0=lateral, s=0.0)
            return command_action(st.pos, st.quat, k_force, k_rot, press), st
        s = st.s + prog.spiral_speed * DT
        xy, r = spiral_point(np.asarray(obs["hole_nominal_pos"], dtype=float)[:2], s, prog.spiral_pitch)
        if r > prog.spiral_max_radius:
            s = 0.0
        pos = np.r_[xy, st.pos[2]]
        action = command_action(pos, st.quat, k_force, k_rot, press)
        dropped = f[2] < limits.drop
        caught = lateral - st.lateral0 > limits.lateral
        if dropped or caught:
            tcp_quat = np.asarray(obs["tcp_quat"], dtype=float).copy()
            anchor = tcp_pos.copy()
            found = PegState(Phase.MACRO, anchor, tcp_quat, st.home_quat, t, anchor=anchor, tare=st.tare, limits=limits)
            return action, found
        return action, dataclasses.replace(st, pos=pos, s=s)

    def _retreat(self, obs: Mapping[str, np.ndarray], st: PegState, tcp_pos: np.ndarray) -> tuple[np.ndarray, PegState]:
        """Back to where the search starts, ``retry_lift`` above the nominal mouth in the robot program's orientation:
        the target rises first, then moves across, at ``retreat_speed`` (a step of the stiff servo's target to there,
        up to 4 cm once the peg slid off the block, jerked the tool so that its inertia read as a touch)."""
        prog = self.program
        goal = np.asarray(obs["hole_nominal_pos"], dtype=float) + np.array([0.0, 0.0, self.params.retry_lift])
        step = self.params.retreat_speed * DT
        pos = st.pos.copy()
        if pos[2] < goal[2]:
            pos[2] = min(goal[2], pos[2] + step)
        else:
            pos[:2] += _clip_norm(goal[:2] - pos[:2], step)
        action = command_action(pos, st.home_quat, np.full(3, prog.stiffness_pos), prog.stiffness_rot)
        if np.allclose(pos, goal) and float(np.linalg.norm(tcp_pos - goal)) < 0.001:
            t = float(np.asarray(obs["time"]).reshape(-1)[0])
            return action, PegState(Phase.TARE, goal, st.home_quat, st.home_quat, t)
        return action, dataclasses.replace(st, pos=pos)

    # -- sensing -----------------------------------------------------------------------------------------------
    def _tare(self, obs: Mapping[str, np.ndarray], st: PegState, t: float) -> tuple[np.ndarray, PegState]:
        """Hold the pose in free space while the sensor is tared (module docstring); at the window's end derive the
        search's :class:`ContactLimits` and start the approach."""
        p, prog = self.params, self.program
        tare = st.tare.add(obs["wrench"]) if t - st.t_phase >= p.tare_settle - 1e-9 else st.tare
        action = command_action(st.pos, st.quat, np.full(3, prog.stiffness_pos), prog.stiffness_rot)
        if t - st.t_phase < p.tare_time - 1e-9:
            return action, dataclasses.replace(st, tare=tare)
        R = quaternion.to_matrix(np.asarray(obs["tcp_quat"], dtype=float))
        limits = self.contact_limits(tare, R)
        return action, dataclasses.replace(st, phase=Phase.APPROACH, t_phase=t, tare=tare, limits=limits)

    def contact_limits(self, tare: Tare, R: np.ndarray) -> ContactLimits:
        """The search's contact thresholds from a tare taken with the tool at orientation ``R`` (3, 3; sensor to
        base): each of the robot program's (and ``m0``) or ``k`` standard deviations of the noise the test sees,
        whichever is further from the quiet reading (module docstring)."""
        p, prog, n, k = self.params, self.program, tare.count, self.params.noise_factor
        sf, sm = tare.std[:3], tare.std[3:]  # force (N) and torque (N m) noise, sensor frame
        var = np.square(R) @ np.square(sf)  # base-frame force noise variances
        search = lowpass_noise_gain(min(1.0, DT / p.search_filter_time))
        z, across = float(np.sqrt(var[2])), float(np.sqrt(var[0] + var[1]))
        # M = t + (-L e_z) x F: Mx = tx + L Fy, My = ty - L Fx (tool frame)
        m = float(np.sqrt(sm[0] ** 2 + sm[1] ** 2 + self.sensor_to_tip**2 * (sf[0] ** 2 + sf[1] ** 2)))
        torque = lowpass_noise_gain(min(1.0, DT / p.torque_filter_time))
        return ContactLimits(
            touch=max(prog.touch_threshold, noise_threshold(z, n, k)),
            drop=min(prog.drop_fraction * prog.contact_force, prog.contact_force - noise_threshold(z * search, n, k)),
            lateral=max(prog.lateral_threshold, noise_threshold(across * search, n, k)),
            m0=max(p.m0, noise_threshold(m * torque, n, k)),
        )

    # -- phases 3-4: orientation adjustment under force control -------------------------------------------------
    def completion_rate(self, obs: Mapping[str, np.ndarray], tcp_pos: np.ndarray, R: np.ndarray) -> float:
        """``alpha`` in [0, 1]: the estimated insertion depth (TCP below the nominal mouth height, along the peg
        axis) over the nominal hole depth."""
        mouth_z = float(obs["hole_nominal_pos"][2])
        depth = (mouth_z - tcp_pos[2]) / max(-R[2, 2], 0.5)
        return float(np.clip(depth / float(obs["hole_nominal_size"][1]), 0.0, 1.0))

    def omega_hat(self, M: np.ndarray) -> np.ndarray:
        """The controller's angular velocity ``omega^ (2,)`` (rad/s, tool x and y) for the tip torque ``M (2,)``."""
        if self.controller == "A":
            return self._rng.uniform(0.0, self.sigma)
        if self.controller == "B":
            return self._rng.normal(0.0, np.sqrt(self.params.sigma_b), 2)
        if self.controller == "C":
            return self.gmm.sample_conditional(M, _M_IDX, _W_IDX, self._rng)[0]
        return self.gmm.condition(M, _M_IDX, _W_IDX)[0]

    def angular_velocity(self, phase: Phase, M: np.ndarray, alpha: float) -> np.ndarray:
        """Tool-frame ``omega (2,)`` (rad/s) of phase 3 (``3 Sigma_B sign(M)``) or 4 (``|gamma omega^| sign(M)``)."""
        p = self.params
        if phase == Phase.MACRO:
            return p.macro_gain * p.sigma_b * np.sign(M)
        return np.abs(gamma(alpha) * self.omega_hat(M)) * np.sign(M)

    def _insert(
        self, obs: Mapping[str, np.ndarray], st: PegState, tcp_pos: np.ndarray, tcp_quat: np.ndarray
    ) -> tuple[np.ndarray, PegState]:
        p = self.params
        mouth_z = float(obs["hole_nominal_pos"][2])
        diameter, depth = (float(v) for v in obs["hole_nominal_size"])
        above = tcp_pos[2] > mouth_z + p.retry_height  # popped out of the hole
        below = tcp_pos[2] < mouth_z - depth - p.retry_height  # slipped off the block
        axis = quaternion.to_matrix(tcp_quat)[:, 2]
        moved = tcp_pos - st.anchor
        across = moved - (moved @ axis) * axis  # inserting moves the tip along the peg; sliding on the face, across
        slid = float(np.sqrt(across @ across)) > p.retry_slide * diameter
        if above or below or slid:  # search again from above the mouth
            home = st.home_quat
            retreat = PegState(Phase.RETREAT, tcp_pos.copy(), home, home, tare=st.tare, limits=st.limits)
            return self._retreat(obs, retreat, tcp_pos)
        wrench = st.tare.remove(obs["wrench"])
        M = st.torque + min(1.0, DT / p.torque_filter_time) * (tip_torque(wrench, self.sensor_to_tip)[:2] - st.torque)
        phase = st.phase
        if phase == Phase.MACRO and float(np.hypot(M[0], M[1])) < st.limits.m0:
            phase = Phase.MICRO
        R_tcp = quaternion.to_matrix(tcp_quat)
        omega = R_tcp @ np.r_[self.angular_velocity(phase, M, self.completion_rate(obs, tcp_pos, R_tcp)), 0.0]
        R = rotate_eq12(quaternion.to_matrix(st.quat), omega)
        lead = _clip_norm(Rotation.from_matrix(R @ R_tcp.T).as_rotvec(), p.max_angular_lead)
        quat = quaternion.from_matrix(Rotation.from_rotvec(lead).as_matrix() @ R_tcp)
        # PI force control in {E} (F_d = [0, 0, F_z^0]): across the peg the target yields to the external force
        # around X_d, where the hole was found; along the peg a constant push.
        f = wrench[:2]
        axes = R_tcp[:, :2]
        integral = st.integral + f * DT
        lead = axes.T @ (st.anchor - tcp_pos) + p.kp_lateral * f + p.ki_lateral * integral
        lead = _clip_norm(lead, p.max_lead)
        integral = (lead - axes.T @ (st.anchor - tcp_pos) - p.kp_lateral * f) / p.ki_lateral  # anti-windup
        pos = tcp_pos + axes @ lead
        k_pos = np.array([p.stiffness_lateral, p.stiffness_lateral, 0.0])
        push = np.r_[self.push * R_tcp[:, 2], 0.0, 0.0, 0.0]
        action = command_action(pos, quat, k_pos, p.stiffness_rot, push, frame=tcp_quat)
        return action, dataclasses.replace(st, phase=phase, pos=pos, quat=quat, integral=integral, torque=M)

    # -- save / load ---------------------------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        program = {f"program/{k}": np.asarray(v) for k, v in dataclasses.asdict(self.program).items()}
        params = {f"params/{k}": np.asarray(v) for k, v in dataclasses.asdict(self.params).items()}
        return {
            **nest("gmm", self.gmm.to_arrays()),
            "controller": np.asarray(self.controller),
            "push": np.asarray(self.push),
            "sensor_to_tip": np.asarray(self.sensor_to_tip),
            **program,
            **params,
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> PegInHolePolicy:
        program = RobotProgram(**{k: float(v) for k, v in unnest("program", arrays).items()})
        params = InsertionParams(**{k: float(v) for k, v in unnest("params", arrays).items()})
        return cls(
            GaussianMixtureModel.from_arrays(unnest("gmm", arrays)),
            str(arrays["controller"]),
            float(arrays["push"]),
            program,
            params,
            float(arrays["sensor_to_tip"]),
        )

    def with_controller(self, controller: str) -> PegInHolePolicy:
        """The same fitted skill with another torque controller (Table 2 compares them on one GMM)."""
        return PegInHolePolicy(self.gmm, controller, self.push, self.program, self.params, self.sensor_to_tip)
