"""Seed 003 sec. IV-B on Button-v0 (policies.tasks.button, policies.skills.hsmm_contact_stiffness): the
belief-to-stiffness map and the force feed-forward on a synthetic two-state model, no privileged reads, and a fitted
Condition 3 that clicks the button (floating robot, 2 demonstrations)."""

import gymnasium as gym
import numpy as np
import pytest
from observations import KeyLog

import policies
from policies.experiments import cached_dataset
from policies.models import quaternion
from policies.models.hsmm import HiddenSemiMarkovModel
from policies.protocol import public_observation, rollout
from policies.skills.hsmm_contact_stiffness import fit
from policies.skills.hsmm_contact_stiffness.data import FORCE, POS, POSE_IDX, TWIST_IDX, demonstration_sequences
from policies.skills.hsmm_contact_stiffness.policy import HSMMSkillPolicy
from policies.tasks.button.card import CARD
from policies.tasks.button.experiments import CONDITIONS, POS_STD

DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # tool z along world -z (the Button's pen)
FREE_POS, PRESS_POS = np.array([0.42, 0.12, 0.15]), np.array([0.42, 0.12, 0.09])
PRESS_FORCE = 20.0  # N: the cap pushes the pen up (+z world) while pressed


def _two_state_model() -> HiddenSemiMarkovModel:
    """A free state above the button and a pressing state on it (17 columns of hsmm_contact_stiffness.data)."""
    mu = np.zeros((2, 17))
    mu[:, list(POS)] = [FREE_POS, PRESS_POS]
    mu[:, 6:10] = DOWN
    mu[1, list(FORCE)] = [0.0, 0.0, PRESS_FORCE]
    var = np.r_[[1e-5] * 3, [1e-4] * 3, [1e-4] * 4, [1e-4] * 4, [0.04] * 3]
    cov = np.stack([np.diag(var)] * 2)
    cov[1, 16, 16] = 4.0
    return HiddenSemiMarkovModel(
        np.eye(2)[0],
        np.eye(2, k=1),
        mu,
        cov,
        np.array([50.0, 50.0]),
        np.array([25.0, 25.0]),
        200,
        POSE_IDX,
        TWIST_IDX,
        FORCE,
    )


@pytest.fixture(scope="module")
def synthetic():
    model = _two_state_model()
    rng = np.random.default_rng(0)
    sequences = [model.sample(rng)[0] for _ in range(3)]
    return model, sequences


def test_belief_to_stiffness_follows_the_contact_probability(synthetic):
    """Eqs. 15-20 as the text says: the free state gets k_max, the pressing state k_min along z, a mixed belief
    in between; x and y never carry a contact force here."""
    model, sequences = synthetic
    stiffness = fit.contact_stiffness(model, sequences)
    assert stiffness.eta[0, 2] < 0.05 and stiffness.eta[1, 2] > 0.95
    np.testing.assert_allclose(stiffness.stiffness(np.array([1.0, 0.0]))[2], fit.K_MAX_POS, rtol=0.05)
    assert stiffness.stiffness(np.array([0.0, 1.0]))[2] < 0.05 * fit.K_MAX_POS
    half = stiffness.stiffness(np.array([0.5, 0.5]))[2]
    assert 0.4 * fit.K_MAX_POS < half < 0.6 * fit.K_MAX_POS
    constant = fit.constant_stiffness(2)
    np.testing.assert_array_equal(constant.stiffness(np.array([0.0, 1.0])), [fit.K_MAX_POS] * 3)


def test_feed_forward_pushes_along_tool_z_into_the_button(synthetic):
    """The sensed force is the cap pushing the pen up; the robot must push down, i.e. along +tool z."""
    model, sequences = synthetic
    policy = fit.skill_policy(model, sequences, DOWN, True, pos_std=0.003)  # the two states 20 sigma apart
    obs = {"tcp_pos": PRESS_POS.copy(), "tcp_quat": DOWN.copy()}
    state = None
    for k in range(5):  # the belief starts in the first (free) state and leaves it for the pose's state
        action, state = policy.predict(obs, state, episode_start=k == 0)
    assert state.belief[1] > 0.99
    np.testing.assert_allclose(state.force[2], PRESS_FORCE, rtol=0.05)
    wrench_tool = quaternion.to_matrix(DOWN).T @ action[18:21]
    assert wrench_tool[2] > 0.9 * PRESS_FORCE and abs(wrench_tool[0]) < 1.0 and abs(wrench_tool[1]) < 1.0
    assert action[9] < 0.05 * fit.K_MAX_POS  # k_z of the pressing state
    forceless = HSMMSkillPolicy(
        HiddenSemiMarkovModel(
            model.initial,
            model.transition,
            model.means[:, :14],
            model.covariances[:, :14, :14],
            model.duration_means,
            model.duration_vars,
            model.t_max,
            POSE_IDX,
            TWIST_IDX,
        ),
        fit.constant_stiffness(2),
        DOWN,
        fit.K_MAX_ROT,
    )
    np.testing.assert_array_equal(forceless.predict(obs, episode_start=True)[0][18:24], np.zeros(6))


