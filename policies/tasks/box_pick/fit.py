"""Seed 004's learning pipeline on BoxPick's two demonstrations: segmentation, skills, relation tree, DMPs.

:func:`learn` runs, on the teacher's first two episodes (seed 004 sec. V: demo A with boxes p11, p21, p22, demo B
with p11 alone):

1. :mod:`policies.tasks.box_pick.data`: the demos as ``x = [x_p, x_o, f, g]`` (payload masked, decimated to the
   policy's rate);
2. :func:`policies.models.segmentation.segment_demos`: 1 Hz low-pass, idle removal, DTW to the medoid, Alg. 1 on
   the averaged force and torque, gripper events, skill identification (MF + IC -> HE, GO, GC, MF; sec. III);
3. :func:`policies.models.skill_tree.fit_skill_tree`: relation distances (eqs. 1-3), parents (eq. 4), the relation
   tree (Alg. 2), the HE exploration paths by PCA with the force's sign (sec. IV.B.a), GMM/GMR over time (eqs. 5-6)
   and one Cartesian DMP per skill;
4. :func:`contact_thresholds`: the force and torque thresholds at which each HE skill registers its contact
   during execution (Alg. 3), learned from the demos, and :func:`exploration_start`: when, into each HE motion, its
   exploration path (where contacts are watched for) begins.

Choices where seed 004 is silent or does not transfer:

* Alg. 1's thresholds ``delta_f`` / ``delta_t`` are "predefined" in seed 004; ours (0.25 N, 0.015 N m) lie between
  the filtered free-motion floor of the recordings (< 0.1 N, < 0.003 N m) and the filtered touch peaks (0.5-1 N,
  0.02-0.03 N m): the teacher's touches last ~0.3 s and the 1 Hz filter flattens them.
* The recording ends at the release (the env terminates on success), so the free-motion segment after the GO event
  is one or two samples: skills shorter than ``min_skill_samples`` carry no motion and are dropped. Seed 004's tree
  has an MF4 (retreat) there; ours ends with GO3.
* The run-time contact thresholds (seed 004: "a defined threshold") are learned per HE skill, on the unfiltered
  125 Hz wrench of the recording, as half the smallest per-demo contact peak of the force and of the torque
  norm: a touch half as firm as the softest demonstrated one registers. A modality whose threshold is not above
  twice the largest norm of the skill's demonstrated free motion (its samples before the contact, every demo; less
  the recording's noise floor, :func:`noise_floors`: on a noisy sensor the largest free-motion norm is noise that
  the run-time test's own floor keeps it above, and counting it refused the JR3's recordings, 0.44 N of noise
  maxima against 1.3 N touches) does not separate touch from motion and is switched off (``inf``; a vertical
  touch on the palm barely twists the sensor); the fit fails when neither separates. The learned thresholds are a
  floor: each episode raises them to its tared sensor's noise (:class:`policies.tasks.box_pick.policy.BoxPickPolicy`,
  "Sensing").
* GMM sizes (eq. 5) are chosen by BIC among K = 1-4 (the model default tries up to 8): with only two demos, BIC
  lets extra components each take one demo's piece of a skill, and GMR then jumps between them (GO3's start, where
  the demos grasp 120 mm apart, jumped 30 mm in one sample); the DMP fitted to that swung 0.2 m off the demos. With
  K <= 4 the largest GMR step is 3 mm and the DMP stays within 6 mm of it.
* The exploration path's sampling speed (``exploration_speed``, not given in seed 004) is the demonstrators'
  mean TCP speed in the ``approach_window`` before their contacts: the robot explores as fast as it was shown.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from policies.models.segmentation import (
    Demo,
    Label,
    Segment,
    Segmentation,
    SegmentationParams,
    Skill,
    segment_demos,
)
from policies.models.skill_tree import SkillLearningParams, SkillTree, fit_skill_tree, relation_distances
from policies.models.tare import noise_threshold, norm_std
from policies.tasks.box_pick.data import load_episodes, recording_rate, to_demo
from policies.tasks.box_pick.policy import BoxPickPolicy, ExecutionParams

TASK = "box_pick"
#: The policy's control rate (Hz): the teacher's 125 Hz decimated by 5.
CONTROL_HZ = 25.0


@dataclass(frozen=True)
class FitParams:
    """Settings of :func:`learn` (module docstring for the choices).

    Attributes:
        demos: how many of the dataset's first episodes to learn from (seed 004: 2).
        segmentation: Alg. 1 thresholds and pre-processing (``delta_f`` N, ``delta_t`` N m).
        learning: relation tree / exploration / GMR / DMP settings; its ``exploration_speed`` is replaced by the
            learned one.
        min_skill_samples: skills with fewer samples are dropped.
        approach_window: s before each HE contact over which the exploration speed is measured.
        execution: controller settings of the policy.
    """

    demos: int = 2
    segmentation: SegmentationParams = field(
        default_factory=lambda: SegmentationParams(force_threshold=0.25, torque_threshold=0.015)
    )
    learning: SkillLearningParams = field(default_factory=lambda: SkillLearningParams(k_range=(1, 2, 3, 4)))
    min_skill_samples: int = 5
    approach_window: float = 0.5
    execution: ExecutionParams = field(default_factory=ExecutionParams)


@dataclass
class Learned:
    """Everything :func:`learn` found, for the policy and the figures.

    Attributes:
        segmentation: the aligned demos and their segments.
        skill_segments: the kept skills as intervals of the aligned time base; skills: their aligned data.
        distances: (R, R) relation distance matrix ``V`` (eq. 3), m.
        tree: the fitted skill tree; thresholds: (R, 2) N, N m (NaN for non-HE skills).
        exploration_speed: m/s; policy: the :class:`BoxPickPolicy`.
    """

    segmentation: Segmentation
    skill_segments: list[Segment]
    skills: list[Skill]
    distances: np.ndarray
    tree: SkillTree
    thresholds: np.ndarray
    exploration_speed: float
    policy: BoxPickPolicy


def contact_thresholds(
    segmentation: Segmentation,
    skills: Sequence[Segment],
    raw_wrench: Sequence[np.ndarray],
    decimate: int,
    noise_floors: Sequence[np.ndarray] | None = None,
) -> np.ndarray:
    """Per skill (R, 2) the run-time contact thresholds on the force (N) and torque (N m) norms (module docstring).

    Args:
        segmentation: from :func:`segment_demos` on the decimated demos.
        skills: the kept skill intervals (aligned time base).
        raw_wrench: per demo the undecimated, unfiltered wrench (n_i, 6), N and N m.
        decimate: the decimation factor between ``raw_wrench`` and the demos.
        noise_floors: per demo (2,) the force and torque norms (N, N m) the recording's sensor noise alone
            reaches (:func:`noise_floors`); ``None``: a noiseless recording (zeros).

    Returns:
        (R, 2) thresholds, ``inf`` for a modality switched off, NaN for the non-HE skills.
    """
    floors = [np.zeros(2)] * len(raw_wrench) if noise_floors is None else list(noise_floors)
    out = np.full((len(skills), 2), np.nan)
    for r, skill in enumerate(skills):
        if skill.label is not Label.HE:
            continue
        free, peaks = np.zeros(2), np.full(2, np.inf)
        for i, wrench in enumerate(raw_wrench):
            index = segmentation.source_index[i]
            start, contact = index[skill.start] * decimate, index[skill.contact] * decimate
            stop = min(len(wrench), (index[skill.stop - 1] + 1) * decimate)
            norms = np.column_stack([np.linalg.norm(wrench[:, :3], axis=1), np.linalg.norm(wrench[:, 3:], axis=1)])
            # What free motion itself reaches: the part of its largest norm above the noise floor (the run-time
            # test keeps its thresholds above the floor it measures: BoxPickPolicy.detection).
            free = np.maximum(free, np.maximum(norms[start:contact].max(axis=0) - floors[i], 0.0))
            peaks = np.minimum(peaks, norms[contact:stop].max(axis=0))
        out[r] = np.where(0.5 * peaks > 2.0 * free, 0.5 * peaks, np.inf)
        if np.isinf(out[r]).all():
            raise ValueError(
                f"skill {r}: half the demonstrated contact peaks {0.5 * peaks} (N, N m) are within twice "
                f"the free-motion maxima {free}: no contact threshold separates them"
            )
    return out


def noise_floors(episodes: Sequence[Mapping[str, np.ndarray]], factor: float) -> list[np.ndarray]:
    """Per episode (2,) the force and torque norms (N, N m) its sensor's noise reaches: ``factor`` standard
    deviations of the noise's RMS norm measured over the recording's tare window (``wrench_noise``, ``tare_count``
    of :func:`policies.tasks.box_pick.data.episode_arrays`; :func:`policies.models.tare.noise_threshold`), the
    floor the policy's run-time test measures the same way. 0 on an ideal sensor."""
    out = []
    for e in episodes:
        std, count = np.asarray(e["wrench_noise"], dtype=float), int(e["tare_count"])
        out.append(np.array([noise_threshold(norm_std(std[c]), count, factor) for c in (slice(0, 3), slice(3, 6))]))
    return out


