"""RMSE of a reproduction against demonstrations (seed 003 Tables I-II), against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from force_envs.reference import DemoReference, ReproductionLog
from force_envs.sim.rotations import rotvec_to_quat


def _log(pos, quat, force):
    log = ReproductionLog(capacity=2)  # grows past its capacity
    for p, q, f in zip(pos, quat, force, strict=True):
        log.append(p, q, f)
    return log


def test_rmse_matches_hand_computed_values():
    t = 5
    pos = np.zeros((t, 3))
    quat = np.tile([1.0, 0, 0, 0], (t, 1))
    force = np.zeros((t, 3))
    demo_a = (pos + [0.01, 0, 0], np.array([rotvec_to_quat(np.array([0, 0, np.deg2rad(3)]))] * t), force + [0, 0, 2.0])
    demo_b = (pos[:3] + [0, 0.03, 0], quat[:3], force[:3] + [0, 4.0, 0])  # shorter: compared over 3 steps
    ref = DemoReference(*(tuple(x) for x in zip(demo_a, demo_b, strict=True)))
    out = _log(pos, quat, force).rmse(ref)
    assert out["pos_rmse"] == pytest.approx((0.01 + 0.03) / 2)
    assert out["rot_rmse_deg"] == pytest.approx(3.0 / 2, rel=1e-6)
    assert out["force_rmse_demo"] == pytest.approx((2.0 + 4.0) / 2)


def test_no_reference_gives_nan_and_bad_shapes_raise():
    assert all(np.isnan(v) for v in ReproductionLog(3).rmse(None).values())
    with pytest.raises(ValueError, match="demo arrays"):
        DemoReference((np.zeros((4, 3)),), (np.zeros((4, 3)),), (np.zeros((4, 3)),))
    with pytest.raises(ValueError, match=">= 1 demo"):
        DemoReference((), (), ())
