"""Segmentation of several kinesthetic demonstrations into labelled skills (seed 004 sec. III).

Pipeline (:func:`segment_demos`), each step after seed 004 sec. III.B-C:

1. Pre-processing: the wrench is low-pass filtered by a 1st-order Butterworth filter (1 Hz cut-off,
   :func:`lowpass`), and periods without motion are removed (:func:`active_samples`).
2. Every demo is aligned by DTW onto the time base of the medoid demo (:func:`policies.models.dtw.align_to_medoid`),
   and force and torque are averaged over the demos.
3. Algorithm 1 (:func:`contact_segments`) finds the in-contact (IC) intervals of the averaged force and
   torque norms, with separate thresholds ``delta_f`` (N) and ``delta_t`` (N m).
4. The timeline is further cut at the gripper events (pedal: open ``g = +1``, closed ``g = -1``), averaged
   over demos (:func:`gripper_events`, :func:`label_segments`).
5. Skill identification (:func:`identify_skills`): an MF segment followed by an IC segment forms a haptic
   exploration (HE) skill; MF (move free), GO (motion ending with gripper open) and GC (motion ending with
   gripper close) segments become skills of their own.

Choices where seed 004 is ambiguous or wrong:

* Filtering is zero-phase (:func:`scipy.signal.sosfiltfilt`): segmentation is offline, and a causal 1 Hz
  filter would delay every force edge by ~0.16 s. Filtering twice makes the magnitude response 2nd order
  (-6 dB at the cut-off); a filtered step still crosses half its height at the step.
* Idle removal: a sample is idle when the translational speed is below ``idle_speed`` *and* the angular
  speed below ``idle_angular_speed``; idle runs of at least ``idle_duration`` seconds are removed, except
  their samples in contact (filtered force or torque above its threshold) and the first sample in a new
  gripper state: users pause while pressing on an object, and removing those samples could delete a whole
  contact; users also stop to press the pedal, and keeping that sample keeps the event where it happened
  rather than at the end of the pause. The paper states no such exceptions.
* The paper writes the averaged force as ``F_m = 1/N~ sum_i F~`` (a sum over samples); it means the mean over
  the ``I`` demos at each aligned sample, which is what is computed. Alg. 1 compares the norm of that mean
  vector (as printed), so opposite forces in different demos would cancel.
* Algorithm 1 as printed: the rising-edge condition is meant as ``(force edge or torque edge) and not IC``;
  the segment counter is incremented between storing a start and its end, which misaligns the two lists; it
  returns ``IC_c`` for ``IC_s``; and a contact present at the first sample is never started. Here intervals
  are ``[start, stop)`` pairs, a contact at sample 0 starts at 0 (the signal is taken to be below the
  thresholds before the record), and a contact still open at the end stops at the last sample + 1.
* Gripper events: the paper averages each event's index over demos (which requires the same sequence of
  events in every demo; a ``ValueError`` otherwise) and labels "segments before these indexes" GO or GC. We
  cut the timeline at every contact edge and every averaged event index; a piece ending at an event takes
  that event's label (GO/GC) even when in contact, since a pedal press is an explicit command while a
  contact is thresholded; other pieces are IC when inside a contact interval, else MF.
* An IC segment *not* preceded by an MF segment (at the very start, or right after a GO/GC motion) still
  forms an HE skill, from the IC data alone: the paper only defines the MF + IC case.
* DTW aligns on ``[position / position_scale, gripper, |f| / delta_f, |t| / delta_t]`` (filtered wrench),
  so that contacts and gripper events line up across demos; the paper does not say which channels it uses.
  Alignment is O(N^2) in memory: decimate long, fast-sampled demos beforehand.

Conventions: positions in m, unit quaternions w-first (as in :mod:`policies.models.dmp`), wrench ``[f, t]`` in N and
N m as measured by the wrist sensor (only its norms matter here), all on the same base frame; indices are
samples of the medoid's (idle-removed) time base unless stated otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
from scipy.ndimage import label as label_runs
from scipy.spatial.transform import Rotation

from policies.models.dtw import align_to_medoid, warping_path
from policies.models.filters import lowpass

GRIPPER_OPEN, GRIPPER_CLOSED = 1.0, -1.0
_N_FEATURES = 6  # DTW features leading each preprocessed row, see _preprocess
_COLUMNS = (slice(6, 9), slice(9, 13), slice(13, 19), 19)  # position, quaternion, wrench, gripper


class Label(str, Enum):
    """Segment and skill labels of seed 004 sec. III."""

    MF = "MF"  # motion in free space
    IC = "IC"  # in contact (segment only; becomes part of an HE skill)
    HE = "HE"  # haptic exploration (skill only): free motion until a contact
    GO = "GO"  # motion ending with gripper open
    GC = "GC"  # motion ending with gripper close


@dataclass(frozen=True)
class Demo:
    """One recorded demonstration, ``x = [x_p, x_o, f, g]`` of seed 004 sec. III.A, sampled at ``rate_hz``.

    Attributes:
        position: (N, 3) tool position, base frame, m.
        orientation: (N, 4) unit quaternions w-first, base frame.
        wrench: (N, 6) force (N) and torque (N m) ``[f_x, f_y, f_z, t_x, t_y, t_z]`` from the wrist sensor.
        gripper: (N,) pedal state, ``+1`` open, ``-1`` closed.
        rate_hz: sampling rate, Hz.
    """

    position: np.ndarray
    orientation: np.ndarray
    wrench: np.ndarray
    gripper: np.ndarray
    rate_hz: float

    def __post_init__(self) -> None:
        n = len(np.asarray(self.position))
        shapes = {"position": (n, 3), "orientation": (n, 4), "wrench": (n, 6), "gripper": (n,)}
        for name, shape in shapes.items():
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != shape or not np.isfinite(value).all():
                raise ValueError(f"{name} must be a finite array of shape {shape}, got {value.shape}")
            object.__setattr__(self, name, value)
        if n < 2:
            raise ValueError(f"a demo needs at least 2 samples, got {n}")
        if np.abs(np.linalg.norm(self.orientation, axis=1) - 1.0).max() > 1e-3:
            raise ValueError("orientation must hold unit quaternions (within 1e-3)")
        if not np.isin(self.gripper, (GRIPPER_OPEN, GRIPPER_CLOSED)).all():
            raise ValueError("gripper must hold only +1 (open) and -1 (closed)")
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz must be > 0, got {self.rate_hz}")


@dataclass(frozen=True)
class SegmentationParams:
    """Thresholds of the pipeline (all > 0).

    Attributes:
        force_threshold: ``delta_f`` of Alg. 1, N.
        torque_threshold: ``delta_t`` of Alg. 1, N m.
        cutoff_hz: low-pass cut-off ``f_co``, Hz (seed 004: 1 Hz).
        idle_speed: m/s; idle_angular_speed: rad/s; idle_duration: s (see the module docstring).
        position_scale: m; positions are divided by it for the DTW cost.
        dtw_window: Sakoe-Chiba band in samples (None: no band), see :func:`policies.models.dtw.warping_path`.
    """

    force_threshold: float
    torque_threshold: float
    cutoff_hz: float = 1.0
    idle_speed: float = 5e-3
    idle_angular_speed: float = 0.05
    idle_duration: float = 0.5
    position_scale: float = 0.05
    dtw_window: int | None = None

    def __post_init__(self) -> None:
        positive = ("force_threshold", "torque_threshold", "cutoff_hz", "idle_speed", "idle_angular_speed")
        for name in (*positive, "idle_duration", "position_scale"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")


@dataclass(frozen=True)
class Segment:
    """A labelled interval ``[start, stop)`` of samples; ``contact``: an HE skill's first contact sample."""

    label: Label
    start: int
    stop: int
    contact: int | None = None


