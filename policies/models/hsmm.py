"""Hidden semi-Markov model (HSMM) of demonstrations with online belief, GMR and pose integration (seed 003).

Seed 003 (in-contact LfD on a KUKA LWR at 100 Hz) sec. III-A encodes demonstrations
``z_t = [x, xdot, q, qdot, f]`` with an N-state HSMM ``lambda = (pi, A, mu, Sigma, mu^D, sigma^D)`` (eq. 1):
full-covariance Gaussian observations (eqs. 4-5) and Gaussian state durations truncated at
``t_max = gamma * ceil(T_max / N)`` (eqs. 2-3). Online, a forward variable over the *pose* columns only (eqs.
6-8) gives the state belief ``h_t``; GMR with those weights gives the desired twist and force (eqs. 9-11),
which are integrated to a commanded pose (eqs. 12-13).

This module is generic in the observation: ``d`` columns chosen by the caller, with index sets ``pose_idx``
(input of the forward variable and of GMR), ``twist_idx`` and ``force_idx`` (GMR outputs). Units and frames
are the caller's; time is counted in control ticks (durations in ticks, ``dt`` in seconds only in
:func:`integrate_pose`).

Public API: :class:`HiddenSemiMarkovModel` (parameters, ``score``, ``sample``, save/load), :func:`fit_hsmm`
(EM), :class:`HSMMForwardFilter` (``reset`` / ``step(x_pose) -> h``), :class:`BeliefRegressor` (eqs. 9-11, on
top of :mod:`policies.models.gmr`) and :func:`integrate_pose` (eqs. 12-13). A control tick is
``h = filt.step(pose); twist, force = reg.regress(pose, h); x, q = integrate_pose(...)``.

Choices where the paper is ambiguous or wrong:

* **Belief (eq. 8).** Eq. 8 as printed sums ``p_i^D(d)``, i.e. it is the probability that a segment of state
  ``i`` *ends* at ``t`` (and its product repeats ``Q_i(x_t)`` ``d`` times instead of ``Q_i(x_s)``); the text
  calls ``h_t`` the probability of *being* in state ``i``. We compute the latter exactly,
  ``h_{i,t} = P(s_t = i | pose_1..t)``, by running the recursion of eq. 8 on the equivalent elapsed-time chain
  (state ``(i, u)``: in ``i`` for ``u`` ticks; continue with ``S_i(u+1)/S_i(u)``, else leave through ``A``),
  using survival ``S_i`` instead of ``p_i^D`` for the current segment. O(N t_max + N^2) per tick, normalised
  every tick.
* **End of the task.** A state with no outgoing transition (the last one of a left-to-right model) is
  *terminal*: a demonstration ends exactly when a terminal state's segment ends (used by EM and
  :meth:`sample`; a model with no terminal state lets a sequence end after any segment). Online, a terminal
  state is absorbing, so that a reproduction slower than the demonstrations keeps its final state instead of
  losing all belief mass.
* **Durations (eqs. 2-3).** ``sigma^D`` is stored as a variance (``duration_vars``, ticks^2). The pmf is the
  Gaussian evaluated at ``d = 1..t_max``, renormalised, with a floor of 1e-10 so that every duration up to
  ``t_max`` stays possible (a slow reproduction is then driven by the pose instead of collapsing). With
  demonstrations of different lengths, ``T_max`` is the longest one, so that every demonstration fits in
  ``N * t_max`` ticks.
* **Learning.** EM (Baum-Welch for explicit-duration HSMMs, Yu 2010 sec. 3) on the elapsed-time chain, scaled
  by the per-tick sum (Rabiner) after subtracting the per-tick maximum log emission, so 10^4-tick sequences
  neither under- nor overflow; the E-step runs all demonstrations side by side (one numpy operation per tick for
  all of them). The duration M-step is moment matching of the expected segment-length counts. ``A`` keeps a
  zero diagonal (self-transitions are the duration model). ``"left-to-right"`` is the chain ``i -> i+1``
  (fixed; demonstrations start in state 0); ``"full"`` learns ``pi`` and every off-diagonal ``a_ij``.
* **GMR (eqs. 9-11).** Each state's outputs are conditioned on the *joint* pose ``[x, q]``. Eqs. 9-10
  condition ``xdot`` on ``x`` only and ``qdot`` on ``q`` only, and eq. 11 adds two separate regressions on
  ``x`` and on ``q``; that drops the cross-covariances and, for correlated ``x`` and ``q``, is not the
  conditional mean (it counts the shared part twice). The joint conditioning equals eqs. 9-11 when
  ``Sigma^xq = 0`` within a state.
* **Orientation (eq. 13).** ``q_omega = exp(tau qdot*)`` is read as the exponential map of the world-frame
  angular velocity ``omega = 2 vec(qdot* (x) conj(q*))``: ``q_{t+1} = exp(tau omega / 2) (x) q_t``. The
  literal exponential of the 4-vector ``tau qdot*`` is not a unit quaternion. The radial part of
  ``qdot*`` (``q . qdot``) is dropped.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from sklearn.cluster import KMeans

from policies.models import quaternion
from policies.models.gmr import GaussianConditional, GaussianMixtureModel, check_indices, whitening
from policies.models.serialization import register

TOPOLOGIES = ("left-to-right", "full")
INITS = ("time", "kmeans")
_LOG_2PI = float(np.log(2.0 * np.pi))
_PMF_FLOOR = 1e-10  # every duration 1..t_max keeps at least this probability
_LOG_EMISSION_FLOOR = -700.0  # per-tick log emission relative to the best state, so the scaled sums stay > 0
_TRANSITION_PSEUDOCOUNT = 1e-6  # keeps every allowed transition of a "full" model possible


# ------------------------------------------------------------------------------------------------------------
# Gaussian densities and the duration model
# ------------------------------------------------------------------------------------------------------------


class _GaussianLogDensity:
    """Per-state log-densities ``log N(z; mu_i, Sigma_i)`` with precomputed inverse Cholesky factors.

    Args:
        means: ``(N, m)``; covariances: ``(N, m, m)`` symmetric positive definite.
    """

    def __init__(self, means: np.ndarray, covariances: np.ndarray) -> None:
        m = means.shape[1]
        self.means = means
        self.chol_inv, logdet = whitening(covariances)
        self.log_norm = -0.5 * (m * _LOG_2PI + logdet)

    def batch(self, Z: np.ndarray) -> np.ndarray:
        """``(T, N)`` log-densities of the rows of ``Z (T, m)``."""
        out = np.empty((len(Z), len(self.means)))
        for i in range(len(self.means)):
            y = (Z - self.means[i]) @ self.chol_inv[i].T
            out[:, i] = self.log_norm[i] - 0.5 * np.einsum("tj,tj->t", y, y)
        return out

    def point(self, z: np.ndarray) -> np.ndarray:
        """``(N,)`` log-densities of one point ``z (m,)`` (the online fast path)."""
        y = np.einsum("nij,nj->ni", self.chol_inv, z - self.means)
        return self.log_norm - 0.5 * np.einsum("ni,ni->n", y, y)


def duration_pmf(means: np.ndarray, variances: np.ndarray, t_max: int) -> np.ndarray:
    """Truncated Gaussian duration pmf ``p_i^D(d)``, ``d = 1..t_max`` (seed 003 eqs. 2-3): ``(N, t_max)``.

    Args:
        means: ``(N,)`` duration means ``mu_i^D`` (ticks).
        variances: ``(N,)`` ``sigma_i^D`` (ticks^2, > 0).
    """
    d = np.arange(1, t_max + 1, dtype=float)
    logp = -0.5 * (d - means[:, None]) ** 2 / variances[:, None]
    p = np.exp(logp - logp.max(axis=1, keepdims=True))
    p = np.maximum(p / p.sum(axis=1, keepdims=True), _PMF_FLOOR)
    return p / p.sum(axis=1, keepdims=True)


def _survival(pmf: np.ndarray) -> np.ndarray:
    """Survival ``S(u) = P(D >= u)``, ``u = 1..t_max``, of duration pmfs ``(N, t_max)``."""
    return np.cumsum(pmf[:, ::-1], axis=1)[:, ::-1]


def _end_probabilities(pmf: np.ndarray) -> np.ndarray:
    """Hazard ``P(D = u | D >= u) = p(u) / S(u)``, ``(N, t_max)``; exactly 1 at ``u = t_max``."""
    end = pmf / _survival(pmf)
    end[:, -1] = 1.0
    return end


# ------------------------------------------------------------------------------------------------------------
# The model
# ------------------------------------------------------------------------------------------------------------


@register("hsmm")
class HiddenSemiMarkovModel:
    """N-state HSMM ``lambda = (pi, A, mu, Sigma, mu^D, sigma^D)`` (seed 003 eq. 1) over ``d`` columns.

    Attributes:
        initial: ``(N,)`` initial state probabilities ``pi``.
        transition: ``(N, N)`` ``a_ij = P(next = j | leaving i)``; zero diagonal; rows sum to 1, or to 0 for a
            terminal state (see the module docstring).
        means: ``(N, d)`` observation means ``mu_i`` (eq. 5); covariances: ``(N, d, d)`` ``Sigma_i``, SPD.
        duration_means: ``(N,)`` ``mu_i^D`` (ticks); duration_vars: ``(N,)`` ``sigma_i^D`` (ticks^2).
        t_max: longest allowed state duration in ticks (eq. 3).
        pose_idx: observation columns of the pose ``[x, q]`` (forward variable input, eqs. 6-8; non-empty).
        twist_idx, force_idx: observation columns of the twist ``[xdot, qdot]`` and of the force (GMR outputs,
            eqs. 9-11); disjoint from ``pose_idx`` and from each other, either may be empty.
    """

    def __init__(
        self,
        initial: np.ndarray,
        transition: np.ndarray,
        means: np.ndarray,
        covariances: np.ndarray,
        duration_means: np.ndarray,
        duration_vars: np.ndarray,
        t_max: int,
        pose_idx: Sequence[int],
        twist_idx: Sequence[int] = (),
        force_idx: Sequence[int] = (),
    ) -> None:
        pi, A = np.asarray(initial, dtype=float), np.asarray(transition, dtype=float)
        mu, S = np.asarray(means, dtype=float), np.asarray(covariances, dtype=float)
        dm, dv = np.asarray(duration_means, dtype=float), np.asarray(duration_vars, dtype=float)
        if mu.ndim != 2 or len(mu) == 0:
            raise ValueError(f"means must be (N, d) with N >= 1, got {mu.shape}")
        n, d = mu.shape
        for name, arr, shape in (
            ("initial", pi, (n,)),
            ("transition", A, (n, n)),
            ("covariances", S, (n, d, d)),
            ("duration_means", dm, (n,)),
            ("duration_vars", dv, (n,)),
        ):
            if arr.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} contains NaN or inf")
        if not np.all(np.isfinite(mu)):
            raise ValueError("means contains NaN or inf")
        if np.any(pi < 0) or not np.isclose(pi.sum(), 1.0, atol=1e-6):
            raise ValueError(f"initial must be non-negative and sum to 1, got sum {pi.sum()}")
        rows = A.sum(axis=1)
        if np.any(A < 0) or np.any(np.diag(A) != 0) or not np.all(np.isclose(rows, 1.0) | (rows == 0)):
            raise ValueError("transition must be non-negative with zero diagonal and rows summing to 1 or 0")
        if np.any(dv <= 0):
            raise ValueError("duration_vars must be positive")
        if int(t_max) != t_max or t_max < 1:
            raise ValueError(f"t_max must be a positive integer, got {t_max}")
        if not np.allclose(S, np.swapaxes(S, 1, 2), atol=1e-9 * max(1.0, float(np.abs(S).max()))):
            raise ValueError("covariances must be symmetric")
        try:
            np.linalg.cholesky(S)
        except np.linalg.LinAlgError as exc:
            raise ValueError("covariances must be positive definite") from exc
        self.pose_idx = check_indices(pose_idx, d, "pose_idx")
        self.twist_idx = check_indices(twist_idx, d, "twist_idx")
        self.force_idx = check_indices(force_idx, d, "force_idx")
        if not self.pose_idx:
            raise ValueError("pose_idx must not be empty")
        groups = (self.pose_idx, self.twist_idx, self.force_idx)
        if len(set().union(*groups)) != sum(len(g) for g in groups):
            raise ValueError(f"pose_idx, twist_idx and force_idx overlap: {groups}")
        self.initial, self.transition = pi / pi.sum(), A
        self.means, self.covariances = mu, 0.5 * (S + np.swapaxes(S, 1, 2))
        self.duration_means, self.duration_vars, self.t_max = dm, dv, int(t_max)

    @property
    def n_states(self) -> int:
        return len(self.means)

    @property
    def n_features(self) -> int:
        return self.means.shape[1]

    @property
    def terminal(self) -> np.ndarray:
        """``(N,)`` bool: states with no outgoing transition."""
        return self.transition.sum(axis=1) == 0

    @cached_property
    def duration_probabilities(self) -> np.ndarray:
        """``(N, t_max)`` duration pmf ``p_i^D(d)``, ``d = 1..t_max`` (eqs. 2-3)."""
        return duration_pmf(self.duration_means, self.duration_vars, self.t_max)

    @cached_property
    def mixture(self) -> GaussianMixtureModel:
        """The state Gaussians as a :class:`GaussianMixtureModel` (equal weights; GMR uses external ``h``)."""
        n = self.n_states
        return GaussianMixtureModel.from_params(np.full(n, 1.0 / n), self.means, self.covariances)

    def _check_sequence(self, Z: np.ndarray, name: str) -> np.ndarray:
        Z = np.asarray(Z, dtype=float)
        if Z.ndim != 2 or Z.shape[1] != self.n_features or len(Z) == 0:
            raise ValueError(f"{name} must be (T, {self.n_features}) with T >= 1, got {Z.shape}")
        if not np.all(np.isfinite(Z)):
            raise ValueError(f"{name} contains NaN or inf")
        return Z

    def score(self, demos: Sequence[np.ndarray]) -> float:
        """Total log-likelihood ``sum_k log p(Z_k | lambda)`` (nats) of observation sequences ``(T_k, d)``."""
        chain = _Chain.of(self)
        density = _GaussianLogDensity(self.means, self.covariances)
        logbs = [density.batch(self._check_sequence(Z, f"demos[{k}]")) for k, Z in enumerate(demos)]
        return _forward_backward(chain, logbs, smooth=False).log_likelihood

    def sample(self, rng: np.random.Generator, n_steps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Draw one sequence: states ``~ pi, A``, durations ``~ p^D``, observations ``~ N(mu_s, Sigma_s)``.

        The sequence stops when a terminal state's segment ends or after ``n_steps`` ticks, whichever comes
        first (``n_steps`` is required for a model without terminal states).

        Returns:
            ``Z (T, d)`` observations and ``states (T,)`` int state labels.
        """
        if n_steps is None and not self.terminal.any():
            raise ValueError("a model without terminal states needs n_steps")
        limit = np.inf if n_steps is None else int(n_steps)
        if limit < 1:
            raise ValueError(f"n_steps must be >= 1, got {n_steps}")
        pmf = self.duration_probabilities
        states: list[np.ndarray] = []
        length, s = 0, rng.choice(self.n_states, p=self.initial)
        while length < limit:
            dur = 1 + rng.choice(self.t_max, p=pmf[s])
            states.append(np.full(dur, s))
            length += dur
            if self.terminal[s]:
                break
            s = rng.choice(self.n_states, p=self.transition[s])
        labels = np.concatenate(states)[: None if n_steps is None else int(n_steps)]
        noise = rng.standard_normal((len(labels), self.n_features))
        factors = np.linalg.cholesky(self.covariances)
        Z = self.means[labels] + np.einsum("tij,tj->ti", factors[labels], noise)
        return Z, labels

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "initial": self.initial,
            "transition": self.transition,
            "means": self.means,
            "covariances": self.covariances,
            "duration_means": self.duration_means,
            "duration_vars": self.duration_vars,
            "t_max": np.asarray(self.t_max),
            "pose_idx": np.asarray(self.pose_idx, dtype=int),
            "twist_idx": np.asarray(self.twist_idx, dtype=int),
            "force_idx": np.asarray(self.force_idx, dtype=int),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> HiddenSemiMarkovModel:
        return cls(
            arrays["initial"],
            arrays["transition"],
            arrays["means"],
            arrays["covariances"],
            arrays["duration_means"],
            arrays["duration_vars"],
            int(arrays["t_max"]),
            arrays["pose_idx"],
            arrays["twist_idx"],
            arrays["force_idx"],
        )


