"""Tests for policies.models.hsmm on data drawn from known HSMMs (seed 003 eqs. 1-13)."""

import itertools

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment
from scipy.stats import multivariate_normal

import policies
from policies.models import hsmm, quaternion
from policies.models.hsmm import (
    BeliefRegressor,
    HiddenSemiMarkovModel,
    HSMMForwardFilter,
    fit_hsmm,
    integrate_pose,
)

POSE, TWIST, FORCE = (0, 1), (2, 3), (4,)


def _chain_model(pose_spacing: float = 1.0, pose_std: float = 0.3) -> HiddenSemiMarkovModel:
    """5-state left-to-right skill over ``[pose (2), twist (2), force (1)]``; contact in states 2-3."""
    n = 5
    mu = np.zeros((n, 5))
    mu[:, 0] = pose_spacing * np.arange(n)
    mu[:, 1] = [0.0, 1.0, 0.0, -1.0, 0.0]
    mu[:, 2:4] = [[0.5, 0.0], [0.2, 0.3], [-0.4, 0.1], [0.0, -0.6], [0.3, 0.3]]
    mu[:, 4] = [0.2, 0.5, 10.0, 12.0, 0.3]
    S = np.stack([np.diag([pose_std**2, pose_std**2, 0.04, 0.04, 1.0])] * n)
    S[:, 0, 2] = S[:, 2, 0] = 0.5 * pose_std * 0.2  # twist correlates with pose: GMR gain is non-zero
    return HiddenSemiMarkovModel(
        np.eye(n)[0],
        np.eye(n, k=1),
        mu,
        S,
        duration_means=np.array([40.0, 60.0, 30.0, 80.0, 50.0]),
        duration_vars=np.array([25.0, 36.0, 16.0, 64.0, 25.0]),
        t_max=200,
        pose_idx=POSE,
        twist_idx=TWIST,
        force_idx=FORCE,
    )


def _cyclic_model() -> HiddenSemiMarkovModel:
    """3 states with a full transition matrix and no terminal state."""
    mu = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 5.0], [0.0, 2.0, -5.0]])
    S = np.stack([np.diag([0.2, 0.2, 1.0])] * 3)
    A = np.array([[0.0, 0.8, 0.2], [0.2, 0.0, 0.8], [0.8, 0.2, 0.0]])
    return HiddenSemiMarkovModel(
        np.full(3, 1 / 3), A, mu, S, np.array([20.0, 35.0, 50.0]), np.array([9.0, 16.0, 25.0]), 120, (0, 1)
    )


