"""Peg-in-hole demonstrations as arrays (seed 000 sec. 4.2.1): torque M and angular velocity omega of the insertions.

Seed 000 records "sensed torque M = [Mx, My] along with the angular velocity omega = [wx, wy] of peg with a
sampling rate of 125 Hz during 20 groups of collaborative insertions". Per recorded episode we keep the samples of
the collaborative insertion only (phase 3 of :mod:`demos.peg_teacher`, Fig. 13d) and compute there

* ``M``: the torque about the peg tip (the end-effector frame {E}, seed 000 eq. 8: ``M_e = M_f + P_t F_f`` with
  ``P_t`` the skew matrix of the sensor-to-tip offset) from the gravity-compensated sensor-frame ``wrench``, in the
  tool frame, x and y (:func:`tip_torque`). It is the external torque the block exerts on the peg; a peg yields to
  it to align. Why the tip and not the raw sensor torque: eq. 12 turns the peg about {E}, the tip, and about the
  sensor a lateral force at the tip 0.11 m below dominates the torque without saying which way the peg is tilted
  (the teacher's note on turning by the sensor torque: it runs away once the peg jams).
* ``omega``: the TCP angular velocity ``tcp_angvel`` (base frame) rotated into the tool frame, x and y.
* ``push``: the axial force along the peg (N, positive pressing), whose mean is the execution's ``F_z^0``.

The recorded ``wrench`` is tared first: its mean over :data:`TARE_TIME` after the first :data:`TARE_SETTLE` of the
recording is subtracted (:func:`policies.models.tare.recording_offset`), as the policy tares its sensor before it
searches. The teacher's robot program starts the approach at once, from high above the block (the first touch came
1.4-1.6 s in on the recordings checked), so the window is free space with the peg moving down at a constant 20 mm/s:
an ideal sensor reads 0.005 N there. The datasets hold the raw readings (the teacher itself feels a zeroed sensor,
:class:`demos.teaching.FeltWrench`); untared, a sensor's per-episode bias enters M as a different offset in every
demonstration (an OptoForce's 2 N across the 0.11 m lever: ~0.25 N m, 2.5 times ``M0``) and the GMM learns it as
structure: GMR (controller D) fitted on such recordings inserted 3 of 20 pegs at ``ft_noise="paper"`` (0.95 on the
ideal sensor), 17 of 20 fitted on the tared ones.

Which samples are the insertion: the robot logs when the demonstrator "pressed the button of the end-effector to
enable a free-drive mode" (sec. 4.2.1); in our recordings the free-drive is the span whose commanded rotational
stiffness (action entries 14:17) is below the robot program's (:class:`demos.peg_teacher.RobotProgram`, 60 N m/rad;
the free-drive servo has 30). Only logged robot state is read, never ``priv_*``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from demos.peg_teacher import RobotProgram
from force_envs.control.command import IMPEDANCE_LAYOUT
from force_envs.tasks.peg_in_hole import MOUNT_OFFSET, PEG_LENGTH
from policies.models import quaternion
from policies.models.tare import recording_offset

#: Observation keys the demonstrations are built from (never ``priv_*``).
DEMO_KEYS = ("time", "tcp_quat", "tcp_angvel", "wrench")
#: The recording's tare window (s): TARE_TIME after the first TARE_SETTLE (the reset's transient; module docstring).
TARE_TIME, TARE_SETTLE = 0.2, 0.1
#: Sensor-to-tip distance (m) along the tool z axis: the peg's mount offset plus its length (tool drawing).
SENSOR_TO_TIP = MOUNT_OFFSET + PEG_LENGTH


def tip_torque(wrench: np.ndarray, sensor_to_tip: float = SENSOR_TO_TIP) -> np.ndarray:
    """Torque (N m, tool frame) about the peg tip from the sensor-frame wrench ``(..., 6)`` (seed 000 eq. 8b).

    The tip lies at ``(0, 0, sensor_to_tip)`` in the sensor frame (tool z toward the tip), so the torque about it
    is ``M_tip = M + (-sensor_to_tip e_z) x F``. Returns ``(..., 3)``.
    """
    w = np.asarray(wrench, dtype=float)
    arm = np.array([0.0, 0.0, -sensor_to_tip])
    return w[..., 3:] + np.cross(arm, w[..., :3])


def tool_angvel(tcp_angvel: np.ndarray, tcp_quat: np.ndarray) -> np.ndarray:
    """The TCP angular velocity (rad/s) in the tool frame: ``R^T omega`` for base-frame ``omega (..., 3)``."""
    R = quaternion.to_matrix(tcp_quat)
    return np.einsum("...ji,...j->...i", R, np.asarray(tcp_angvel, dtype=float))


@dataclass(frozen=True)
class InsertionData:
    """The collaborative-insertion samples of all demonstrations (seed 000 sec. 4.2.1).

    Attributes:
        M: ``(N, 2)`` torque about the peg tip, tool x and y (N m).
        omega: ``(N, 2)`` peg angular velocity, tool x and y (rad/s).
        push: ``(N,)`` axial force along the peg, pressing positive (N).
        episode: ``(N,)`` index of the demonstration each sample comes from.
    """

    M: np.ndarray
    omega: np.ndarray
    push: np.ndarray
    episode: np.ndarray

    @property
    def joint(self) -> np.ndarray:
        """``(N, 4)`` the GMM's data vector ``xi = [M, omega]`` (seed 000 sec. 4.2.2: M input, omega output)."""
        return np.column_stack([self.M, self.omega])

    @property
    def n_demos(self) -> int:
        return len(np.unique(self.episode))


def free_drive_mask(actions: np.ndarray, robot_stiffness_rot: float = RobotProgram.stiffness_rot) -> np.ndarray:
    """``(T,)`` True where the commanded rotational stiffness is below the robot program's: the free-drive span."""
    k_rot = np.asarray(actions, dtype=float)[:, IMPEDANCE_LAYOUT.stiffness_rot]
    return k_rot.max(axis=1) < robot_stiffness_rot


def insertion_data(episodes: Iterable[Any], sensor_to_tip: float = SENSOR_TO_TIP) -> InsertionData:
    """:class:`InsertionData` from Minari ``EpisodeData`` (``.observations`` a dict of ``(T + 1, ...)`` arrays and
    ``.actions`` ``(T, 24)`` impedance actions), the wrench tared by the start-up tare (module docstring). The
    observation after each free-drive action is kept (the robot's response to the person's command); episodes
    without a free-drive span are skipped."""
    Ms, omegas, pushes, index = [], [], [], []
    for i, ep in enumerate(episodes):
        obs = ep.observations
        missing = [k for k in DEMO_KEYS if k not in obs]
        if missing:
            raise KeyError(f"episode observations lack {missing}")
        keep = np.flatnonzero(free_drive_mask(ep.actions)) + 1
        if len(keep) == 0:
            continue
        wrench = np.asarray(obs["wrench"], dtype=float)
        wrench = (wrench - recording_offset(wrench, obs["time"], TARE_TIME, TARE_SETTLE))[keep]
        Ms.append(tip_torque(wrench, sensor_to_tip)[:, :2])
        omegas.append(tool_angvel(np.asarray(obs["tcp_angvel"])[keep], np.asarray(obs["tcp_quat"])[keep])[:, :2])
        pushes.append(-wrench[:, 2])
        index.append(np.full(len(keep), i))
    if not Ms:
        raise ValueError("no demonstration has a collaborative-insertion (free-drive) span")
    return InsertionData(np.concatenate(Ms), np.concatenate(omegas), np.concatenate(pushes), np.concatenate(index))
