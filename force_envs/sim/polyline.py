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
        self.cumulative = np.r_[0.0, np.cumsum(seg_len)]
        self.length = float(self.cumulative[-1])

    def project(self, p: np.ndarray) -> tuple[float, float]:
        """(arc length s (m) of the point of the path closest to ``p`` (d,), distance (m) of ``p`` from it)."""
        rel = p - self.vertices[:-1]
        t = ((rel * self._seg).sum(axis=1) * self._inv_len2).clip(0.0, 1.0)
        diff = rel - t[:, None] * self._seg
        dist2 = (diff * diff).sum(axis=1)
        i = int(dist2.argmin())
        return float(self.cumulative[i] + t[i] * self._seg_len[i]), float(np.sqrt(dist2[i]))
