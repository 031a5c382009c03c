"""Tests for policies.models.dtw: warped copies align back, path properties, band, medoid of a known set."""

import numpy as np
import pytest

from policies.models.dtw import align_to_medoid, align_to_reference, distance_matrix, medoid_index, warping_path


def _signal(t: np.ndarray) -> np.ndarray:
    return np.stack([np.sin(2 * np.pi * t), np.cos(3 * np.pi * t), t], axis=1)


def test_warped_copy_aligns_back():
    t_ref = np.linspace(0, 1, 300)
    ref = _signal(t_ref)
    warped = _signal(np.linspace(0, 1, 240) ** 1.6)  # slow start, fast end, different length
    naive = _signal(np.linspace(0, 1, 300) ** 1.6)
    aligned = align_to_reference([warped], ref)
    assert aligned.shape == (1, 300, 3)
    err = np.abs(aligned[0] - ref).max()
    assert err < 0.06  # a few samples' worth of signal change at the fastest part
    assert np.abs(naive - ref).max() > 0.5  # without alignment the error is large


def test_path_monotone_with_fixed_endpoints():
    rng = np.random.default_rng(0)
    a, b = rng.standard_normal((60, 2)), rng.standard_normal((45, 2))
    path, dist = warping_path(a, b)
    assert path.shape[1] == 2 and path.dtype.kind == "i"
    np.testing.assert_array_equal(path[0], [0, 0])
    np.testing.assert_array_equal(path[-1], [59, 44])
    steps = np.diff(path, axis=0)
    assert np.all(steps >= 0) and np.all(steps.max(axis=1) == 1)  # monotone and continuous
    np.testing.assert_allclose(dist, np.sqrt(np.sum((a[path[:, 0]] - b[path[:, 1]]) ** 2)))


def test_identical_sequences_have_diagonal_path_and_zero_distance():
    a = _signal(np.linspace(0, 1, 50))
    path, dist = warping_path(a, a)
    np.testing.assert_array_equal(path, np.stack([np.arange(50)] * 2, axis=1))
    assert dist == pytest.approx(0.0)


def test_sakoe_chiba_band_restricts_path():
    t = np.linspace(0, 1, 100)
    a, b = _signal(t), _signal(t**2)
    free, d_free = warping_path(a, b)
    banded, d_band = warping_path(a, b, window=5)
    assert np.abs(free[:, 0] - free[:, 1]).max() > 5
    assert np.abs(banded[:, 0] - banded[:, 1]).max() < 5
    assert d_band >= d_free


def test_medoid_of_known_set():
    offsets = [0.0, 0.1, 0.2, 0.3, 0.4]
    order = [3, 0, 4, 2, 1]  # the middle offset (0.2) is at position 3
    demos = [_signal(np.linspace(0, 1, 100 + 10 * i) ** (1 + 0.1 * i)) + offsets[o] for i, o in enumerate(order)]
    assert medoid_index(demos) == 3
    D = distance_matrix(demos)
    np.testing.assert_allclose(D, D.T)
    np.testing.assert_allclose(np.diag(D), 0.0)
    aligned, k = align_to_medoid(demos, dtw_columns=[0, 1, 2])
    assert k == 3 and aligned.shape == (5, len(demos[3]), 3)


def test_dtw_columns_carry_other_channels():
    """Align on a monotone position channel only; the force channel (offset by 3 N) is carried along."""

    def position(t):
        return t - 0.1 * np.sin(2 * np.pi * t)

    t_ref = np.linspace(0, 1, 200)
    ref = np.stack([position(t_ref), 5 * t_ref], axis=1)
    tw = np.linspace(0, 1, 150) ** 1.4
    demo = np.stack([position(tw), 5 * tw + 3.0], axis=1)
    aligned = align_to_reference([demo], ref, dtw_columns=[0])
    assert aligned.shape == (1, 200, 2)
    np.testing.assert_allclose(aligned[0, :, 1] - 3.0, ref[:, 1], atol=0.1)
    # aligning on both columns instead lets the force offset distort the warping
    both = align_to_reference([demo], ref)
    assert np.abs(both[0, :, 1] - 3.0 - ref[:, 1]).max() > 0.1


@pytest.mark.parametrize(
    "call",
    [
        lambda: warping_path(np.zeros((5, 2)), np.zeros((5, 3))),
        lambda: warping_path(np.array([[0.0, np.nan]]), np.zeros((5, 2))),
        lambda: warping_path(np.zeros((0, 2)), np.zeros((5, 2))),
        lambda: warping_path(np.zeros((5, 2)), np.zeros((5, 2)), window=0),
        lambda: align_to_reference([], np.zeros((5, 2))),
        lambda: align_to_reference([np.zeros((5, 2))], np.zeros((5, 2)), dtw_columns=[2]),
        lambda: medoid_index([np.zeros((5, 2)), np.zeros((4, 1))]),
    ],
)
def test_bad_input_raises(call):
    with pytest.raises(ValueError):
        call()
