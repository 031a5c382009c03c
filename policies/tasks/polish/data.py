"""Polish demonstrations as arrays (seed 000 sec. 4.1.1): the in-contact stroke of each recorded episode.

Per episode the logged TCP position and velocity, time, and the normal contact force ``F_n``
(:func:`sensed_normal_force`: the gravity-compensated sensor-frame force rotated by ``tcp_quat`` and projected on
the path normal, which is ``-wrench[2]`` when the tool z axis points into the surface; seed 000 eq. 8a with ``S``
selecting the normal), cut to the in-contact stroke; plus the path's public waypoints and normals. Only keys a
robot logs are read, never ``priv_*``.

Clean-up (the paper is silent): the stroke is the in-contact span (``F_n > 1 N``) without the dwell before moving
off and after the path end (``trim_stationary``), because the replayed demonstrations press in place before and
after the stroke.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from force_envs.sim.polyline import Polyline
from policies.models import quaternion
from policies.models.tare import recording_offset

#: Observation keys a robot logs and the demonstrations are built from (never ``priv_*``).
DEMO_KEYS = ("time", "tcp_pos", "tcp_quat", "tcp_linvel", "wrench", "path_points", "path_normals")


class SurfacePath(Polyline):
    """The path to polish: a :class:`~force_envs.sim.polyline.Polyline` through the waypoints (m, base frame) with
    the outward unit surface normals at the waypoints, interpolated linearly along arc length."""

    def __init__(self, points: np.ndarray, normals: np.ndarray) -> None:
        super().__init__(points)
        self.normals = np.asarray(normals, dtype=float)
        if self.normals.shape != self.vertices.shape:
            raise ValueError(f"normals must have the points' shape {self.vertices.shape}, got {self.normals.shape}")

    def normal_at(self, s: np.ndarray | float) -> np.ndarray:
        """The unit normal (..., 3) at arc length ``s`` (m)."""
        i, u = self.locate(s)
        u = np.asarray(u)[..., None]
        n = (1.0 - u) * self.normals[i] + u * self.normals[i + 1]
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


@dataclass(frozen=True)
class PathDemo:
    """One in-contact demonstration of a polishing path (seed 000 sec. 4.1.1: x_p, xdot_p, F_p at 125 Hz).

    Attributes:
        t: ``(T,)`` time stamps (s).
        pos: ``(T, 3)`` TCP position (m, base frame).
        vel: ``(T, 3)`` TCP linear velocity (m/s).
        force: ``(T,)`` normal contact force ``F_n`` (N, positive pressing).
        path_points: ``(P, 3)`` the path's waypoints (m), start to end.
        path_normals: ``(P, 3)`` outward unit surface normals at the waypoints.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    force: np.ndarray
    path_points: np.ndarray
    path_normals: np.ndarray

    def __post_init__(self) -> None:
        T = len(self.t)
        for name, arr, shape in (
            ("t", self.t, (T,)),
            ("pos", self.pos, (T, 3)),
            ("vel", self.vel, (T, 3)),
            ("force", self.force, (T,)),
        ):
            if np.shape(arr) != shape:
                raise ValueError(f"PathDemo.{name} must have shape {shape}, got {np.shape(arr)}")
        if T < 2:
            raise ValueError(f"a PathDemo needs at least 2 samples, got {T}")
        P = np.shape(self.path_points)
        if len(P) != 2 or P[1] != 3 or P[0] < 2 or np.shape(self.path_normals) != P:
            raise ValueError(f"path_points/path_normals must be (P >= 2, 3), got {P}, {np.shape(self.path_normals)}")

    @property
    def path_key(self) -> bytes:
        """Identity of the path (demos sharing it are repetitions of one path)."""
        return path_key(self.path_points)

    def arc_length(self) -> np.ndarray:
        """``(T,)`` arc length (m) of the TCP's closest path point."""
        return SurfacePath(self.path_points, self.path_normals).project_many(self.pos)

    def path_speed(self) -> np.ndarray:
        """``(T,)`` speed (m/s) along the path: the TCP velocity's component along the local path tangent."""
        path = SurfacePath(self.path_points, self.path_normals)
        return np.einsum("ij,ij->i", self.vel, path.tangent_at(path.project_many(self.pos)))


def path_key(points: np.ndarray) -> bytes:
    """Bytes identifying a path by its waypoints (rounded to 1 um so float noise does not split a path)."""
    return np.round(np.asarray(points, dtype=float) * 1e6).astype(np.int64).tobytes()


