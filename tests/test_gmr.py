"""Tests for policies.models.gmr: GMR vs analytic Gaussian conditioning, BIC model selection, sampling, saving."""

import warnings

import numpy as np
import pytest

import policies
from policies.models.gmr import GaussianMixtureModel, fit_gmm, gmr_from_weights

RNG = np.random.default_rng(0)


def _random_spd(d: int, rng: np.random.Generator) -> np.ndarray:
    A = rng.standard_normal((d, d))
    return A @ A.T + 0.5 * np.eye(d)


def _analytic(mu, S, x, i, o):
    S_ii, S_oi, S_oo = S[np.ix_(i, i)], S[np.ix_(o, i)], S[np.ix_(o, o)]
    G = S_oi @ np.linalg.inv(S_ii)
    return mu[o] + (x - mu[i]) @ G.T, S_oo - G @ S_oi.T


def test_single_component_equals_analytic_conditioning():
    d = 5
    mu, S = RNG.standard_normal(d), _random_spd(d, RNG)
    gmm = GaussianMixtureModel.from_params(np.ones(1), mu[None], S[None])
    i, o = [4, 0], [2, 1, 3]
    X = RNG.standard_normal((7, 2))
    mean, cov = gmm.condition(X, i, o)
    ref_mean, ref_cov = _analytic(mu, S, X, i, o)
    assert mean.shape == (7, 3) and cov.shape == (7, 3, 3)
    np.testing.assert_allclose(mean, ref_mean, atol=1e-10)
    np.testing.assert_allclose(cov, np.broadcast_to(ref_cov, (7, 3, 3)), atol=1e-10)
    m1, c1 = gmm.condition(X[3], i, o)
    assert m1.shape == (3,) and c1.shape == (3, 3)
    np.testing.assert_allclose(m1, ref_mean[3], atol=1e-10)
    np.testing.assert_allclose(c1, ref_cov, atol=1e-10)


def test_two_components_total_covariance_and_responsibilities():
    """Two 2-D components with independent coordinates: the answer is known in closed form."""
    means = np.array([[0.0, -1.0], [0.0, 3.0]])
    covs = np.array([np.diag([1.0, 0.25]), np.diag([1.0, 0.25])])
    gmm = GaussianMixtureModel.from_params(np.array([0.3, 0.7]), means, covs)
    cond = gmm.conditional([0], [1])
    h = cond.responsibilities(np.array([0.0]))
    np.testing.assert_allclose(h, [0.3, 0.7])  # input carries no information: h = priors
    mean, cov = gmm.condition(np.array([0.0]), [0], [1])
    np.testing.assert_allclose(mean, [0.3 * -1 + 0.7 * 3])
    np.testing.assert_allclose(cov, [[0.25 + 0.3 * 0.7 * 4.0**2]])  # law of total variance
    # external weights (HSMM-style, seed 003 eqs. 9-11)
    m_ext, c_ext = cond.mean_and_covariance(np.array([0.0]), h=np.array([1.0, 0.0]))
    np.testing.assert_allclose(m_ext, [-1.0])
    np.testing.assert_allclose(c_ext, [[0.25]])
    m_b, _ = gmr_from_weights(
        np.array([[0.5, 0.5]]), cond.component_means(np.zeros((1, 1))), cond.component_covariances
    )
    np.testing.assert_allclose(m_b, [[1.0]])


def test_bic_picks_true_k():
    centres = np.array([[0.0, 0.0], [8.0, 0.0], [0.0, 8.0]])
    X = np.concatenate([c + 0.7 * RNG.standard_normal((150, 2)) for c in centres])
    gmm = fit_gmm(X, k_range=range(1, 7))
    assert gmm.n_components == 3
    found = gmm.means[np.argsort(gmm.means[:, 0] + 2 * gmm.means[:, 1])]
    np.testing.assert_allclose(found, centres, atol=0.3)
    np.testing.assert_allclose(gmm.bic(X), -2 * gmm.log_likelihood(X) + 17 * np.log(450))


def test_fit_on_aligned_phase_force_data_regresses_the_profile():
    """Seed 000 polishing: alpha = i/N repeats exactly over 5 aligned demos; F in N on a different scale."""
    alpha = np.tile(np.linspace(0.0, 1.0, 1000), 5)
    F = 10 + 3 * np.sin(6 * alpha) + 0.3 * RNG.standard_normal(alpha.size)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # sklearn ConvergenceWarning would fail the test
        gmm = fit_gmm(np.stack([alpha, F], axis=1))
    a = np.linspace(0.05, 0.95, 50)
    mean, cov = gmm.condition(a[:, None], [0], [1])
    assert np.sqrt(np.mean((mean[:, 0] - (10 + 3 * np.sin(6 * a))) ** 2)) < 0.3
    assert np.all(np.sqrt(cov[:, 0, 0]) < 1.0) and np.all(np.sqrt(cov[:, 0, 0]) > 0.2)  # ~ the 0.3 N noise


