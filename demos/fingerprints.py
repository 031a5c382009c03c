"""Physics fingerprints: a short seeded teacher demonstration per teacher, digested and compared with a reference.

Every README table depends on the physics version (MuJoCo, dm-control's Jaco) as much as on our code. A
fingerprint replays the first demonstration of a teacher (:data:`demos.teachers.TEACHERS`, seed 0, the Jaco, the
teacher's default variant) and keeps what a physics change moves first:

* ``pos`` (S, 3) TCP position (m, base frame), ``quat`` (S, 4) TCP orientation (w, x, y, z) and ``force`` (S, 3)
  the true external force on the tool (N, base frame; noise-free, :meth:`FTSensor.true_force`) at S =
  :data:`SAMPLES` control steps spread evenly over the demonstration;
* ``steps``: the demonstration's length in control steps (a changed contact usually changes when it ends);
* ``metrics``: the task's numeric ``info`` at the episode end (force in band, completion time, energy, ...);
* ``sha256``: a digest of the full-rate trajectory (every step's pose and force, bit for bit).

:func:`compare` reports the largest change of each quantity; :data:`TOLERANCE` is what counts as the same physics.
Two runs on one machine and one set of versions agree bit for bit (``sha256``). What the tolerance was set from
(measured 2026-12-18 on the 2-core AMD EPYC machine):

* MuJoCo 4.0.1 / dm-control 1.0.52 against 4.1.0 / 1.0.53 moves every trajectory by rounding only: at most
  2.4e-10 m (Polish: the height-field pad contact amplifies it over 1133 steps) and 3e-14 m elsewhere, forces by
  at most 4e-6 N. A tolerance tight enough to fail on that would also fail on a CPU whose numpy or MuJoCo kernels
  round differently (numpy picks its SIMD kernels at run time), so :func:`check` also fails when the installed
  physics versions are not the references' (:func:`demos.provenance.physics_versions`), with the measured change.
* The Button cap's contact mixed 1000:1 by ``solmix`` instead of by ``priority`` (a 0.1 % change of the contact's
  solref) moves the Button by 4.0e-6 m, 2.3e-6 in the quaternion and 0.050 N: the smallest contact-model change we
  know of; the tolerance (1e-7 m, 1e-7, 1e-4 N, 1e-6 relative) fails it on every quantity and passes rounding
  400-fold.

The references live in ``fingerprints.json`` beside this module, with the versions they were taken with;
``force-envs fingerprint --write`` rewrites them after a deliberate upgrade (README, "Upgrading the physics").
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from demos.provenance import physics_versions
from demos.teachers import TEACHERS, record
from force_envs.atomic_file import atomic_open

#: Control steps sampled from each demonstration.
SAMPLES = 40
#: The stored references (package data).
REFERENCE_FILE = Path(__file__).with_name("fingerprints.json")


@dataclass(frozen=True)
class Tolerance:
    """The largest change that still counts as the same physics: TCP position (m), quaternion components, true
    force (N), relative change of an end metric, and the demonstration's length (control steps)."""

    pos_m: float = 1e-7
    quat: float = 1e-7
    force_n: float = 1e-4
    metric_rel: float = 1e-6
    steps: int = 0


TOLERANCE = Tolerance()


@dataclass
class Fingerprint:
    """One teacher's digest (see the module docstring)."""

    task: str
    steps: int
    pos: np.ndarray
    quat: np.ndarray
    force: np.ndarray
    metrics: dict[str, float]
    sha256: str

    def as_dict(self) -> dict[str, Any]:
        return {
            "steps": self.steps,
            "pos": self.pos.tolist(),
            "quat": self.quat.tolist(),
            "force": self.force.tolist(),
            "metrics": self.metrics,
            "sha256": self.sha256,
        }

    @classmethod
    def from_dict(cls, task: str, value: dict[str, Any]) -> Fingerprint:
        return cls(
            task,
            int(value["steps"]),
            np.asarray(value["pos"], dtype=float),
            np.asarray(value["quat"], dtype=float),
            np.asarray(value["force"], dtype=float),
            {k: float(v) for k, v in value["metrics"].items()},
            str(value["sha256"]),
        )


class _FirstEpisodeDone(Exception):
    """Raised by :class:`_Trace` to stop the teacher once its first demonstration has ended."""


class _Trace(gym.Wrapper):
    """Keeps the first episode stepped through it (TCP pose and true force after every step, the end ``info``),
    then stops the teacher (:class:`_FirstEpisodeDone`)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.rows: list[np.ndarray] = []
        self.final: dict[str, Any] | None = None

    def step(self, action):
        out = self.env.step(action)
        base = self.env.unwrapped
        state = base.step_state
        self.rows.append(np.concatenate([state.tcp_pos, state.tcp_quat, base.sensor.true_force(base.data)]))
        if out[2] or out[3]:
            self.final = out[4]
            raise _FirstEpisodeDone
        return out


def _numeric(info: dict[str, Any]) -> dict[str, float]:
    """The numeric entries of ``info`` (booleans as 0 / 1), sorted by key."""
    return {
        k: float(v)
        for k, v in sorted(info.items())
        if isinstance(v, (bool, int, float, np.bool_, np.integer, np.floating))
    }


def take(task: str, seed: int = 0) -> Fingerprint:
    """The fingerprint of ``task``'s teacher (a key of :data:`TEACHERS`): its first demonstration on the Jaco."""
    run, env, _ = record(task, "jaco", 1, seed)
    trace = _Trace(env)
    try:
        run(trace)
    except _FirstEpisodeDone:
        pass
    else:
        raise RuntimeError(f"{task}: the teacher recorded no demonstration")
    finally:
        env.close()
    rows = np.asarray(trace.rows)
    pick = np.unique(np.linspace(0, len(rows) - 1, SAMPLES).round().astype(int))
    return Fingerprint(
        task,
        len(rows),
        rows[pick, :3],
        rows[pick, 3:7],
        rows[pick, 7:],
        _numeric(trace.final),
        hashlib.sha256(np.ascontiguousarray(rows).tobytes()).hexdigest(),
    )