# ------------------------------------------------------------------------------------------------------------
# Forward-backward on the elapsed-time chain (Yu 2010), scaled
# ------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Chain:
    """The HSMM as a chain over ``(state i, elapsed u = 1..t_max)``: all arrays ``(N, t_max)`` unless stated.

    ``end``: hazard ``P(segment ends after u | lasted u)``; ``cont = 1 - end``; ``pmf``: duration pmf ``p(u)``;
    ``survival``: ``S(u) = P(D >= u)`` (so ``end = p / S`` and ``S(u) cont(u) = S(u + 1)``); ``initial (N,)``;
    ``transition (N, N)``; ``final (N,)``: weight of a sequence ending when a segment of ``i`` ends.
    """

    initial: np.ndarray
    transition: np.ndarray
    end: np.ndarray
    cont: np.ndarray
    pmf: np.ndarray
    survival: np.ndarray
    final: np.ndarray

    @classmethod
    def of(cls, model: HiddenSemiMarkovModel) -> _Chain:
        pmf = model.duration_probabilities
        end = _end_probabilities(pmf)
        term = model.terminal
        final = term.astype(float) if term.any() else np.ones(model.n_states)
        return cls(model.initial, model.transition, end, 1.0 - end, pmf, _survival(pmf), final)


@dataclass(frozen=True)
class _Posteriors:
    """E-step output summed over a set of sequences (``None`` fields when only the likelihood was asked for)."""

    log_likelihood: float  # sum_k log p(Z_k | lambda)
    occupancy: list[np.ndarray] | None = None  # per sequence, (T_k, N) P(s_t = i | Z_k)
    starts: np.ndarray | None = None  # (N,) expected first segments of i
    transitions: np.ndarray | None = None  # (N, N) expected i -> j transitions
    durations: np.ndarray | None = None  # (N, t_max) expected segments of i lasting u ticks


