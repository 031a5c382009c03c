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
from scipy.signal import sosfiltfilt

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


#: deg: a velocity at the contact detection farther than this from the pressed force is no approach velocity.
APPROACH_CONE_DEG = 45.0
#: s: the slowest low-pass :func:`pushes` reads a push's edges through (the person's last 5 mm at 1 cm/s).
EDGE_TIME = 0.5
#: s after the detection whose mean force gives the pressed direction (0.1 s: 1 N of noise averages to ~0.1 N).
PRESS_WINDOW = 0.1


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

    Where the detector had to be designed for the noise, its contact runs are first moved onto the pushes they
    belong to (:func:`pushes`); the estimator then runs over the runs. It starts each contact from the velocity at
    the detection (seed 002: the approach velocity, which points into the surface) where the detection is the
    teacher's own: on an ideal sensor every detection comes during the descent and the replay is the teacher's
    estimator, sample for sample. Elsewhere it starts from the pressed force (the mean of the next
    :data:`PRESS_WINDOW` s of ``-force``), as the estimator itself does when the tool has stopped
    (:mod:`force_envs.control.normal_estimator`, "Sign"): where the velocity is no approach (more than
    :data:`APPROACH_CONE_DEG` off the pressed force; a detector designed for a noisy sensor detects later, once the
    tool has stopped on the surface or begun to glide), and at every push :func:`pushes` found, whose start is
    where the force arrived, not where a detector fired: the velocity there is whatever the tool did at that sample
    (on a UR10e recording, pushes found one sample apart and started from the velocity gave normals that left the
    true force 0.16 and 0.76 N above the 5 N the policy sensed; started from the pressed force, 0.17 N).
    """
    detector = ContactDetector() if force_std is None else ContactDetector.for_noise(force_std)
    flags = np.array([detector.step(v, f, dt) for v, f in zip(velocity, force, strict=True)], dtype=bool)
    moved = detector.release_alpha < 1.0
    if moved:
        flags = pushes(flags, force, detector, dt)
    estimator = SurfaceNormalEstimator(gamma=ESTIMATOR_GAMMA, beta=ESTIMATOR_BETA)
    normals = np.full((len(velocity), 3), np.nan)
    window = max(1, int(round(PRESS_WINDOW / dt)))
    cone = np.cos(np.radians(APPROACH_CONE_DEG))
    was = False
    for k, (v, f, now) in enumerate(zip(velocity, force, flags, strict=True)):
        if now and not was:
            estimator.reset()
            pressed = -np.mean(force[k : k + window], axis=0)
            speed, press = float(np.linalg.norm(v)), float(np.linalg.norm(pressed))
            if press > 0.0 and (moved or (speed > 0.0 and float(v @ pressed) < cone * speed * press)):
                normals[k] = estimator.step(np.zeros(3), -pressed, dt)  # starts from the pressed force
                was = True
                continue
        if now:
            normals[k] = estimator.step(v, f, dt)
        elif was:
            estimator.reset()
        was = bool(now)
    return flags, normals


def pushes(flags: np.ndarray, force: np.ndarray, detector: ContactDetector, dt: float) -> np.ndarray:
    """The contact flags (T,) bool moved onto the pushes they belong to. A detector designed for a noisy sensor
    detects late (its threshold sits above the noise), releases late (its release filter's ~0.5 s time constant:
    1.5 s from a 5 N push) and may raise a false alarm in free air that runs on into the push: replayed as is, the
    approach would end with the tool already pressed into the surface (its DMP dips into the board and the raised
    goal then lifts the tool off) and the retraction would be encoded as contact (the policy's force control
    pressing on when it should lift). Offline the force can be read both ways: through a first-order low-pass run
    forward and backward (zero phase, so a step is smeared symmetrically about where it happened), each run's push
    is the stretch around its peak where the smoothed force norm (``force`` (T, 3) N, tared; samples ``dt`` s
    apart) stays at or above half the peak (and ``release_force``), reaching no further back than the previous
    push's end: the half-height points of a symmetrically smeared step are where the step was.

    The low-pass is the detector's release filter, designed to bring the noise under its 0.3 N release, but never
    one slower than :data:`EDGE_TIME`: the smear has to stay shorter than the free air before a touch. At twice the
    UR10e's noise (2 N an axis) the release filter's 2.2 s time constant smeared a 5 N push over the 2.4 s of
    descent before it, the half height fell 7 mm above the board, and the normal estimate started there pointed
    sideways (0/20 episodes); through the 0.5 s filter the push is found where the tool met the board, and the
    noise it lets through (4 sigma of the norm ~0.6 N there) stays far under the half height."""
    a = max(detector.release_alpha, 1.0 - float(np.exp(-dt / EDGE_TIME)))
    smooth = sosfiltfilt(np.array([[a, 0.0, 0.0, 1.0, a - 1.0, 0.0]]), force, axis=0)  # the force, then its norm,
    norm = np.linalg.norm(smooth, axis=1)  # as the online release test reads it (noise has no zero-mean norm)
    out = np.zeros_like(flags, dtype=bool)
    floor = 0
    for start, stop in zip(*runs(flags), strict=True):
        peak = start + int(np.argmax(norm[start:stop]))
        level = max(detector.release_force, 0.5 * float(norm[peak]))
        begin, end = peak, peak + 1
        while begin > floor and norm[begin - 1] >= level:
            begin -= 1
        while end < stop and norm[end] >= level:
            end += 1
        out[begin:end] = True
        floor = end
    return out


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
    starts, stops = runs(flags)
    return int(starts[np.argmax(stops - starts)])


def runs(flags: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The runs of True in ``flags`` (T,) bool: their first samples and one past their last, (R,) each."""
    edges = np.diff(np.r_[0, np.asarray(flags, dtype=np.int8), 0])
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