@dataclass
class Deviation:
    """How far a fingerprint moved from its reference: the largest change of each quantity."""

    task: str
    identical: bool
    steps: int
    pos_m: float
    quat: float
    force_n: float
    metric_rel: float
    metric_worst: str
    metrics_added: list[str] = field(default_factory=list)
    metrics_removed: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def describe(self) -> str:
        """One line: the task and the size of each change."""
        keys = "".join(
            f"; metrics {how}: {', '.join(ks)}"
            for how, ks in (("added", self.metrics_added), ("removed", self.metrics_removed))
            if ks
        )
        if self.identical:
            return f"{self.task}: bit-identical{keys}"
        return (
            f"{self.task}: steps {self.steps:+d}, TCP position {self.pos_m * 1e3:.3g} mm, quaternion "
            f"{self.quat:.3g}, true force {self.force_n:.3g} N, end metric {self.metric_rel:.3g} relative "
            f"({self.metric_worst or '-'}){keys}"
        )


def _max_abs(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return math.inf
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def compare(reference: Fingerprint, new: Fingerprint, tolerance: Tolerance = TOLERANCE) -> Deviation:
    """The :class:`Deviation` of ``new`` from ``reference``; its ``problems`` name each quantity over ``tolerance``.

    Samples are compared index by index, so a demonstration of another length is compared at the same fractions of
    its length (its length change is reported, and fails unless ``tolerance.steps`` allows it). End metrics are
    compared where both have them: a metric added to or removed from the task's ``info`` is an API change, not a
    physics change (:attr:`Deviation.metrics_added`, :attr:`Deviation.metrics_removed` list them).
    """
    worst, rel = "", 0.0
    for k in sorted(set(reference.metrics) & set(new.metrics)):
        a, b = reference.metrics[k], new.metrics[k]
        if math.isnan(a) and math.isnan(b):
            continue
        change = abs(a - b) / max(abs(a), 1e-9) if math.isfinite(a) and math.isfinite(b) else math.inf
        if not change <= rel:
            worst, rel = k, change
    dev = Deviation(
        reference.task,
        reference.sha256 == new.sha256,
        new.steps - reference.steps,
        _max_abs(reference.pos, new.pos),
        _max_abs(reference.quat, new.quat),
        _max_abs(reference.force, new.force),
        rel,
        worst,
        sorted(set(new.metrics) - set(reference.metrics)),
        sorted(set(reference.metrics) - set(new.metrics)),
    )
    checks = (
        ("demonstration length (steps)", abs(dev.steps), tolerance.steps),
        ("TCP position (m)", dev.pos_m, tolerance.pos_m),
        ("TCP quaternion", dev.quat, tolerance.quat),
        ("true force (N)", dev.force_n, tolerance.force_n),
        (f"end metric {worst!r} (relative)", dev.metric_rel, tolerance.metric_rel),
    )
    dev.problems = [
        f"{name} changed by {value:.3g} (tolerance {limit:g})" for name, value, limit in checks if not value <= limit
    ]
    return dev


def check(task: str, versions: dict[str, str], reference: Fingerprint, tolerance: Tolerance = TOLERANCE) -> Deviation:
    """Take ``task``'s fingerprint and :func:`compare` it with ``reference`` (taken with ``versions``); the physics
    versions installed now must be those too (see the module docstring), else that is one more problem."""
    dev = compare(reference, take(task), tolerance)
    installed = physics_versions()
    if installed != versions:
        moved = ", ".join(f"{k} {versions.get(k)} -> {v}" for k, v in installed.items() if versions.get(k) != v)
        dev.problems.append(f"the physics versions differ from the references' ({moved})")
    return dev


def load_references(path: str | Path = REFERENCE_FILE) -> tuple[dict[str, str], dict[str, Fingerprint]]:
    """``(versions, {task: Fingerprint})`` stored in ``path``."""
    with open(path) as fh:
        stored = json.load(fh)
    return stored["versions"], {t: Fingerprint.from_dict(t, v) for t, v in stored["tasks"].items()}


def write_references(prints: Sequence[Fingerprint], path: str | Path = REFERENCE_FILE) -> None:
    """Store ``prints`` with the installed physics versions in ``path`` (atomically)."""
    stored = {"versions": physics_versions(), "samples": SAMPLES, "tasks": {p.task: p.as_dict() for p in prints}}
    with atomic_open(path, "w") as fh:
        json.dump(stored, fh, indent=1)
        fh.write("\n")


def fingerprint_tasks() -> list[str]:
    """Every teacher key: one fingerprint each (all eight task variants and the phase-1 recordings)."""
    return list(TEACHERS)
