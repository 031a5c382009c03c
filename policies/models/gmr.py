"""Gaussian mixture model (GMM) with BIC model selection and Gaussian mixture regression (GMR).

Seed 000 (Gao et al.) sec. 3.2: a joint density over a data vector ``xi = [xi^i, xi^o]`` is encoded as a GMM
(eq. 3), each component's mean and covariance are partitioned into input and output blocks (eq. 4), and the
conditional density of the outputs given the inputs is again a mixture (eq. 5a) of the per-component Gaussian
conditionals (eqs. 5b, 5c) weighted by the responsibilities ``h_k = p(k | xi^i)`` (eq. 6); GMR returns its
mean (eq. 7). EM is delegated to :class:`sklearn.mixture.GaussianMixture`; K is chosen by BIC as in the paper.

Choices where the paper is silent:

* The conditional covariance returned by :meth:`GaussianMixtureModel.condition` is the *total* covariance of
  the mixture (5a), by the law of total covariance:
  ``Cov = sum_k h_k (Sigma_hat_k + xi_hat_k xi_hat_k^T) - mean mean^T``
  (within-component spread plus the spread of the component means). The paper only states the mean (eq. 7);
  the total covariance is what its polishing controller needs for sigma_F (eq. 9b) when components overlap.
* Seed 003 eqs. 9-11 run the same regression with weights ``h`` supplied from outside (the HSMM forward
  variable) instead of eq. 6: :meth:`GaussianConditional.mean_and_covariance` takes an optional ``h`` and
  :func:`gmr_from_weights` does the moment matching for any weights.
* Every covariance type is stored as full ``(K, d, d)`` matrices; the fitted ``covariance_type`` is kept only
  so that :meth:`GaussianMixtureModel.bic` counts free parameters the way sklearn does.

Units and frames are those of the caller's data; nothing here assumes any.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve, solve_triangular
from scipy.special import logsumexp
from sklearn.mixture import GaussianMixture

from policies.models.serialization import register

_COVARIANCE_TYPES = ("full", "tied", "diag", "spherical")
_LOG_2PI = float(np.log(2.0 * np.pi))


def _as_2d_finite(X: np.ndarray, name: str, d: int | None = None) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim != 2:
        raise ValueError(f"{name} must be 2-D (n, d), got shape {X.shape}")
    if d is not None and X.shape[1] != d:
        raise ValueError(f"{name} must have {d} columns, got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{name} contains NaN or inf")
    return X


def _psd_factor(S: np.ndarray) -> np.ndarray:
    """A factor ``A`` with ``A A^T = S`` for symmetric PSD ``S (..., m, m)`` (eigh: rank-deficient ok)."""
    w, V = np.linalg.eigh(S)
    return V * np.sqrt(np.clip(w, 0.0, None))[..., None, :]


def gmr_from_weights(
    h: np.ndarray, component_means: np.ndarray, component_covariances: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Moment-match a Gaussian mixture with weights ``h``: its mean and total covariance.

    Args:
        h: component weights, ``(n, K)`` or ``(K,)``; rows non-negative, summing to 1 (seed 000 eq. 6, or the
            HSMM forward variable of seed 003 eqs. 9-11).
        component_means: per-component conditional means ``xi_hat_k``, ``(n, K, m)`` or ``(K, m)`` (eq. 5b).
        component_covariances: per-component conditional covariances ``Sigma_hat_k``, ``(K, m, m)`` (eq. 5c),
            shared by all rows.

    Returns:
        ``mean`` ``(n, m)`` / ``(m,)`` (eq. 7) and ``cov`` ``(n, m, m)`` / ``(m, m)``,
        ``cov = sum_k h_k (Sigma_hat_k + xi_hat_k xi_hat_k^T) - mean mean^T``.
    """
    mean = np.einsum("...k,...km->...m", h, component_means)
    dev = component_means - mean[..., None, :]
    cov = np.einsum("...k,kab->...ab", h, component_covariances) + np.einsum("...k,...ka,...kb->...ab", h, dev, dev)
    return mean, cov