def test_policy_reads_no_privileged_key_and_never_sees_the_offset(synthetic):
    """Condition 4a: the moved button is only in priv_* keys; the policy reads the pose only and acts the same."""
    model, sequences = synthetic
    policy = fit.skill_policy(model, sequences, DOWN, True, POS_STD)
    actions = {}
    for offset in (0.0, 0.02):
        env = gym.make(
            "force_envs/Button-v0",
            robot="floating",
            control="impedance",
            control_hz=100.0,
            privileged=True,
            button_offset=offset,
        )
        obs, _ = env.reset(seed=3)
        seen: set[str] = set()
        action, _ = policy.predict(KeyLog(obs, seen), episode_start=True)
        env.close()
        assert seen and not any(k.startswith("priv_") for k in seen) and "button_nominal" not in seen
        actions[offset] = action
    np.testing.assert_array_equal(actions[0.0], actions[0.02])


def test_conditions_are_registered_as_table_ii():
    assert [s.name for s in CARD.policies] == [
        "condition_1",
        "condition_2",
        "condition_3",
        "condition_4a",
        "condition_4b",
    ]
    offsets = [dict(s.env_kwargs).get("button_offset", 0.0) for s in CARD.policies]
    assert offsets == [0.0, 0.0, 0.0, 0.02, -0.02]
    assert [(c.with_force, c.select_stiffness) for c in CONDITIONS] == [
        (False, False),
        (True, False),
        (True, True),
        (True, True),
        (True, True),
    ]
    assert all(s.control == "impedance" and s.control_hz == 100.0 for s in CARD.policies)


@pytest.fixture(scope="module")
def fitted(shared_datasets):
    dataset = cached_dataset(shared_datasets, "button", "floating", 2, 0, quiet=True)
    sequences, quat = demonstration_sequences(dataset.iterate_episodes())
    model = fit.fit_model(sequences, 10)
    return fit.skill_policy(model, sequences, quat, True, POS_STD)


def test_condition_3_clicks_the_button(fitted):
    env = gym.make("force_envs/Button-v0", robot="floating", control="impedance", control_hz=100.0)
    episode = rollout(env, fitted, seed=1000)
    env.close()
    assert episode.success and episode.info["clicks"] == 1


def test_save_load_gives_identical_actions(fitted, tmp_path):
    loaded = policies.load(policies.save(fitted, tmp_path / "button"))
    env = gym.make("force_envs/Button-v0", robot="floating", control="impedance", control_hz=100.0)
    obs, _ = env.reset(seed=1001)
    s1 = s2 = None
    for k in range(60):
        a1, s1 = fitted.predict(public_observation(obs), s1, episode_start=k == 0)
        a2, s2 = loaded.predict(public_observation(obs), s2, episode_start=k == 0)
        np.testing.assert_array_equal(a1, a2)
        obs, *_ = env.step(a1)
    env.close()


def test_spring_evidence_reads_the_spring_pull_in_contact_and_the_force_met_while_stiff():
    from policies.skills.hsmm_contact_stiffness.reproduction import PolicyTrace
    from policies.tasks.button.experiments import spring_evidence

    class Stub:
        control, control_hz = "impedance", 100.0

        def reset(self, seed=None):
            pass

    trace = PolicyTrace(Stub())
    trace.reset()
    z, z_cmd = [0.10, 0.09, 0.09, 0.10], [0.10, 0.095, 0.095, 0.10]
    k_z, f_z = [2000.0, 2000.0, 0.0, 2000.0], [0.0, 10.0, 20.0, 0.0]
    for i in range(4):
        trace.episodes[-1]["pos"].append(np.array([0.0, 0.0, z[i]]))
        trace.episodes[-1]["cmd_pos"].append(np.array([0.0, 0.0, z_cmd[i]]))
        trace.episodes[-1]["stiffness"].append(np.array([2000.0, 2000.0, k_z[i]]))
        trace.episodes[-1]["force"].append(np.array([0.0, 0.0, f_z[i]]))
    out = spring_evidence(trace)
    # In contact (steps 1, 2) the spring pulls up by 2000 N/m x 5 mm = 10 N, then 0 (k = 0): mean 5 N.
    assert out["spring_force_in_contact_n"] == pytest.approx(5.0)
    assert out["peak_force_while_stiff_n"] == pytest.approx(10.0)  # the 20 N step had k = 0
