"""The one controller command every action mode produces (docs/design.md, "one controller command for every mode").

All quantities are in the robot base frame (= world frame) unless stated; quaternions are (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def _vec(value: object, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} elements, got shape {np.shape(value)}")
    return arr


@dataclass
class ImpedanceCommand:
    """A Cartesian impedance set-point for the tool centre point (TCP).

    The realised law (``force_envs.control.impedance``) is, per physics step,

        f = V diag(stiffness_pos) V^T (pos - p_tcp) - D_pos v_tcp + wrench[:3]
        tau = R diag(stiffness_rot) log(R^T R_tcp)^-  - D_rot omega_tcp + wrench[3:]

    with V the rotation of ``stiffness_frame``, R that of ``quat``, and damping D = 2 * damping_ratio *
    sqrt(k * m_eff) per axis (m_eff the arm's apparent mass along that axis). A full 3x3 stiffness K = V D V^T
    (seed 001 eq. 4, seed 002's normal-aligned gains) is expressed by ``stiffness_frame`` + ``stiffness_pos``.

    Attributes:
        pos: target TCP position (m), shape (3,).
        quat: target TCP orientation, shape (4,).
        stiffness_pos: translational stiffness (N/m) along the axes of ``stiffness_frame``, shape (3,), >= 0.
        stiffness_frame: orientation of the translational stiffness axes, shape (4,).
        stiffness_rot: rotational stiffness (N m / rad) about the target frame's axes, shape (3,), >= 0.
        damping_ratio: dimensionless, >= 0.
        wrench: feed-forward force (N) and torque (N m) the robot applies at the TCP, base frame, shape (6,).
    """

    pos: np.ndarray
    quat: np.ndarray = field(default_factory=lambda: IDENTITY_QUAT.copy())
    stiffness_pos: np.ndarray = field(default_factory=lambda: np.full(3, 1000.0))
    stiffness_frame: np.ndarray = field(default_factory=lambda: IDENTITY_QUAT.copy())
    stiffness_rot: np.ndarray = field(default_factory=lambda: np.full(3, 30.0))
    damping_ratio: float = 1.0
    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        self.pos = _vec(self.pos, 3, "pos")
        self.quat = _unit(_vec(self.quat, 4, "quat"), "quat")
        self.stiffness_pos = _nonneg(_vec(self.stiffness_pos, 3, "stiffness_pos"), "stiffness_pos")
        self.stiffness_frame = _unit(_vec(self.stiffness_frame, 4, "stiffness_frame"), "stiffness_frame")
        self.stiffness_rot = _nonneg(_vec(self.stiffness_rot, 3, "stiffness_rot"), "stiffness_rot")
        self.wrench = _vec(self.wrench, 6, "wrench")
        if not np.isfinite(self.damping_ratio) or self.damping_ratio < 0:
            raise ValueError(f"damping_ratio must be finite and >= 0, got {self.damping_ratio}")
        finite = np.isfinite(self.pos).all() and np.isfinite(self.wrench).all()
        if not (finite and np.isfinite(self.stiffness_pos).all() and np.isfinite(self.stiffness_rot).all()):
            raise ValueError(f"impedance command must be finite, got {self}")

    @classmethod
    def trusted(
        cls,
        pos: np.ndarray,
        quat: np.ndarray,
        stiffness_pos: np.ndarray,
        stiffness_rot: np.ndarray,
        stiffness_frame: np.ndarray = IDENTITY_QUAT,
        damping_ratio: float = 1.0,
        wrench: np.ndarray | None = None,
    ) -> ImpedanceCommand:
        """Build without the checks, for callers whose inputs are already validated float arrays of the right
        shapes with unit quaternions: the env's action modes, which see only actions the env has checked
        (finite, right shape) and clipped to the action box. Saves ~15 us per control step."""
        cmd = object.__new__(cls)
        cmd.pos, cmd.quat, cmd.stiffness_pos, cmd.stiffness_rot = pos, quat, stiffness_pos, stiffness_rot
        cmd.stiffness_frame, cmd.damping_ratio = stiffness_frame, damping_ratio
        cmd.wrench = np.zeros(6) if wrench is None else wrench
        return cmd


@dataclass(frozen=True, slots=True)
class ImpedanceLayout:
    """Where each :class:`ImpedanceCommand` field sits in the ``impedance`` action mode's action vector.

    The fields follow :class:`ImpedanceCommand`'s order and units; each is a ``slice`` (``damping_ratio`` an index,
    it is a scalar), precomputed so that the control step indexes with it at no extra cost. They index the last
    axis, so ``actions[..., IMPEDANCE_LAYOUT.stiffness_rot]`` reads a recorded ``(T, 24)`` array too. ``force``
    and ``torque`` split ``wrench``. A gripper's command, where the tool has one, follows at index ``size``.
    """

    pos: slice
    quat: slice
    stiffness_pos: slice
    stiffness_frame: slice
    stiffness_rot: slice
    damping_ratio: int
    wrench: slice
    force: slice
    torque: slice
    size: int


#: ``[pos (3), quat (4), stiffness_pos (3), stiffness_frame (4), stiffness_rot (3), damping_ratio (1), wrench (6)]``
IMPEDANCE_LAYOUT = ImpedanceLayout(
    pos=slice(0, 3),
    quat=slice(3, 7),
    stiffness_pos=slice(7, 10),
    stiffness_frame=slice(10, 14),
    stiffness_rot=slice(14, 17),
    damping_ratio=17,
    wrench=slice(18, 24),
    force=slice(18, 21),
    torque=slice(21, 24),
    size=24,
)


def impedance_action(command: ImpedanceCommand) -> np.ndarray:
    """The ``impedance`` action mode's action (24,) float32 that requests ``command`` (:data:`IMPEDANCE_LAYOUT`)."""
    c, at = command, IMPEDANCE_LAYOUT
    out = np.empty(at.size, dtype=np.float32)
    out[at.pos], out[at.quat], out[at.stiffness_pos] = c.pos, c.quat, c.stiffness_pos
    out[at.stiffness_frame], out[at.stiffness_rot] = c.stiffness_frame, c.stiffness_rot
    out[at.damping_ratio], out[at.wrench] = c.damping_ratio, c.wrench
    return out


def command_from_action(action: np.ndarray) -> ImpedanceCommand:
    """The :class:`ImpedanceCommand` an ``impedance`` action (24,) requests: the inverse of
    :func:`impedance_action`, validated (quaternions normalised; ``ValueError`` on a wrong shape, non-finite
    values, negative stiffness or damping, a zero quaternion). Before the action mode's clipping and rate limits."""
    at = IMPEDANCE_LAYOUT
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (at.size,):
        raise ValueError(f"an impedance action has shape ({at.size},), got {a.shape}")
    return ImpedanceCommand(
        pos=a[at.pos],
        quat=a[at.quat],
        stiffness_pos=a[at.stiffness_pos],
        stiffness_frame=a[at.stiffness_frame],
        stiffness_rot=a[at.stiffness_rot],
        damping_ratio=float(a[at.damping_ratio]),
        wrench=a[at.wrench],
    )


def _unit(q: np.ndarray, name: str) -> np.ndarray:
    n = float(np.sqrt(q @ q))
    if not n > 1e-9:
        raise ValueError(f"{name} must be a non-zero quaternion")
    return q / n


def _nonneg(x: np.ndarray, name: str) -> np.ndarray:
    if (x < 0).any():
        raise ValueError(f"{name} must be >= 0, got {x}")
    return x
