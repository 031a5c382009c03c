"""Seed 001's skill (policies.skills.pd_mixture_force_profile) and its Iron-v0 policies: eqs. 4, 6 and 7 through the
two-phase fit, the ironing policies with and without the force profile, save/load, stochastic replay, public keys only,
and the quick Fig. 7 / stiffness experiments."""

import gymnasium as gym
import numpy as np
import pytest
from observations import KeyLog

import policies
from force_envs.control.command import ImpedanceCommand, impedance_action
from policies.experiments import Context, cached_dataset
from policies.models.pd_mixture import force_envelope
from policies.protocol import rollout
from policies.skills.pd_mixture_force_profile.fit import fit_skill
from policies.tasks.registry import experiments, get_policy

DT = 0.01
K_RANGE = (200.0, 1000.0)


def _synthetic(n=5, T=300, seed=0):
    """Demos along x that agree in z and spread in y (3 mm std); forces ramp to -10 N z within 0.2 s, then hold."""
    rng = np.random.default_rng(seed)
    u = np.linspace(0.0, 1.0, T)
    positions = [
        np.column_stack(
            [
                0.2 * u,
                rng.normal(0, 0.003) + 0.003 * rng.standard_normal(T).cumsum() / 10,
                0.1 + 1e-5 * rng.standard_normal(T),
            ]
        )
        for _ in range(n)
    ]
    ramp = np.minimum(np.arange(T) * DT / 0.2, 1.0)
    forces = [np.column_stack([0 * u, 0 * u, -10.0 * ramp]) for _ in range(3)]
    return positions, forces


def test_eq4_stiffness_in_range_and_stiff_where_demos_agree():
    positions, forces = _synthetic()
    model = fit_skill(positions, forces, DT, n_states=10, k_range=K_RANGE, force_k_range=(100.0, 1000.0))
    eig = np.linalg.eigvalsh(model.position.stiffness)
    assert eig.min() >= K_RANGE[0] - 1e-6 and eig.max() <= K_RANGE[1] + 1e-6
    assert eig.min() == pytest.approx(K_RANGE[0], abs=1.0) and eig.max() == pytest.approx(K_RANGE[1], abs=1.0)
    k = model.position.stiffness
    assert np.all(k[:, 2, 2] > 2.0 * k[:, 1, 1])  # z agrees across demos, y varies: stiff in z, soft in y


def test_force_dmp_converges_to_constant_demonstrated_force():
    positions, forces = _synthetic()
    model = fit_skill(positions, forces, DT, n_states=10, k_range=K_RANGE, force_k_range=(100.0, 1000.0))
    model.reset()
    model.rollout(DT, int(round(model.duration / DT)))
    assert model.f[2] == pytest.approx(-10.0, abs=0.2)
    assert abs(model.f[0]) < 1e-6 and abs(model.f[1]) < 1e-6


