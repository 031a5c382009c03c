"""Tests for policies.models.contact_stiffness on forces from known Exp + Gaussian mixtures (seed 003 eqs. 15-20)."""

import numpy as np
import pytest

import policies
from policies.models.contact_stiffness import ContactMixture, ContactStiffness

RATE = np.array([2.0, 0.5, 1.0])  # 1/N
MEAN = np.array([8.0, 15.0, 6.0])  # N
STD = np.array([1.5, 3.0, 1.0])  # N
PRIOR = np.array([0.3, 0.5, 0.2])


def _forces(n: int, rng: np.random.Generator) -> np.ndarray:
    """Signed readings whose absolute values follow the mixture of eq. 17."""
    contact = rng.random((n, 3)) < PRIOR
    magnitude = np.where(contact, rng.normal(MEAN, STD, (n, 3)), rng.exponential(1.0 / RATE, (n, 3)))
    return magnitude * rng.choice([-1.0, 1.0], (n, 3))


@pytest.fixture(scope="module")
def mixture() -> ContactMixture:
    rng = np.random.default_rng(0)
    demos = [_forces(int(n), rng) for n in rng.integers(1000, 1500, 10)]  # 10 demos of different lengths
    return ContactMixture.fit(demos)


def test_em_recovers_mixture_parameters(mixture):
    np.testing.assert_allclose(mixture.rate, RATE, rtol=0.05)
    np.testing.assert_allclose(mixture.mean, MEAN, rtol=0.02)
    np.testing.assert_allclose(mixture.std, STD, rtol=0.05)
    np.testing.assert_allclose(mixture.prior, PRIOR, atol=0.02)


def test_contact_probability_increases_from_free_to_contact(mixture):
    grid = np.linspace(0.0, 1.0, 201)[:, None] * mixture.mean  # exponential mode (0) to Gaussian mean
    p = mixture.contact_probability(grid)
    assert np.all(np.diff(p, axis=0) > 0)
    assert np.all(p[0] < 1e-3) and np.all(p[-1] > 0.9)
    # Beyond the Gaussian mean it never drops (eq. 18 would: see the module docstring).
    far = np.linspace(1.0, 10.0, 50)[:, None] * mixture.mean
    assert np.all(np.diff(mixture.contact_probability(far), axis=0) >= 0)
    np.testing.assert_array_equal(mixture.contact_probability(-grid), p)  # |F|


def test_stiffness_is_low_in_contact_and_high_in_free_motion(mixture):
    # Four HSMM states: free, contact on axis 0, contact on axes 0 and 1, free again.
    state_forces = np.array([[0.1, 0.3, 0.2], [-8.5, 0.5, 0.1], [7.5, -14.0, 0.4], [0.2, 0.1, 0.0]])
    k_min, k_max = np.array([0.0, 10.0, 0.0]), np.array([2000.0, 2000.0, 200.0])
    stiff = ContactStiffness.from_state_forces(mixture, state_forces, k_min, k_max)
    band = 0.02 * (k_max - k_min)
    assert np.all(np.abs(stiff.stiffness(np.eye(4)[0]) - k_max) < band)
    assert np.all(np.abs(stiff.stiffness(np.eye(4)[3]) - k_max) < band)
    k1 = stiff.stiffness(np.eye(4)[1])
    assert abs(k1[0] - k_min[0]) < band[0] and np.all(np.abs(k1[1:] - k_max[1:]) < band[1:])
    k2 = stiff.stiffness(np.eye(4)[2])
    assert np.all(np.abs(k2[:2] - k_min[:2]) < band[:2]) and abs(k2[2] - k_max[2]) < band[2]
    half = stiff.stiffness(np.array([0.5, 0.5, 0.0, 0.0]))  # linear in the belief (eq. 20)
    np.testing.assert_allclose(half, 0.5 * (stiff.stiffness(np.eye(4)[0]) + k1))


def test_save_load_round_trip(mixture, tmp_path):
    loaded = policies.load(policies.save(mixture, tmp_path / "mix"))
    assert isinstance(loaded, ContactMixture)
    F = np.linspace(0, 30, 31)[:, None] * np.ones(3)
    np.testing.assert_array_equal(loaded.contact_probability(F), mixture.contact_probability(F))
    stiff = ContactStiffness.from_state_forces(mixture, np.array([[0.0, 0.0, 0.0], [9.0, 15.0, 6.0]]), 0.0, 2000.0)
    back = policies.load(policies.save(stiff, tmp_path / "stiff"))
    h = np.array([0.3, 0.7])
    np.testing.assert_array_equal(back.stiffness(h), stiff.stiffness(h))


def test_inputs_are_validated(mixture):
    with pytest.raises(ValueError, match="NaN"):
        ContactMixture.fit(np.array([[1.0], [np.nan], [2.0], [3.0]]))
    with pytest.raises(ValueError, match="non-constant"):
        ContactMixture.fit(np.ones((10, 2)))
    with pytest.raises(ValueError, match="last dimension"):
        mixture.contact_probability(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="k_min"):
        ContactStiffness(np.zeros((2, 3)), 10.0, 5.0)
    with pytest.raises(ValueError, match="h must"):
        ContactStiffness(np.zeros((2, 3)), 0.0, 5.0).stiffness(np.ones(3) / 3)