@dataclass(frozen=True)
class Skill:
    """The aligned data of one identified skill, from ``I`` demos over its ``n`` samples.

    Attributes:
        label: HE, MF, GO or GC.
        position: (I, n, 3) m; orientation: (I, n, 4) unit quaternions w-first; wrench: (I, n, 6) N, N m
            (filtered), all on the medoid's time base.
        contact: for HE, the index (into the ``n`` samples) of the first in-contact sample, else None.
        rate_hz: sampling rate of the time base, Hz.
    """

    label: Label
    position: np.ndarray
    orientation: np.ndarray
    wrench: np.ndarray
    contact: int | None
    rate_hz: float

    @property
    def keypoints(self) -> np.ndarray:
        """(I, 3) goal point ``x_g`` of each demo (seed 004 sec. IV.A), m.

        For HE it is the position at the first in-contact sample, the contact point an execution stops at
        (seed 004 sec. IV.C); for the other skills the position at the last sample.
        """
        return self.position[:, -1 if self.contact is None else self.contact]

    @property
    def max_contact_forces(self) -> np.ndarray:
        """(I, 3), N: per demo the force of largest norm while in contact, ``F_f,IC^i`` (seed 004 IV.B.a)."""
        if self.contact is None:
            raise ValueError(f"a {self.label.value} skill has no contact")
        forces = self.wrench[:, self.contact :, :3]
        return forces[np.arange(len(forces)), np.argmax(np.linalg.norm(forces, axis=2), axis=1)]