def test_eq7_envelope_scales_the_reproduced_force():
    positions, _ = _synthetic()
    constant = [np.tile([0.0, 0.0, -10.0], (300, 1))]
    model = fit_skill(positions, constant, DT, n_states=10, k_range=K_RANGE, force_k_range=(100.0, 1000.0))
    n = int(round(model.duration / DT))
    model.reset()
    _, cmd = model.rollout(DT, n + 1)
    for u, index in ((0.0, 0), (0.5, n // 2), (1.0, n)):
        # beta^F = 3: the robot exerts 3x the haptic force; k^F(0) = k^F(1) = 0.1116, k^F(0.5) = 3
        assert cmd.force[index, 2] == pytest.approx(-10.0 * float(force_envelope(u)), abs=0.05)
    assert cmd.force[n // 2, 2] == pytest.approx(-30.0, abs=0.05)


# -- Iron-v0 -------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def data_root(shared_datasets):
    return shared_datasets


@pytest.fixture(scope="module")
def fitted(data_root):
    """Both iron policies from the quick protocol (3 kinesthetic, 1 force demonstration; floating robot)."""
    datasets = {
        "iron_positional": cached_dataset(data_root, "iron_positional", "floating", 3, 0, quiet=True),
        "iron": cached_dataset(data_root, "iron", "floating", 1, 0, quiet=True),
    }
    return {name: get_policy("iron", name).fit_from(datasets) for name in ("position_force", "position_only")}


def _env(**kw):
    return gym.make("force_envs/Iron-v0", robot="floating", control="impedance", control_hz=125, **kw)


def test_force_profile_presses_the_garment_position_alone_does_not(fitted):
    env = _env()
    try:
        with_force = rollout(env, fitted["position_force"], seed=100).info
        without = rollout(env, fitted["position_only"], seed=100).info
    finally:
        env.close()
    assert with_force["is_success"] and with_force["pressed_fraction"] >= 0.9
    assert with_force["mean_force_forward"] > 2 * with_force["mean_force_backward"]  # seed 001 sec. 3.3
    assert not without["is_success"] and without["pressed_fraction"] == 0.0
    assert without["path_error"] < 0.01  # the positional profile alone still follows the S


def _observations(n=60):
    env = _env(privileged=True)
    obs, _ = env.reset(seed=3)
    out = [obs]
    for _ in range(n - 1):
        obs, *_ = env.step(_hold(obs))
        out.append(obs)
    env.close()
    return out


def _hold(obs):
    """Hold the current pose (impedance action)."""
    return impedance_action(ImpedanceCommand(pos=obs["tcp_pos"], quat=obs["tcp_quat"]))


def _actions(policy, observations, deterministic=True, seed=None):
    policy.reset(seed)
    state, out = None, []
    for i, obs in enumerate(observations):
        action, state = policy.predict(KeyLog(obs, allowed=("tcp_pos", "tcp_linvel")), state, i == 0, deterministic)
        out.append(action)
    return np.array(out)


def test_reads_only_public_pose_and_velocity_and_save_load_round_trip(fitted, tmp_path):
    observations = _observations()
    for name, policy in fitted.items():
        path = policies.save(policy, tmp_path / name)
        loaded = policies.load(path)
        np.testing.assert_array_equal(_actions(policy, observations), _actions(loaded, observations))
    force = _actions(fitted["position_force"], observations)[:, 18:21]
    assert np.any(force != 0) and np.all(_actions(fitted["position_only"], observations)[:, 18:21] == 0)


def test_stochastic_reproduction_replays_bit_for_bit(fitted):
    policy, observations = fitted["position_force"], _observations(30)
    a = _actions(policy, observations, deterministic=False, seed=7)
    np.testing.assert_array_equal(a, _actions(policy, observations, deterministic=False, seed=7))
    assert not np.array_equal(a, _actions(policy, observations, deterministic=False, seed=8))
    assert not np.array_equal(a, _actions(policy, observations))


def test_fig7_spring_bounds_exclude_each_other_on_our_table_but_not_on_a_floor_far_below():
    from force_envs.tasks.iron import IRON, SURFACE_Z
    from policies.tasks.iron.experiments import spring_bounds

    ours = spring_bounds(SURFACE_Z, IRON.pad.stiffness, SURFACE_Z, 0.0)
    assert ours["k_min_above_floor_n_per_m"] == pytest.approx(46.19 / SURFACE_Z, rel=1e-3)  # eq. 10 peak / gap
    assert ours["k_max_for_ratio_target_n_per_m"] < ours["k_min_above_floor_n_per_m"]
    assert not ours["all_three_possible"]
    # Closed form 5 cm lower at the reference height: R = (|F3| - 0.05 k) / (1 + k / k_pad), mean ratio 0.8 at k*.
    k = ours["k_max_for_ratio_target_n_per_m"]
    assert (25.05 - 0.05 * k) / (1 + k / IRON.pad.stiffness) == pytest.approx(0.8 * 25.05, rel=0.01)
    assert ours["floor_gap_needed_m"] == pytest.approx(46.19 / k, rel=1e-3)
    deep = spring_bounds(SURFACE_Z, IRON.pad.stiffness, SURFACE_Z, SURFACE_Z - 0.7)  # seed 001: table removed
    assert deep["all_three_possible"]


def test_quick_fig7_and_stiffness_experiments(data_root, fitted):
    context = Context(quick=True, data_root=data_root, robot="floating", quiet=True)
    fig7 = {r.label: r for r in experiments()["iron_fig7"].run(context)}
    assert set(fig7) == {"table_0", "table_minus_5cm", "no_table"}
    assert fig7["table_0"].ours["force_ratio"] > fig7["table_minus_5cm"].ours["force_ratio"]  # F^P lifts it
    assert np.isnan(fig7["no_table"].ours["force_rmse_n"]) and fig7["no_table"].ours["above_floor_rate"] == 1.0
    (row,) = experiments()["iron_stiffness"].run(context)
    assert row.ours["stiffness_ratio_vertical_horizontal"] > 1.0  # seed 001 Fig. 10: vertical stiff
