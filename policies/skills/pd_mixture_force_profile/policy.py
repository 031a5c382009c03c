"""Seed 001's controller (eqs. 8-9) as a task policy in the env's ``impedance`` action mode.

Seed 001 sec. 2.3 drives the arm by inverse dynamics with the external forces ``f^e = F^P + F^F + F^G`` (eq. 9) at
the end-effector: ``F^P = m^P xddot`` with ``xddot`` from the mixture of PD systems (eq. 1), ``F^F = [k^F(s) f, 0]``
the enveloped force profile (eqs. 6-7), ``F^G`` the gravity compensation. The env realises the same law natively
(:mod:`force_envs.control.command`): gravity compensation is always on, and eq. 1's ``m^P sum_i h_i [K_i (mu_i - x)
- kappa_v xdot]`` is exactly an impedance command with target ``x* = Khat^-1 sum_i h_i K_i mu_i`` and full stiffness
``m^P Khat``, ``Khat = sum_i h_i K_i``, which the env takes as eigenvalues along the axes of a stiffness frame
(``Khat = V diag(D) V^T``, :meth:`policies.models.pd_mixture.PDMixture.step` gives ``x*`` and ``m^P Khat``). The
feed-forward wrench is ``F^F``; ``use_force=False`` drops it, the paper's position-only variant (sec. 3.4: "if f^F is
removed from Eq. (9), the results are not satisfactory").

Choices where eqs. 8-9 do not carry over (deliberate):

* Damping. Eq. 1's scalar ``kappa_v`` is a gain per unit virtual mass; the env's impedance sets damping by a ratio
  per stiffness axis (``D = 2 zeta sqrt(k m_eff)``, with the arm's apparent mass ``m_eff``, which a policy does not
  know). We use ``zeta = damping_ratio`` (1: critically damped along each axis); ``kappa_v`` enters only the fit.
* Orientation: held at the demonstrations' mean (seed 001 sec. 4: "the orientation of the end-effector was kept
  constant"), with a fixed rotational stiffness ``stiffness_rot`` (N m/rad).
* Stochastic reproduction (seed 001 Fig. 2): with ``deterministic=False`` each episode draws its attractors from
  ``N(mu_i, Sigma_i)`` (position and force) with the generator :meth:`ForceProfilePDPolicy.reset` seeds; the default
  (``True``) uses the means, as the paper's experiments.

The phase advances by ``1 / control_hz`` per call from the episode start (``s = exp(-alpha t)``); past the mean
demonstration's end it holds the last state. Reads only ``tcp_pos`` and ``tcp_linvel`` (closed-loop state of eq. 1,
which the impedance command does not need but the model integrates) from the observation.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from force_envs.control.command import ImpedanceCommand, impedance_action
from policies.models.pd_mixture import PDMixture
from policies.models.serialization import nest, register, unnest
from policies.protocol import Observation


def stiffness_axes(stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A symmetric stiffness ``(3, 3)`` (N/m) as the env's (eigenvalues ``(3,)`` N/m, stiffness-frame quaternion
    ``(4,)`` of the eigenvectors, a proper rotation): seed 001 eq. 4's ``V D V^T``."""
    d, v = np.linalg.eigh(0.5 * (stiffness + stiffness.T))
    if np.linalg.det(v) < 0:
        v[:, 0] = -v[:, 0]
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(v).ravel())  # plain math (a 3x3 rotation to a quaternion)
    return np.maximum(d, 0.0), q


@register("pd_mixture_force_profile_policy")
class ForceProfilePDPolicy:
    """Seed 001's skill in the ``impedance`` action mode (module docstring).

    Attributes:
        model: the fitted :class:`~policies.models.pd_mixture.PDMixture` (positional profile, force profile,
            envelope; stiffness in N/m with ``m^P`` = 1 kg).
        quat: the constant tool orientation (4,), w-first, base frame.
        use_force: apply the force profile ``F^F`` (eq. 9) or not (the position-only variant).
        stiffness_rot: rotational stiffness (N m/rad); damping_ratio: the env's damping ratio.
    """

    control = "impedance"

    def __init__(
        self,
        model: PDMixture,
        quat: np.ndarray,
        control_hz: float,
        use_force: bool,
        stiffness_rot: float = 60.0,
        damping_ratio: float = 1.0,
    ) -> None:
        if model.force is None:
            raise ValueError("the model has no force profile")
        if not control_hz > 0:
            raise ValueError(f"control_hz must be positive, got {control_hz}")
        self.model = model
        self.quat = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
        self.control_hz = float(control_hz)
        self.use_force = bool(use_force)
        self.stiffness_rot = float(stiffness_rot)
        self.damping_ratio = float(damping_ratio)
        self._k_rot = np.full(3, self.stiffness_rot)
        self._rng = np.random.default_rng()

    def reset(self, seed: int | None = None) -> None:
        """Reseed the generator of the stochastic reproduction (``deterministic=False``)."""
        self._rng = np.random.default_rng(seed)

    def predict(
        self,
        observation: Observation,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, int]:
        """One control step: the impedance action (24,) of eqs. 1 and 9 at the current phase; ``state`` is the
        number of steps taken in the episode (``None`` or ``episode_start`` starts one)."""
        x = np.asarray(observation["tcp_pos"], dtype=float)
        v = np.asarray(observation["tcp_linvel"], dtype=float)
        if state is None or (episode_start is not None and bool(np.any(episode_start))):
            self.model.reset(x=x, v=v, rng=None if deterministic else self._rng)
            state = 0
        cmd = self.model.step(1.0 / self.control_hz, x=x, v=v)
        k, frame = stiffness_axes(cmd.stiffness)
        force = cmd.force if self.use_force else np.zeros(3)
        action = impedance_action(  # trusted: every part is built here from finite fitted arrays
            ImpedanceCommand.trusted(
                cmd.target, self.quat, k, self._k_rot, frame, self.damping_ratio, np.r_[force, 0.0, 0.0, 0.0]
            )
        )
        return action, state + 1

    def to_arrays(self) -> dict[str, np.ndarray]:
        scalars = [self.control_hz, float(self.use_force), self.stiffness_rot, self.damping_ratio]
        return nest("model", self.model.to_arrays()) | {"quat": self.quat, "scalars": np.array(scalars)}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> ForceProfilePDPolicy:
        control_hz, use_force, stiffness_rot, damping_ratio = arrays["scalars"].tolist()
        model = PDMixture.from_arrays(unnest("model", arrays))
        return cls(model, arrays["quat"], control_hz, bool(use_force), stiffness_rot, damping_ratio)
