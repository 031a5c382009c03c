"""The GP surface map of seed 000 Fig. 10b: surface position -> planned speed, force and force spread.

GP length scales are bounded below by ``min_length_scale`` = 10 mm (about the pad size): marginal likelihood on the
dense along-path profiles otherwise fits sub-centimetre demonstration noise (speed, sigma).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from threadpoolctl import threadpool_limits

from policies.models.serialization import register

#: The map's outputs, in column order.
OUTPUT_NAMES = ("speed", "force", "sigma")


def _kernel(amplitude: float, length_scale: np.ndarray, noise: float, fixed: bool, min_length_scale: float = 0.01):
    if fixed:
        return ConstantKernel(amplitude, "fixed") * RBF(length_scale, "fixed") + WhiteKernel(noise, "fixed")
    return ConstantKernel(amplitude, (1e-2, 1e2)) * RBF(length_scale, (min_length_scale, 2.0)) + WhiteKernel(
        noise, (1e-6, 1.0)
    )


@register("polish_surface_map")
class SurfaceMap:
    """GP regression from surface position ``(x, y)`` (m) to ``(v_hat, F_hat, sigma_F)`` (seed 000 Fig. 10b).

    One :class:`sklearn.gaussian_process.GaussianProcessRegressor` per output (``normalize_y=True``), kernel
    ``C * RBF([l_x, l_y]) + White``. Saved as the training data and the fitted hyperparameters; loading refits
    with the kernel fixed (``optimizer=None``), which reproduces the predictions exactly.

    Attributes:
        X: ``(n, 2)`` training inputs (m). Y: ``(n, 3)`` training targets ``[v, F, sigma]``.
        amplitudes: ``(3,)`` ConstantKernel values. length_scales: ``(3, 2)`` RBF length scales (m).
        noises: ``(3,)`` WhiteKernel noise levels (in normalised target units).
    """

    def __init__(
        self, X: np.ndarray, Y: np.ndarray, amplitudes: np.ndarray, length_scales: np.ndarray, noises: np.ndarray
    ) -> None:
        self.X = np.asarray(X, dtype=float)
        self.Y = np.asarray(Y, dtype=float)
        self.amplitudes = np.asarray(amplitudes, dtype=float).reshape(3)
        self.length_scales = np.asarray(length_scales, dtype=float).reshape(3, 2)
        self.noises = np.asarray(noises, dtype=float).reshape(3)
        if self.X.ndim != 2 or self.X.shape[1] != 2 or self.Y.shape != (len(self.X), 3):
            raise ValueError(f"need X (n, 2) and Y (n, 3), got {self.X.shape}, {self.Y.shape}")
        self.gps = []
        with threadpool_limits(limits=1):  # single-threaded BLAS: a reloaded map predicts bit for bit the same
            for j in range(3):
                gp = GaussianProcessRegressor(
                    _kernel(self.amplitudes[j], self.length_scales[j], self.noises[j], fixed=True),
                    optimizer=None,
                    normalize_y=True,
                )
                self.gps.append(gp.fit(self.X, self.Y[:, j]))

    @classmethod
    def fit(
        cls,
        X: np.ndarray,
        Y: np.ndarray,
        max_points: int = 400,
        length_scale: float = 0.05,
        min_length_scale: float = 0.01,
        random_state: int = 0,
    ) -> SurfaceMap:
        """Fit the three GPs (hyperparameters by marginal likelihood) on at most ``max_points`` of ``X, Y``.

        ``length_scale`` (m) is the initial RBF length scale; ``min_length_scale`` (m) its lower bound (about the
        pad's size: finer detail is not polishable, and shorter scales only fit demonstration noise).
        """
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        if len(X) > max_points:
            keep = np.sort(np.random.default_rng(random_state).choice(len(X), max_points, replace=False))
            X, Y = X[keep], Y[keep]
        amps, ls, noises = np.empty(3), np.empty((3, 2)), np.empty(3)
        with threadpool_limits(limits=1), warnings.catch_warnings():
            # Noise-like outputs (speed, sigma) sit at min_length_scale on purpose: not worth a warning.
            warnings.simplefilter("ignore", ConvergenceWarning)
            for j in range(3):
                gp = GaussianProcessRegressor(
                    _kernel(1.0, np.full(2, length_scale), 0.01, False, min_length_scale),
                    normalize_y=True,
                    n_restarts_optimizer=0,
                    random_state=random_state,
                ).fit(X, Y[:, j])
                k = gp.kernel_
                amps[j] = k.k1.k1.constant_value
                ls[j] = k.k1.k2.length_scale
                noises[j] = k.k2.noise_level
        return cls(X, Y, amps, ls, noises)

    def profile_at(self, xy: np.ndarray, return_std: bool = False):
        """``(n, 3)`` predicted ``[v_hat, F_hat, sigma_F]`` at ``xy (n, 2)``; with ``return_std`` also the GP stds."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        with threadpool_limits(limits=1):
            out = [gp.predict(xy, return_std=return_std) for gp in self.gps]
        if return_std:
            return np.column_stack([o[0] for o in out]), np.column_stack([o[1] for o in out])
        return np.column_stack(out)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "X": self.X,
            "Y": self.Y,
            "amplitudes": self.amplitudes,
            "length_scales": self.length_scales,
            "noises": self.noises,
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> SurfaceMap:
        return cls(arrays["X"], arrays["Y"], arrays["amplitudes"], arrays["length_scales"], arrays["noises"])
