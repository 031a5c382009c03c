"""Seed 003's reproduction loop as a task policy: belief, GMR, commanded pose, feed-forward force and stiffness.

One control tick of :class:`HSMMSkillPolicy` (100 Hz, the env's ``impedance`` mode, base frame):

1. the belief ``h_t`` over the HSMM states from the measured pose ``[x_t, q_t]`` only (eqs. 6-8,
   :class:`policies.models.hsmm.HSMMForwardFilter`);
2. the desired twist ``[xdot*, qdot*]`` and force ``f*`` by GMR on that belief (eqs. 9-11,
   :class:`policies.models.hsmm.BeliefRegressor`);
3. the commanded pose ``x*_{t+1} = x*_t + tau xdot*`` and ``q*_{t+1} = q_omega (x) q*_t`` (eqs. 12-13,
   :func:`policies.models.hsmm.integrate_pose`, ``tau`` = 10 ms), starting from the measured pose;
4. the stiffness ``k_c(t)`` per base axis from the belief (eq. 20, :class:`ContactStiffness`), the angular one
   constant (:mod:`.fit`);
5. the impedance command (eq. 14): target pose ``[x*, q*]``, ``k_c``, damping ratio 0.7 and the feed-forward
   force ``F_cmd = -f*``.

Choices:

* **Sign of F_cmd.** ``f`` is the F/T force the environment exerts on the tool (what seed 003's sensor between
  flange and tool records while the person pushes through it); to meet the same force the robot pushes with
  ``-f*``. Expressed in the tool frame this pushes along +tool z into a button below the pen.
* **Position integration (eq. 12).** Eq. 12 adds ``tau xdot*`` to the *measured* ``x_t``. Our impedance mode feeds
  the target's own velocity forward into its damping term (``force_envs.control.impedance``), so a target kept one
  tick ahead of the measured TCP leaves the motion undamped: the 10 ms lead is only a constant push
  (``k tau |xdot*|``, ~0.6 N at 2000 N/m and 3 cm/s) with nothing to bound the velocity. We integrate the previous
  command instead, as eq. 13 does for the orientation, so ``x*`` is a reference path the impedance tracks with the
  paper's spring-damper lag (its Fig. 4); GMR and the belief still read the measured pose. Measured on the Button
  (issue 26, one reproduction per condition): integrating from the measured pose moved the pen down at ~40 % of the
  demonstrated speed (0.196 -> 0.160 m in 3.25 s against 0.117 m in 3 s) and stalled it 5 cm above the button, in
  every condition (position RMSE 0.048 m, force RMSE 10.8 N, no click).
* **Damping (eq. 14).** ``d_c = 0.7`` (sec. IV; printed "N s/m", but the KUKA FRI Cartesian damping is the
  dimensionless damping ratio in [0.1, 1]) is our impedance mode's ``damping_ratio``; the env damps a zero-stiffness
  axis as if it had its floor stiffness (``force_envs.control.impedance.K_FLOOR_POS``), as the LWR's controller
  does not let a compliant axis run away either.
* **Quaternion sign.** Observed orientations are put on the demonstrations' hemisphere (:func:`.data.align_quat`).

The policy is deterministic (``reset`` is a no-op) and reads only ``tcp_pos``, ``tcp_quat`` (the pose; Conditions
4a/4b's moved button is never observed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from force_envs.control.command import IDENTITY_QUAT, ImpedanceCommand, impedance_action
from policies.models.contact_stiffness import ContactStiffness
from policies.models.hsmm import BeliefRegressor, HiddenSemiMarkovModel, HSMMForwardFilter, integrate_pose
from policies.models.serialization import nest, register, unnest
from policies.protocol import Observation
from policies.skills.hsmm_contact_stiffness.data import align_quat

#: Seed 003 sec. IV: the FRI loop rate (Hz) and the damping d_c.
CONTROL_HZ = 100.0
DAMPING_RATIO = 0.7


@dataclass(frozen=True)
class SkillState:
    """The recurrent state :meth:`HSMMSkillPolicy.predict` returns: the commanded pose (m; w-first quaternion),
    the belief ``h (N,)``, the stiffness ``k_c (3,)`` (N/m) and the desired force ``f* (3,)`` (N, on the tool)."""

    pos: np.ndarray
    quat: np.ndarray
    belief: np.ndarray
    stiffness: np.ndarray
    force: np.ndarray


@register("hsmm_contact_stiffness_policy")
class HSMMSkillPolicy:
    """Seed 003's HSMM-GMR skill with belief-selected stiffness (see the module docstring).

    Args:
        model: the HSMM over ``z`` (:mod:`.data`); with force columns the policy feeds ``-f*`` forward, without
            them (Condition 1) it sends no force.
        stiffness: belief -> translational stiffness (eq. 20; constant for Conditions 1-2, :mod:`.fit`).
        reference_quat: the demonstrations' hemisphere (4,).
        k_rot: angular stiffness (N m/rad), ``(3,)`` or scalar.
        damping_ratio: the impedance damping ratio (``d_c``).
        control_hz: the control rate (Hz); ``tau = 1 / control_hz`` in eqs. 12-13.
    """

    control = "impedance"

    def __init__(
        self,
        model: HiddenSemiMarkovModel,
        stiffness: ContactStiffness,
        reference_quat: np.ndarray,
        k_rot: float | np.ndarray,
        damping_ratio: float = DAMPING_RATIO,
        control_hz: float = CONTROL_HZ,
    ) -> None:
        if stiffness.eta.shape[0] != model.n_states:
            raise ValueError(f"stiffness has {stiffness.eta.shape[0]} states, the model {model.n_states}")
        self.model, self.stiffness = model, stiffness
        self.reference_quat = np.asarray(reference_quat, dtype=float) / np.linalg.norm(reference_quat)
        self.k_rot = np.broadcast_to(np.asarray(k_rot, dtype=float), (3,)).copy()
        self.damping_ratio, self.control_hz = float(damping_ratio), float(control_hz)
        self.feed_forward = bool(model.force_idx)
        self._filter = HSMMForwardFilter(model)
        self._regressor = BeliefRegressor(model)

    def reset(self, seed: int | None = None) -> None:
        """Deterministic policy: nothing to reseed (the belief restarts on ``episode_start``)."""

    def predict(
        self,
        observation: Observation,
        state: SkillState | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, SkillState]:
        """One 10 ms tick: the impedance action (24,) and the new :class:`SkillState`."""
        x = np.asarray(observation["tcp_pos"], dtype=float)
        q = align_quat(observation["tcp_quat"], self.reference_quat)
        pose = np.r_[x, q]
        if state is None or bool(np.any(episode_start)):
            self._filter.reset()
            x_cmd, q_cmd = x, q
        else:
            x_cmd, q_cmd = state.pos, state.quat
        h = self._filter.step(pose)
        twist, force = self._regressor.regress(pose, h)
        x_next, q_next = integrate_pose(x_cmd, q_cmd, twist[:3], twist[3:], 1.0 / self.control_hz)
        # h . eta may exceed 1 by rounding: keep k_c inside [k_min, k_max].
        k = np.clip(self.stiffness.stiffness(h), self.stiffness.k_min, self.stiffness.k_max)
        wrench = np.zeros(6)
        if self.feed_forward:
            wrench[:3] = -force
        command = ImpedanceCommand(x_next, q_next, k, IDENTITY_QUAT, self.k_rot, self.damping_ratio, wrench)
        return impedance_action(command), SkillState(x_next, q_next, h, k, force if self.feed_forward else np.zeros(3))

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            **nest("model", self.model.to_arrays()),
            **nest("stiffness", self.stiffness.to_arrays()),
            "reference_quat": self.reference_quat,
            "k_rot": self.k_rot,
            "damping_ratio": np.asarray(self.damping_ratio),
            "control_hz": np.asarray(self.control_hz),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> HSMMSkillPolicy:
        return cls(
            HiddenSemiMarkovModel.from_arrays(unnest("model", arrays)),
            ContactStiffness.from_arrays(unnest("stiffness", arrays)),
            arrays["reference_quat"],
            arrays["k_rot"],
            float(arrays["damping_ratio"]),
            float(arrays["control_hz"]),
        )
