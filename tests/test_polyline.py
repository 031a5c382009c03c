"""Projection onto a polyline against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from force_envs.sim.polyline import Polyline


def test_projection_gives_arc_length_and_distance():
    path = Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]))
    assert path.length == pytest.approx(3.0)
    assert path.project(np.array([0.5, 0.2])) == pytest.approx((0.5, 0.2))
    assert path.project(np.array([1.3, 1.0])) == pytest.approx((2.0, 0.3))
    assert path.project(np.array([-1.0, 0.0])) == pytest.approx((0.0, 1.0))  # before the start: clamped


def test_degenerate_paths_raise():
    with pytest.raises(ValueError, match="polyline"):
        Polyline(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))


def test_batched_projection_point_and_tangent_agree_with_the_single_point_projection():
    path = Polyline(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]))
    pts = np.array([[0.5, 0.2], [1.3, 1.0], [-1.0, 0.0]])
    s = path.project_many(pts)
    assert s == pytest.approx([path.project(p)[0] for p in pts])
    assert path.point_at(s) == pytest.approx(np.array([[0.5, 0.0], [1.0, 1.0], [0.0, 0.0]]))
    assert path.tangent_at(np.array([0.5, 2.0])) == pytest.approx(np.array([[1.0, 0.0], [0.0, 1.0]]))
    assert path.point_at(10.0) == pytest.approx([1.0, 2.0])  # clamped to the end