def approach_speed(
    segmentation: Segmentation, skills: Sequence[Segment], demos: Sequence[Demo], window: float
) -> float:
    """Mean TCP speed (m/s) over ``window`` s before each HE skill's contact, on each demo's own samples (the
    aligned data repeat and average samples, which distorts speeds)."""
    n = max(1, int(round(window * segmentation.rate_hz)))
    speeds = []
    for skill in skills:
        if skill.label is not Label.HE:
            continue
        for demo, index in zip(demos, segmentation.source_index, strict=True):
            contact = index[skill.contact]
            part = demo.position[max(0, contact - n) : contact + 1]
            speeds.append(np.linalg.norm(np.diff(part, axis=0), axis=1).mean() * demo.rate_hz)
    if not speeds:
        raise ValueError("the demonstrations hold no haptic exploration skill")
    return float(np.mean(speeds))


def exploration_start(tree: SkillTree, exploration_speed: float) -> np.ndarray:
    """(R,) s, per HE skill the time into its motion at which the extended exploration path starts; NaN otherwise.

    The HE data are ``[R_AP, R_EEP]`` (:func:`policies.models.skill_tree.exploration_motion`) with the EEP sampled
    at ``exploration_speed`` (m/s); GMR on time keeps that timing, so the EEP starts ``|x_ep - x_sp| / speed``
    before the DMP's end ``tau`` (to within one sample)."""
    out = np.full(len(tree.skills), np.nan)
    for r, skill in enumerate(tree.skills):
        if skill.exploration is not None:
            length = float(np.linalg.norm(skill.exploration.end - skill.exploration.start))
            out[r] = max(0.0, skill.dmp.tau - length / exploration_speed)
    return out