def _runs(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    first = np.flatnonzero(np.r_[True, labels[1:] != labels[:-1]])
    return labels[first], np.diff(np.r_[first, len(labels)])


def _brute_force(model, Z, cols, censored_last):
    """Log-likelihood and ``P(s_t | Z)`` by enumerating every state path (tiny models only)."""
    n, D = model.n_states, model.t_max
    pmf = model.duration_probabilities
    survival = np.cumsum(pmf[:, ::-1], axis=1)[:, ::-1]
    B = np.array(
        [
            [
                multivariate_normal(model.means[i, cols], model.covariances[i][np.ix_(cols, cols)]).pdf(z)
                for i in range(n)
            ]
            for z in Z[:, cols]
        ]
    )
    final = model.terminal.astype(float) if model.terminal.any() else np.ones(n)
    total, post = 0.0, np.zeros((len(Z), n))
    for path in itertools.product(range(n), repeat=len(Z)):
        path = np.array(path)
        states, lengths = _runs(path)
        if np.any(lengths > D):
            continue
        p = model.initial[states[0]] * np.prod(B[np.arange(len(Z)), path])
        for k, (s, d) in enumerate(zip(states, lengths, strict=True)):
            if k < len(states) - 1:
                p *= pmf[s, d - 1] * model.transition[s, states[k + 1]]
            else:
                p *= survival[s, d - 1] if censored_last else pmf[s, d - 1] * final[s]
        total += p
        post[np.arange(len(Z)), path] += p
    return np.log(total), post / total


def _tiny_model(A, pi, rng):
    return HiddenSemiMarkovModel(
        pi,
        A,
        rng.standard_normal((3, 2)),
        np.stack([0.5 * np.eye(2)] * 3),
        [1.5, 2.0, 2.5],
        [1.0, 0.7, 2.0],
        3,
        [0],
    )


@pytest.mark.parametrize(
    "A, pi",
    [
        (np.array([[0, 0.7, 0.3], [0.4, 0, 0.6], [0.5, 0.5, 0]]), np.array([0.5, 0.3, 0.2])),
        (np.eye(3, k=1), np.eye(3)[0]),
    ],
)
def test_score_equals_brute_force_enumeration(A, pi):
    rng = np.random.default_rng(1)
    model = _tiny_model(A, pi, rng)
    Z = rng.standard_normal((6, 2))
    log_lik, _ = _brute_force(model, Z, [0, 1], censored_last=False)
    assert model.score([Z]) == pytest.approx(log_lik, abs=1e-10)


def test_forward_filter_equals_brute_force_filtering_posterior():
    rng = np.random.default_rng(2)
    model = _tiny_model(np.array([[0, 0.7, 0.3], [0.4, 0, 0.6], [0.5, 0.5, 0]]), np.array([0.5, 0.3, 0.2]), rng)
    Z = rng.standard_normal((6, 2))
    filt = HSMMForwardFilter(model)
    for t in range(1, len(Z) + 1):
        h = filt.step(Z[t - 1, :1])
        _, post = _brute_force(model, Z[:t], [0], censored_last=True)
        np.testing.assert_allclose(h, post[-1], atol=1e-12)


def test_em_recovers_state_means_and_durations_from_non_aligned_demos():
    true = _chain_model()
    rng = np.random.default_rng(0)
    samples = [true.sample(rng) for _ in range(10)]
    demos = [Z for Z, _ in samples]
    assert len({len(Z) for Z in demos}) > 1  # non-aligned, variable lengths
    model = fit_hsmm(demos, 5, POSE, TWIST, FORCE)

    np.testing.assert_allclose(model.means, true.means, atol=0.25)
    np.testing.assert_allclose(model.duration_means, true.duration_means, rtol=0.1)
    # EM finds the sampled segmentation itself: durations match the empirical segment lengths to ~1 tick.
    lengths = np.array([_runs(labels)[1] for _, labels in samples])
    np.testing.assert_allclose(model.duration_means, lengths.mean(axis=0), atol=1.0)
    np.testing.assert_allclose(model.duration_vars, lengths.var(axis=0), rtol=0.2, atol=2.0)
    assert model.t_max == 2 * int(np.ceil(max(len(Z) for Z in demos) / 5))
    np.testing.assert_array_equal(model.transition, np.eye(5, k=1))


def test_em_full_topology_recovers_transitions():
    true = _cyclic_model()
    rng = np.random.default_rng(0)
    demos, lengths, states = [], [], []
    for _ in range(3):
        Z, labels = true.sample(rng, 800)
        s, d = _runs(labels)
        demos.append(Z[: d[:-1].sum()])  # end on a segment boundary: EM assumes a complete last segment
        states.append(s[:-1])
        lengths.append(d[:-1])
    model = fit_hsmm(demos, 3, (0, 1), topology="full")
    _, perm = linear_sum_assignment(((true.means[:, None] - model.means[None]) ** 2).sum(-1))
    np.testing.assert_allclose(model.means[perm], true.means, atol=0.15)
    A = model.transition[np.ix_(perm, perm)]
    np.testing.assert_allclose(A, true.transition, atol=0.2)  # ~20 transitions per state were sampled
    counts = np.zeros((3, 3))
    for s in states:
        np.add.at(counts, (s[:-1], s[1:]), 1.0)
    np.testing.assert_allclose(A, counts / counts.sum(axis=1, keepdims=True), atol=0.02)  # the sampled ones
    s, d = np.concatenate(states), np.concatenate(lengths)
    empirical = [d[s == i].mean() for i in range(3)]
    np.testing.assert_allclose(model.duration_means[perm], empirical, atol=1.0)


@pytest.mark.parametrize("topology", ["left-to-right", "full"])
def test_em_batched_across_demos_equals_one_demo_at_a_time(monkeypatch, topology):
    """The E-step runs demos of different lengths side by side; alone (batches of one) it gives the same fit."""
    true = _chain_model() if topology == "left-to-right" else _cyclic_model()
    rng = np.random.default_rng(1)
    demos = [true.sample(rng, None if topology == "left-to-right" else 300)[0] for _ in range(4)]
    demos[1] = demos[1][:-7]  # lengths differ (the chain model's already do)
    fit = lambda: fit_hsmm(demos, true.n_states, true.pose_idx, topology=topology, max_iter=5)  # noqa: E731
    together = fit()
    monkeypatch.setattr(hsmm, "_BATCH_BYTES", 1)
    alone = fit()
    for key, value in together.to_arrays().items():
        np.testing.assert_allclose(value, alone.to_arrays()[key], rtol=1e-9, atol=1e-12, err_msg=key)
    assert together.score(demos) == pytest.approx(alone.score(demos), rel=1e-12)


def test_forward_belief_follows_true_state_on_held_out_sequence():
    # Overlapping poses (spacing 1, std 0.5 per axis): the duration model has to help.
    true = _chain_model(pose_spacing=1.0, pose_std=0.5)
    rng = np.random.default_rng(3)
    model = fit_hsmm([true.sample(rng)[0] for _ in range(6)], 5, POSE, TWIST, FORCE)
    Z, labels = true.sample(rng)
    filt = HSMMForwardFilter(model)
    H = np.array([filt.step(z[list(POSE)]) for z in Z])
    np.testing.assert_allclose(H.sum(axis=1), 1.0)
    states = zip(model.means, model.covariances, strict=True)
    pose_only = np.stack([multivariate_normal(m[:2], c[:2, :2]).logpdf(Z[:, :2]) for m, c in states], axis=1)
    assert (H.argmax(axis=1) == labels).mean() > 0.9
    assert (H.argmax(axis=1) == labels).mean() > (pose_only.argmax(axis=1) == labels).mean()


def test_ten_thousand_tick_sequence_has_finite_probabilities():
    true = _cyclic_model()
    Z, labels = true.sample(np.random.default_rng(4), 10_000)
    assert len(Z) == 10_000
    log_lik = true.score([Z[: _runs(labels)[1][:-1].sum()]])
    assert np.isfinite(log_lik) and log_lik < 0
    filt = HSMMForwardFilter(true)
    H = np.array([filt.step(z[:2]) for z in Z])
    assert np.all(np.isfinite(H)) and np.allclose(H.sum(axis=1), 1.0)
    assert (H.argmax(axis=1) == labels).mean() > 0.95


def test_filter_holds_terminal_state_after_the_demonstrated_duration():
    model = _chain_model()
    filt = HSMMForwardFilter(model)
    rest = model.means[-1, list(POSE)]
    for z in model.sample(np.random.default_rng(5))[0]:
        filt.step(z[list(POSE)])
    for _ in range(3 * model.t_max):  # much longer than any duration of the last state
        h = filt.step(rest)
    assert np.all(np.isfinite(h)) and h[-1] > 0.999


def test_filter_survives_an_impossible_pose():
    model = _chain_model()
    filt = HSMMForwardFilter(model)
    far = np.array([1e6, -1e6])
    # Tick 1 can only be state 0 (pi = e_0, eq. 6), whose likelihood underflows next to state 4's: the pose is
    # ignored and the prior kept.
    np.testing.assert_array_equal(filt.step(far), np.eye(5)[0])
    for _ in range(10):
        h = filt.step(model.means[0, list(POSE)])
    assert h[0] > 0.999
    h = filt.step(far)
    assert np.all(np.isfinite(h)) and h.sum() == pytest.approx(1.0)
    filt.reset()
    np.testing.assert_allclose(filt.step(model.means[3, list(POSE)]), np.eye(5)[0])


def test_belief_regression_is_the_weighted_per_state_conditional_mean():
    model = _chain_model()
    reg = BeliefRegressor(model)
    x = np.array([1.3, 0.4])
    out = list(TWIST + FORCE)
    cond = []
    for i in range(model.n_states):
        S = model.covariances[i]
        gain = S[np.ix_(out, POSE)] @ np.linalg.inv(S[np.ix_(POSE, POSE)])
        cond.append(model.means[i, out] + gain @ (x - model.means[i, list(POSE)]))
    cond = np.array(cond)
    assert np.abs(cond[:, 0] - model.means[:, 2]).max() > 0.01  # the gain matters at this pose
    for h in (np.eye(5)[2], np.array([0.1, 0.2, 0.3, 0.4, 0.0])):
        twist, force = reg.regress(x, h)
        np.testing.assert_allclose(np.r_[twist, force], h @ cond, atol=1e-12)
        assert twist.shape == (2,) and force.shape == (1,)


def test_integrate_pose_follows_constant_twist():
    omega, v, dt, n = np.array([0.0, 0.0, 0.5]), np.array([0.1, -0.2, 0.3]), 0.01, 200
    x, q = np.zeros(3), np.array([np.cos(0.3), np.sin(0.3), 0.0, 0.0])  # start rotated about x
    q0 = q.copy()
    for _ in range(n):
        qdot = 0.5 * quaternion.multiply(np.r_[0.0, omega], q)  # world-frame angular velocity
        x, q = integrate_pose(x, q, v, qdot, dt)
    angle = 0.5 * n * dt * 0.5
    expected = quaternion.multiply(np.array([np.cos(angle), 0.0, 0.0, np.sin(angle)]), q0)
    np.testing.assert_allclose(x, n * dt * v, atol=1e-12)
    np.testing.assert_allclose(q, expected, atol=1e-9)
    assert np.linalg.norm(q) == pytest.approx(1.0)


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(6)
    model = fit_hsmm([_chain_model().sample(rng)[0] for _ in range(3)], 5, POSE, TWIST, FORCE)
    loaded = policies.load(policies.save(model, tmp_path / "hsmm"))
    assert isinstance(loaded, HiddenSemiMarkovModel)
    for key, value in model.to_arrays().items():
        np.testing.assert_array_equal(loaded.to_arrays()[key], value)
    Z = _chain_model().sample(rng)[0]
    f1, f2 = HSMMForwardFilter(model), HSMMForwardFilter(loaded)
    r1, r2 = BeliefRegressor(model), BeliefRegressor(loaded)
    for z in Z[:50]:
        p = z[list(POSE)]
        h1, h2 = f1.step(p), f2.step(p)
        np.testing.assert_array_equal(h1, h2)
        np.testing.assert_array_equal(np.r_[r1.regress(p, h1)], np.r_[r2.regress(p, h2)])


def test_inputs_are_validated():
    model = _chain_model()
    args = model.to_arrays()
    with pytest.raises(ValueError, match="zero diagonal"):
        HiddenSemiMarkovModel.from_arrays({**args, "transition": np.eye(5)})
    with pytest.raises(ValueError, match="overlap"):
        HiddenSemiMarkovModel.from_arrays({**args, "force_idx": np.array([0])})
    with pytest.raises(ValueError, match="x_pose"):
        HSMMForwardFilter(model).step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        fit_hsmm([np.full((50, 5), np.nan)], 5, POSE)
    with pytest.raises(ValueError, match="topology"):
        fit_hsmm([np.zeros((50, 5))], 5, POSE, topology="ergodic")
    with pytest.raises(ValueError, match="h must"):
        BeliefRegressor(model).regress(np.zeros(2), np.ones(3) / 3)
