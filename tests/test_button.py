"""Button-v0 (seed 003 sec. IV-B): the button's force-travel curve, the offsets of Conditions 4a/4b, the teacher,
the episode metrics and the Table II RMSE against recorded demonstrations."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import force_envs  # noqa: F401
from demos.button_teacher import ButtonTeacherParams, demonstrate, record
from demos.recorder import write_dataset
from force_envs.reference import reference_from_episodes
from force_envs.tasks.button import BUTTON, BUTTON_JOINT, CAP_BODY, ButtonMechanism

KIN = {"control": "kinesthetic", "control_hz": 100}


def _env(robot: str = "floating", **kw) -> gym.Env:
    return gym.make("force_envs/Button-v0", robot=robot, **KIN, **kw)


@pytest.fixture(scope="module")
def env():
    return _env()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The paper's D = 4 demonstrations, recorded to a Minari dataset and read back."""
    run, rec_env, successes = record("floating", 4, seed=0)
    ds = write_dataset(rec_env, run, "force_envs/button/test-v0", tmp_path_factory.mktemp("ds"), description="test")
    assert successes == [True] * 4
    return reference_from_episodes(ds.iterate_episodes())


def test_force_travel_curve_is_a_click(env):
    """The simulated static resisting force matches the documented curve: preload, ~22 N click, snap, stop."""
    env.reset(seed=0)
    m, d = env.unwrapped.model, mujoco.MjData(env.unwrapped.model)
    d.qpos[:] = env.unwrapped.data.qpos
    d.ctrl[:] = env.unwrapped.data.ctrl
    joint = m.joint(BUTTON_JOINT)
    qadr, dof = m.jnt_qposadr[joint.id], m.jnt_dofadr[joint.id]
    depths = np.linspace(0.0, BUTTON.travel, 9)
    sim = []
    for x in depths:
        d.qpos[qadr] = -x
        mujoco.mj_forward(m, d)
        sim.append(d.qfrc_passive[dof] + d.qfrc_actuator[dof])
    np.testing.assert_allclose(sim, BUTTON.force(depths), atol=1e-6)
    assert BUTTON.force(0.0)[0] == pytest.approx(3.0)
    assert 20.0 <= BUTTON.click_force <= 30.0  # seed 003 Fig. 8: the demonstrated push reaches 20-30 N
    assert BUTTON.force(BUTTON.detent_end)[0] < 0.3 * BUTTON.click_force  # the snap
    assert np.argmax(BUTTON.force(depths)) in (3, 4)  # peak near 1.8 mm of 4 mm


