"""Seed 002's one demonstration as arrays: the contact detection and the normal estimate replayed from its log.

The dataset keeps what the robot logged (pose, twist, compensated wrench), not the teaching controller's internal
signals. Both are functions of that log alone, so they are recomputed here with the teacher's own parts and
defaults (:class:`force_envs.control.admittance.ContactDetector`, seed 002 eq. 8, and
:class:`force_envs.control.normal_estimator.SurfaceNormalEstimator`, eqs. 6-7, as in
:class:`force_envs.control.admittance.TeachingController`): fed the same samples they give the values the teacher had
at run time. Seed 002 sec. 4.4.1 segments the demonstration at the first contact detection into the *approach* phase
(everything before) and the *process* phase (the contact and the retraction after it).

Units: m, s, N; base frame; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from force_envs.control.admittance import ContactDetector
from force_envs.control.normal_estimator import SurfaceNormalEstimator
from policies.models.tare import recording_noise, recording_offset

#: The teaching controller's estimator gains (``TeachingController`` default): gamma_n, beta_n (1/s).
ESTIMATOR_GAMMA, ESTIMATOR_BETA = 8000.0, 1.0
#: s at the start of the demonstration whose mean force is the sensor's offset (:func:`demo_from_episode`).
TARE_TIME = 0.2


@dataclass(frozen=True)
class GlueDemo:
    """One demonstration, segmented.

    Attributes:
        dt: sample period (s).
        pos: (T, 3) TCP (= tip) positions (m). quat: (T, 4) TCP orientations.
        in_contact: (T,) the latched CUSUM contact flag (eq. 8) at each sample.
        normals: (T, 3) the inward unit normal estimate (eqs. 6-7); NaN where not in contact.
        contact_index: the first sample of the gluing contact (:func:`main_contact_onset`): the approach is
            ``[:contact_index + 1]``, the process ``[contact_index:]``.
        path_start: (3,) the first waypoint of the CAD path the demonstration was taught on (``path_points[0]``).
    """

    dt: float
    pos: np.ndarray
    quat: np.ndarray
    in_contact: np.ndarray
    normals: np.ndarray
    contact_index: int
    path_start: np.ndarray

    @property
    def approach(self) -> slice:
        return slice(0, self.contact_index + 1)

    @property
    def process(self) -> slice:
        return slice(self.contact_index, len(self.pos))

    def process_normals(self) -> np.ndarray:
        """(n, 3) unit inward normals over the process phase; after the contact is released (the retraction) the
        last estimate is held (the estimator is reset in free air, seed 002 sec. 4.1.1)."""
        normals = self.normals[self.process].copy()
        valid = np.isfinite(normals[:, 0])
        last = np.maximum.accumulate(np.where(valid, np.arange(len(normals)), 0))
        return normals[last]


def contact_and_normals(
    velocity: np.ndarray, force: np.ndarray, dt: float, force_std: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Replay the teacher's contact detector and normal estimator over a log.

    Args:
        velocity: (T, 3) tip velocity (m/s). force: (T, 3) environment force on the tool (N). dt: s.
        force_std: (3,) N, the log's force noise; the detector is designed for it as the teaching controller's was
            (:meth:`force_envs.control.admittance.ContactDetector.for_noise`); ``None``: the default detector.

    Returns:
        (in_contact (T,) bool, normals (T, 3) inward unit normals, NaN out of contact).
    """
    detector = ContactDetector() if force_std is None else ContactDetector.for_noise(force_std)
    estimator = SurfaceNormalEstimator(gamma=ESTIMATOR_GAMMA, beta=ESTIMATOR_BETA)
    flags = np.zeros(len(velocity), dtype=bool)
    normals = np.full((len(velocity), 3), np.nan)
    was = False
    for k, (v, f) in enumerate(zip(velocity, force, strict=True)):
        now = detector.step(v, f, dt)
        if now and not was:
            estimator.reset()
        if now:
            normals[k] = estimator.step(v, f, dt)
        elif was:
            estimator.reset()
        flags[k], was = now, now
    return flags, normals


def demo_from_episode(observations: dict[str, np.ndarray]) -> GlueDemo:
    """Segment one recorded episode (Minari ``observations``: per-key stacks, the reset observation first).

    The teacher acted on observation ``k`` at step ``k``; the final observation (after the last action) is
    dropped so every sample is one the controller saw. The logged force is tared by its first :data:`TARE_TIME`
    (the tool starts in free air; :func:`policies.models.tare.recording_offset`), as the teacher's own detector
    saw it zeroed (:class:`demos.teaching.FeltWrench`): replayed on a biased log (``ft_noise="paper"``, the UR10e's
    2.75 N bias std) the CUSUM fired on the bias 12 ms into the demonstration, and the 6-sample approach DMP it left
    diverged at once. The same window's spread is the log's force noise, for which the replayed detector is designed
    as the teaching controller's was (:func:`contact_and_normals`); the approach ends where the longest contact
    starts (:func:`main_contact_onset`).

    Raises:
        ValueError: when the demonstration never detects a contact.
    """
    time = np.asarray(observations["time"], dtype=float).reshape(-1)
    dt = float(np.median(np.diff(time)))
    n = len(time) - 1
    pos = np.asarray(observations["tcp_pos"], dtype=float)[:n]
    quat = np.asarray(observations["tcp_quat"], dtype=float)[:n]
    velocity = np.asarray(observations["tcp_linvel"], dtype=float)[:n]
    force = np.asarray(observations["wrench_world"], dtype=float)[:n, :3]
    noise, _ = recording_noise(force, time[:n], TARE_TIME)
    force = force - recording_offset(force, time[:n], TARE_TIME)
    flags, normals = contact_and_normals(velocity, force, dt, noise)
    if not flags.any():
        raise ValueError("the demonstration never touches the workpiece (no CUSUM contact detection)")
    path_start = np.asarray(observations["path_points"], dtype=float)[0, 0]
    return GlueDemo(dt, pos, quat, flags, normals, main_contact_onset(flags), path_start)


def main_contact_onset(flags: np.ndarray) -> int:
    """The first sample (index) of the longest run of ``flags`` (T,) bool, at least one True: the demonstration's
    gluing contact. A detector designed for a noisy sensor may still raise a short false alarm in free air
    before it (its design allows one per :data:`force_envs.control.admittance.NOISE_DESIGN_ARL` samples and
    releases it within ~0.6 s); the process starts at the contact that lasts."""
    f = np.asarray(flags, dtype=bool)
    edges = np.diff(np.r_[0, f.astype(np.int8), 0])
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int(starts[np.argmax(stops - starts)])
