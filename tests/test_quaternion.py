"""policies.models.quaternion against closed forms and scipy."""

import numpy as np

from policies.models import quaternion


def test_frame_quaternions_round_trip():
    from scipy.spatial.transform import Rotation

    for R in Rotation.random(200, random_state=0).as_matrix():
        q = quaternion.from_matrix(R)
        assert q[0] >= 0
        np.testing.assert_allclose(quaternion.to_matrix(q), R, atol=1e-9)
    for z in ([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.3, -0.2, -0.9]):
        z = np.asarray(z) / np.linalg.norm(z)
        M = quaternion.to_matrix(quaternion.frame(z, np.array([1.0, 0.0, 0.0])))
        np.testing.assert_allclose(M[:, 2], z, atol=1e-12)
        assert M[0, 0] >= -1e-12  # x axis as close to the hint as possible
