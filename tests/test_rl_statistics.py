"""policies.rl.statistics against closed forms and a synthetic coverage experiment (Agarwal et al. 2021)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from policies.rl import statistics as st


def test_iqm_is_the_mean_of_the_middle_half():
    assert st.iqm(np.arange(1, 9)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert st.iqm([-100, 1, 2, 3, 4, 5, 6, 100]) == pytest.approx(3.5)  # the outliers and 1, 6 trimmed
    assert st.iqm([1, 2, 10]) == pytest.approx(13 / 3)  # n < 4: nothing trimmed
    np.testing.assert_allclose(st.iqm([[1, 2, 3, 4], [0, 0, 8, 8]]), [2.5, 4.0])  # along the last axis


def test_normalise_puts_scratch_at_0_and_the_teacher_at_1_in_either_direction():
    np.testing.assert_allclose(st.normalise([30.0, 12.0, 21.0], 30.0, 12.0, higher_is_better=False), [0, 1, 0.5])
    np.testing.assert_allclose(st.normalise([0.2, 0.9, 0.55], 0.2, 0.9, higher_is_better=True), [0, 1, 0.5])
    # a teacher worse than scratch scores -1; an improvement over scratch still scores > 0
    np.testing.assert_allclose(st.normalise([2.0, 1.0], 1.0, 2.0, higher_is_better=False), [-1.0, 0.0])
    assert st.normalise(0.5, 1.0, 2.0, higher_is_better=False) > 0


@pytest.mark.parametrize("scratch, teacher", [(5.0, 5.0), (0.0, 0.0), (3.0, float("nan")), (float("inf"), 1.0)])
def test_normalise_refuses_an_undefined_scale(scratch, teacher):
    with pytest.raises(ValueError, match="cannot normalise"):
        st.normalise([1.0], scratch, teacher, higher_is_better=True)


@pytest.mark.parametrize("statistic", ["mean", "iqm"])
def test_stratified_intervals_cover_the_true_value_about_95_percent_of_the_time(statistic):
    # 3 tasks x 10 seeds, N(mu_task, 1) with mu symmetric about 0: the pooled mean and IQM of the population are 0
    rng = np.random.default_rng(7)
    mus = np.array([-1.0, 0.0, 1.0])
    hits = 0
    for _ in range(200):
        strata = {f"t{i}": rng.normal(mu, 1.0, size=10) for i, mu in enumerate(mus)}
        e = st.aggregate(strata, statistic, n_resamples=500, rng=rng)
        hits += e.low <= 0.0 <= e.high
        assert e.low <= e.value <= e.high
    assert 0.88 <= hits / 200 <= 0.99


def test_resampling_stays_within_each_task():
    # a one-run task is held fixed, never resampled into (or out of) another task
    e = st.aggregate({"a": [0.0, 0.0, 0.0, 0.0], "b": [1.0]}, "mean", n_resamples=300, rng=0)
    assert (e.value, e.low, e.high) == (0.2, 0.2, 0.2)
    # every resample keeps exactly one 10: the mean stays in [10 / 3, 12 / 3]
    e = st.aggregate({"a": [0.0, 1.0], "b": [10.0]}, "mean", n_resamples=300, rng=0)
    assert 10 / 3 - 1e-12 <= e.low < e.high <= 4 + 1e-12
    # one run per task: nothing to resample, the interval is the point
    e = st.aggregate({"a": [0.3], "b": [0.7]}, "iqm", rng=0)
    assert (e.value, e.low, e.high) == (0.5, 0.5, 0.5)


def test_the_same_seed_gives_the_same_interval():
    strata = {"a": [0.1, 0.4, 0.9], "b": [0.2, 0.3, 0.8]}
    first, again = (st.aggregate(strata, "iqm", n_resamples=400, rng=3) for _ in range(2))
    assert first == again
    assert st.aggregate(strata, "iqm", n_resamples=400, rng=4) != first


def test_probability_of_improvement_closed_forms():
    x, y = {"a": [5.0, 6.0, 7.0], "b": [2.0, 3.0]}, {"a": [1.0, 2.0], "b": [0.0, 1.0, 1.5]}
    e = st.probability_of_improvement(x, y, n_resamples=300, rng=0)
    assert (e.value, e.low, e.high) == (1.0, 1.0, 1.0)  # X dominates on every task
    assert st.probability_of_improvement(y, x, n_resamples=300, rng=0).value == 0.0
    same = st.probability_of_improvement(x, x, n_resamples=300, rng=0)
    assert same.value == 0.5 and same.low < 0.5 < same.high
    assert st.probability_of_improvement({"a": [1.0, 1.0]}, {"a": [1.0, 1.0]}, rng=0).value == 0.5  # ties count 1/2
    # X wins one task, loses the other: the task average
    assert st.probability_of_improvement({"a": [2.0], "b": [0.0]}, {"a": [1.0], "b": [1.0]}, rng=0).value == 0.5


def test_probability_of_improvement_is_mann_whitney_u_over_n_m_per_task():
    rng = np.random.default_rng(1)
    x, y = np.round(rng.normal(size=6), 1), np.round(rng.normal(size=4), 1)  # rounded: some ties
    u = mannwhitneyu(x, y).statistic
    e = st.probability_of_improvement({"a": x}, {"a": y}, n_resamples=500, rng=0)
    assert e.value == pytest.approx(u / (x.size * y.size))
    assert e.low <= e.value <= e.high


def test_performance_profile_is_the_task_averaged_fraction_above_tau():
    p = st.performance_profile(
        {"a": [1.0, 2.0, 3.0], "b": [5.0, 6.0]}, [0.0, 1.5, 2.5, 5.5, 7.0], n_resamples=300, rng=0
    )
    np.testing.assert_allclose(p.fraction.value, [1.0, (2 / 3 + 1) / 2, (1 / 3 + 1) / 2, 0.25, 0.0])
    assert np.all(np.diff(p.fraction.value) <= 0)
    assert np.all(p.fraction.low <= p.fraction.value) and np.all(p.fraction.value <= p.fraction.high)


def test_curve_band_per_point_across_seeds():
    nan = np.nan
    band = st.curve_band([[0.0, 1.0, nan, 0.2], [0.2, 1.5, nan, 0.4], [0.4, nan, nan, 0.6]], n_resamples=300, rng=0)
    np.testing.assert_allclose(band.value[[0, 1, 3]], [0.2, 1.25, 0.4])
    assert np.isnan([band.value[2], band.low[2], band.high[2]]).all()  # no finite value at that point
    keep = [0, 1, 3]
    assert np.all(band.low[keep] <= band.value[keep]) and np.all(band.value[keep] <= band.high[keep])
    one = st.curve_band([[0.7, 0.1]], rng=0)  # one seed: its values, no spread
    np.testing.assert_allclose([one.value, one.low, one.high], [[0.7, 0.1]] * 3)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: st.aggregate({}, "iqm"), "no tasks"),
        (lambda: st.aggregate({"a": []}, "iqm"), "'a'.*non-empty"),
        (lambda: st.aggregate({"a": [1.0, np.nan]}, "mean"), "'a'.*finite"),
        (lambda: st.aggregate({"a": [1.0, 2.0]}, "median"), "statistic must be"),
        (lambda: st.aggregate({"a": [1.0, 2.0]}, "mean", confidence=1.0), "confidence"),
        (lambda: st.aggregate({"a": [1.0, 2.0]}, "mean", n_resamples=0), "n_resamples"),
        (lambda: st.probability_of_improvement({"a": [1.0]}, {"b": [1.0]}), "same tasks"),
        (lambda: st.performance_profile({"a": [1.0]}, []), "taus"),
        (lambda: st.curve_band([1.0, 2.0]), r"\(runs, curve points\)"),
    ],
)
def test_degenerate_inputs_give_clear_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()
