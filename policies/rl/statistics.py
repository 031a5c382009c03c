"""Interval estimates for few-run RL comparisons, after Agarwal et al. [1]_: normalised scores, the interquartile
mean, stratified-bootstrap confidence intervals, the probability of improvement, performance profiles and learning-
curve bands. Pure numpy / scipy; no env.

Scores come as **strata**: ``{task: scores of its runs}`` (one score per seed; tasks may have different numbers of
runs). Every interval is a percentile bootstrap ([2]_, ch. 13; rliable's default): ``n_resamples`` resamples, each
drawing every task's runs with replacement *within that task* (a stratified bootstrap: a run never moves to another
task, and each task keeps its number of runs), and the interval is the ``(1 - c) / 2`` and ``(1 + c) / 2`` quantiles
of the statistic over the resamples, ``c`` the confidence level.

The resampling is :func:`scipy.stats.bootstrap` with one sample per task: it resamples each sample on its own,
which is the stratification. scipy refuses a sample of one observation; resampling one value with replacement only
ever gives that value, so such tasks are held fixed and enter every resample unchanged (exactly the stratified
bootstrap, not an approximation). When every task has one run there is nothing to resample and the interval is the
point estimate. rliable 1.2.0, the reference implementation, does not import here (docs/design.md).

Percentile intervals from few runs are too narrow: in tests/test_rl_statistics.py's experiment (3 tasks, normal
scores) the nominal 95 % intervals of the mean and IQM covered the true value in 92-93 % of 200 repetitions with
10 seeds per task and in 83 % with 3 seeds, so read a 3-seed interval as roughly an 80 % one.

Every function that resamples takes ``rng`` (a seed or a :class:`numpy.random.Generator`), so a report is
reproducible.

References:
    .. [1] Agarwal, R., Schwarzer, M., Castro, P. S., Courville, A., Bellemare, M. G. (2021). Deep Reinforcement
       Learning at the Edge of the Statistical Precipice. NeurIPS 34. arXiv:2108.13264.
    .. [2] Efron, B., Tibshirani, R. J. (1993). An Introduction to the Bootstrap. Chapman & Hall.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.stats import bootstrap, trim_mean

#: A seed or a generator for the resampling (``None``: fresh entropy, not reproducible).
Seed = int | np.random.Generator | None
#: ``{task: scores of its runs}``.
Strata = Mapping[str, ArrayLike]
#: A statistic of resampled strata: arrays of shape ``(*batch, n_task)`` in, shape ``(*batch,)`` out (a statistic
#: with ``k`` values per resample returns ``(k, *batch)``).
StratifiedStatistic = Callable[[Sequence[np.ndarray]], np.ndarray]

N_RESAMPLES = 10_000
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Estimate:
    """A point estimate and its confidence interval ``[low, high]`` (floats, or arrays of one shape)."""

    value: float | np.ndarray
    low: float | np.ndarray
    high: float | np.ndarray


@dataclass(frozen=True)
class Profile:
    """A performance profile: at each threshold ``taus[i]``, the fraction of runs above it and its interval."""

    taus: np.ndarray
    fraction: Estimate


def normalise(
    values: ArrayLike, scratch: float, teacher: float, higher_is_better: bool, rtol: float = 1e-9
) -> np.ndarray:
    """Scores of a metric on the scratch-to-teacher scale, oriented so that higher is better:

    .. math:: s = \\sigma \\, \\frac{m - m_\\text{scratch}}{|m_\\text{teacher} - m_\\text{scratch}|}, \\qquad
        \\sigma = +1 \\text{ if higher is better, else } -1.

    Scratch's level scores 0, one unit is the scratch-teacher gap, and a better metric always scores higher. When
    the teacher is better than scratch (the usual case) this is :math:`(m - m_s) / (m_t - m_s)`, the teacher scoring
    1 ([1]_, Sec. 3: scores normalised between a random and a reference agent); a teacher worse than scratch scores
    -1 rather than flipping the sign of every improvement.

    Raises:
        ValueError: the scale is undefined: ``teacher`` or ``scratch`` not finite, or
            :math:`|m_t - m_s| \\le` ``rtol`` :math:`\\cdot \\max(|m_s|, |m_t|)` (no gap to scale by).
    """
    if not (np.isfinite(scratch) and np.isfinite(teacher)):
        raise ValueError(f"cannot normalise: scratch {scratch} and teacher {teacher} must both be finite")
    gap = abs(teacher - scratch)
    if gap <= rtol * max(abs(scratch), abs(teacher)):
        raise ValueError(
            f"cannot normalise: the teacher ({teacher:g}) and scratch ({scratch:g}) coincide, so the "
            "scratch-teacher gap gives no scale"
        )
    sign = 1.0 if higher_is_better else -1.0
    return sign * (np.asarray(values, dtype=float) - scratch) / gap


def iqm(scores: ArrayLike, axis: int = -1) -> np.ndarray:
    """The interquartile mean ([1]_, Sec. 4.1): the mean of the middle 50 % of ``scores`` along ``axis``,
    :math:`\\frac{1}{n - 2k} \\sum_{i=k+1}^{n-k} x_{(i)}`, :math:`k = \\lfloor n / 4 \\rfloor` from each end (as
    rliable, through :func:`scipy.stats.trim_mean`; for :math:`n < 4` it is the mean)."""
    return trim_mean(np.asarray(scores, dtype=float), 0.25, axis=axis)


def _generator(rng: Seed) -> np.random.Generator:
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def _arrays(strata: Strata) -> list[np.ndarray]:
    """The strata as 1-D float arrays, checked: at least one task, at least one run each, finite scores."""
    if not strata:
        raise ValueError("no tasks: the strata are empty")
    out = []
    for task, scores in strata.items():
        a = np.asarray(scores, dtype=float)
        if a.ndim != 1 or a.size == 0:
            raise ValueError(f"task {task!r}: scores must be a non-empty 1-D array (one per run), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"task {task!r}: scores must be finite, got {a.tolist()}")
        out.append(a)
    return out


def stratified_bootstrap(
    strata: Sequence[np.ndarray],
    statistic: StratifiedStatistic,
    *,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
    rng: Seed = None,
) -> Estimate:
    """``statistic`` of ``strata`` and its percentile-bootstrap interval, resampling within each stratum (module
    docstring). Strata of one value are held fixed; with no stratum of two or more the interval is the point."""
    if n_resamples < 1 or not 0 < confidence < 1:
        raise ValueError(f"need n_resamples >= 1 and 0 < confidence < 1, got {n_resamples}, {confidence}")
    point = np.asarray(statistic(list(strata)), dtype=float)
    free = [i for i, a in enumerate(strata) if a.size > 1]
    if not free:
        return Estimate(_plain(point), _plain(point), _plain(point))

    def resampled(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        batch = samples[0].shape[:-1]
        full = [np.broadcast_to(a, (*batch, a.size)) for a in strata]
        for i, sample in zip(free, samples, strict=True):
            full[i] = sample
        return statistic(full)

    result = bootstrap(
        tuple(strata[i] for i in free),
        resampled,
        n_resamples=n_resamples,
        vectorized=True,
        confidence_level=confidence,
        method="percentile",
        batch=min(n_resamples, 1000),
        rng=_generator(rng),
    )
    ci = result.confidence_interval
    return Estimate(_plain(point), _plain(ci.low), _plain(ci.high))


def _plain(x: np.ndarray) -> float | np.ndarray:
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def aggregate(
    strata: Strata,
    statistic: str = "iqm",
    *,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
    rng: Seed = None,
) -> Estimate:
    """The IQM (``"iqm"``) or mean (``"mean"``) of every run's score pooled across runs x tasks ([1]_, Sec. 4.1:
    IQM over the :math:`\\sum_m N_m` scores) and its stratified-bootstrap interval."""
    reducers = {"iqm": iqm, "mean": lambda x: np.mean(x, axis=-1)}
    if statistic not in reducers:
        raise ValueError(f"statistic must be one of {list(reducers)}, got {statistic!r}")
    reduce = reducers[statistic]
    return stratified_bootstrap(
        _arrays(strata),
        lambda s: reduce(np.concatenate(s, axis=-1)),
        n_resamples=n_resamples,
        confidence=confidence,
        rng=rng,
    )


def _p_greater(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """:math:`\\frac{1}{NK} \\sum_{i,j} S(x_i, y_j)` over the last axes, :math:`S = 1[x > y] + \\frac12 1[x = y]`."""
    diff = x[..., :, None] - y[..., None, :]
    return np.mean((diff > 0) + 0.5 * (diff == 0), axis=(-2, -1))


def probability_of_improvement(
    x: Strata, y: Strata, *, n_resamples: int = N_RESAMPLES, confidence: float = CONFIDENCE, rng: Seed = None
) -> Estimate:
    """The probability that method X beats method Y on a task drawn at random ([1]_, Sec. 4.3):

    .. math:: P(X > Y) = \\frac{1}{M} \\sum_{m=1}^{M} \\frac{1}{N_m K_m} \\sum_{i=1}^{N_m} \\sum_{j=1}^{K_m}
        S(x_{m,i}, y_{m,j}), \\qquad S(a, b) = 1[a > b] + \\tfrac12 \\, 1[a = b],

    the Mann-Whitney U statistic of each task averaged over the M tasks (1 when X dominates, 1/2 for identical
    samples). The interval resamples X's and Y's runs within each task, independently.

    Raises:
        ValueError: ``x`` and ``y`` cover different tasks (pass the tasks both have), or as :func:`aggregate`.
    """
    if set(x) != set(y):
        raise ValueError(
            f"x and y must cover the same tasks; only in x: {sorted(set(x) - set(y))}, "
            f"only in y: {sorted(set(y) - set(x))}"
        )
    tasks = list(x)
    m = len(tasks)
    strata = _arrays({t: x[t] for t in tasks}) + _arrays({t: y[t] for t in tasks})

    def statistic(s: Sequence[np.ndarray]) -> np.ndarray:
        return np.mean([_p_greater(s[i], s[m + i]) for i in range(m)], axis=0)

    return stratified_bootstrap(strata, statistic, n_resamples=n_resamples, confidence=confidence, rng=rng)


def performance_profile(
    strata: Strata, taus: ArrayLike, *, n_resamples: int = N_RESAMPLES, confidence: float = CONFIDENCE, rng: Seed = None
) -> Profile:
    """The run-score distribution ([1]_, Sec. 4.2), each task weighted equally:

    .. math:: \\hat F(\\tau) = \\frac{1}{M} \\sum_{m=1}^{M} \\frac{1}{N_m} \\sum_{n=1}^{N_m} 1[x_{m,n} > \\tau],

    the fraction of runs scoring above each threshold in ``taus``, with stratified-bootstrap bands (the same
    resamples for every threshold)."""
    t = np.asarray(taus, dtype=float)
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)):
        raise ValueError(f"taus must be a non-empty 1-D array of finite thresholds, got {t.tolist()}")

    def statistic(s: Sequence[np.ndarray]) -> np.ndarray:
        per_task = [np.mean(a[..., None, :] > t[:, None], axis=-1) for a in s]  # (*batch, k) each
        return np.moveaxis(np.mean(per_task, axis=0), -1, 0)  # (k, *batch)

    fraction = stratified_bootstrap(_arrays(strata), statistic, n_resamples=n_resamples, confidence=confidence, rng=rng)
    return Profile(t, fraction)


def curve_band(
    values: ArrayLike, *, n_resamples: int = N_RESAMPLES, confidence: float = CONFIDENCE, rng: Seed = None
) -> Estimate:
    """A learning curve across seeds: ``values`` of shape (runs, curve points) -> per point the mean over the runs
    and its percentile-bootstrap interval (the runs resampled with replacement, one stratum). A NaN is a missing
    value and is left out of its point; a point with one finite value has that value as its interval, a point with
    none is NaN throughout."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 2 or v.size == 0:
        raise ValueError(f"values must be (runs, curve points) with at least one of each, got shape {v.shape}")
    gen = _generator(rng)
    mean, low, high = (np.full(v.shape[1], np.nan) for _ in range(3))
    for j, column in enumerate(v.T):
        finite = column[np.isfinite(column)]
        if finite.size:
            e = stratified_bootstrap(
                [finite], lambda s: np.mean(s[0], axis=-1), n_resamples=n_resamples, confidence=confidence, rng=gen
            )
            mean[j], low[j], high[j] = e.value, e.low, e.high
    return Estimate(mean, low, high)
