"""Adaptive admittance control for kinesthetic teaching (seed 002 sec. 4.1, Fig. 3): pure numpy, no simulator.

The block of seed 002 Fig. 3 as three small parts and the controller that wires them:

* :class:`ContactDetector`: the non-restarting CUSUM on the contact power ``phi = p_dot_tip^T f_tip`` (seed 002
  eq. 8, :class:`force_envs.control.cusum.Cusum`), latched, with a force-based release (below).
* the norm-preserving surface-normal estimator of seed 002 eqs. 6-7
  (:class:`force_envs.control.normal_estimator.SurfaceNormalEstimator`).
* :class:`AdaptiveAdmittance`: the admittance law of seed 002 eq. 1 with the force-dependent damping of eqs. 9-10,
  its eigen-axes turned to the estimated normal in contact (sec. 4.1.3).

:class:`TeachingController` runs the three once per control period: sensed wrench in, compliant reference pose and
twist out (what a stiff inner position loop then tracks; seed 002 sends it to the UR's servo at 500 Hz).

Law (seed 002 eq. 1, base frame, one control period ``T_s``)::

    M_p dv/dt + D_p v + K_p (p_c - p_d)  = f          M_o dw/dt + D_o w + K_o eps_cd = mu
    D = R diag(max(-alpha Gamma' sign(x_dot') + D_0, D_obs)) R^T                              (eqs. 9, 10)

with ``Gamma' = R^T Gamma`` and ``x_dot' = R^T x_dot`` the wrench and twist in the gain frame ``R``: the base axes in
free air; in contact a frame whose z axis is the estimated normal, so the normal axis gets its own (higher) damping
and the two tangent axes theirs (seed 002 sec. 4.1.3: "change the eigenaxis of the parameter matrices according to
the surface normal, and change the eigenvalues according to a force-dependent heuristic"). ``M`` and ``K`` are
isotropic (scalar times identity), so only ``D`` has an eigenstructure to turn. Discretisation: implicit in the
damping and stiffness (backward Euler), so the update is stable for every ``D, K >= 0``::

    v(k+1) = (M / T_s + D + T_s K)^-1 (M / T_s v(k) + f(k) - K (p_c(k) - p_d))
    p_c(k+1) = p_c(k) + T_s v(k+1)

and the same for the rotation, with ``q_c(k+1) = exp(T_s w(k+1) / 2) * q_c(k)`` (world-frame angular velocity).

Choices where seed 002 gives no numbers or is ambiguous (all documented in :class:`AdmittanceParams`):

* The damping schedule of seed 002 Fig. 7/sec. 5.1.1: free air ``D_0 = damping``; on contact detection all axes
  jump to ``boost_damping`` for ``boost_time`` (0.5 s, as in the paper), then vary around the contact base values
  (``contact_tangent_damping`` on the tangent axes, the larger ``contact_normal_damping`` on the normal); when
  contact is released, the free-air values return at once (the paper's z damping "very rapidly decreases").
* ``D_obs``, the stability floor of eq. 10, is a constant per block here (the paper derives it from the LMI of
  eq. 17 without giving the values); ``alpha`` has one value for forces (s/m) and one for torques (s/rad) since
  eq. 9 mixes units.
* ``sign(0) = 0`` (a body at rest gets ``D_0``).
* The wrench is taken about the tool centre point (the tip), not the sensor, so that the tip's own contact forces do
  not turn the tool; the torque part and the rotation are about the TCP.
* Eq. 8 uses the environment's force on the tool (``f_tip``); where the sensor also carries the operator's force the
  caller passes the environment part. The paper does not say how leaving the surface is detected (its damping
  drops at retraction); :class:`ContactDetector` latches the CUSUM alarm and releases it after the sensed force has
  stayed below ``release_force`` for ``release_time``.

Units: m, s, N, N m, rad; kg and kg m^2; all vectors in the base frame; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from force_envs.control.cusum import Cusum, cusum_arl, cusum_threshold
from force_envs.control.noise_floor import norm_std, smoothing_for
from force_envs.control.normal_estimator import SurfaceNormalEstimator
from force_envs.sim.rotations import quat_mul, rotvec_to_quat

_EYE3 = np.eye(3)


# -- small rotation helpers (numpy) ----------------------------------------------------------------------------
def orientation_error(q_c: np.ndarray, q_d: np.ndarray) -> np.ndarray:
    """``eps_cd = eta_d eps_c - eta_c eps_d - S(eps_c) eps_d`` (seed 002 eq. 1, Caccavale et al. 1999), (3,)."""
    eta_c, eps_c, eta_d, eps_d = q_c[0], q_c[1:], q_d[0], q_d[1:]
    return eta_d * eps_c - eta_c * eps_d - np.cross(eps_c, eps_d)


def normal_frame(normal: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose z column is the unit ``normal`` (the gain frame in contact)."""
    z = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - (helper @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def variable_damping(
    d0: np.ndarray, alpha: float, wrench: np.ndarray, velocity: np.ndarray, d_obs: float
) -> np.ndarray:
    """Damping eigenvalues (n,) of seed 002 eqs. 9-10: ``max(-alpha Gamma sign(x_dot) + D_0, D_obs)`` per axis.

    ``wrench`` and ``velocity`` (n,) are in the gain frame; ``d0`` (n,) in N s/m (or N m s/rad), ``alpha`` in s/m
    (s/rad), ``d_obs`` the stability floor.
    """
    return np.maximum(d0 - alpha * wrench * np.sign(velocity), d_obs)


# -- contact detection, eq. 8 ----------------------------------------------------------------------------------
#: m/s: the tool speed :meth:`ContactDetector.for_noise` designs the chart's noise for: twice the teachers' 1 cm/s
#: descent onto a surface (their speeds vary by ~30 %), the motion in which a contact must be told from the noise.
NOISE_DESIGN_SPEED = 0.02
#: samples: the mean run between false alarms :meth:`ContactDetector.for_noise` designs for: 20 s at 500 Hz, about
#: one demonstration (a false alarm in free air is released again by the filtered release test within ~0.6 s).
NOISE_DESIGN_ARL = 1e4
#: standard deviations of noise the release test's filtered force keeps below ``release_force``.
NOISE_DESIGN_FACTOR = 4.0


class ContactDetector:
    """Latched contact detector: the CUSUM alarm of seed 002 eq. 8 starts contact, which ends once
    ``|f| < release_force`` has held for ``release_time`` (s) (module docstring).

    Args:
        drift: W; about half the smallest drop of ``phi`` to detect.
        threshold: W x samples.
        ceiling: W x samples, > threshold (bounds the statistic).
        target: W; mean of ``phi`` in free air.
        release_force: N. release_time: s.
        release_alpha: smoothing factor in (0, 1] of the first-order low-pass on the force the release test reads
            (1: the raw force; :meth:`for_noise` lowers it on a noisy sensor).
    """

    def __init__(
        self,
        drift: float = 0.0015,
        threshold: float = 0.01,
        ceiling: float = 0.05,
        target: float = 0.0,
        release_force: float = 0.3,
        release_time: float = 0.08,
        release_alpha: float = 1.0,
    ) -> None:
        if not (release_force > 0 and release_time >= 0 and 0.0 < release_alpha <= 1.0):
            raise ValueError(
                "need release_force > 0, release_time >= 0 and release_alpha in (0, 1]; "
                f"got {release_force}, {release_time}, {release_alpha}"
            )
        self.cusum = Cusum(drift, threshold, target=target, ceiling=ceiling)
        self.release_force, self.release_time, self.release_alpha = release_force, release_time, release_alpha
        self.reset()

    @classmethod
    def for_noise(
        cls,
        force_std: np.ndarray,
        speed: float = NOISE_DESIGN_SPEED,
        arl0: float = NOISE_DESIGN_ARL,
        factor: float = NOISE_DESIGN_FACTOR,
    ) -> ContactDetector:
        """The detector designed for a sensor whose force noise has per-axis std ``force_std`` (3,) N (the CUSUM
        recipe of :mod:`force_envs.control.cusum`, steps 1 and 3; the drift stays the default's, step 2).

        The chart's noise is ``sigma_phi = speed * max(force_std)`` (the power ``v . f`` at the design ``speed``,
        m/s: ``var(v . n) = sum_i v_i^2 sigma_i^2 <= |v|^2 max_i sigma_i^2`` for independent axis noise ``n``);
        where the default threshold already keeps the mean run between false alarms at or above ``arl0``
        samples, the default detector is returned unchanged (an ideal sensor, or one far quieter than the
        drift); else the threshold is the one of in-control run length ``arl0``
        (:func:`force_envs.control.cusum.cusum_threshold`), the ceiling the default's multiple of it, and the
        release test reads the force through the weakest first-order low-pass that keeps ``factor`` standard
        deviations of the noise's RMS norm below ``release_force`` (:func:`force_envs.control.noise_floor.
        smoothing_for`): a release at 0.3 N cannot be read through 1 N of raw noise.
        """
        std = np.asarray(force_std, dtype=float)
        if std.shape != (3,) or not (np.isfinite(std).all() and (std >= 0).all()):
            raise ValueError(f"force_std must be 3 finite values >= 0 (N), got {force_std!r}")
        if not (speed > 0 and arl0 > 1 and factor > 0):
            raise ValueError(f"need speed > 0, arl0 > 1 and factor > 0; got {speed}, {arl0}, {factor}")
        default = cls()
        chart = default.cusum
        sigma_phi = speed * float(std.max())
        if sigma_phi == 0.0 or cusum_arl(chart.threshold, chart.drift, 0.0, sigma_phi) >= arl0:
            return default
        threshold = cusum_threshold(chart.drift, sigma_phi, arl0)
        alpha = smoothing_for(default.release_force, factor * norm_std(std), alpha_min=1e-6)
        return cls(
            drift=chart.drift,
            threshold=threshold,
            ceiling=threshold * chart.ceiling / chart.threshold,
            release_force=default.release_force,
            release_time=default.release_time,
            release_alpha=alpha,
        )

    @property
    def statistic(self) -> float:
        return self.cusum.statistic

    def reset(self) -> None:
        """Free air, statistic 0."""
        self.cusum.reset()
        self.in_contact = False
        self._quiet = 0.0
        self._filtered = np.zeros(3)

    def step(self, velocity: np.ndarray, force: np.ndarray, dt: float) -> bool:
        """One sample: tip velocity (3,) m/s and the environment's force on the tool (3,) N; returns in-contact."""
        alarm = self.cusum.step(velocity, force)
        if self.release_alpha < 1.0:
            self._filtered = self._filtered + self.release_alpha * (np.asarray(force, dtype=float) - self._filtered)
            felt = self._filtered
        else:
            felt = force
        if not self.in_contact:
            self.in_contact = alarm
            self._quiet = 0.0
        elif float(np.sqrt(felt @ felt)) < self.release_force:
            self._quiet += dt
            if self._quiet >= self.release_time:
                self.in_contact, self._quiet = False, 0.0
                self.cusum.reset()
        else:
            self._quiet = 0.0
        return self.in_contact


# -- the admittance law, eqs. 1, 9, 10 -------------------------------------------------------------------------
@dataclass(frozen=True)
class AdmittanceParams:
    """Gains of the teaching admittance (seed 002 gives none; chosen so a person moves the tool at 1-5 cm/s with a
    few newtons and the contact with a ~10 kN/m tool mount stays well damped at 125 Hz).

    Translational (N s/m, kg, N/m, s/m): ``mass`` M_p; ``damping`` free-air D_0; ``alpha`` of eq. 9; ``d_obs`` the
    eq. 10 floor; in contact ``contact_tangent_damping`` / ``contact_normal_damping`` (D_0 on the tangent / normal
    eigen-axes; critical damping of 3 kg on 8 kN/m is 310 N s/m) and ``boost_damping`` on all axes for
    ``boost_time`` (s) after contact detection; ``stiffness`` K_p (0: free teaching). Rotational (N m s/rad,
    kg m^2, N m/rad, s/rad): the ``rot_`` counterparts.
    """

    mass: float = 3.0
    damping: float = 30.0
    alpha: float = 3.0
    d_obs: float = 12.0
    contact_tangent_damping: float = 45.0
    contact_normal_damping: float = 500.0
    boost_damping: float = 700.0
    boost_time: float = 0.5
    stiffness: float = 0.0
    rot_inertia: float = 0.02
    rot_damping: float = 1.0
    rot_alpha: float = 0.5
    rot_d_obs: float = 0.4
    rot_contact_damping: float = 2.0
    rot_boost_damping: float = 4.0
    rot_stiffness: float = 0.0

    def __post_init__(self) -> None:
        positive = (self.mass, self.rot_inertia)
        nonneg = (
            self.damping, self.alpha, self.d_obs, self.contact_tangent_damping, self.contact_normal_damping,
            self.boost_damping, self.boost_time, self.stiffness, self.rot_damping, self.rot_alpha, self.rot_d_obs,
            self.rot_contact_damping, self.rot_boost_damping, self.rot_stiffness,
        )  # fmt: skip
        if not all(np.isfinite(positive)) or min(positive) <= 0 or not all(np.isfinite(nonneg)) or min(nonneg) < 0:
            raise ValueError(f"admittance masses must be > 0 and gains >= 0 (finite), got {self}")


class AdaptiveAdmittance:
    """Seed 002 eq. 1 with the damping of eqs. 9-10 (module docstring): wrench in, compliant reference out.

    Args:
        params: the gains. dt: control period T_s (s).
    """

    def __init__(self, params: AdmittanceParams, dt: float) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self.params, self.dt = params, dt
        self.reset(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))

    def reset(self, pos: np.ndarray, quat: np.ndarray) -> None:
        """Start at rest at ``pos`` (m) / ``quat``, which are also the rest pose p_d, q_d of the stiffness term."""
        self.pos, self.quat = np.array(pos, dtype=float), np.array(quat, dtype=float)
        self.rest_pos, self.rest_quat = self.pos.copy(), self.quat.copy()
        self.linvel, self.angvel = np.zeros(3), np.zeros(3)
        self.damping_pos, self.damping_rot = np.full(3, self.params.damping), np.full(3, self.params.rot_damping)
        self.frame = _EYE3.copy()

    def base_damping(self, in_contact: bool, since_contact: float) -> tuple[np.ndarray, np.ndarray]:
        """D_0 eigenvalues (translational (3,), rotational (3,)) on the gain-frame axes for the contact state."""
        p = self.params
        if not in_contact:
            return np.full(3, p.damping), np.full(3, p.rot_damping)
        if since_contact < p.boost_time:
            return np.full(3, p.boost_damping), np.full(3, p.rot_boost_damping)
        tangent, normal = p.contact_tangent_damping, p.contact_normal_damping
        return np.array([tangent, tangent, normal]), np.full(3, p.rot_contact_damping)

    def step(
        self, wrench: np.ndarray, normal: np.ndarray | None = None, in_contact: bool = False, since_contact: float = 0.0
    ) -> None:
        """Advance one period under ``wrench`` (6,): force (N) and torque about the TCP (N m), base frame.

        ``normal``: the estimated surface normal (gain frame z axis) or None (base axes); ``in_contact`` and
        ``since_contact`` (s since detection) select D_0. Updates :attr:`pos`, :attr:`quat`, :attr:`linvel`,
        :attr:`angvel`, and the damping eigenvalues :attr:`damping_pos` / :attr:`damping_rot` on :attr:`frame`.
        """
        p, dt = self.params, self.dt
        r = normal_frame(normal) if (in_contact and normal is not None) else _EYE3
        d0_pos, d0_rot = self.base_damping(in_contact, since_contact)
        f, mu = r.T @ wrench[:3], r.T @ wrench[3:]
        v, w = r.T @ self.linvel, r.T @ self.angvel
        self.damping_pos = variable_damping(d0_pos, p.alpha, f, v, p.d_obs)
        self.damping_rot = variable_damping(d0_rot, p.rot_alpha, mu, w, p.rot_d_obs)
        self.frame = r
        spring = r.T @ (p.stiffness * (self.pos - self.rest_pos))
        rot_spring = r.T @ (p.rot_stiffness * orientation_error(self.quat, self.rest_quat))
        v = (p.mass / dt * v + f - spring) / (p.mass / dt + self.damping_pos + dt * p.stiffness)
        w = (p.rot_inertia / dt * w + mu - rot_spring) / (p.rot_inertia / dt + self.damping_rot + dt * p.rot_stiffness)
        self.linvel, self.angvel = r @ v, r @ w
        self.pos = self.pos + dt * self.linvel
        q = quat_mul(rotvec_to_quat(dt * self.angvel), self.quat)
        self.quat = q / np.sqrt(q @ q)