@dataclass(frozen=True)
class Segmentation:
    """Result of :func:`segment_demos`.

    Attributes:
        position, orientation, wrench, gripper: the aligned demos, (I, M, 3), (I, M, 4), (I, M, 6), (I, M),
            on the medoid's time base of M samples (gripper averaged over matched samples, in [-1, 1]).
        source_index: (I, M) int, for each aligned sample the original index (before idle removal) of the
            first demo sample matched to it: a segment starting at ``j`` starts at ``source_index[i, j]`` in
            demo ``i``.
        medoid: index of the medoid demo.
        segments: the labelled segments (MF, IC, GO, GC) covering ``[0, M)``.
        skills: the identified skills (HE, MF, GO, GC), as :class:`Segment` intervals of the same time base.
        rate_hz: sampling rate, Hz.
    """

    position: np.ndarray
    orientation: np.ndarray
    wrench: np.ndarray
    gripper: np.ndarray
    source_index: np.ndarray
    medoid: int
    segments: list[Segment]
    skills: list[Segment]
    rate_hz: float

    def skill_data(self, skill: Segment) -> Skill:
        """The aligned data of one of :attr:`skills`."""
        part = slice(skill.start, skill.stop)
        return Skill(
            label=skill.label,
            position=self.position[:, part],
            orientation=self.orientation[:, part],
            wrench=self.wrench[:, part],
            contact=None if skill.contact is None else skill.contact - skill.start,
            rate_hz=self.rate_hz,
        )


def active_samples(
    position: np.ndarray,
    orientation: np.ndarray,
    protected: np.ndarray,
    rate_hz: float,
    idle_speed: float,
    idle_angular_speed: float,
    idle_duration: float,
) -> np.ndarray:
    """Mask (N,) of the samples kept by idle removal (seed 004 III.B.a; see the module docstring).

    Args:
        position: (N, 3) m; orientation: (N, 4) unit quaternions w-first.
        protected: (N,) bool, samples kept even when idle (in contact, or at a gripper event).
        rate_hz: Hz; idle_speed: m/s; idle_angular_speed: rad/s; idle_duration: s.
    """
    speed = np.linalg.norm(np.gradient(position, axis=0), axis=1) * rate_hz
    rotations = Rotation.from_quat(orientation, scalar_first=True)
    step_angle = (rotations[1:] * rotations[:-1].inv()).magnitude()
    angular_speed = np.maximum(np.append(step_angle, 0.0), np.insert(step_angle, 0, 0.0)) * rate_hz
    runs, n_runs = label_runs((speed < idle_speed) & (angular_speed < idle_angular_speed))
    lengths = np.bincount(runs, minlength=n_runs + 1)
    long_idle = (runs > 0) & (lengths[runs] >= idle_duration * rate_hz)
    return ~long_idle | protected


