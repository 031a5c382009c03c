"""Contact probability from demonstrated forces, and the stiffness it selects (seed 003 eqs. 15-20).

Per Cartesian axis ``j``, the absolute force readings ``F_j = |f_j|`` of all demonstrations are modelled as a
mixture (eq. 17) of an exponential for the free-space phases, ``P(F | NC) = lambda e^{-lambda F}`` (eq. 15),
and a Gaussian for the in-contact phases, ``P(F | C) = N(F; mu, sigma^2)`` (eq. 16), with prior
``phi = P(C)``, fitted by EM. Bayes' rule gives ``P(C | F)`` (eq. 18); each HSMM state's contact probability
is that of its absolute mean force, ``eta_i = P(C | |mu_i^f|)`` (eq. 19); online, the belief ``h_t`` selects
the stiffness (eq. 20).

An "axis" is any force-like column the caller gives (forces in N, or torques in N m with stiffness in
N m/rad); frames are the caller's (the paper uses the tool/base axes of its F/T readings).

Choices and corrections:

* **Stiffness (eq. 20).** As printed, ``k_c = sum_i (h_i diag(eta_i) (k_max - k_min) + k_min)`` gives
  in-contact states (``eta -> 1``) the *highest* stiffness and adds ``k_min`` once per state (``N k_min`` in
  total). The text and Fig. 6 say the opposite: in contact, the stiffness goes to ``k_min`` so that the
  feedforward force dominates the spring term of the impedance law (eq. 14), and free motion gets ``k_max`` to
  track the pose. We implement the text and figure: ``k_c = k_min + (k_max - k_min) (1 - sum_i h_i eta_i)``,
  per axis.
* **Large forces (eq. 18).** The log-odds of eq. 18 are ``const + lambda F - (F - mu)^2 / (2 sigma^2)``:
  increasing up to ``F* = mu + lambda sigma^2`` and *decreasing* beyond it (the Gaussian tail falls faster
  than the exponential), so eq. 18 would call a force far larger than any demonstrated contact "free". We hold
  ``P(C | F) = P(C | F*)`` for ``F > F*``, which keeps it non-decreasing in ``|F|`` and equal to eq. 18 on
  ``[0, F*]``.
* The Gaussian of eq. 16 is on ``|F| >= 0`` but, as in the paper, not truncated at 0. Its standard deviation
  is floored at ``min_std_ratio`` times the spread of ``|F|`` so that a cluster of identical readings cannot
  collapse it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from policies.models.serialization import register

_LOG_SQRT_2PI = 0.5 * float(np.log(2.0 * np.pi))
_PRIOR_CLIP = 1e-6  # keeps phi in (0, 1) so that neither component can vanish


def _as_force_matrix(forces: np.ndarray | Sequence[np.ndarray], name: str) -> np.ndarray:
    """Absolute forces ``(n, n_axes)`` from one ``(n, n_axes)`` array or a list of ``(T_k, n_axes)`` ones."""
    if isinstance(forces, np.ndarray):
        F = forces.astype(float)
    else:
        parts = [np.asarray(f, dtype=float) for f in forces]
        if not parts or any(p.ndim != 2 or p.shape[1] != parts[0].shape[1] for p in parts):
            raise ValueError(f"{name} must be a non-empty list of (T_k, n_axes) arrays with equal n_axes")
        F = np.concatenate(parts)
    if F.ndim == 1:
        F = F[:, None]
    if F.ndim != 2 or F.shape[1] == 0:
        raise ValueError(f"{name} must be (n, n_axes), got shape {F.shape}")
    if not np.all(np.isfinite(F)):
        raise ValueError(f"{name} contains NaN or inf")
    return np.abs(F)


def _posterior(log_c: np.ndarray, log_nc: np.ndarray) -> np.ndarray:
    """``P(C | F) = 1 / (1 + exp(log p(F, not C) - log p(F, C)))`` (eq. 18) from the two log joints; where the
    no-contact term dominates the exponential overflows to ``inf`` and the probability is exactly 0 (no warning)."""
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(log_nc - log_c))


@register("exp_gauss_contact_mixture")
class ContactMixture:
    """Per-axis mixture ``phi N(F; mu, sigma^2) + (1 - phi) Exp(F; lambda)`` of absolute forces (eqs. 15-18).

    Attributes (all ``(n_axes,)``, units of the force column):
        rate: ``lambda^F`` of the not-in-contact exponential (1/N).
        mean, std: ``mu^F``, ``sigma^F`` of the in-contact Gaussian (N).
        prior: ``phi = P(C)``.
    """

    def __init__(self, rate: np.ndarray, mean: np.ndarray, std: np.ndarray, prior: np.ndarray) -> None:
        arrays = [np.atleast_1d(np.asarray(a, dtype=float)) for a in (rate, mean, std, prior)]
        if any(a.ndim != 1 or a.shape != arrays[0].shape for a in arrays) or not np.all(np.isfinite(arrays)):
            raise ValueError("rate, mean, std and prior must be finite (n_axes,) arrays of equal length")
        self.rate, self.mean, self.std, self.prior = arrays
        if np.any(self.rate <= 0) or np.any(self.std <= 0) or np.any((self.prior <= 0) | (self.prior >= 1)):
            raise ValueError("need rate > 0, std > 0 and 0 < prior < 1")

    @property
    def n_axes(self) -> int:
        return len(self.rate)

    @classmethod
    def fit(
        cls,
        forces: np.ndarray | Sequence[np.ndarray],
        max_iter: int = 500,
        tol: float = 1e-8,
        min_std_ratio: float = 1e-3,
    ) -> ContactMixture:
        """EM fit on force readings (signed or absolute; eq. 17).

        Args:
            forces: ``(n, n_axes)`` readings, or a list of per-demonstration ``(T_k, n_axes)`` arrays.
            max_iter, tol: EM stops when the mean log-likelihood per reading changes by less than ``tol``.
            min_std_ratio: floor of ``sigma^F`` relative to the standard deviation of ``|F|`` per axis.

        Initialisation: 1-D two-means split of ``|F|`` per axis; the low cluster gives ``lambda = 1 / mean``,
        the high one ``mu, sigma`` and ``phi``.
        """
        F = _as_force_matrix(forces, "forces")
        if len(F) < 4:
            raise ValueError(f"need at least 4 readings to fit the mixture, got {len(F)}")
        spread = F.std(axis=0)
        if np.any(spread == 0):
            raise ValueError("every axis needs non-constant absolute forces")
        std_floor = min_std_ratio * spread
        high = _two_means(F)
        rate = 1.0 / np.maximum(_masked_mean(F, ~high), 1e-3 * spread)
        mean = _masked_mean(F, high)
        std = np.maximum(np.sqrt(_masked_mean((F - mean) ** 2, high)), std_floor)
        prior = np.clip(high.mean(axis=0), _PRIOR_CLIP, 1.0 - _PRIOR_CLIP)
        model = cls(rate, mean, std, prior)
        previous = -np.inf
        for _ in range(max_iter):
            log_c, log_nc = model._log_joint(F)
            top = np.maximum(log_c, log_nc)
            loglik = float(np.mean(top + np.log(np.exp(log_c - top) + np.exp(log_nc - top))))
            r = _posterior(log_c, log_nc)  # P(C | F), eq. 18 (unclamped: this is the E-step)
            mass_c, mass_nc = r.sum(axis=0), (1.0 - r).sum(axis=0)
            mean = (r * F).sum(axis=0) / mass_c
            std = np.maximum(np.sqrt((r * (F - mean) ** 2).sum(axis=0) / mass_c), std_floor)
            rate = mass_nc / np.maximum(((1.0 - r) * F).sum(axis=0), 1e-12)
            prior = np.clip(mass_c / len(F), _PRIOR_CLIP, 1.0 - _PRIOR_CLIP)
            model = cls(rate, mean, std, prior)
            if abs(loglik - previous) < tol:
                break
            previous = loglik
        return model

    def _log_joint(self, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``log phi P(F | C)`` and ``log (1 - phi) P(F | NC)`` for absolute ``F (n, n_axes)``."""
        z = (F - self.mean) / self.std
        log_c = np.log(self.prior) - 0.5 * z * z - np.log(self.std) - _LOG_SQRT_2PI
        log_nc = np.log1p(-self.prior) + np.log(self.rate) - self.rate * F
        return log_c, log_nc

    @property
    def peak_force(self) -> np.ndarray:
        """``F* = mu + lambda sigma^2 (n_axes,)``: where eq. 18 peaks; ``P(C | F)`` is held there beyond."""
        return self.mean + self.rate * self.std**2

    def contact_probability(self, forces: np.ndarray) -> np.ndarray:
        """``P(C | |F|)`` (eq. 18, held at its peak beyond ``F*``) of forces ``(..., n_axes)``, same shape."""
        F = np.abs(np.asarray(forces, dtype=float))
        if F.shape[-1:] != (self.n_axes,) or not np.all(np.isfinite(F)):
            raise ValueError(f"forces must be finite with last dimension {self.n_axes}, got shape {F.shape}")
        return _posterior(*self._log_joint(np.minimum(F, self.peak_force)))

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"rate": self.rate, "mean": self.mean, "std": self.std, "prior": self.prior}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> ContactMixture:
        return cls(arrays["rate"], arrays["mean"], arrays["std"], arrays["prior"])