_BATCH_BYTES = 2**29  # forward variables of a batch of sequences kept for its backward pass (512 MiB)


def _forward_backward(chain: _Chain, logbs: Sequence[np.ndarray], smooth: bool = True) -> _Posteriors:
    """Scaled forward(-backward) of sequences with per-tick log emissions ``logbs[k] (T_k, N)``, summed over them.

    The sequences run side by side, longest first, in batches whose forward variables fit in ``_BATCH_BYTES``:
    one numpy operation per tick covers a whole batch (the sequences still running at a tick are a prefix of it).
    """
    order = np.argsort([-len(logb) for logb in logbs], kind="stable")
    size = max(1, _BATCH_BYTES // (8 * chain.end.size * len(logbs[order[0]])))
    groups = np.split(order, range(size, len(order), size))
    batches = [_batch_forward_backward(chain, logbs, ks, smooth) for ks in groups]
    total = sum(p.log_likelihood for p in batches)
    if not smooth:
        return _Posteriors(total)
    occupancy = [np.empty(0)] * len(logbs)
    for ks, p in zip(groups, batches, strict=True):
        for k, occ in zip(ks, p.occupancy, strict=True):
            occupancy[k] = occ
    return _Posteriors(
        total,
        occupancy=occupancy,
        starts=sum(p.starts for p in batches),
        transitions=sum(p.transitions for p in batches),
        durations=sum(p.durations for p in batches),
    )


def _batch_forward_backward(chain: _Chain, logbs: Sequence[np.ndarray], ks: np.ndarray, smooth: bool) -> _Posteriors:
    """:func:`_forward_backward` of the sequences ``logbs[k]``, ``k in ks`` (longest first), run side by side.

    Forward (seed 003 eq. 8 on the full observation): ``alpha_t(i, u)`` normalised to sum 1 each tick by the
    scale ``c_t``. Backward: ``beta_t`` scaled by the same ``c_{t+1}``, so ``alpha_t beta_t`` is the
    posterior. Both are kept divided / multiplied by the survival ``S(i, u)``: ``alpha~ = alpha / S`` and
    ``gamma = beta S``. Since ``S(u) cont(u) = S(u + 1)`` and ``S(u) end(u) = p(u)``, a tick then moves the
    elapsed-time axis by one and scales each state by one factor (no per-entry ``cont``), ``alpha_t beta_t =
    alpha~_t gamma_t``, and segment ends weigh by ``p``. Every quantity carries a leading sequence axis ``k``; a
    sequence's ticks past its end are padding (zero in ``alpha``).
    """
    lengths = np.array([len(logbs[k]) for k in ks])
    K, T, (n, D) = len(ks), int(lengths[0]), chain.end.shape
    running = (lengths[None, :] > np.arange(T + 1)[:, None]).sum(axis=1)  # sequences still running at tick t
    shift, b = np.zeros((T, K)), np.ones((T, K, n))
    for j, k in enumerate(ks):
        shift[: lengths[j], j] = logbs[k].max(axis=1)
        b[: lengths[j], j] = np.exp(np.maximum(logbs[k] - shift[: lengths[j], j, None], _LOG_EMISSION_FLOOR))
    A, pmf, S = chain.transition, chain.pmf, chain.survival
    S_next = np.pad(S[:, 1:], ((0, 0), (0, 1)))  # S(u + 1), 0 past t_max
    alpha = np.empty((T, K, n, D))  # alpha~
    ends = np.zeros((T, K, n))  # P(a segment of i ends at t | z_1..t)
    scale = np.ones((T, K))
    enter = np.tile(chain.initial, (K, 1))  # pred_t(i, 1): mass entering i at t
    stay = np.zeros((K, n))  # sum_{u >= 2} pred_t(i, u): mass continuing in i at t
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero scale is reported after the loop
        for t in range(T):
            m = running[t]
            c = np.einsum("ki,ki->k", enter[:m] + stay[:m], b[t, :m], out=scale[t, :m])
            f = b[t, :m] / c[:, None]
            a = alpha[t, :m]
            if t:
                np.multiply(alpha[t - 1, :m, :, :-1], f[:, :, None], out=a[:, :, 1:])
            else:
                a[:, :, 1:] = 0.0
            a[:, :, 0] = enter[:m] * f / S[:, 0]
            np.einsum("kiu,iu->ki", a, pmf, out=ends[t, :m])
            np.einsum("kiu,iu->ki", a, S_next, out=stay[:m])
            np.matmul(ends[t, :m], A, out=enter[:m])
    bad = ~(scale > 0.0)
    if bad.any():
        t = int(np.argmax(bad.any(axis=1)))
        raise ValueError(f"demos[{ks[np.argmax(bad[t])]}] is impossible under the model at tick {t} (zero likelihood)")
    final = ends[lengths - 1, np.arange(K)] * chain.final
    norm = final.sum(axis=1)
    if not np.all(norm > 0.0):
        j = np.argmin(norm > 0.0)
        raise ValueError(f"demos[{ks[j]}] cannot end at tick {lengths[j]} under the model (zero likelihood)")
    log_likelihood = float(np.log(scale).sum() + shift.sum() + np.log(norm).sum())
    if not smooth:
        return _Posteriors(log_likelihood)

    for j in range(K):
        alpha[lengths[j] :, j] = 0.0  # padding, so that sums over all ticks can include it
    b_scaled = np.minimum(b / scale[:, :, None], 1e100)
    # start[t, j] = b_{t+1}(j) beta_{t+1}(j, 1) / c_{t+1}: value of starting j at t + 1 (0 at the last tick);
    # leave[t, i] = sum_j a_ij start[t, j]: value of ending a segment of i at t (end weight at the last tick).
    # Emissions are divided by the forward scale c_{t+1}, so the entries the forward pass supports are O(1). With
    # very peaked emissions c_{t+1} reaches 1e-300 and states the forward pass cannot reach get b / c ~ 1e300:
    # the textbook recursion overflowed on 10 x 1500-tick 19-D demos with 1 % noise. Those entries are clipped
    # (they only meet alpha ~ 1 / (b / c) in any posterior), gamma_t is renormalised to max 1 every tick (the
    # division by its peak is folded into the next tick's emission factor g) and each posterior of tick t is divided
    # by z_t = sum alpha_t beta_t taken before that renormalisation (z = 1 at a sequence's last tick).
    last_leave = chain.final / norm[:, None]
    gamma, work = np.empty((K, n, D)), np.empty((K, n, D))
    peak = np.ones(K)
    occupancy, start, leave = np.zeros((T, K, n)), np.zeros((T, K, n)), np.zeros((T, K, n))
    z = np.ones((T, K))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # a lost sequence is reported after the loop
        for t in range(T - 1, -1, -1):
            m, c = running[t], running[t + 1]  # running at t; of those, continuing at t + 1 (the rest end at t)
            gt = work[:m]
            if c:
                g = b_scaled[t + 1, :c] / peak[:c, None]
                np.multiply(gamma[:c, :, 0], g / S[:, 0], out=start[t, :c])
                np.matmul(start[t, :c], A.T, out=leave[t, :c])
                np.multiply(gamma[:c, :, 1:], g[:, :, None], out=gt[:c, :, :-1])
                gt[:c, :, -1] = 0.0
            if c < m:
                leave[t, c:m] = last_leave[c:m]
                gt[c:] = 0.0
            gt += pmf * leave[t, :m, :, None]
            occ = np.einsum("kiu,kiu->ki", alpha[t, :m], gt, out=occupancy[t, :m])
            if c:
                z[t, :c] = occ[:c].sum(axis=1)
                peak[:c] = gt[:c].max(axis=(1, 2))
            peak[c:m] = 1.0
            gamma, work = work, gamma
    bad = ~(np.isfinite(z) & (z > 0.0))
    if bad.any():
        t = T - 1 - int(np.argmax(bad.any(axis=1)[::-1]))
        raise ValueError(f"demos[{ks[np.argmax(bad[t])]}]: backward pass lost all probability at tick {t}")
    occupancy /= z[:, :, None]
    return _Posteriors(
        log_likelihood,
        occupancy=[occupancy[: lengths[j], j] for j in range(K)],
        starts=occupancy[0].sum(axis=0),
        transitions=A * np.einsum("tki,tkj->ij", ends, start / z[:, :, None]),
        durations=pmf * np.einsum("tkiu,tki->iu", alpha, leave / z[:, :, None]),
    )


# ------------------------------------------------------------------------------------------------------------
# Learning
# ------------------------------------------------------------------------------------------------------------


def _check_demos(demos: Sequence[np.ndarray], n_states: int) -> list[np.ndarray]:
    if isinstance(demos, np.ndarray) and demos.ndim == 2:
        demos = [demos]
    out = []
    for k, Z in enumerate(demos):
        Z = np.asarray(Z, dtype=float)
        if Z.ndim != 2 or (out and Z.shape[1] != out[0].shape[1]):
            raise ValueError(f"demos[{k}] must be (T_k, d) with the same d as demos[0], got {Z.shape}")
        if not np.all(np.isfinite(Z)):
            raise ValueError(f"demos[{k}] contains NaN or inf")
        if len(Z) < n_states:
            raise ValueError(f"demos[{k}] has {len(Z)} ticks, fewer than n_states = {n_states}")
        out.append(Z)
    if not out:
        raise ValueError("need at least one demonstration")
    return out


def _weighted_gaussians(
    Z: np.ndarray, weights: np.ndarray, reg: np.ndarray, old: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted means ``(N, d)`` and covariances ``(N, d, d)`` (+ ``diag(reg)``) of ``Z (n, d)``.

    ``weights (n, N)`` are the state occupancies of the rows.
    A state with (almost) no weight keeps its ``old`` parameters.
    """
    mass = weights.sum(axis=0)
    n, d = len(mass), Z.shape[1]
    means, covs = np.empty((n, d)), np.empty((n, d, d))
    for i in range(n):
        if mass[i] < 1e-8:
            means[i], covs[i] = old[0][i], old[1][i]
            continue
        means[i] = weights[:, i] @ Z / mass[i]
        dev = Z - means[i]
        covs[i] = (weights[:, i, None] * dev).T @ dev / mass[i] + np.diag(reg)
    return means, covs


def _duration_moments(
    counts: np.ndarray, min_var: float, old: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and variance (>= ``min_var``) of segment lengths ``1..t_max`` with counts ``(N, t_max)``."""
    d = np.arange(1, counts.shape[1] + 1, dtype=float)
    mass = counts.sum(axis=1)
    ok = mass > 1e-8
    safe = np.where(ok, mass, 1.0)
    mean = counts @ d / safe
    var = counts @ d**2 / safe - mean**2
    return np.where(ok, mean, old[0]), np.where(ok, np.maximum(var, min_var), old[1])


def _allowed_transitions(n_states: int, topology: str) -> np.ndarray:
    if topology == "left-to-right":
        return np.eye(n_states, k=1, dtype=bool)
    return ~np.eye(n_states, dtype=bool)


def _initial_labels(demos: list[np.ndarray], n_states: int, init: str, random_state: int | None) -> list[np.ndarray]:
    """Per-demo state labels: equal time segments, or k-means on standardised data ordered by mean phase."""
    if init == "time":
        return [np.minimum(np.arange(len(Z)) * n_states // len(Z), n_states - 1) for Z in demos]
    X = np.concatenate(demos)
    std = X.std(axis=0)
    km = KMeans(n_clusters=n_states, n_init=4, random_state=random_state)
    raw = km.fit_predict((X - X.mean(axis=0)) / np.where(std > 0, std, 1.0))
    phase = np.concatenate([np.linspace(0.0, 1.0, len(Z)) for Z in demos])
    order = np.argsort([phase[raw == i].mean() if np.any(raw == i) else 2.0 for i in range(n_states)])
    rank = np.empty(n_states, dtype=int)
    rank[order] = np.arange(n_states)
    return np.split(rank[raw], np.cumsum([len(Z) for Z in demos])[:-1])


def _runs(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Run-length encoding of a label sequence: ``(states, lengths)`` of its maximal constant runs."""
    first = np.flatnonzero(np.r_[True, labels[1:] != labels[:-1]])
    return labels[first], np.diff(np.r_[first, len(labels)])


def _initial_model(
    demos: list[np.ndarray],
    labels: list[np.ndarray],
    allowed: np.ndarray,
    topology: str,
    t_max: int,
    reg: np.ndarray,
    min_duration_var: float,
    index_sets: tuple[Sequence[int], Sequence[int], Sequence[int]],
) -> HiddenSemiMarkovModel:
    """Parameters from hard labels: Gaussians per label, durations and transitions from the label runs.

    The duration variance starts broad (at least ``(mean / 4)^2``) so that the first E-step can move
    boundaries.
    """
    n = len(allowed)
    X, lab = np.concatenate(demos), np.concatenate(labels)
    pooled = (np.tile(X.mean(axis=0), (n, 1)), np.tile(np.atleast_2d(np.cov(X.T)) + np.diag(reg), (n, 1, 1)))
    means, covs = _weighted_gaussians(X, np.eye(n)[lab], reg, pooled)
    runs = [_runs(L) for L in labels]
    run_states = np.concatenate([s for s, _ in runs])
    run_lengths = np.concatenate([d for _, d in runs]).astype(float)
    dur_mean, dur_var = np.empty(n), np.empty(n)
    for i in range(n):
        lens = run_lengths[run_states == i]
        dur_mean[i] = lens.mean() if len(lens) else t_max / 4.0
        dur_var[i] = max(lens.var() if len(lens) else 0.0, (dur_mean[i] / 4.0) ** 2, min_duration_var)
    counts = np.zeros((n, n))
    for s, _ in runs:
        np.add.at(counts, (s[:-1], s[1:]), 1.0)
    transition = _normalise_transitions(counts, allowed)
    if topology == "left-to-right":
        initial = np.eye(n)[0]
    else:
        initial = np.bincount([s[0] for s, _ in runs], minlength=n) + _TRANSITION_PSEUDOCOUNT
        initial = initial / initial.sum()
    return HiddenSemiMarkovModel(initial, transition, means, covs, dur_mean, dur_var, t_max, *index_sets)


def _normalise_transitions(counts: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """Rows of ``counts`` on ``allowed`` entries (+ a pseudocount), normalised; all-forbidden rows stay 0."""
    c = np.where(allowed, counts + _TRANSITION_PSEUDOCOUNT, 0.0)
    rows = c.sum(axis=1, keepdims=True)
    return np.divide(c, rows, out=np.zeros_like(c), where=rows > 0)


def fit_hsmm(
    demos: Sequence[np.ndarray],
    n_states: int,
    pose_idx: Sequence[int],
    twist_idx: Sequence[int] = (),
    force_idx: Sequence[int] = (),
    *,
    topology: str = "left-to-right",
    init: str | None = None,
    gamma: float = 2.0,
    max_iter: int = 100,
    tol: float = 1e-4,
    reg_covar: float = 1e-3,
    min_duration_var: float = 1.0,
    random_state: int | None = 0,
) -> HiddenSemiMarkovModel:
    """Fit an HSMM to several non-aligned demonstrations by EM (seed 003 sec. III-A, eqs. 1-5).

    Args:
        demos: ``D`` observation sequences ``(T_k, d)``, lengths may differ; one tick per row.
        n_states: ``N``.
        pose_idx, twist_idx, force_idx: column roles (see :class:`HiddenSemiMarkovModel`).
        topology: ``"left-to-right"`` (chain ``0 -> 1 -> ... -> N-1``, start in 0, end in N-1) or ``"full"``.
        init: ``"time"`` (equal time segments per demo; default for left-to-right) or ``"kmeans"``
            (default for full; clusters ordered by mean phase).
        gamma: ``t_max = ceil(gamma * ceil(T_max / N))`` with ``T_max`` the longest demo (eq. 3).
        max_iter, tol: EM stops when the log-likelihood gains less than ``tol`` nats per tick.
        reg_covar: added to each covariance diagonal, relative to the column's variance over all demos.
        min_duration_var: floor of ``sigma_i^D`` (ticks^2).
        random_state: seed of k-means.

    Returns:
        The fitted model (a ``RuntimeWarning`` is issued when EM did not converge in ``max_iter`` iterations).
    """
    if int(n_states) != n_states or n_states < 1:
        raise ValueError(f"n_states must be a positive integer, got {n_states}")
    if topology not in TOPOLOGIES:
        raise ValueError(f"topology must be one of {TOPOLOGIES}, got {topology!r}")
    init = init or ("time" if topology == "left-to-right" else "kmeans")
    if init not in INITS:
        raise ValueError(f"init must be one of {INITS}, got {init!r}")
    if not gamma >= 1.0 or max_iter < 1 or not tol > 0 or not reg_covar > 0 or not min_duration_var > 0:
        raise ValueError("need gamma >= 1, max_iter >= 1, tol > 0, reg_covar > 0, min_duration_var > 0")
    n_states = int(n_states)
    demos = _check_demos(demos, n_states)
    X = np.concatenate(demos)
    reg = reg_covar * np.maximum(X.var(axis=0), 1e-12)
    t_max = int(np.ceil(gamma * np.ceil(max(len(Z) for Z in demos) / n_states)))
    allowed = _allowed_transitions(n_states, topology)
    labels = _initial_labels(demos, n_states, init, random_state)
    index_sets = (pose_idx, twist_idx, force_idx)
    model = _initial_model(demos, labels, allowed, topology, t_max, reg, min_duration_var, index_sets)

    previous = -np.inf
    for _ in range(max_iter):
        chain = _Chain.of(model)
        density = _GaussianLogDensity(model.means, model.covariances)
        post = _forward_backward(chain, [density.batch(Z) for Z in demos])
        total = post.log_likelihood
        initial = model.initial if topology == "left-to-right" else post.starts / post.starts.sum()
        transition = _normalise_transitions(post.transitions, allowed)
        means, covs = _weighted_gaussians(X, np.concatenate(post.occupancy), reg, (model.means, model.covariances))
        dur = _duration_moments(post.durations, min_duration_var, (model.duration_means, model.duration_vars))
        model = HiddenSemiMarkovModel(initial, transition, means, covs, *dur, t_max, *index_sets)
        if total - previous < tol * len(X):
            break
        previous = total
    else:
        warnings.warn(f"HSMM EM did not converge in {max_iter} iterations", RuntimeWarning, stacklevel=2)
    return model


# ------------------------------------------------------------------------------------------------------------
# Online reproduction
# ------------------------------------------------------------------------------------------------------------


class HSMMForwardFilter:
    """Online state belief ``h_t = P(s_t | pose_1..t)`` from the pose columns only (seed 003 eqs. 6-8).

    ``reset()`` starts a reproduction; ``step(x_pose)`` consumes one tick's pose ``(len(pose_idx),)`` (the
    model's pose columns, in order) and returns ``h_t (N,)``, non-negative, summing to 1. The first step is
    eq. 6-7 (``pi_i Q_i(pose_1)``); later steps are eq. 8 on the elapsed-time chain (see the module
    docstring); terminal states are absorbing. A pose that every reachable state finds impossible (relative
    likelihood below ``exp(-700)``) is ignored for that tick: the belief then moves with the duration model
    alone.
    """

    def __init__(self, model: HiddenSemiMarkovModel) -> None:
        idx = list(model.pose_idx)
        self._density = _GaussianLogDensity(model.means[:, idx], model.covariances[:, idx][:, :, idx])
        self._dim = len(idx)
        chain = _Chain.of(model)
        term = model.terminal
        self._end = np.where(term[:, None], 0.0, chain.end)
        self._cont = np.where(term[:, None], 1.0, chain.cont)[:, :-1]
        self._stay = term.astype(float)
        self._transition = model.transition
        self._initial = model.initial
        self._belief = np.zeros((model.n_states, model.t_max))
        self._pred = np.zeros_like(self._belief)
        self.reset()

    def reset(self) -> None:
        """Forget the past: the next :meth:`step` is the first tick (eq. 6)."""
        self._pred[:] = 0.0
        self._pred[:, 0] = self._initial

    def step(self, x_pose: np.ndarray) -> np.ndarray:
        """Belief ``h_t (N,)`` after observing the pose ``x_pose (len(pose_idx),)`` of this tick."""
        x = np.asarray(x_pose, dtype=float)
        if x.shape != (self._dim,) or not np.isfinite(x).all():
            raise ValueError(f"x_pose must be a finite ({self._dim},) vector, got shape {x.shape}")
        logq = self._density.point(x)
        lik = np.exp(logq - logq.max())
        a = np.multiply(self._pred, lik[:, None], out=self._belief)
        total = a.sum()
        if total > 0.0:
            a /= total
        else:
            a[:] = self._pred
        pred = self._pred
        np.multiply(a[:, :-1], self._cont, out=pred[:, 1:])
        pred[:, 0] = 0.0
        pred[:, -1] += a[:, -1] * self._stay
        pred[:, 0] += np.einsum("iu,iu->i", a, self._end) @ self._transition
        return a.sum(axis=1)


class BeliefRegressor:
    """Desired twist and force as the belief-weighted GMR of the states (seed 003 eqs. 9-11).

    ``[twist*, force*] = sum_i h_i [mu_i^o + Sigma_i^op (Sigma_i^pp)^-1 (pose - mu_i^p)]``, ``o`` the output
    and ``p`` the pose columns: conditioned on the joint pose (see the module docstring). The per-state gains
    are cached by :meth:`policies.models.gmr.GaussianMixtureModel.conditional`.
    """

    def __init__(self, model: HiddenSemiMarkovModel) -> None:
        out = model.twist_idx + model.force_idx
        if not out:
            raise ValueError("the model has neither twist nor force columns to regress")
        self._cond: GaussianConditional = model.mixture.conditional(model.pose_idx, out)
        self._n_twist = len(model.twist_idx)
        self._n_states = model.n_states

    def regress(self, x_pose: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``twist (len(twist_idx),)``, ``force (len(force_idx),)`` at ``x_pose`` with belief ``h (N,)``."""
        h = np.asarray(h, dtype=float)
        if h.shape != (self._n_states,):
            raise ValueError(f"h must have shape ({self._n_states},), got {h.shape}")
        y = h @ self._cond.component_means(x_pose)
        return y[: self._n_twist], y[self._n_twist :]


def integrate_pose(
    x: np.ndarray, q: np.ndarray, xdot: np.ndarray, qdot: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """One tick of seed 003 eqs. 12-13: ``x' = x + dt xdot``, ``q' = exp(dt omega / 2) (x) q``.

    Args:
        x: ``(3,)`` position (m); q: ``(4,)`` unit quaternion (w-first, world frame). The paper integrates the
            measured position (eq. 12) and the previous commanded orientation (eq. 13): the caller chooses.
        xdot: ``(3,)`` linear velocity (m/s); qdot: ``(4,)`` quaternion derivative (1/s) from GMR, with
            ``omega = 2 vec(qdot (x) conj(q))`` the world-frame angular velocity (rad/s).
        dt: tick length ``tau`` (s).

    Returns:
        ``x' (3,)`` and unit ``q' (4,)``.
    """
    x, q = np.asarray(x, dtype=float), np.asarray(q, dtype=float)
    xdot, qdot = np.asarray(xdot, dtype=float), np.asarray(qdot, dtype=float)
    if x.shape != (3,) or xdot.shape != (3,) or q.shape != (4,) or qdot.shape != (4,):
        raise ValueError(f"need x, xdot (3,) and q, qdot (4,), got {x.shape}, {xdot.shape}, {q.shape}, {qdot.shape}")
    norm = float(np.linalg.norm(q))
    if not norm > 0.0 or not dt > 0.0:
        raise ValueError("q must be non-zero and dt positive")
    q = q / norm
    half_omega = quaternion.multiply(qdot, quaternion.conjugate(q))[1:]
    q_next = quaternion.multiply(quaternion.exp(dt * half_omega), q)
    return x + dt * xdot, q_next / np.linalg.norm(q_next)
