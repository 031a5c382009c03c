"""BoxPick demonstrations -> seed 004's demo arrays ``x = [x_p, x_o, f, g]`` (sec. III-A).

Each recorded episode becomes a :class:`policies.models.segmentation.Demo` built from what a robot logs while it is
taught: TCP position (m) and orientation (unit quaternion, w-first) in the base frame (``tcp_pos``, ``tcp_quat``),
the wrist wrench compensated for the gripper (``wrench_world``: force N and torque N m on the tool, base axes, as
seed 004 sec. V compensates its gripper mass) and the pedal state ``g`` (+1 open, -1 closed) from the recording's
``infos["pedal"]``. No privileged key is read.

Choices where seed 004 does not transfer as printed:

* Payload masking: while the pedal is closed the tool holds the box, whose weight (2.45 N for the default 0.25 kg)
  is on the wrench during the whole carry. After the 1 Hz low-pass (seed 004 III.B.a) the demonstrator's touches
  peak at only ~0.5 N, so no threshold of Alg. 1 separates touches from the carry and the carry would be one long
  in-contact segment. Seed 004 compensates only the gripper mass and segments its carry as free motion (its Fig. 6:
  HE0, HE1, GC2, GO3, MF4), so we treat the held object as part of the tool: the wrench is set to zero while the
  pedal is closed, before any filtering (so no filtered load tail leaks past the release). Exploration contacts
  with a closed gripper, which seed 004 allows, are therefore not segmented here; the task has none.
* Tare: the wrench is tared by its mean over :data:`TARE_TIME` after the reset's settling (the teacher holds the
  arm still for :data:`demos.box_pick_teacher.START_HOLD` before the first motion, while seed 004's JR3 receiver
  resets its offsets at start-up; :func:`policies.models.tare.recording_offset`), as the policy tares before it
  moves: a demonstration recorded with a biased sensor would otherwise read its bias as a contact from the first
  sample on, and Alg. 1 would find no free motion before the first touch. (A start-window mean over a moving arm
  takes in its inertial force: without the hold it cost 0.3-3 extra touches per arrangement on the ideal sensor.)
* Drift: the tared wrench is re-tared continuously, by its running median over :data:`DRIFT_WINDOW` with the pedal
  open (:func:`policies.models.tare.drift_baseline`; the carry's payload left out), as the policy re-tares before
  each exploration path. A tare removes the bias, not the drift after it: at twice the JR3's drift (0.04 N/sqrt(s)
  along z) the 1 Hz filtered free motion wandered 0.1-0.25 N over a demonstration, as high as Alg. 1's 0.25 N,
  and the segmentation found a third HE skill (the policy then failed every episode); the teacher's person feels
  a touch against the force at the start of each motion, never against the start-up tare. A touch (~0.3 s) is
  far shorter than half the window and keeps its peak.
* Decimation: the teacher records at 125 Hz; demos are decimated by ``decimate`` (block means for the wrench, the
  block's first sample for pose and pedal) to the policy's rate, which keeps DTW's O(N^2) memory small and lets
  each skill's DMP be stepped at the rate it was fitted at.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from policies.models.segmentation import GRIPPER_CLOSED, Demo
from policies.models.tare import drift_baseline, recording_noise, recording_offset

#: s of still free space (after the reset's 0.1 s settling, within the teacher's start hold) whose mean wrench is
#: the recording's sensor offset (module docstring, "Tare").
TARE_TIME = 0.2
#: s of the running median that re-tares the recording against the sensor's drift (module docstring, "Drift").
DRIFT_WINDOW = 3.0


def episode_arrays(episode) -> dict[str, np.ndarray]:
    """One Minari ``EpisodeData`` as aligned arrays of its N observations (the reset one included): ``position``
    (N, 3) m, ``orientation`` (N, 4) w-first, ``wrench`` (N, 6) N and N m (base axes; tared, and re-tared against
    drift: module docstring), ``gripper`` (N,) +1/-1, ``time`` (N,) s; and the sensor's noise over the tare window,
    ``wrench_noise`` (6,) the per-channel std (N, N m) and ``tare_count`` its samples
    (:func:`policies.models.tare.recording_noise`)."""
    obs = episode.observations
    n = len(obs["tcp_pos"])
    pedal = np.asarray(episode.infos["pedal"], dtype=float).reshape(-1)
    if len(pedal) != n:
        raise ValueError(f"{len(pedal)} pedal samples for {n} observations")
    gripper = np.where(pedal >= 0.0, 1.0, -1.0)
    time = np.asarray(obs["time"], dtype=float).reshape(-1)
    wrench = np.asarray(obs["wrench_world"], dtype=float)
    noise, count = recording_noise(wrench, time, TARE_TIME)
    wrench = wrench - recording_offset(wrench, time, TARE_TIME)
    wrench = wrench - drift_baseline(wrench, time, DRIFT_WINDOW, where=gripper != GRIPPER_CLOSED)
    return {
        "position": np.asarray(obs["tcp_pos"], dtype=float),
        "orientation": np.asarray(obs["tcp_quat"], dtype=float),
        "wrench": wrench,
        "gripper": gripper,
        "time": time,
        "wrench_noise": noise,
        "tare_count": np.asarray(count),
    }


def mask_payload(wrench: np.ndarray, gripper: np.ndarray) -> np.ndarray:
    """``wrench`` (N, 6) with the samples of a closed pedal (``gripper == -1``) set to zero (module docstring)."""
    out = np.array(wrench, dtype=float)
    out[np.asarray(gripper) == GRIPPER_CLOSED] = 0.0
    return out


def to_demo(arrays: dict[str, np.ndarray], rate_hz: float, decimate: int) -> Demo:
    """The seed 004 demo of one episode's :func:`episode_arrays`, payload-masked and decimated (module docstring).

    Blocks of ``decimate`` samples (the last one may be shorter) give one sample each: the block's first pose, the
    mean of its wrench and the pedal at its last sample, so a pedal event in the final samples (the release ends
    the recording: the env terminates on success) is kept.

    Args:
        arrays: from :func:`episode_arrays`.
        rate_hz: the recording's rate, Hz.
        decimate: integer factor; the demo is sampled at ``rate_hz / decimate``.
    """
    if decimate < 1:
        raise ValueError(f"decimate must be >= 1, got {decimate}")
    n = len(arrays["position"])
    starts = np.arange(0, n, decimate)
    if len(starts) < 2:
        raise ValueError(f"an episode of {n} samples is too short to decimate by {decimate}")
    wrench = mask_payload(arrays["wrench"], arrays["gripper"])
    counts = np.diff(np.r_[starts, n])
    q = arrays["orientation"][starts]
    return Demo(
        position=arrays["position"][starts],
        orientation=q / np.linalg.norm(q, axis=1, keepdims=True),
        wrench=np.add.reduceat(wrench, starts, axis=0) / counts[:, None],
        gripper=arrays["gripper"][starts + counts - 1],
        rate_hz=rate_hz / decimate,
    )


def recording_rate(arrays: dict[str, np.ndarray]) -> float:
    """The sampling rate (Hz) of one episode, from its observation times."""
    dt = np.diff(arrays["time"])
    if len(dt) == 0 or not (dt > 0).all():
        raise ValueError("episode times must increase")
    return float(1.0 / np.median(dt))


def load_episodes(dataset, count: int) -> list[dict[str, np.ndarray]]:
    """The first ``count`` episodes of a ``MinariDataset`` as :func:`episode_arrays` (seed 004's demos A and B are
    the teacher's episodes 0 and 1)."""
    episodes: Iterable = dataset.iterate_episodes()
    out = []
    for episode in episodes:
        out.append(episode_arrays(episode))
        if len(out) == count:
            return out
    raise ValueError(f"the dataset holds {len(out)} episodes, {count} needed")