def sensed_normal_force(wrench: np.ndarray, tcp_quat: np.ndarray, normal: np.ndarray) -> np.ndarray | float:
    """Pressing force ``F_n`` (N) along the outward surface ``normal`` from the sensor-frame wrench.

    ``F_n = normal . (R_tcp f)``, with ``f = wrench[..., :3]`` the gravity-compensated external force on the tool
    in the sensor frame (which shares the TCP's orientation ``tcp_quat``). With the tool z axis along
    ``-normal`` this is ``-wrench[2]`` (seed 000 eq. 8a with ``S`` selecting the normal); for a tool that does
    not follow the normal it is the normal component still. Batched over leading axes.
    """
    f = np.einsum("...ij,...j->...i", quaternion.to_matrix(tcp_quat), np.asarray(wrench, dtype=float)[..., :3])
    out = np.einsum("...i,...i->...", f, np.asarray(normal, dtype=float))
    return float(out) if np.ndim(out) == 0 else out


def _moving_span(arc: np.ndarray, span: slice, margin: float) -> slice | None:
    """Shrink ``span`` to the stroke: from the last sample within ``margin`` (m) of the span's first arc length
    to the first sample within ``margin`` of its largest arc length (drops the dwell before and after)."""
    a = arc[span]
    start = int(np.flatnonzero(a <= a[0] + margin)[-1]) if a.max() > a[0] + margin else 0
    stop = int(np.flatnonzero(a >= a.max() - margin)[0]) + 1
    if stop - start < 2:
        return None
    return slice(span.start + start, span.start + stop)


def _contact_span(force: np.ndarray, threshold: float) -> slice | None:
    idx = np.flatnonzero(force > threshold)
    if len(idx) < 2:
        return None
    return slice(int(idx[0]), int(idx[-1]) + 1)


def demos_from_episodes(
    episodes: Iterable[Any],
    contact_threshold: float = 1.0,
    min_samples: int = 10,
    trim_stationary: float = 0.002,
    tare_time: float = 0.2,
) -> list[PathDemo]:
    """Build :class:`PathDemo` s from Minari ``EpisodeData`` (anything with ``.observations``, a dict of arrays).

    Reads only :data:`DEMO_KEYS` (``time, tcp_pos, tcp_quat, tcp_linvel, wrench, path_points, path_normals``),
    of shape ``(T + 1, ...)``. ``F_n`` is :func:`sensed_normal_force` along the path normal at the TCP's
    closest path point (``-wrench[:, 2]`` when the tool z axis is along ``-normal``). The demo keeps the span from
    the first to the last sample with ``F_n > contact_threshold`` (N); episodes with fewer than ``min_samples``
    such samples are skipped. The path is read from the episode's first observation. With ``trim_stationary``
    (m, 0 to keep all) the dwell at the start (pressing before moving off) and at the end (holding after the
    path end) is cut: the demo runs from the last sample within that distance of its first arc length to the
    first sample within it of its last, the stroke itself. The sensor is tared first, as the robot does before it
    polishes (:class:`~policies.tasks.polish.policy.PolishPolicy`, "Sensing"): the mean sensor-frame wrench of the
    episode's first ``tare_time`` (s; the tool starts in free space above the path) is subtracted from every
    sample, so a demonstration recorded with a biased sensor yields the force the tool pressed with, not that
    force plus the bias.
    """
    demos = []
    for ep in episodes:
        obs = ep.observations
        missing = [k for k in DEMO_KEYS if k not in obs]
        if missing:
            raise KeyError(f"episode observations lack {missing}")
        points = np.asarray(obs["path_points"], dtype=float)[0]
        normals = np.asarray(obs["path_normals"], dtype=float)[0]
        pos = np.asarray(obs["tcp_pos"], dtype=float)
        path = SurfacePath(points, normals)
        arc = path.project_many(pos)
        t = np.asarray(obs["time"], dtype=float).reshape(len(pos), -1)[:, 0]
        wrench = np.asarray(obs["wrench"], dtype=float)
        wrench = wrench - recording_offset(wrench, t, tare_time)
        force = sensed_normal_force(wrench, obs["tcp_quat"], path.normal_at(arc))
        span = _contact_span(force, contact_threshold)
        if span is not None and trim_stationary > 0:
            span = _moving_span(arc, span, trim_stationary)
        if span is None or span.stop - span.start < min_samples:
            continue
        demos.append(
            PathDemo(
                t=t[span].copy(),
                pos=pos[span].copy(),
                vel=np.asarray(obs["tcp_linvel"], dtype=float)[span].copy(),
                force=force[span].copy(),
                path_points=points.copy(),
                path_normals=normals.copy(),
            )
        )
    return demos


def group_by_path(demos: Sequence[PathDemo]) -> list[list[PathDemo]]:
    """Demonstrations grouped by identical ``path_points``, in order of first appearance."""
    groups: dict[bytes, list[PathDemo]] = {}
    for d in demos:
        groups.setdefault(d.path_key, []).append(d)
    return list(groups.values())