def test_offsets_move_the_button_along_the_pressing_axis():
    """+2 cm (Condition 4a) is 2 cm lower, -2 cm (4b) 2 cm higher; the public input and the start do not move."""
    out = {}
    for offset in (0.0, 0.02, -0.02):
        e = _env(button_offset=offset, privileged=True)
        obs, _ = e.reset(seed=5)
        cap_z = e.unwrapped.data.xpos[e.unwrapped.model.body(CAP_BODY).id][2]
        out[offset] = (cap_z, obs)
    z0, obs0 = out[0.0]
    for offset in (0.02, -0.02):
        z, obs = out[offset]
        assert z - z0 == pytest.approx(-offset, abs=1e-9)
        assert obs["priv_button_height"][0] - obs0["priv_button_height"][0] == pytest.approx(-offset)
        np.testing.assert_array_equal(obs["button_nominal"], obs0["button_nominal"])
        np.testing.assert_allclose(obs["tcp_pos"], obs0["tcp_pos"], atol=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_teacher_clicks_releases_and_retracts(env, seed):
    info = demonstrate(env, seed)
    assert info["is_success"] and info["clicks"] == 1 and info["clicked"]
    assert 20.0 < info["peak_force"] < 40.0
    assert 4.0 < info["click_time"] < 7.5  # seed 003 Fig. 8: contact at 4 s, pushing 4-6 s
    assert info["max_depth"] >= BUTTON.click_depth
    assert not info["pressed"] and info["button_depth"] < BUTTON.release_depth
    assert env.unwrapped.step_state.time < env.unwrapped.max_episode_seconds - 1.0  # terminated, held still


def test_demonstrations_repeat_bit_for_bit(env):
    class Log(gym.Wrapper):
        def step(self, action):
            self.actions.append(action)
            return self.env.step(action)

    runs = []
    for _ in range(2):
        log = Log(env)
        log.actions = []
        demonstrate(log, 4)
        runs.append(np.array(log.actions))
    np.testing.assert_array_equal(*runs)
    log.actions = []
    demonstrate(log, 5)
    assert len(log.actions) != len(runs[0]) or np.any(np.array(log.actions) != runs[0])  # the person varies


@pytest.mark.parametrize("offset", [0.02, -0.02])
def test_teacher_adapts_to_a_moved_button(offset):
    info = demonstrate(_env(button_offset=offset), 3)
    assert info["is_success"] and info["clicks"] == 1


def test_teacher_on_the_jaco():
    info = demonstrate(_env("jaco"), 0)
    assert info["is_success"] and info["clicks"] == 1


def test_a_weak_push_does_not_click(env):
    """15 N, below the 21.8 N click force: the button goes down only to the detent and never clicks."""
    info = demonstrate(env, 0, ButtonTeacherParams(push_max=15.0), options={"reference": None})
    assert info["clicks"] == 0 and not info["is_success"]
    assert 0.0005 < info["max_depth"] < BUTTON.detent_peak
    assert np.isnan(info["click_time"]) and np.isnan(info["pos_rmse"]) and np.isnan(info["force_rmse_demo"])


def test_rmse_against_recorded_demonstrations(reference):
    """Seed 003 Table II measures: finite and small for the teacher itself, larger with the button moved."""
    rmse = {}
    for offset in (0.0, 0.02):
        e = _env(button_offset=offset)
        rmse[offset] = demonstrate(e, 7, options={"reference": reference})
    same = rmse[0.0]
    assert same["pos_rmse"] < 0.015 and same["rot_rmse_deg"] < 1.0 and same["force_rmse_demo"] < 8.0
    assert rmse[0.02]["pos_rmse"] > same["pos_rmse"] + 0.005
    assert np.isfinite(demonstrate(e, 8)["force_rmse_demo"])  # the reference is kept by a plain reset


def test_bad_values_raise():
    for kw in ({"button_offset": 0.1}, {"button_offset": float("nan")}, {"button": "big"}):
        with pytest.raises(ValueError):
            gym.make("force_envs/Button-v0", robot="floating", **kw)
    with pytest.raises(ValueError, match="detent_peak"):
        ButtonMechanism(detent_peak=0.003)
    with pytest.raises(ValueError, match="DemoReference"):
        _env().reset(seed=0, options={"reference": [1, 2]})
    with pytest.raises(ValueError, match="episodes"):
        record("floating", 0, seed=0)


def test_shaping_telescopes_so_lingering_earns_nothing(env):
    """The dense terms are potential-based: a successful demonstration earns the two +5 bonuses plus at most
    Phi's 0.4, whatever its length (per-step terms would add up to hundreds over its ~850 steps)."""

    class Rewards(gym.Wrapper):
        def step(self, action):
            out = self.env.step(action)
            self.rewards.append(out[1])
            return out

    log = Rewards(env)
    log.rewards = []
    info = demonstrate(log, 0)
    assert info["is_success"]
    assert 9.9 < sum(log.rewards) <= 10.4


def test_reward_terms_of_a_demonstration_follow_their_weights():
    """The terms in ``info`` sum to the reward; a demonstration earns one click bonus and one success bonus of the
    weights given, shaping within Phi's 0.4 and no force penalty; the weights change the reward, not the motion."""

    class Terms(gym.Wrapper):
        def step(self, action):
            out = self.env.step(action)
            terms = {k: v for k, v in out[4].items() if k.startswith("reward_")}
            assert sum(terms.values()) == out[1]
            self.rows.append((out[0]["tcp_pos"], terms))
            return out

    paths = []
    for click, success in ((5.0, 5.0), (2.0, 1.0)):
        log = Terms(_env(reward_click_weight=click, reward_success_weight=success))
        log.rows = []
        assert demonstrate(log, 0)["is_success"]
        total = {k: sum(terms[k] for _, terms in log.rows) for k in log.rows[0][1]}
        assert total["reward_click"] == click and total["reward_success"] == success
        assert 0.0 < total["reward_shaping"] <= 0.4 and total["reward_force"] == 0.0
        paths.append(np.array([pos for pos, _ in log.rows]))
    np.testing.assert_array_equal(*paths)
