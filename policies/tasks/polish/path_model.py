"""Per-path GMM/GMR of the aligned demonstrations (seed 000 sec. 4.1.2, eqs. 3-7, Fig. 9).

The demonstrations of one path are aligned by DTW onto the medoid's time base, the completion rate
``alpha_i = i / N`` is the GMM input, and a GMM over ``(alpha, v, F)`` with K chosen by BIC (eqs. 3-4) gives, by GMR
(eqs. 5-7), the speed ``v_hat(alpha)``, the force ``F_hat(alpha)`` and the force's conditional standard deviation
``sigma_F(alpha)``. The mean aligned position ``x_p(alpha)`` gives the one-to-one map from ``alpha`` to the surface
(sec. 4.1.2: "a one-to-one correspondence between alpha_i and x_p").

Choices where the paper is silent or does not fit our setting:

* Speed and force are low-passed (zero-phase Butterworth, order 2, ``cutoff_hz = 2``; the paper low-passes the
  wrench, sec. 4.1.1) before alignment, because the replayed demonstrations stick-slip (speed 0-6 cm/s at a few Hz)
  and chatter (force spikes to 0 N).
* GMM inputs/outputs. The paper's GMM is ``p(alpha, F)`` and it obtains ``v_hat`` "in the same way"; we fit one GMM
  over ``(alpha, v, F)`` (:func:`policies.models.gmr.fit_gmm` standardises the columns for EM) and condition on
  ``alpha``. ``v`` is the TCP velocity along the path tangent.
* DTW runs on the TCP position only (``dtw_columns``), the speed and force are carried along; ``alpha = i / N`` on
  the medoid's time base, ``i = 1..N``. The aligned data are thinned to ``max_gmm_points_per_path`` (300, about one
  sample per 0.1 s per demo, near the low-passed signal's effective sample rate) for EM: BIC's penalty counts
  samples as independent, and with all 125 Hz samples it keeps adding components (K = 14 of 14 allowed on one
  path).
* sigma_F is the square root of the GMR *total* conditional variance of ``F`` (:mod:`policies.models.gmr`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from policies.models.dtw import align_to_medoid
from policies.models.filters import lowpass
from policies.models.gmr import GaussianMixtureModel, fit_gmm
from policies.tasks.polish.data import PathDemo


@dataclass
class PathModel:
    """The GMR result for one demonstrated path.

    Attributes:
        gmm: GMM over ``(alpha, v, F)`` in SI units (eq. 3), K chosen by BIC.
        alpha: ``(n,)`` grid of completion rates at which the profile was evaluated.
        xy: ``(n, 2)`` surface position (m) at those ``alpha`` (mean of the DTW-aligned demonstrations).
        speed, force, sigma: ``(n,)`` GMR ``v_hat`` (m/s), ``F_hat`` (N) and ``sigma_F`` (N) (eqs. 5-7).
        n_demos: demonstrations of this path. medoid: index of the DTW reference among them.
        aligned: ``(n_demos, N, 5)`` the aligned demos ``[x, y, z, v, F]`` on the medoid time base.
    """

    gmm: GaussianMixtureModel
    alpha: np.ndarray
    xy: np.ndarray
    speed: np.ndarray
    force: np.ndarray
    sigma: np.ndarray
    n_demos: int
    medoid: int
    aligned: np.ndarray = field(repr=False)

    @property
    def n_components(self) -> int:
        return self.gmm.n_components


def gmr_profile(gmm: GaussianMixtureModel, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(v_hat, F_hat, sigma_F)`` at ``alpha (n,)`` from a GMM over ``(alpha, v, F)`` (GMR, eqs. 5a-7)."""
    mean, cov = gmm.condition(np.asarray(alpha, dtype=float)[:, None], [0], [1, 2])
    return mean[:, 0], mean[:, 1], np.sqrt(np.maximum(cov[:, 1, 1], 0.0))


def _median_dt(t: np.ndarray) -> float:
    d = np.diff(t)
    d = d[d > 0]
    return float(np.median(d)) if len(d) else 1.0 / 125.0


def fit_path_model(
    demos: Sequence[PathDemo],
    k_range: Iterable[int] = range(1, 9),
    n_alpha: int = 50,
    max_gmm_points_per_path: int = 300,
    cutoff_hz: float = 2.0,
    random_state: int = 0,
) -> PathModel:
    """DTW-align the demos of one path, fit the GMM over ``(alpha, v, F)`` by BIC and evaluate GMR (sec. 4.1.2).

    Args:
        demos: demonstrations of the same path (any number >= 1; the paper has 5).
        k_range: candidate numbers of Gaussian components (BIC picks one, eq. 3 / sec. 3.2).
        n_alpha: grid size of the returned profile (``alpha = linspace(1/N, 1, n_alpha)``).
        max_gmm_points_per_path: the aligned data are thinned (uniform stride in alpha) to at most this many
            points before EM.
        cutoff_hz: the speed and force are low-passed (:func:`~policies.models.filters.lowpass`, order 2)
            before alignment; 0 (or above Nyquist) to skip.
        random_state: for EM initialisation.
    """
    if len(demos) == 0:
        raise ValueError("need at least one demonstration of the path")
    seqs = []
    for d in demos:
        speed_force = np.column_stack([d.path_speed(), d.force])
        rate = 1.0 / _median_dt(d.t)
        if 0 < cutoff_hz < rate / 2:
            speed_force = lowpass(speed_force, rate, cutoff_hz, order=2)
        seqs.append(np.column_stack([d.pos, speed_force]))
    if len(seqs) > 1:
        aligned, medoid = align_to_medoid(seqs, dtw_columns=[0, 1, 2])
    else:
        aligned, medoid = seqs[0][None], 0
    n_demo, N, _ = aligned.shape
    alpha = np.arange(1, N + 1) / N  # alpha_i = i / N (sec. 4.1.2)
    stride = max(1, int(np.ceil(n_demo * N / max_gmm_points_per_path)))
    idx = np.arange(0, N, stride)
    X = np.column_stack([np.tile(alpha[idx], n_demo), aligned[:, idx, 3].ravel(), aligned[:, idx, 4].ravel()])
    gmm = fit_gmm(X, k_range, random_state=random_state)
    grid = np.linspace(1.0 / N, 1.0, n_alpha)
    v, F, sig = gmr_profile(gmm, grid)
    mean_xy = aligned[:, :, :2].mean(axis=0)
    xy = np.column_stack([np.interp(grid, alpha, mean_xy[:, 0]), np.interp(grid, alpha, mean_xy[:, 1])])
    return PathModel(gmm, grid, xy, v, F, sig, n_demo, int(medoid), aligned)
