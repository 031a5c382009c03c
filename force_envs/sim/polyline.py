"""A path of straight segments and the projection of points onto it (paths to polish, glue and iron)."""

from __future__ import annotations

import numpy as np


class Polyline:
    """Straight segments through ``vertices`` (n, d) (m, any frame, d = 2 or 3), at least two distinct points.

    Attributes:
        vertices: the points (n, d). length: total arc length (m). cumulative: arc length at each vertex (n,).
    """

    def __init__(self, vertices: np.ndarray) -> None:
        self.vertices = np.asarray(vertices, dtype=float)
        seg = np.diff(self.vertices, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        if len(self.vertices) < 2 or np.any(seg_len <= 0):
            raise ValueError("a polyline needs >= 2 vertices and no zero-length segment")
        self._seg, self._seg_len, self._inv_len2 = seg, seg_len, 1.0 / seg_len**2
        self._starts = self.vertices[:-1]
        self.cumulative = np.r_[0.0, np.cumsum(seg_len)]
        self.length = float(self.cumulative[-1])

    def project(self, p: np.ndarray) -> tuple[float, float]:
        """(arc length s (m) of the point of the path closest to ``p`` (d,), distance (m) of ``p`` from it)."""
        rel = p - self._starts
        t = np.minimum(np.maximum((rel * self._seg).sum(axis=1) * self._inv_len2, 0.0), 1.0)  # clip costs 3x
        diff = rel - t[:, None] * self._seg
        dist2 = (diff * diff).sum(axis=1)
        i = int(dist2.argmin())
        return float(self.cumulative[i] + t[i] * self._seg_len[i]), float(np.sqrt(dist2[i]))

    def project_many(self, points: np.ndarray) -> np.ndarray:
        """Arc lengths (m) of the path points closest to each of ``points`` (n, d): :meth:`project`, batched."""
        p = np.asarray(points, dtype=float)
        rel = p[:, None, :] - self.vertices[None, :-1]
        t = (np.einsum("nkj,kj->nk", rel, self._seg) * self._inv_len2).clip(0.0, 1.0)
        diff = rel - t[..., None] * self._seg[None]
        k = np.einsum("nkj,nkj->nk", diff, diff).argmin(axis=1)
        return self.cumulative[k] + t[np.arange(len(p)), k] * self._seg_len[k]

    def locate(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(segment index, fraction in [0, 1] along it) of arc length ``s`` (m), clamped to the path."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        i = np.clip(np.searchsorted(self.cumulative, s, side="right") - 1, 0, len(self._seg_len) - 1)
        return i, (s - self.cumulative[i]) / self._seg_len[i]

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        """The path point (..., d) at arc length ``s`` (m)."""
        i, u = self.locate(s)
        return self.vertices[i] + np.asarray(u)[..., None] * self._seg[i]

    def tangent_at(self, s: np.ndarray | float) -> np.ndarray:
        """The unit direction (..., d) of the segment at arc length ``s`` (m)."""
        i, _ = self.locate(s)
        return self._seg[i] / self._seg_len[i][..., None]