def _two_means(F: np.ndarray, n_iter: int = 50) -> np.ndarray:
    """Per-axis 1-D two-means split of ``F (n, n_axes)``: ``(n, n_axes)`` bool, True for the high cluster."""
    threshold = F.mean(axis=0)
    for _ in range(n_iter):
        high = F > threshold
        new = 0.5 * (_masked_mean(F, high) + _masked_mean(F, ~high))
        if np.allclose(new, threshold):
            break
        threshold = new
    return F > threshold


def _masked_mean(F: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Column means of ``F`` over ``mask``; the plain column mean where a column's mask is empty."""
    count = mask.sum(axis=0)
    return np.where(count > 0, (F * mask).sum(axis=0) / np.maximum(count, 1), F.mean(axis=0))


@register("contact_stiffness")
class ContactStiffness:
    """Stiffness selection from the HSMM belief (seed 003 eqs. 19-20, as the text and Fig. 6 describe).

    Attributes:
        eta: ``(N, n_axes)`` per-state contact probabilities ``eta_i = P(C | |mu_i^f|)`` (eq. 19).
        k_min, k_max: ``(n_axes,)`` stiffness bounds, ``0 <= k_min <= k_max`` (N/m, or N m/rad for torques).
    """

    def __init__(self, eta: np.ndarray, k_min: np.ndarray, k_max: np.ndarray) -> None:
        eta = np.asarray(eta, dtype=float)
        if eta.ndim != 2 or not np.all(np.isfinite(eta)) or np.any((eta < 0) | (eta > 1)):
            raise ValueError(f"eta must be (N, n_axes) with entries in [0, 1], got shape {eta.shape}")
        k_min = np.broadcast_to(np.asarray(k_min, dtype=float), eta.shape[1:]).copy()
        k_max = np.broadcast_to(np.asarray(k_max, dtype=float), eta.shape[1:]).copy()
        if not (np.all(np.isfinite(k_max)) and np.all(k_min >= 0) and np.all(k_min <= k_max)):
            raise ValueError("need finite 0 <= k_min <= k_max per axis")
        self.eta, self.k_min, self.k_max = eta, k_min, k_max

    @classmethod
    def from_state_forces(
        cls, mixture: ContactMixture, state_forces: np.ndarray, k_min: np.ndarray, k_max: np.ndarray
    ) -> ContactStiffness:
        """Eq. 19 from the state mean forces ``state_forces (N, n_axes)`` (``hsmm.means[:, force_idx]``)."""
        state_forces = np.asarray(state_forces, dtype=float)
        if state_forces.ndim != 2:
            raise ValueError(f"state_forces must be (N, n_axes), got shape {state_forces.shape}")
        return cls(mixture.contact_probability(state_forces), k_min, k_max)

    def stiffness(self, h: np.ndarray) -> np.ndarray:
        """``k_c (n_axes,) = k_min + (k_max - k_min) (1 - h . eta)`` for the state belief ``h (N,)``."""
        h = np.asarray(h, dtype=float)
        if h.shape != (len(self.eta),):
            raise ValueError(f"h must have shape ({len(self.eta)},), got {h.shape}")
        return self.k_max - (self.k_max - self.k_min) * (h @ self.eta)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"eta": self.eta, "k_min": self.k_min, "k_max": self.k_max}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> ContactStiffness:
        return cls(arrays["eta"], arrays["k_min"], arrays["k_max"])