def test_log_likelihood_matches_sklearn():
    from sklearn.mixture import GaussianMixture

    X = RNG.standard_normal((200, 3))
    gm = GaussianMixture(2, random_state=0).fit(X)
    gmm = GaussianMixtureModel.from_sklearn(gm)
    np.testing.assert_allclose(gmm.score_samples(X), gm.score_samples(X), atol=1e-9)
    np.testing.assert_allclose(gmm.bic(X), gm.bic(X), rtol=1e-10)


def test_conditional_samples_have_conditional_moments():
    means = np.array([[0.0, 0.0, 0.0], [2.0, 1.0, -1.0]])
    covs = np.stack([_random_spd(3, RNG), _random_spd(3, RNG)])
    gmm = GaussianMixtureModel.from_params(np.array([0.4, 0.6]), means, covs)
    x = np.array([1.0])
    mean, cov = gmm.condition(x, [0], [1, 2])
    s = gmm.sample_conditional(x, [0], [1, 2], np.random.default_rng(1), n=40000)
    assert s.shape == (40000, 2)
    np.testing.assert_allclose(s.mean(axis=0), mean, atol=4 * np.sqrt(np.diag(cov).max() / 40000))
    np.testing.assert_allclose(np.cov(s.T), cov, rtol=0.05, atol=0.02)
    sb = gmm.sample_conditional(np.array([[1.0], [-1.0]]), [0], [1, 2], np.random.default_rng(2), n=3)
    assert sb.shape == (2, 3, 2)


def test_save_load_round_trip(tmp_path):
    X = np.concatenate([RNG.standard_normal((100, 3)), 5 + RNG.standard_normal((100, 3))])
    gmm = fit_gmm(X, k_range=[1, 2, 3])
    path = policies.save(gmm, tmp_path / "gmm")
    back = policies.load(path)
    assert isinstance(back, GaussianMixtureModel) and back.covariance_type == gmm.covariance_type
    for name in ("weights", "means", "covariances"):
        np.testing.assert_array_equal(getattr(back, name), getattr(gmm, name))
    np.testing.assert_allclose(back.condition(X[:5, :1], [0], [1, 2])[0], gmm.condition(X[:5, :1], [0], [1, 2])[0])


def test_diag_covariance_type_converts_to_full():
    X = RNG.standard_normal((300, 2)) * [1.0, 3.0]
    gmm = fit_gmm(X, k_range=[1], covariance_type="diag")
    assert gmm.covariances.shape == (1, 2, 2) and gmm.n_parameters() == 4
    np.testing.assert_allclose(gmm.covariances[0, 0, 1], 0.0)


@pytest.mark.parametrize(
    "call",
    [
        lambda: fit_gmm(np.array([[0.0, np.nan], [1.0, 2.0]])),
        lambda: fit_gmm(np.zeros(5)),
        lambda: fit_gmm(np.zeros((1, 2))),
        lambda: fit_gmm(np.zeros((5, 2)), k_range=[10]),
        lambda: GaussianMixtureModel.from_params(np.array([0.5, 0.4]), np.zeros((2, 2)), np.stack([np.eye(2)] * 2)),
        lambda: GaussianMixtureModel.from_params(np.ones(1), np.zeros((1, 2)), -np.eye(2)[None]),
        lambda: GaussianMixtureModel.from_params(np.ones(1), np.zeros((1, 2)), np.eye(3)[None]),
        lambda: GaussianMixtureModel.from_params(np.ones(1), np.zeros((1, 2)), np.eye(2)[None]).condition(
            np.zeros(2), [0], [1]
        ),
        lambda: GaussianMixtureModel.from_params(np.ones(1), np.zeros((1, 2)), np.eye(2)[None]).condition(
            np.zeros(1), [0], [0]
        ),
        lambda: GaussianMixtureModel.from_params(np.ones(1), np.zeros((1, 2)), np.eye(2)[None]).condition(
            np.zeros(1), [0], [2]
        ),
        lambda: GaussianMixtureModel.from_params(np.ones(1), np.zeros((1, 2)), np.eye(2)[None]).condition(
            np.array([np.nan]), [0], [1]
        ),
        lambda: (
            GaussianMixtureModel.from_params(np.ones(1), np.zeros((1, 2)), np.eye(2)[None])
            .conditional([0], [1])
            .mean_and_covariance(np.zeros(1), h=np.array([0.5, 0.5]))
        ),
    ],
)
def test_bad_input_raises(call):
    with pytest.raises(ValueError):
        call()