class TeachingController:
    """Seed 002 Fig. 3: contact detection + normal estimation + adaptive admittance, once per control period.

    Args:
        dt: control period (s). params, detector, estimator: the parts (defaults as documented on each).
    """

    def __init__(
        self,
        dt: float,
        params: AdmittanceParams | None = None,
        detector: ContactDetector | None = None,
        estimator: SurfaceNormalEstimator | None = None,
    ) -> None:
        self.dt = dt
        self.admittance = AdaptiveAdmittance(params or AdmittanceParams(), dt)
        self.detector = detector or ContactDetector()
        self.estimator = estimator or SurfaceNormalEstimator(gamma=8000.0, beta=1.0)
        self.since_contact = 0.0

    def reset(self, pos: np.ndarray, quat: np.ndarray) -> None:
        """At rest at the TCP pose ``pos`` (m), ``quat``; free air."""
        self.admittance.reset(pos, quat)
        self.detector.reset()
        self.estimator.reset()
        self.since_contact = 0.0

    @property
    def in_contact(self) -> bool:
        return self.detector.in_contact

    @property
    def normal(self) -> np.ndarray | None:
        """The current normal estimate (inward, unit) or None in free air."""
        return self.estimator.normal

    def step(self, wrench: np.ndarray, tip_velocity: np.ndarray, env_force: np.ndarray) -> None:
        """One period. ``wrench`` (6,): everything acting on the tool (operator + environment; force N, torque about
        the TCP N m); ``tip_velocity`` (3,) m/s, the contact-point velocity (eq. 3); ``env_force`` (3,) N, the
        environment's force on the tool (eq. 8 and the estimator's initialisation)."""
        was = self.detector.in_contact
        now = self.detector.step(tip_velocity, env_force, self.dt)
        if now and not was:
            self.since_contact = 0.0
            self.estimator.reset()
        elif now:
            self.since_contact += self.dt
        normal = self.estimator.step(tip_velocity, env_force, self.dt) if now else None  # raises if it cannot start
        if not now and was:
            self.estimator.reset()
        self.admittance.step(wrench, normal, now, self.since_contact)
