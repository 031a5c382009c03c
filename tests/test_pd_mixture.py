"""Tests for policies.models.pd_mixture (seed 001): stiffness from variability, eq. 4 range, eq. 7, reproduction."""

import numpy as np
import pytest

import policies
from policies.models.pd_mixture import PDMixture, force_envelope, time_weights

DT = 0.01
K_RANGE = (50.0, 2000.0)


def _base(u):
    return np.stack([0.3 * u, 0.1 * np.sin(np.pi * u), 0.05 * np.cos(np.pi * u)], axis=1)


def _demos(n=5, spread_y=0.03, seed=0):
    """Demos of different lengths along one path; they agree in the first half and spread in y in the second.

    Forces: ``f_z = -10 sin(pi u)`` N in every demo.
    """
    rng = np.random.default_rng(seed)
    positions, forces = [], []
    for m in range(n):
        u = np.linspace(0.0, 1.0, 200 + 20 * m)
        x = _base(u)
        x[:, 1] += spread_y * (m - (n - 1) / 2) / n * np.clip(2 * u - 1, 0, 1) ** 2
        positions.append(x + 1e-4 * rng.standard_normal(x.shape))
        forces.append(np.stack([0 * u, 0 * u, -10 * np.sin(np.pi * u)], axis=1))
    return positions, forces


def test_force_envelope_hand_computed_points():
    # 3 [1 - |artanh(1.52 (u - 0.5))|^10], by hand:
    # artanh(0.76) = 0.99621, artanh(0.608) = 0.70575, artanh(0.38) = 0.40006
    u = np.array([0.0, 0.1, 0.25, 0.5, 0.75, 1.0])
    expected = [0.11163, 2.90804, 2.99968, 3.0, 2.99968, 0.11163]
    np.testing.assert_allclose(force_envelope(u), expected, atol=2e-5)
    assert force_envelope(-0.3) == pytest.approx(force_envelope(0.0))  # clipped argument
    assert force_envelope(0.0, k_l=1.6) == 0.0  # would be negative: clipped at 0
    with pytest.raises(ValueError):
        force_envelope(0.5, k_l=2.0)


def test_time_weights_partition_of_unity():
    h = time_weights(np.linspace(-0.5, 1.5, 41), 8)
    np.testing.assert_allclose(h.sum(axis=1), 1.0)
    assert np.argmax(h[0]) == 0 and np.argmax(h[-1]) == 7  # beyond the ends: the end states