@dataclass(frozen=True)
class GaussianConditional:
    """Precomputed pieces of ``p(xi^o | xi^i)`` for one input/output split of a :class:`GaussianMixtureModel`.

    Built once per split by :meth:`GaussianMixtureModel.conditional` (and cached there), so that a
    single-point call costs a few small matrix products. ``K`` components, ``d_in`` inputs, ``d_out`` outputs.

    Attributes:
        in_idx, out_idx: the column indices of the joint vector used as input and output.
        mu_in: ``(K, d_in)`` input means ``mu_k^i`` (eq. 4).
        mu_out: ``(K, d_out)`` output means ``mu_k^o``.
        gain: ``(K, d_out, d_in)`` regression matrices ``Sigma_k^oi (Sigma_k^i)^-1`` (eq. 5b).
        component_covariances: ``(K, d_out, d_out)`` conditional covariances ``Sigma_hat_k`` (eq. 5c).
        chol_inv_in: ``(K, d_in, d_in)`` inverse Cholesky factors ``L_k^-1`` of ``Sigma_k^i``.
        log_norm: ``(K,)`` ``log pi_k - (d_in log 2 pi + log|Sigma_k^i|) / 2``, the constant of eq. 6.
        sample_factor: ``(K, d_out, d_out)`` ``A_k`` with ``A_k A_k^T = Sigma_hat_k`` for sampling.
    """

    in_idx: tuple[int, ...]
    out_idx: tuple[int, ...]
    mu_in: np.ndarray
    mu_out: np.ndarray
    gain: np.ndarray
    component_covariances: np.ndarray
    chol_inv_in: np.ndarray
    log_norm: np.ndarray
    sample_factor: np.ndarray

    @classmethod
    def build(
        cls, model: GaussianMixtureModel, in_idx: tuple[int, ...], out_idx: tuple[int, ...]
    ) -> GaussianConditional:
        i, o = list(in_idx), list(out_idx)
        S = model.covariances
        S_ii, S_oi, S_oo = S[:, i][:, :, i], S[:, o][:, :, i], S[:, o][:, :, o]
        K, d_in = len(model.weights), len(i)
        gain = np.empty((K, len(o), d_in))
        chol_inv, logdet = whitening(S_ii)
        for k in range(K):
            gain[k] = cho_solve(cho_factor(S_ii[k], lower=True), S_oi[k].T).T
        cond = S_oo - gain @ np.swapaxes(S_oi, 1, 2)
        cond = 0.5 * (cond + np.swapaxes(cond, 1, 2))
        return cls(
            in_idx=in_idx,
            out_idx=out_idx,
            mu_in=model.means[:, i].copy(),
            mu_out=model.means[:, o].copy(),
            gain=gain,
            component_covariances=cond,
            chol_inv_in=chol_inv,
            log_norm=np.log(model.weights) - 0.5 * (d_in * _LOG_2PI + logdet),
            sample_factor=_psd_factor(cond),
        )

    def _inputs(self, x_in: np.ndarray) -> tuple[np.ndarray, bool]:
        x = np.asarray(x_in, dtype=float)
        single = x.ndim == 1
        x2 = x[None] if single else x
        if x2.ndim != 2 or x2.shape[1] != len(self.in_idx):
            raise ValueError(f"x_in must be ({len(self.in_idx)},) or (n, {len(self.in_idx)}), got {x.shape}")
        if not np.all(np.isfinite(x2)):
            raise ValueError("x_in contains NaN or inf")
        return x2, single

    def _diff(self, x2: np.ndarray) -> np.ndarray:
        return x2[:, None, :] - self.mu_in  # (n, K, d_in)

    def _responsibilities(self, diff: np.ndarray) -> np.ndarray:
        z = np.einsum("kij,nkj->nki", self.chol_inv_in, diff)
        logp = self.log_norm - 0.5 * np.einsum("nki,nki->nk", z, z)
        p = np.exp(logp - logp.max(axis=1, keepdims=True))  # scipy's logsumexp costs ~60 us per call
        return p / p.sum(axis=1, keepdims=True)

    def _component_means(self, diff: np.ndarray) -> np.ndarray:
        return self.mu_out + np.einsum("kij,nkj->nki", self.gain, diff)

    def _weights(self, h: np.ndarray | None, diff: np.ndarray) -> np.ndarray:
        if h is None:
            return self._responsibilities(diff)
        h = np.asarray(h, dtype=float)
        h2 = np.broadcast_to(h, (diff.shape[0], diff.shape[1])) if h.ndim == 1 else h
        if h2.shape != diff.shape[:2]:
            raise ValueError(f"h must be ({diff.shape[1]},) or ({diff.shape[0]}, {diff.shape[1]}), got {h.shape}")
        if not np.all(np.isfinite(h2)) or np.any(h2 < 0) or not np.allclose(h2.sum(axis=1), 1.0, atol=1e-6):
            raise ValueError("h must be finite, non-negative, and each row must sum to 1")
        return h2

    def responsibilities(self, x_in: np.ndarray) -> np.ndarray:
        """``h_k = p(k | xi^i)`` (seed 000 eq. 6): ``(n, K)`` for ``(n, d_in)``, ``(K,)`` for ``(d_in,)``."""
        x2, single = self._inputs(x_in)
        h = self._responsibilities(self._diff(x2))
        return h[0] if single else h

    def component_means(self, x_in: np.ndarray) -> np.ndarray:
        """Per-component conditional means ``xi_hat_k`` (eq. 5b): ``(n, K, d_out)`` or ``(K, d_out)``."""
        x2, single = self._inputs(x_in)
        m = self._component_means(self._diff(x2))
        return m[0] if single else m

    def mean_and_covariance(self, x_in: np.ndarray, h: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """GMR mean (eq. 7) and total covariance of ``p(xi^o | xi^i)``.

        Args:
            x_in: ``(d_in,)`` or ``(n, d_in)`` inputs.
            h: optional external component weights ``(K,)`` or ``(n, K)`` (seed 003 eqs. 9-11); default eq. 6.

        Returns:
            ``mean (d_out,)`` / ``(n, d_out)`` and ``cov (d_out, d_out)`` / ``(n, d_out, d_out)``.
        """
        x2, single = self._inputs(x_in)
        diff = self._diff(x2)
        mean, cov = gmr_from_weights(self._weights(h, diff), self._component_means(diff), self.component_covariances)
        return (mean[0], cov[0]) if single else (mean, cov)

    def sample(self, x_in: np.ndarray, rng: np.random.Generator, n: int = 1, h: np.ndarray | None = None) -> np.ndarray:
        """Draw ``n`` samples of ``p(xi^o | xi^i)`` (eq. 5a): ``k ~ h``, then ``N(xi_hat_k, Sigma_hat_k)``.

        Returns ``(n, d_out)`` for a ``(d_in,)`` input, ``(m, n, d_out)`` for ``(m, d_in)`` inputs.
        """
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        x2, single = self._inputs(x_in)
        diff = self._diff(x2)
        w = self._weights(h, diff)  # (m, K)
        means = self._component_means(diff)  # (m, K, d_out)
        cdf = np.cumsum(w, axis=1)
        u = rng.random((len(x2), n)) * cdf[:, -1:]
        k = np.minimum((u[:, :, None] > cdf[:, None, :]).sum(axis=2), w.shape[1] - 1)  # (m, n)
        eps = rng.standard_normal((len(x2), n, len(self.out_idx)))
        rows = np.arange(len(x2))[:, None]
        out = means[rows, k] + np.einsum("mnij,mnj->mni", self.sample_factor[k], eps)
        return out[0] if single else out


@register("gaussian_mixture_model")
class GaussianMixtureModel:
    """A fitted GMM ``p(xi) = sum_k pi_k N(xi; mu_k, Sigma_k)`` (seed 000 eq. 3) with GMR (eqs. 5-7).

    Attributes:
        weights: ``(K,)`` priors ``pi_k``, positive, summing to 1.
        means: ``(K, d)`` component means ``mu_k``.
        covariances: ``(K, d, d)`` symmetric positive-definite ``Sigma_k`` (always stored full).
        covariance_type: the sklearn covariance type fitted (only used to count parameters for BIC).
    """

    def __init__(
        self, weights: np.ndarray, means: np.ndarray, covariances: np.ndarray, covariance_type: str = "full"
    ) -> None:
        self.weights, self.means, self.covariances = _validate_params(weights, means, covariances)
        if covariance_type not in _COVARIANCE_TYPES:
            raise ValueError(f"covariance_type must be one of {_COVARIANCE_TYPES}, got {covariance_type!r}")
        self.covariance_type = covariance_type
        self._conditionals: dict[tuple[tuple[int, ...], tuple[int, ...]], GaussianConditional] = {}

    @classmethod
    def from_params(cls, weights: np.ndarray, means: np.ndarray, covariances: np.ndarray) -> GaussianMixtureModel:
        """Build from ``weights (K,)``, ``means (K, d)``, ``covariances (K, d, d)`` (full covariances)."""
        return cls(weights, means, covariances, "full")

    @classmethod
    def from_sklearn(cls, gm: GaussianMixture) -> GaussianMixtureModel:
        """Convert a fitted :class:`sklearn.mixture.GaussianMixture` (any covariance type)."""
        K, d = gm.means_.shape
        ct = gm.covariance_type
        c = gm.covariances_
        if ct == "full":
            full = c
        elif ct == "tied":
            full = np.broadcast_to(c, (K, d, d))
        elif ct == "diag":
            full = c[:, :, None] * np.eye(d)
        else:
            full = c[:, None, None] * np.eye(d)
        return cls(gm.weights_, gm.means_, np.array(full), ct)

    @property
    def n_components(self) -> int:
        return len(self.weights)

    @property
    def n_features(self) -> int:
        return self.means.shape[1]

    def conditional(self, in_idx: Sequence[int], out_idx: Sequence[int]) -> GaussianConditional:
        """The cached :class:`GaussianConditional` for this input/output split of the joint columns."""
        cond = self._conditionals.get((tuple(in_idx), tuple(out_idx)))
        if cond is None:
            key = (
                check_indices(in_idx, self.n_features, "in_idx"),
                check_indices(out_idx, self.n_features, "out_idx"),
            )
            if set(key[0]) & set(key[1]):
                raise ValueError(f"in_idx {key[0]} and out_idx {key[1]} overlap")
            cond = self._conditionals[key] = GaussianConditional.build(self, *key)
        return cond

    def condition(
        self, x_in: np.ndarray, in_idx: Sequence[int], out_idx: Sequence[int]
    ) -> tuple[np.ndarray, np.ndarray]:
        """GMR: mean (eq. 7) and total covariance of ``p(xi[out_idx] | xi[in_idx] = x_in)``.

        ``x_in (d_in,)`` gives ``(d_out,), (d_out, d_out)``; ``x_in (n, d_in)`` gives ``(n, d_out)``,
        ``(n, d_out, d_out)``.
        """
        return self.conditional(in_idx, out_idx).mean_and_covariance(x_in)

    def sample_conditional(
        self,
        x_in: np.ndarray,
        in_idx: Sequence[int],
        out_idx: Sequence[int],
        rng: np.random.Generator,
        n: int = 1,
    ) -> np.ndarray:
        """Samples of ``p(xi[out_idx] | xi[in_idx] = x_in)`` (seed 000 controller C: omega ~ p(omega | M)).

        Returns ``(n, d_out)`` for ``(d_in,)`` input, ``(m, n, d_out)`` for ``(m, d_in)``.
        """
        return self.conditional(in_idx, out_idx).sample(x_in, rng, n)

    def score_samples(self, X: np.ndarray) -> np.ndarray:
        """Per-sample log density ``log p(xi_j)`` (eq. 3), ``(n,)`` for ``X (n, d)``."""
        return _log_density(self, _as_2d_finite(X, "X", self.n_features))

    def log_likelihood(self, X: np.ndarray) -> float:
        """Total log-likelihood ``sum_j log p(xi_j)`` of ``X (n, d)``."""
        return float(np.sum(self.score_samples(X)))

    def n_parameters(self) -> int:
        """Free parameters, counted as sklearn does for the fitted covariance type."""
        K, d = self.means.shape
        cov = {"full": K * d * (d + 1) // 2, "tied": d * (d + 1) // 2, "diag": K * d, "spherical": K}
        return cov[self.covariance_type] + K * d + K - 1

    def bic(self, X: np.ndarray) -> float:
        """Bayesian information criterion ``-2 log L + p log n`` (lower is better; seed 000 sec. 3.2)."""
        X = _as_2d_finite(X, "X", self.n_features)
        return -2.0 * self.log_likelihood(X) + self.n_parameters() * np.log(len(X))

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "weights": self.weights,
            "means": self.means,
            "covariances": self.covariances,
            "covariance_type": np.asarray(self.covariance_type),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> GaussianMixtureModel:
        return cls(arrays["weights"], arrays["means"], arrays["covariances"], str(arrays["covariance_type"]))


def whitening(covariances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(L^-1 (K, d, d), log det Sigma (K,))`` of SPD ``covariances (K, d, d)`` with ``Sigma_k = L_k L_k^T``:
    ``|L^-1 (x - mu)|^2`` is the Mahalanobis term of a Gaussian log-density (GMR eq. 6, HSMM eq. 5)."""
    L = np.linalg.cholesky(covariances)
    eye = np.eye(covariances.shape[-1])
    chol_inv = np.stack([solve_triangular(Lk, eye, lower=True) for Lk in L])
    return chol_inv, 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)


def _log_density(model: GaussianMixtureModel, X: np.ndarray) -> np.ndarray:
    chol_inv, logdet = whitening(model.covariances)
    z = np.einsum("kij,nkj->nki", chol_inv, X[:, None, :] - model.means[None])
    logp = np.log(model.weights) - 0.5 * (model.n_features * _LOG_2PI + np.sum(z * z, axis=2) + logdet)
    return logsumexp(logp, axis=1)


def check_indices(idx: Iterable[int], d: int, name: str) -> tuple[int, ...]:
    """``idx`` as a tuple of distinct column indices in ``[0, d)`` (``ValueError`` naming ``name`` otherwise)."""
    t = tuple(int(i) for i in np.asarray(list(idx), dtype=int).reshape(-1))
    if len(set(t)) != len(t) or any(i < 0 or i >= d for i in t):
        raise ValueError(f"{name} must be distinct column indices in [0, {d}), got {t}")
    return t


def _validate_params(
    weights: np.ndarray, means: np.ndarray, covariances: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w = np.asarray(weights, dtype=float)
    mu = np.asarray(means, dtype=float)
    S = np.asarray(covariances, dtype=float)
    if w.ndim != 1 or mu.ndim != 2 or S.ndim != 3 or len(w) == 0:
        raise ValueError(
            f"need weights (K,), means (K, d), covariances (K, d, d); got {w.shape}, {mu.shape}, {S.shape}"
        )
    K, d = mu.shape
    if len(w) != K or S.shape != (K, d, d):
        raise ValueError(f"inconsistent shapes: weights {w.shape}, means {mu.shape}, covariances {S.shape}")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(mu)) and np.all(np.isfinite(S))):
        raise ValueError("GMM parameters contain NaN or inf")
    if np.any(w <= 0) or not np.isclose(w.sum(), 1.0, atol=1e-6):
        raise ValueError(f"weights must be positive and sum to 1, got sum {w.sum()}")
    if not np.allclose(S, np.swapaxes(S, 1, 2), atol=1e-9 * max(1.0, float(np.abs(S).max()))):
        raise ValueError("covariances must be symmetric")
    try:
        np.linalg.cholesky(S)
    except np.linalg.LinAlgError as exc:
        raise ValueError("covariances must be positive definite") from exc
    return w / w.sum(), mu, 0.5 * (S + np.swapaxes(S, 1, 2))


def fit_gmm(
    X: np.ndarray,
    k_range: Iterable[int] = range(1, 9),
    covariance_type: str = "full",
    reg_covar: float = 1e-6,
    random_state: int | None = 0,
    n_init: int = 1,
) -> GaussianMixtureModel:
    """Fit GMMs by EM for every K in ``k_range`` and keep the one with the lowest BIC (seed 000 sec. 3.2).

    EM runs on the standardised data (each column shifted to zero mean and scaled to unit variance; constant
    columns are only shifted) and the result is mapped back, so ``reg_covar`` acts as a fraction of each
    column's variance and columns in different units (m, N) weigh alike in the k-means initialisation. Without
    this, data such as seed 000's ``(alpha, F)``, where ``alpha = i / N`` repeats exactly across the aligned
    demonstrations, let a component collapse onto a few equal ``alpha`` values (EM not converging, a
    spuriously low BIC, and seconds per fit). The affine map shifts every K's BIC by the same constant, so the
    chosen K is that of the original data.

    Args:
        X: ``(n, d)`` joint data ``xi = [xi^i, xi^o]`` (seed 000 eq. 3), finite, ``n >= 2``.
        k_range: candidate numbers of components; those above ``n`` are skipped.
        covariance_type, reg_covar, random_state, n_init: passed to :class:`sklearn.mixture.GaussianMixture`.

    Returns:
        The BIC-optimal :class:`GaussianMixtureModel`, in the units of ``X``.
    """
    X = _as_2d_finite(X, "X")
    if len(X) < 2:
        raise ValueError(f"need at least 2 samples to fit a GMM, got {len(X)}")
    if covariance_type not in _COVARIANCE_TYPES:
        raise ValueError(f"covariance_type must be one of {_COVARIANCE_TYPES}, got {covariance_type!r}")
    ks = sorted({int(k) for k in k_range if 1 <= int(k) <= len(X)})
    if not ks:
        raise ValueError(f"no candidate K in k_range with 1 <= K <= n = {len(X)}")
    shift, scale = X.mean(axis=0), X.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    Z = (X - shift) / scale
    best, best_bic = None, np.inf
    for k in ks:
        gm = GaussianMixture(
            n_components=k,
            covariance_type=covariance_type,
            reg_covar=reg_covar,
            random_state=random_state,
            n_init=n_init,
        ).fit(Z)
        score = gm.bic(Z)
        if score < best_bic:
            best, best_bic = gm, score
    z_model = GaussianMixtureModel.from_sklearn(best)
    return GaussianMixtureModel(
        z_model.weights,
        z_model.means * scale + shift,
        z_model.covariances * np.outer(scale, scale),
        z_model.covariance_type,
    )
