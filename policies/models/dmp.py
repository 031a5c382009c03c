"""Cartesian dynamic movement primitive (DMP): position + unit-quaternion DMP with phase-encoded signals.

Seed 002 (gluing) sec. 4.2.1, after Ude et al. (2014). With phase ``x``, position ``y`` (m), scaled velocity
``z = tau * ydot``, unit quaternion ``q`` (w-first, base frame) and scaled angular velocity ``eta = tau *
omega`` (rad/s, base frame)::

    tau zdot   = alpha_y (beta_y (g - y) - z) + f_p(x)                 (eq. 20, position)
    tau etadot = alpha_o (beta_o 2 log(g_o * conj(q)) - eta) + f_o(x)  (eq. 20, orientation)
    tau ydot = z,   tau qdot = 1/2 eta * q                             (eq. 21)
    tau xdot = -alpha_x x                                              (eq. 22)
    f(x) = sum_i psi_i(x) w_i / sum_i psi_i(x) * x,  psi_i = exp(-h_i (x - c_i)^2)   (eqs. 23-25)

The weights are fitted to the forcing terms the single demonstration requires (eq. 26 and its orientation
counterpart ``f_o = tau^2 omegadot - alpha_o (beta_o 2 log(g_o * conj(q)) - tau omega)``) by ridge-regularised
global least squares over all samples (the paper says "e.g. least-squares weighted linear regression"; the
global fit reproduces the demonstration more closely with the same basis). The forcing term is *not* scaled by
``g - y_0`` (as in seed 002 and Ude et al.), so moving the goal shifts the learned shape instead of stretching
it, and a goal near the start does not blow it up; this is what the goal modulation along the surface normal
in seed 002 sec. 4.4.1 needs.

Extra signals (seed 002 eq. 27, e.g. the estimated surface normals) are regressed on the same basis and
evaluated at the current phase. Eq. 27 as printed multiplies by ``x`` like the forcing terms; that would drive
the encoded normal to zero as the phase decays, while the paper applies ``F_in n_c(x)`` throughout the process
phase, so the factor is dropped here: ``s(x) = sum_i psi_i(x) w_i^s / sum_i psi_i(x)``.

Integration (:meth:`CartesianDMP.step`): semi-implicit Euler for ``z, y`` and ``eta``, the exact exponential
map for the quaternion (``q <- exp(dt/(2 tau) eta) * q``, so it stays unit-norm) and the exact decay of the
phase.

Library: ``movement_primitives`` (PyPI 0.9.1) was evaluated from its source and not used. Its Cartesian DMP is
the same formulation, but it ships as an sdist only, with undeclared run-time dependencies (pytransform3d) and
an optional Cython build; its ``step()`` takes no ``dt`` (a fixed ``dt`` is set at construction) and, without
Cython, integrates an internal 1 ms sub-step loop in Python through pytransform3d (not measured here; not
installed); and it cannot encode extra signals on the phase (eq. 27). Wrapping it would cost as
much code as the ~200 numpy lines here.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from policies.models.quaternion import conjugate as quat_conj
from policies.models.quaternion import exp as quat_exp
from policies.models.quaternion import log as quat_log
from policies.models.quaternion import multiply as quat_mul
from policies.models.serialization import register


class CartesianState(NamedTuple):
    """A Cartesian DMP state, or a stack of them along a leading time axis.

    ``p`` position (m) ``(3,)``, ``v`` linear velocity (m/s) ``(3,)``, ``q`` unit quaternion w-first ``(4,)``,
    ``omega`` angular velocity (rad/s) ``(3,)``, all in the base frame.
    """

    p: np.ndarray
    v: np.ndarray
    q: np.ndarray
    omega: np.ndarray


def _unit_quaternions(quaternions: np.ndarray, T: int) -> np.ndarray:
    q = np.asarray(quaternions, dtype=float)
    if q.shape != (T, 4):
        raise ValueError(f"quaternions must be ({T}, 4) w-first, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("quaternions contain NaN or inf")
    n = np.linalg.norm(q, axis=1, keepdims=True)
    if np.any(np.abs(n - 1.0) > 1e-3):
        raise ValueError("quaternions must be unit-norm (within 1e-3)")
    q = q / n
    q[0] *= np.sign(q[0, 0]) or 1.0  # canonical start (w >= 0), then continuity
    flips = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0))  # remove sign jumps
    q[1:] *= flips[:, None]
    return q


def _angular_velocity(q: np.ndarray, dt: float) -> np.ndarray:
    """Base-frame angular velocity ``(T, 3)`` of sign-continuous ``q (T, 4)``, central differences."""
    omega = np.empty((len(q), 3))
    omega[1:-1] = quat_log(quat_mul(q[2:], quat_conj(q[:-2]))) / dt  # 2 log(.) / (2 dt)
    omega[0] = 2.0 * quat_log(quat_mul(q[1], quat_conj(q[0]))) / dt
    omega[-1] = 2.0 * quat_log(quat_mul(q[-1], quat_conj(q[-2]))) / dt
    return omega


@register("cartesian_dmp")
class CartesianDMP:
    """Position + orientation DMP (seed 002 eqs. 20-26) with phase-encoded signals (eq. 27).

    Build with :meth:`fit`. Online use: :meth:`reset` (optionally at a new start pose), :meth:`set_goal` at
    any time, then :meth:`step` once per control tick; :meth:`signal` gives the encoded signals at the current
    phase.

    Attributes:
        tau: time constant (s), the demonstration's duration; change it to replay faster or slower.
        goal_p ``(3,)``, goal_q ``(4,)``: the current attractor (initially the demonstration's last pose).
        x: the current phase, 1 at the start, decaying to 0.
    """

    def __init__(
        self,
        weights: np.ndarray,
        signal_weights: np.ndarray,
        centers: np.ndarray,
        widths: np.ndarray,
        tau: float,
        gains: np.ndarray,
        demo_start: np.ndarray,
        demo_goal: np.ndarray,
    ) -> None:
        """Low-level constructor; use :meth:`fit`. ``gains = [alpha_x, alpha_y, beta_y, alpha_o, beta_o]``,
        ``weights (N, 6)`` (position then orientation), ``signal_weights (N, m)``, ``demo_start / demo_goal
        (7,)`` as ``[p, q]``."""
        self.weights = np.asarray(weights, dtype=float)
        self.signal_weights = np.asarray(signal_weights, dtype=float)
        self.centers = np.asarray(centers, dtype=float)
        self.widths = np.asarray(widths, dtype=float)
        self.tau = float(tau)
        self.gains = np.asarray(gains, dtype=float)
        self.demo_start = np.asarray(demo_start, dtype=float)
        self.demo_goal = np.asarray(demo_goal, dtype=float)
        self.alpha_x, self.alpha_y, self.beta_y, self.alpha_o, self.beta_o = (float(g) for g in self.gains)
        self.goal_p, self.goal_q = self.demo_goal[:3].copy(), self.demo_goal[3:].copy()
        self.reset()

    @classmethod
    def fit(
        cls,
        positions: np.ndarray,
        quaternions: np.ndarray,
        dt: float,
        signals: np.ndarray | None = None,
        n_basis: int = 30,
        alpha_y: float = 25.0,
        alpha_o: float = 25.0,
        alpha_x: float = 3.0,
        ridge: float = 1e-8,
    ) -> CartesianDMP:
        """Learn from ONE demonstration sampled every ``dt`` seconds.

        Args:
            positions: ``(T, 3)`` positions (m), base frame, ``T >= 3``.
            quaternions: ``(T, 4)`` unit quaternions, w-first; made sign-continuous from a ``w >= 0`` start.
            dt: sample period (s).
            signals: optional ``(T, m)`` or ``(T,)`` signals to encode on the phase (eq. 27).
            n_basis: number of RBFs ``N`` (eq. 25), centres equally spaced in time.
            alpha_y, alpha_o: spring gains; ``beta = alpha / 4`` (critical damping).
            alpha_x: phase decay (eq. 22); the phase ends at ``exp(-alpha_x)``.
            ridge: Tikhonov term relative to the mean diagonal of the normal equations.
        """
        p = np.asarray(positions, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3:
            raise ValueError(f"positions must be (T, 3) with T >= 3, got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError("positions contain NaN or inf")
        T = len(p)
        q = _unit_quaternions(quaternions, T)
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be positive, got {dt}")
        s = np.zeros((T, 0)) if signals is None else np.asarray(signals, dtype=float).reshape(T, -1)
        if not np.all(np.isfinite(s)):
            raise ValueError("signals contain NaN or inf")
        if n_basis < 2 or min(alpha_y, alpha_o, alpha_x) <= 0 or ridge < 0:
            raise ValueError("need n_basis >= 2, positive gains and ridge >= 0")

        tau = dt * (T - 1)
        beta_y, beta_o = alpha_y / 4.0, alpha_o / 4.0
        centers = np.exp(-alpha_x * np.linspace(0.0, 1.0, n_basis))
        widths = 1.0 / np.diff(centers) ** 2
        widths = np.append(widths, widths[-1])
        x = np.exp(-alpha_x * np.arange(T) * dt / tau)

        v = np.gradient(p, dt, axis=0)
        a = np.gradient(v, dt, axis=0)
        omega = _angular_velocity(q, dt)
        omega_dot = np.gradient(omega, dt, axis=0)
        f_p = tau**2 * a - alpha_y * (beta_y * (p[-1] - p) - tau * v)  # eq. 26
        rot_err = 2.0 * quat_log(quat_mul(q[-1], quat_conj(q)))
        f_o = tau**2 * omega_dot - alpha_o * (beta_o * rot_err - tau * omega)

        psi = np.exp(-widths * (x[:, None] - centers) ** 2)
        basis = psi / psi.sum(axis=1, keepdims=True)
        weights = _ridge_lstsq(basis * x[:, None], np.hstack([f_p, f_o]), ridge)
        signal_weights = _ridge_lstsq(basis, s, ridge)
        return cls(
            weights,
            signal_weights,
            centers,
            widths,
            tau,
            np.array([alpha_x, alpha_y, beta_y, alpha_o, beta_o]),
            np.concatenate([p[0], q[0]]),
            np.concatenate([p[-1], q[-1]]),
        )

    @property
    def max_stable_dt(self) -> float:
        """The longest step (s) :meth:`step` integrates without oscillating: ``tau / alpha`` (the larger gain).

        :meth:`step` is semi-implicit Euler on the critically damped transformation system (eqs. 20-21, ``beta =
        alpha / 4``; ``z`` first, then ``p`` from the new ``z``). With ``y = dt alpha / tau`` its step matrix has
        determinant ``1 - y`` and trace ``2 - y - y^2 / 4``: both eigenvalues are real and in [0, 1) for ``y <= 1``,
        and the integration diverges beyond ``y = 4 (sqrt 2 - 1) = 1.66``. A demonstration of fewer than ``alpha +
        1`` samples (26 at ``alpha = 25``) gives a DMP that cannot be stepped at its own sample period."""
        return self.tau / max(self.alpha_y, self.alpha_o)

    def _basis(self, x: float) -> np.ndarray:
        psi = np.exp(-self.widths * (x - self.centers) ** 2)
        return psi / psi.sum()

    def reset(self, p: np.ndarray | None = None, q: np.ndarray | None = None) -> CartesianState:
        """Restart at phase 1, at rest, at pose ``(p, q)`` (default: the demonstration's start pose).

        Seed 002 starts the process DMP at the pose where contact was detected.
        """
        self.x = 1.0
        self.p = self.demo_start[:3].copy() if p is None else _check_vec(p, 3, "p")
        self.q = self.demo_start[3:].copy() if q is None else _check_unit_quat(q)
        self.z = np.zeros(3)
        self.eta = np.zeros(3)
        return self.state

    def set_goal(self, p: np.ndarray | None = None, q: np.ndarray | None = None) -> None:
        """Move the attractor online (either part; ``None`` keeps it). Takes effect from the next step."""
        if p is not None:
            self.goal_p = _check_vec(p, 3, "goal p")
        if q is not None:
            self.goal_q = _check_unit_quat(q)

    @property
    def state(self) -> CartesianState:
        """The current state ``(p, v, q, omega)``, copies."""
        return CartesianState(self.p.copy(), self.z / self.tau, self.q.copy(), self.eta / self.tau)

    def step(self, dt: float, forcing: bool = True) -> CartesianState:
        """Advance by ``dt`` seconds (eqs. 20-22) and return the new state ``(p, v, q, omega)``; ``forcing=False``
        steps the transformation system alone (``f = 0``: a spring-damper toward the goal)."""
        x, tau = self.x, self.tau
        f = (self._basis(x) @ self.weights) * x if forcing else np.zeros(6)
        rot_err = 2.0 * quat_log(quat_mul(self.goal_q, quat_conj(self.q)))
        self.z = self.z + dt / tau * (self.alpha_y * (self.beta_y * (self.goal_p - self.p) - self.z) + f[:3])
        self.eta = self.eta + dt / tau * (self.alpha_o * (self.beta_o * rot_err - self.eta) + f[3:])
        self.p = self.p + dt / tau * self.z
        q = quat_mul(quat_exp(0.5 * dt / tau * self.eta), self.q)
        self.q = q / np.linalg.norm(q)
        self.x = x * np.exp(-self.alpha_x * dt / tau)
        return self.state

    def rollout(self, dt: float, n_steps: int) -> CartesianState:
        """Step ``n_steps`` times by ``dt``; states stacked ``(n_steps + 1, .)``, the current one first."""
        states = [self.state] + [self.step(dt) for _ in range(n_steps)]
        return CartesianState(*(np.stack(parts) for parts in zip(*states, strict=True)))

    def signal(self, x: float | None = None) -> np.ndarray:
        """Encoded signals ``(m,)`` at phase ``x`` (default: current), seed 002 eq. 27 (module doc)."""
        return self._basis(self.x if x is None else float(x)) @ self.signal_weights

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "weights": self.weights,
            "signal_weights": self.signal_weights,
            "centers": self.centers,
            "widths": self.widths,
            "tau": np.asarray(self.tau),
            "gains": self.gains,
            "demo_start": self.demo_start,
            "demo_goal": self.demo_goal,
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> CartesianDMP:
        keys = ("weights", "signal_weights", "centers", "widths", "tau", "gains", "demo_start", "demo_goal")
        return cls(**{k: arrays[k] for k in keys})


def _ridge_lstsq(A: np.ndarray, B: np.ndarray, ridge: float) -> np.ndarray:
    """``argmin_W ||A W - B||^2 + lam ||W||^2`` with ``lam = ridge * mean(diag(A^T A))``."""
    G = A.T @ A
    lam = ridge * np.trace(G) / len(G)
    return np.linalg.solve(G + lam * np.eye(len(G)), A.T @ B)


def _check_vec(v: np.ndarray, n: int, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a finite ({n},) vector, got {v.shape}")
    return v.copy()


def _check_unit_quat(q: np.ndarray) -> np.ndarray:
    q = _check_vec(q, 4, "quaternion")
    n = np.linalg.norm(q)
    if abs(n - 1.0) > 1e-3:
        raise ValueError(f"quaternion must be unit-norm, got norm {n}")
    return q / n
