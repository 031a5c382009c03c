"""policies.models.quaternion against closed forms and scipy."""

import numpy as np
import pytest

from force_envs.sim.rotations import frame_quat
from policies.models import quaternion


def test_frame_quaternions_round_trip():
    from scipy.spatial.transform import Rotation

    for R in Rotation.random(200, random_state=0).as_matrix():
        q = quaternion.from_matrix(R)
        assert q[0] >= 0
        np.testing.assert_allclose(quaternion.to_matrix(q), R, atol=1e-9)
    for z in ([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.3, -0.2, -0.9]):  # none along the hint
        z = np.asarray(z) / np.linalg.norm(z)
        M = quaternion.to_matrix(quaternion.frame(z, np.array([1.0, 0.0, 0.0])))
        np.testing.assert_allclose(M[:, 2], z, atol=1e-12)
        assert M[0, 0] >= -1e-12  # x axis as close to the hint as possible


@pytest.mark.parametrize(
    "z_axis, x_hint",
    [([0.0, 0.0, 1.0], [0.0, 0.0, 2.0]), ([0.0, 0.0, -1.0], [0.0, 0.0, 1.0]), ([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])],
    ids=["parallel", "antiparallel", "zero hint"],
)
def test_frame_refuses_a_hint_that_gives_no_x_axis(z_axis, x_hint):
    with pytest.raises(ValueError, match="x_hint must be non-zero and not parallel"):
        quaternion.frame(np.array(z_axis), np.array(x_hint))


def test_frame_refuses_a_zero_z_axis():
    with pytest.raises(ValueError, match="z_axis must be a non-zero"):
        quaternion.frame(np.zeros(3), np.array([1.0, 0.0, 0.0]))


def test_the_policies_and_the_sim_share_one_frame():
    assert quaternion.frame is frame_quat