def contact_segments(
    force_norm: np.ndarray, torque_norm: np.ndarray, force_threshold: float, torque_threshold: float
) -> list[tuple[int, int]]:
    """Algorithm 1 of seed 004: in-contact intervals ``[start, stop)`` of a force and a torque norm (N,).

    A contact starts when either norm rises above its threshold and ends when both are below theirs (see the
    module docstring for the fixes to the printed algorithm).
    """
    f, t = np.asarray(force_norm, dtype=float), np.asarray(torque_norm, dtype=float)
    if f.ndim != 1 or f.shape != t.shape:
        raise ValueError(f"force_norm and torque_norm must be 1-d of equal length, got {f.shape}, {t.shape}")
    f_prev, t_prev = np.insert(f[:-1], 0, -np.inf), np.insert(t[:-1], 0, -np.inf)
    rising = ((f_prev < force_threshold) & (f > force_threshold)) | (
        (t_prev < torque_threshold) & (t > torque_threshold)
    )
    falling = (f < force_threshold) & (t < torque_threshold)
    intervals, start = [], None
    for n in range(len(f)):
        if start is None and rising[n]:
            start = n
        elif start is not None and falling[n]:
            intervals.append((start, n))
            start = None
    if start is not None:
        intervals.append((start, len(f)))
    return intervals


def gripper_events(gripper: np.ndarray) -> list[tuple[int, Label]]:
    """The gripper events of a pedal signal (N,) in [-1, 1]: ``(index, GO | GC)``, the index being the first
    sample in the new state (``g >= 0`` reads as open)."""
    state = np.where(np.asarray(gripper, dtype=float) >= 0, GRIPPER_OPEN, GRIPPER_CLOSED)
    changes = np.flatnonzero(np.diff(state)) + 1
    return [(int(k), Label.GO if state[k] == GRIPPER_OPEN else Label.GC) for k in changes]


def label_segments(
    n_samples: int, contacts: Sequence[tuple[int, int]], events: Sequence[tuple[int, Label]]
) -> list[Segment]:
    """Cut ``[0, n_samples)`` at contact edges and gripper events and label the pieces (seed 004 III.B.b-c).

    A piece ending at a gripper event is GO/GC, else IC inside a contact interval, else MF.
    """
    cuts = sorted({0, n_samples, *(k for c in contacts for k in c), *(k for k, _ in events)})
    event_at = dict(events)
    in_contact = np.zeros(n_samples, dtype=bool)
    for start, stop in contacts:
        in_contact[start:stop] = True
    segments = []
    for start, stop in zip(cuts[:-1], cuts[1:], strict=True):
        label = event_at.get(stop, Label.IC if in_contact[start] else Label.MF)
        segments.append(Segment(label, start, stop))
    return segments


def identify_skills(segments: Sequence[Segment]) -> list[Segment]:
    """Skill identification of seed 004 III.C: MF + IC -> HE (contact at the IC start); IC alone -> HE; MF,
    GO, GC -> themselves. Returns the skills as intervals, in order."""
    skills: list[Segment] = []
    for seg in segments:
        if seg.label is not Label.IC:
            skills.append(seg)
        elif skills and skills[-1].label is Label.MF:
            skills[-1] = Segment(Label.HE, skills[-1].start, seg.stop, contact=seg.start)
        else:
            skills.append(Segment(Label.HE, seg.start, seg.stop, contact=seg.start))
    return skills