def learn(episodes: Sequence[Mapping[str, np.ndarray]], params: FitParams | None = None) -> Learned:
    """The whole pipeline (module docstring) on episodes as :func:`policies.tasks.box_pick.data.episode_arrays`."""
    params = params or FitParams()
    if len(episodes) < 2:
        raise ValueError(f"seed 004 needs at least 2 demonstrations, got {len(episodes)}")
    rate = recording_rate(episodes[0])
    decimate = int(round(rate / CONTROL_HZ))
    if abs(decimate * CONTROL_HZ - rate) > 1e-6 * rate:
        raise ValueError(f"the recording rate {rate} Hz is not a multiple of the policy's {CONTROL_HZ} Hz")
    demos = [to_demo(e, rate, decimate) for e in episodes]
    segmentation = segment_demos(demos, params.segmentation)
    kept = [s for s in segmentation.skills if s.stop - s.start >= params.min_skill_samples]
    skills = [segmentation.skill_data(s) for s in kept]
    speed = approach_speed(segmentation, kept, demos, params.approach_window)
    tree = fit_skill_tree(skills, replace(params.learning, exploration_speed=speed))
    floors = noise_floors(episodes, params.execution.noise_factor)
    thresholds = contact_thresholds(segmentation, kept, [e["wrench"] for e in episodes], decimate, floors)
    distances = relation_distances(np.stack([s.keypoints for s in skills]))
    policy = BoxPickPolicy(tree, thresholds, exploration_start(tree, speed), CONTROL_HZ, params.execution)
    return Learned(segmentation, kept, skills, distances, tree, thresholds, speed, policy)


def fit(datasets: Mapping[str, object], seed: int = 0, **options: object) -> BoxPickPolicy:
    """The :class:`policies.tasks.registry.PolicySpec` fit: :func:`learn` on the first two ``box_pick`` demos.

    ``options`` are :class:`FitParams` fields. The pipeline is deterministic (EM starts from a fixed k-means
    seed), so ``seed`` is unused."""
    params = FitParams(**options)  # type: ignore[arg-type]
    return learn(load_episodes(datasets[TASK], params.demos), params).policy
