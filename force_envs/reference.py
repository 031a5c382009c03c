"""Measuring a reproduction against recorded demonstrations: the RMSE figures of seed 003 Tables I-II.

Seed 003 sec. IV: "The RMSE values are computed between the reproduction and the *non-aligned* demonstrations", so
the comparison is by time from the episode start, no time warping. We take, for each demonstration, the RMS over
the common time span (the shorter of the two) of the position error norm (m), the orientation error angle (deg) and
the force error norm (N), and average over the demonstrations.

Tasks that report these figures (Button, Door, Iron) accept a :class:`DemoReference` through
``env.reset(options={"reference": ref})`` (kept until another is given, ``None`` clears it;
:func:`reference_from_options`) and add ``pos_rmse``, ``rot_rmse_deg``
and ``force_rmse_demo`` to the episode metrics; without one those are NaN. :func:`reference_from_episodes` builds one
from Minari episodes (``dataset.iterate_episodes()``); a recorded episode's first observation is the reset one, so the
reference skips a recorded episode's reset observation, and a task's :class:`ReproductionLog` logs one row per
control step: row k of both is the state after step k + 1.
Force is the compensated F/T reading in the base frame (``wrench_world[:3]``), as the paper measured its own with
its F/T sensor.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DemoReference:
    """Demonstrations sampled at the env's control rate, each from its episode start.

    Attributes:
        pos: per demo, TCP positions (T_i, 3) (m, base frame).
        quat: per demo, TCP orientations (T_i, 4) (w, x, y, z).
        force: per demo, sensed forces on the tool (T_i, 3) (N, base frame).
    """

    pos: tuple[np.ndarray, ...]
    quat: tuple[np.ndarray, ...]
    force: tuple[np.ndarray, ...]

    def __post_init__(self) -> None:
        if not self.pos or not (len(self.pos) == len(self.quat) == len(self.force)):
            raise ValueError("a DemoReference needs >= 1 demo with pos, quat and force each")
        for p, q, f in zip(self.pos, self.quat, self.force, strict=True):
            if p.shape != (len(p), 3) or q.shape != (len(p), 4) or f.shape != (len(p), 3):
                raise ValueError(f"demo arrays must be (T, 3), (T, 4), (T, 3); got {p.shape}, {q.shape}, {f.shape}")


def reference_from_episodes(episodes: Iterable) -> DemoReference:
    """A :class:`DemoReference` from Minari episodes (``observations`` with tcp_pos, tcp_quat, wrench_world), each
    without its reset observation (see the module docstring)."""
    pos, quat, force = [], [], []
    for ep in episodes:
        obs = ep.observations
        pos.append(np.asarray(obs["tcp_pos"][1:], dtype=float))
        quat.append(np.asarray(obs["tcp_quat"][1:], dtype=float))
        force.append(np.asarray(obs["wrench_world"][1:, :3], dtype=float))
    return DemoReference(tuple(pos), tuple(quat), tuple(force))


def reference_from_options(options: dict, current: DemoReference | None) -> DemoReference | None:
    """The reference a reset's ``options["reference"]`` sets (``None`` clears it), else ``current``."""
    if "reference" not in options:
        return current
    ref = options["reference"]
    if ref is not None and not isinstance(ref, DemoReference):
        raise ValueError(f"options['reference'] must be a DemoReference or None, got {type(ref).__name__}")
    return ref


class ReproductionLog:
    """Per-step TCP pose and sensed force of one episode, preallocated (append is O(1), no per-step allocation).

    Args:
        capacity: the most steps an episode can have.
    """

    def __init__(self, capacity: int) -> None:
        self.pos = np.zeros((capacity, 3))
        self.quat = np.zeros((capacity, 4))
        self.force = np.zeros((capacity, 3))
        self.n = 0

    def reset(self) -> None:
        """Start a new episode's log."""
        self.n = 0

    def append(self, pos: np.ndarray, quat: np.ndarray, force: np.ndarray) -> None:
        """Log one control step (the log grows if the episode outlasts its capacity)."""
        if self.n == len(self.pos):
            self.pos, self.quat, self.force = (
                np.concatenate([a, np.zeros_like(a)]) for a in (self.pos, self.quat, self.force)
            )
        self.pos[self.n], self.quat[self.n], self.force[self.n] = pos, quat, force
        self.n += 1

    def rmse(self, reference: DemoReference | None) -> dict[str, float]:
        """``pos_rmse`` (m), ``rot_rmse_deg`` (deg), ``force_rmse_demo`` (N) against ``reference`` (NaN if None)."""
        nan = float("nan")
        if reference is None or self.n == 0:
            return {"pos_rmse": nan, "rot_rmse_deg": nan, "force_rmse_demo": nan}
        rows = []
        for p, q, f in zip(reference.pos, reference.quat, reference.force, strict=True):
            n = min(self.n, len(p))
            dp = np.linalg.norm(self.pos[:n] - p[:n], axis=1)
            dot = np.abs(np.einsum("ij,ij->i", self.quat[:n], q[:n])).clip(0.0, 1.0)
            angle = np.rad2deg(2.0 * np.arccos(dot))
            df = np.linalg.norm(self.force[:n] - f[:n], axis=1)
            rows.append([np.sqrt(np.mean(x**2)) for x in (dp, angle, df)])
        pos_rmse, rot_rmse, force_rmse = np.mean(rows, axis=0)
        return {"pos_rmse": float(pos_rmse), "rot_rmse_deg": float(rot_rmse), "force_rmse_demo": float(force_rmse)}
