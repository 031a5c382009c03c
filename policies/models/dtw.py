"""Dynamic time warping (DTW) of multi-dimensional demonstrations: paths, alignment, medoid.

Seed 000 sec. 4.1.2 aligns the 5 demonstrations of one polishing path with DTW before fitting the GMM; seed
004 low-pass filters the demonstrations and aligns them by DTW to a medoid demonstration. This module provides
the three pieces both need: the warping path between two sequences, the alignment of several demonstrations
onto a reference's time base, and the medoid.

Library: the dynamic programme is delegated to ``dtaidistance`` (its C kernels, ``use_c=True``): a 1000 x 900
path in 3-D takes ~8 ms there, against ~3 s for its own pure-Python fallback, and a pure-numpy version can at
best vectorise along anti-diagonals (n + m Python iterations). It is a small wheel with no further
dependencies.

Cost: the local cost is the squared Euclidean distance between samples (dtaidistance's ``inner_dist``
default); the DTW distance reported is the square root of its sum along the optimal path. Columns are compared
in the units given, so pass ``dtw_columns`` (and scale the data beforehand) when channels of different units
are stacked, e.g. align on position and carry the force along.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from dtaidistance import dtw, dtw_ndim


def _as_sequence(x: np.ndarray, name: str, d: int | None = None) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or len(x) < 1:
        raise ValueError(f"{name} must be a non-empty (n, d) array, got shape {x.shape}")
    if d is not None and x.shape[1] != d:
        raise ValueError(f"{name} must have {d} columns, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains NaN or inf")
    return np.ascontiguousarray(x)


def _as_sequences(seqs: Sequence[np.ndarray], name: str = "demos") -> list[np.ndarray]:
    if len(seqs) == 0:
        raise ValueError(f"{name} must hold at least one sequence")
    first = _as_sequence(seqs[0], f"{name}[0]")
    return [first] + [_as_sequence(s, f"{name}[{i}]", first.shape[1]) for i, s in enumerate(seqs[1:], 1)]


def _check_window(window: int | None) -> None:
    if window is not None and (int(window) != window or window < 1):
        raise ValueError(f"window must be a positive integer or None, got {window}")


def _check_columns(dtw_columns: Sequence[int] | None, d: int) -> np.ndarray:
    cols = np.arange(d) if dtw_columns is None else np.asarray(dtw_columns, dtype=np.intp)
    if cols.ndim != 1 or len(cols) == 0 or np.any(cols < 0) or np.any(cols >= d):
        raise ValueError(f"dtw_columns must be column indices in [0, {d}), got {dtw_columns}")
    return cols


def warping_path(a: np.ndarray, b: np.ndarray, window: int | None = None) -> tuple[np.ndarray, float]:
    """Optimal DTW alignment of ``a (n, d)`` and ``b (m, d)`` (1-D input is read as ``d = 1``).

    Args:
        a, b: sequences sampled on their own time bases; same number of columns.
        window: Sakoe-Chiba band in samples as dtaidistance defines it: ``|i - j| < window`` for equal
            lengths, the band widened by ``|n - m|`` otherwise; ``None`` for no band.

    Returns:
        ``path (L, 2)`` int array of matched index pairs ``(i, j)``, monotone non-decreasing in both columns,
        from ``(0, 0)`` to ``(n - 1, m - 1)``; and the DTW distance ``sqrt(sum ||a_i - b_j||^2)`` along it.
    """
    a = _as_sequence(a, "a")
    b = _as_sequence(b, "b", a.shape[1])
    _check_window(window)
    if a.shape[1] == 1:  # dtaidistance's n-D C path rejects one column; its 1-D path computes the same cost
        path, dist = dtw.warping_path(a[:, 0], b[:, 0], window=window, use_c=True, include_distance=True)
    else:
        path, dist = dtw_ndim.warping_path(a, b, window=window, use_c=True, include_distance=True)
    return np.asarray(path, dtype=np.intp).reshape(-1, 2), float(dist)


def align_to_reference(
    demos: Sequence[np.ndarray],
    reference: np.ndarray,
    window: int | None = None,
    dtw_columns: Sequence[int] | None = None,
) -> np.ndarray:
    """Resample each demonstration onto the reference's time base by DTW.

    For each reference index ``j``, the aligned sample is the mean of the demonstration samples the warping
    path matches to ``j`` (one or several; every ``j`` is matched at least once).

    Args:
        demos: ``N`` arrays ``(n_i, d)`` of variable length.
        reference: ``(m, d)`` sequence defining the common time base (e.g. the medoid, :func:`medoid_index`).
        window: Sakoe-Chiba band, see :func:`warping_path`.
        dtw_columns: the columns the warping is computed on (default all); every column is resampled.

    Returns:
        ``(N, m, d)`` aligned demonstrations.
    """
    seqs = _as_sequences(demos)
    ref = _as_sequence(reference, "reference", seqs[0].shape[1])
    cols = _check_columns(dtw_columns, ref.shape[1])
    ref_cols = np.ascontiguousarray(ref[:, cols])
    out = np.empty((len(seqs), *ref.shape))
    for n, seq in enumerate(seqs):
        path, _ = warping_path(ref_cols, seq[:, cols], window)
        counts = np.bincount(path[:, 0], minlength=len(ref))
        sums = np.zeros(ref.shape)
        np.add.at(sums, path[:, 0], seq[path[:, 1]])
        out[n] = sums / counts[:, None]
    return out


def distance_matrix(demos: Sequence[np.ndarray], window: int | None = None) -> np.ndarray:
    """Symmetric ``(N, N)`` matrix of pairwise DTW distances (as in :func:`warping_path`) of ``N`` demos."""
    seqs = _as_sequences(demos)
    _check_window(window)
    if len(seqs) == 1:
        return np.zeros((1, 1))
    D = np.asarray(dtw_ndim.distance_matrix_fast(seqs, window=window, parallel=False), dtype=float)
    return np.minimum(D, D.T)  # guards against a version filling only one triangle (the other with inf)


def medoid_index(demos: Sequence[np.ndarray], window: int | None = None) -> int:
    """Index of the medoid: the demo with the minimal summed DTW distance to all others (seed 004)."""
    return int(np.argmin(distance_matrix(demos, window).sum(axis=1)))


def align_to_medoid(
    demos: Sequence[np.ndarray], window: int | None = None, dtw_columns: Sequence[int] | None = None
) -> tuple[np.ndarray, int]:
    """Align all demos onto the medoid's time base (seed 004); returns ``(aligned (N, m, d), medoid index)``.

    The medoid is chosen on the ``dtw_columns`` only, like the warping.
    """
    seqs = _as_sequences(demos)
    cols = _check_columns(dtw_columns, seqs[0].shape[1])
    k = medoid_index([s[:, cols] for s in seqs], window)
    return align_to_reference(seqs, seqs[k], window, dtw_columns), k
