"""Online surface-normal estimation from the sliding condition (seed 002, sec. 4.1.1, eqs. 2-7).

While a tool slides on a surface, the contact-point velocity is tangent to it: ``n_c^T p_dot_c = 0``
(seed 002 eq. 2). The integral adaptive law of seed 002 eqs. 4-5 (after Karayiannidis et al. 2014)
accumulates the excitation matrix ``L_n`` of the velocities and turns the estimate ``n_hat`` on the unit
sphere towards the direction least excited by them, i.e. the eigenvector of ``L_n`` with the smallest
eigenvalue. It is implemented in the norm-preserving discrete form of eqs. 6-7::

    omega(k)     = n_hat(k) x (-gamma * L_n(k) n_hat(k))
    n_hat(k + 1) = expm(T_s S(omega(k))) n_hat(k)                                   (eq. 6)
    L_n(k + 1)   = (1 - T_s beta) L_n(k) + T_s p_dot_c p_dot_c^T / (1 + |p_dot_c|^2)   (eq. 7)

``expm(T_s S(omega))`` is a rotation, so ``|n_hat| = 1`` holds to rounding at every step; it is evaluated in
closed form (Rodrigues) by :func:`expm_skew`. ``omega = n_hat x (-gamma L n_hat)`` indeed gives
``n_hat_dot = omega x n_hat = -gamma P(n_hat) L n_hat`` with ``P(a) = I - a a^T``, i.e. eq. 4.

Frames and units: every vector is in one fixed frame (the robot base frame), velocities in m/s, forces in N,
times in s. ``gamma`` has units 1/(s m^2/s^2) ~ s/m^2 for velocities well below 1 m/s (the
``1/(1+|p_dot|^2)`` normalisation of eq. 5 is then ~1), ``beta`` is in 1/s.

Choices where seed 002 is ambiguous or wrong:

* Sign. The sliding condition fixes the normal only up to sign, and the law keeps the estimate in the
  hemisphere it starts in (Proposition 1, item 2). The paper initialises ``n_hat(0) = p_dot_c(0) /
  |p_dot_c(0)|`` at contact detection: the approach velocity, which points *into* the surface. We keep that
  convention: ``n_hat`` is the inward normal, the direction in which the tool presses (seed 002 sec. 4.3
  then commands ``f_d = F_in n_c`` along it). When the velocity at the first call is too small to give a
  direction (the tool stopped on impact, which a cumulative contact detector makes likely), we initialise
  from ``-f / |f|`` instead: ``f`` is the force the environment exerts on the tool, which points out of the
  surface. This is the only use of the force.
* The initialising sample is not added to ``L_n``: it is an approach (normal) velocity, not a sliding one, and
  would push the estimate away from the very direction it was initialised with.
* Proposition 1 item 3 reads ``lim |n_hat| = 0``, which contradicts item 1; it is meant as the tangential
  error term ``P(n_hat) L_n n_hat -> 0``. The "``omega = n_hat x n_hat``" printed above eq. 6 is
  ``n_hat x n_hat_dot``.
* Eq. 7 is the forward-Euler step of eq. 5; it needs ``T_s beta < 1``. The rotation per step is
  ``T_s gamma |P L n|`` rad; keep ``T_s gamma lambda_max(L_n) << 1`` (``lambda_max(L_n) <= 1/(2 beta)``).

Convergence (persistent excitation): near the true normal the angle error decays like
``exp(-gamma lambda_t t)`` with ``lambda_t`` the tangential eigenvalue of ``L_n``; for a tangential speed
``s`` (m/s) spread evenly in the plane, ``lambda_t ~ s^2 / (2 beta (1 + s^2))``. Isotropic velocity noise adds
``sigma^2 / beta * I`` to ``L_n`` and so does not move its eigenvectors.
"""

from __future__ import annotations

import numpy as np

_SMALL_ANGLE = 1e-6  # rad; below it the Rodrigues coefficients use their Taylor series