def segment_demos(demos: Sequence[Demo], params: SegmentationParams) -> Segmentation:
    """The whole seed 004 sec. III pipeline (module docstring) on ``I >= 2`` demos of equal ``rate_hz``."""
    if len(demos) < 2:
        raise ValueError(f"seed 004 needs at least 2 demos, got {len(demos)}")
    rate = demos[0].rate_hz
    if any(d.rate_hz != rate for d in demos):
        raise ValueError("all demos must share one sampling rate")
    reference_q = demos[0].orientation[0]
    rows, kept = zip(*(_preprocess(d, params, reference_q) for d in demos), strict=True)
    aligned, medoid = align_to_medoid(rows, window=params.dtw_window, dtw_columns=range(_N_FEATURES))
    source_index = np.stack(
        [k[_first_matches(rows[medoid], r, params.dtw_window)] for r, k in zip(rows, kept, strict=True)]
    )
    position, orientation, wrench, gripper = (aligned[..., c] for c in _COLUMNS)
    orientation = orientation / np.linalg.norm(orientation, axis=2, keepdims=True)

    mean_wrench = wrench.mean(axis=0)
    contacts = contact_segments(
        np.linalg.norm(mean_wrench[:, :3], axis=1),
        np.linalg.norm(mean_wrench[:, 3:], axis=1),
        params.force_threshold,
        params.torque_threshold,
    )
    segments = label_segments(position.shape[1], contacts, _mean_events([gripper_events(g) for g in gripper]))
    return Segmentation(
        position,
        orientation,
        wrench,
        gripper,
        source_index,
        medoid,
        segments,
        identify_skills(segments),
        rate,
    )


def _preprocess(demo: Demo, params: SegmentationParams, reference_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Filter, remove idle periods and stack one demo as (n, 20) rows: the DTW features, then position,
    quaternion (sign-continuous, in the hemisphere of ``reference_q``), filtered wrench and gripper
    (:data:`_COLUMNS`); also return the original indices (n,) of the kept samples."""
    wrench = lowpass(demo.wrench, demo.rate_hz, params.cutoff_hz)
    force, torque = np.linalg.norm(wrench[:, :3], axis=1), np.linalg.norm(wrench[:, 3:], axis=1)
    in_contact = (force > params.force_threshold) | (torque > params.torque_threshold)
    at_event = np.insert(np.diff(demo.gripper) != 0, 0, False)
    keep = active_samples(
        demo.position,
        demo.orientation,
        in_contact | at_event,
        demo.rate_hz,
        params.idle_speed,
        params.idle_angular_speed,
        params.idle_duration,
    )
    q = demo.orientation.copy()
    q[1:] *= np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0))[:, None]
    q *= 1.0 if q[0] @ reference_q >= 0 else -1.0
    features = np.column_stack(
        [
            demo.position / params.position_scale,
            demo.gripper,
            force / params.force_threshold,
            torque / params.torque_threshold,
        ]
    )
    return np.column_stack([features, demo.position, q, wrench, demo.gripper])[keep], np.flatnonzero(keep)


def _first_matches(reference: np.ndarray, rows: np.ndarray, window: int | None) -> np.ndarray:
    """(M,) for each reference sample, the first of ``rows`` that DTW matches to it.

    A thin adapter: :func:`policies.models.dtw.align_to_medoid` returns the averaged samples but not the warping
    paths, so the path is recomputed here (one more DTW per demo)."""
    path, _ = warping_path(reference[:, :_N_FEATURES], rows[:, :_N_FEATURES], window)
    firsts = np.unique(path[:, 0], return_index=True)[1]  # the path is sorted by reference index
    return path[firsts, 1]


def _mean_events(per_demo: Sequence[list[tuple[int, Label]]]) -> list[tuple[int, Label]]:
    """Average each gripper event's index over demos (seed 004 III.B.c); demos must agree on the events."""
    labels = [label for _, label in per_demo[0]]
    if any([label for _, label in events] != labels for events in per_demo):
        raise ValueError(f"the demos disagree on the sequence of gripper events: {per_demo}")
    indices = np.array([[k for k, _ in events] for events in per_demo], dtype=float).reshape(len(per_demo), -1)
    return [(int(round(k)), label) for k, label in zip(indices.mean(axis=0), labels, strict=True)]