def test_stiffness_high_where_demos_agree_low_where_they_vary():
    positions, _ = _demos()
    model = PDMixture.fit(positions, DT, n_states=10, k_range=K_RANGE)
    _, cmd = model.rollout(DT, int(round(model.duration / DT)))
    n = len(cmd.stiffness)
    k_yy = cmd.stiffness[:, 1, 1]
    k_xx = cmd.stiffness[:, 0, 0]
    early, late = slice(n // 8, 3 * n // 8), slice(3 * n // 4, n)
    assert k_yy[early].mean() > 5 * k_yy[late].mean()  # y: agree early, vary late
    assert k_yy[late].mean() < 0.2 * K_RANGE[1]
    assert k_xx[late].mean() > 0.5 * K_RANGE[1]  # x agrees throughout: stays stiff (direction-specific)


def test_stiffness_eigenvalues_rescaled_into_range():
    positions, _ = _demos()
    model = PDMixture.fit(positions, DT, n_states=7, k_range=(100.0, 900.0))
    eig = np.linalg.eigvalsh(model.position.stiffness)
    assert eig.min() == pytest.approx(100.0) and eig.max() == pytest.approx(900.0)  # global range, eq. 4
    # K_i shares the eigenvectors of Sigma_i and orders the same way: the most variable direction is softest
    for S, K in zip(model.position.covariances, model.position.stiffness, strict=True):
        w, V = np.linalg.eigh(S)
        assert V[:, -1] @ K @ V[:, -1] == pytest.approx(np.linalg.eigvalsh(K)[0])


def test_reproduction_follows_the_mean_demo():
    positions, forces = _demos(spread_y=0.0)
    model = PDMixture.fit(positions, DT, forces=forces, n_states=15, k_range=(500.0, 2000.0))
    assert model.duration == pytest.approx(DT * (240 - 1))
    xs, cmd = model.rollout(DT, int(round(model.duration / DT)))
    u = np.linspace(0.0, 1.0, len(xs))
    rmse = np.sqrt(np.mean(np.sum((xs - _base(u)) ** 2, axis=1)))
    print(f"PD mixture reproduction RMSE vs mean demo: {rmse * 1e3:.2f} mm (path length ~0.4 m)")
    assert rmse < 0.01
    # the force profile (eq. 6) tracks the demonstrated force; the envelope (eq. 7, beta^F = 3) modulates it
    env = force_envelope(u[:-1])
    raw = cmd.force[:, 2] / env
    np.testing.assert_allclose(raw, -10 * np.sin(np.pi * u[:-1]), atol=1.5)
    assert cmd.force[:, 2].min() == pytest.approx(-30.0, abs=3.0)


def test_step_outputs_consistent_impedance_command():
    positions, _ = _demos()
    model = PDMixture.fit(positions, DT, n_states=8, virtual_mass=2.0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, v = rng.normal(0, 0.1, 3), rng.normal(0, 0.1, 3)
        cmd = model.step(DT, x=x, v=v)
        K, D = cmd.stiffness / 2.0, cmd.damping / 2.0
        np.testing.assert_allclose(cmd.acceleration, K @ (cmd.target - x) - D @ v, atol=1e-9)
        np.testing.assert_allclose(K, K.T, atol=1e-9)
        assert np.all(np.linalg.eigvalsh(K) > 0)
    assert cmd.force.shape == (0,)


def test_stochastic_reproduction_spreads_where_demos_vary():
    positions, _ = _demos(spread_y=0.06)
    model = PDMixture.fit(positions, DT, n_states=10)
    rng = np.random.default_rng(0)
    n = int(round(model.duration / DT))
    runs = []
    for _ in range(12):
        model.reset(rng=rng)
        runs.append(model.rollout(DT, 3 * n)[0])  # run on so the soft late states settle on their attractors
    spread_y = np.std(np.array(runs)[:, :, 1], axis=0)
    demo_end_spread = np.std([p[-1, 1] for p in positions])
    assert spread_y[-1] > 5 * spread_y[n // 4]
    assert spread_y[-1] == pytest.approx(demo_end_spread, rel=0.5)
    model.reset()
    a = model.rollout(DT, 50)[0]
    model.reset()
    np.testing.assert_array_equal(model.rollout(DT, 50)[0], a)  # deterministic without rng


@pytest.mark.parametrize("with_force", [False, True])
def test_save_load_round_trip(tmp_path, with_force):
    positions, forces = _demos()
    model = PDMixture.fit(positions, DT, forces=forces if with_force else None, n_states=6)
    back = policies.load(policies.save(model, tmp_path / "pd"))
    assert isinstance(back, PDMixture) and (back.force is None) == (not with_force)
    a, b = model.rollout(DT, 100), back.rollout(DT, 100)
    np.testing.assert_array_equal(a[0], b[0])
    for x, y in zip(a[1], b[1], strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"positions": []},
        {"positions": [np.zeros((50, 3)), np.zeros((50, 2))]},
        {"positions": [np.full((50, 3), np.nan)]},
        {"positions": [np.zeros((2, 3))]},
        {"dt": -0.01},
        {"k_range": (0.0, 100.0)},
        {"k_range": (200.0, 100.0)},
        {"forces": [np.zeros((49, 3))]},
        {"forces": [np.zeros((50, 3)), np.zeros((50, 3))]},
        {"n_states": 0},
        {"n_grid": 2},
        {"s_end": 1.0},
        {"envelope": (2.5, 10.0, 3.0)},
    ],
)
def test_bad_input_raises(kwargs):
    args = {"positions": [np.random.default_rng(0).standard_normal((50, 3))], "dt": DT}
    with pytest.raises(ValueError):
        PDMixture.fit(**(args | kwargs))