def skew(w: np.ndarray) -> np.ndarray:
    """The skew-symmetric matrix ``S(w)``, (3, 3), of a 3-vector ``w``: ``S(w) @ u == np.cross(w, u)``."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def expm_skew(w: np.ndarray) -> np.ndarray:
    """``expm(S(w))`` in closed form (Rodrigues): the rotation by ``|w|`` rad about ``w``; (3,) -> (3, 3).

    ``I + sin(t)/t S + (1 - cos t)/t^2 S^2`` with ``t = |w|``, with Taylor coefficients for ``t < 1e-6`` so
    the result stays orthogonal to rounding for tiny angles too.
    """
    theta2 = float(w @ w)
    if theta2 < _SMALL_ANGLE**2:
        a, b = 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0
    else:
        theta = np.sqrt(theta2)
        a, b = np.sin(theta) / theta, (1.0 - np.cos(theta)) / theta2
    s = skew(w)
    return np.eye(3) + a * s + b * (s @ s)


def contact_point_velocity(
    linear_velocity: np.ndarray, angular_velocity: np.ndarray, rotation: np.ndarray, tip_offset: np.ndarray
) -> np.ndarray:
    """Contact-point velocity (3,), m/s, seed 002 eq. 3: ``p_dot_c = p_dot_e + S(omega) R_e r_e``.

    Args:
        linear_velocity: (3,) end-effector linear velocity ``p_dot_e``, base frame, m/s.
        angular_velocity: (3,) end-effector angular velocity ``omega``, base frame, rad/s.
        rotation: (3, 3) end-effector orientation ``R_e`` (maps end-effector-frame vectors to the base frame).
        tip_offset: (3,) constant vector ``r_e`` from the end-effector origin to the contact point, in the
            end-effector frame, m.
    """
    return np.asarray(linear_velocity, float) + np.cross(
        np.asarray(angular_velocity, float), np.asarray(rotation, float) @ np.asarray(tip_offset, float)
    )


class SurfaceNormalEstimator:
    """Online estimator of the (inward) surface normal from the contact-point velocity, seed 002 eqs. 6-7.

    Call :meth:`step` once per control tick while in contact (e.g. while a :class:`force_envs.control.cusum.Cusum`
    detector alarms); :meth:`reset` when contact is lost, so the next contact re-initialises the estimate.

    Args:
        gamma: adaptation gain ``gamma_n`` of eq. 4, > 0 (see the module docstring for units and scale).
        beta: forgetting rate ``beta_n`` of eqs. 5/7, 1/s, >= 0.
        min_speed: m/s; below it the first velocity is not used to initialise the estimate (the force is).
        min_force: N; below it the first force cannot initialise it either.
    """

    def __init__(self, gamma: float, beta: float, min_speed: float = 1e-3, min_force: float = 1e-2) -> None:
        if not (np.isfinite(gamma) and gamma > 0):
            raise ValueError(f"gamma must be finite and > 0, got {gamma}")
        if not (np.isfinite(beta) and beta >= 0):
            raise ValueError(f"beta must be finite and >= 0, got {beta}")
        if not (min_speed > 0 and min_force > 0):
            raise ValueError(f"min_speed and min_force must be > 0, got {min_speed}, {min_force}")
        self.gamma = float(gamma)
        self.beta = float(beta)
        self.min_speed = float(min_speed)
        self.min_force = float(min_force)
        self.reset()

    def reset(self) -> None:
        """Forget the estimate and set ``L_n = 0``: the next :meth:`step` initialises from its inputs."""
        self._n: np.ndarray | None = None
        self._L = np.zeros((3, 3))

    @property
    def normal(self) -> np.ndarray | None:
        """(3,) current unit estimate ``n_hat`` (inward normal, base frame), or None before initialisation."""
        return None if self._n is None else self._n.copy()

    @property
    def excitation(self) -> np.ndarray:
        """(3, 3) the excitation matrix ``L_n`` of eq. 7, (m/s)^2 s."""
        return self._L.copy()

    def step(self, velocity: np.ndarray, force: np.ndarray, dt: float) -> np.ndarray:
        """Advance one sample and return ``n_hat(k + 1)``, shape (3,), unit norm, base frame.

        Args:
            velocity: (3,) contact-point velocity ``p_dot_c(k)``, m/s (eq. 3, :func:`contact_point_velocity`).
            force: (3,) force exerted on the tool by the environment, base frame, N; only used to initialise.
            dt: sample time ``T_s``, s, with ``dt * beta < 1``.

        Raises:
            ValueError: on inputs of the wrong shape, non-finite inputs, a bad ``dt``, or when the first call
                has neither a usable velocity nor a usable force to initialise from.
        """
        v = np.asarray(velocity, dtype=float)
        f = np.asarray(force, dtype=float)
        if v.shape != (3,) or f.shape != (3,):
            raise ValueError(f"velocity and force must have shape (3,), got {v.shape} and {f.shape}")
        if not (np.isfinite(v).all() and np.isfinite(f).all()):
            raise ValueError("velocity and force must be finite")
        if not (dt > 0 and dt * self.beta < 1):
            raise ValueError(f"dt must be > 0 with dt * beta < 1, got dt={dt}, beta={self.beta}")
        if self._n is None:
            self._n = self._initial_normal(v, f)
            return self._n.copy()
        omega = -self.gamma * (skew(self._n) @ (self._L @ self._n))
        self._n = expm_skew(dt * omega) @ self._n
        self._L = (1.0 - dt * self.beta) * self._L + (dt / (1.0 + v @ v)) * np.outer(v, v)
        return self._n.copy()

    def _initial_normal(self, v: np.ndarray, f: np.ndarray) -> np.ndarray:
        """``p_dot_c / |p_dot_c|`` (seed 002, below Proposition 1), else ``-f / |f|`` (module docstring)."""
        speed = np.linalg.norm(v)
        if speed >= self.min_speed:
            return v / speed
        magnitude = np.linalg.norm(f)
        if magnitude >= self.min_force:
            return -f / magnitude
        raise ValueError(
            f"cannot initialise the normal: |velocity| = {speed:.3g} m/s < {self.min_speed} and "
            f"|force| = {magnitude:.3g} N < {self.min_force}"
        )

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The configuration (gains and thresholds); the running estimate is not saved."""
        return {
            "gamma": np.asarray(self.gamma),
            "beta": np.asarray(self.beta),
            "min_speed": np.asarray(self.min_speed),
            "min_force": np.asarray(self.min_force),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> SurfaceNormalEstimator:
        """A fresh estimator with the saved configuration."""
        return cls(
            gamma=float(arrays["gamma"]),
            beta=float(arrays["beta"]),
            min_speed=float(arrays["min_speed"]),
            min_force=float(arrays["min_force"]),
        )
