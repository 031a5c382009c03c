"""Seed 000 sec. 4.2 peg-in-hole policies: data, GMM fit, eq. 12, gamma(alpha), the tare and the contact limits
from its noise, phases, controllers A-D (ideal and biased, noisy sensor), replay."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from force_envs.ft_sensor import FTNoise
from policies import load, save
from policies.experiments import cached_dataset
from policies.models.tare import Tare, lowpass_noise_gain
from policies.protocol import public_observation, rollout
from policies.tasks.peg_in_hole.card import CARD
from policies.tasks.peg_in_hole.data import SENSOR_TO_TIP, insertion_data, tip_torque
from policies.tasks.peg_in_hole.experiments import (
    PAPER_TABLE2,
    grid_teacher,
    paper_metrics,
    row_metrics,
    trial_grid,
)
from policies.tasks.peg_in_hole.fit import fit_policy
from policies.tasks.peg_in_hole.policy import (
    CONTROLLERS,
    DT,
    POLICY_KEYS,
    ContactLimits,
    PegInHolePolicy,
    Phase,
    gamma,
    rotate_eq12,
    skew,
)
from policies.tasks.registry import experiments, policies_of

ENV = "force_envs/PegInHole-v0"


def _env(**kw) -> gym.Env:
    return gym.make(ENV, robot="floating", control="impedance", control_hz=125.0, **kw)


@pytest.fixture(scope="module")
def data(shared_datasets):
    dataset = cached_dataset(shared_datasets, "peg_in_hole", "floating", 2, 0, quiet=True)
    return insertion_data(dataset.iterate_episodes())


@pytest.fixture(scope="module")
def policy(data) -> PegInHolePolicy:
    return fit_policy(data, "C", k_range=range(1, 5), max_points=1500)


def test_insertion_data_has_the_recorded_shape(data):
    n = len(data.M)
    assert data.n_demos == 2
    assert data.M.shape == data.omega.shape == (n, 2) and data.push.shape == (n,)
    assert n > 125  # more than a second of free-drive at 125 Hz
    assert 4.0 < data.push.mean() < 12.0  # the person pushes ~8 N
    assert np.abs(data.omega).max() < 1.5  # rad/s: the person turns at most 0.4 rad/s plus a wiggle


def test_tip_torque_moves_the_sensor_torque_to_the_tip():
    # A lateral force at the tip has no torque about the tip; about the sensor it has L x F.
    f_tip = np.array([2.0, -1.0, -8.0])
    sensor_torque = np.cross([0.0, 0.0, SENSOR_TO_TIP], f_tip)
    np.testing.assert_allclose(tip_torque(np.r_[f_tip, sensor_torque]), 0.0, atol=1e-12)


def test_gmm_fit_by_bic_and_its_conditionals(policy, data):
    gmm = policy.gmm
    assert gmm.means.shape == (gmm.n_components, 4) and 1 <= gmm.n_components <= 4
    assert policy.push == pytest.approx(data.push.mean())
    mean, cov = gmm.condition(data.M[:50], (0, 1), (2, 3))
    assert mean.shape == (50, 2) and np.all(np.linalg.eigvalsh(cov) > 0)
    # Controller A's bound is the GMM's spread of omega, of the order of the data's.
    np.testing.assert_allclose(policy.sigma, data.omega.std(axis=0), rtol=0.5)


def test_gamma_decreases_from_one_to_zero():
    a = np.linspace(0.0, 1.0, 101)
    g = gamma(a)
    assert g[0] == pytest.approx(1.0) and g[-1] == pytest.approx(0.0)
    assert np.all(np.diff(g) < 0)
    assert gamma(0.5) == pytest.approx(0.75 * np.exp(-0.25))


def test_eq12_integrates_a_constant_angular_velocity():
    omega = np.array([0.3, -0.2, 0.1])
    R = np.eye(3)
    for _ in range(125):
        R = rotate_eq12(R, omega)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    # One second at omega: the rotation exp(S(omega)), to first order per 8 ms step.
    from scipy.linalg import expm

    np.testing.assert_allclose(R, expm(skew(omega)), atol=1e-3)
    step = rotate_eq12(np.eye(3), omega)
    np.testing.assert_allclose(step, np.eye(3) + DT * skew(omega), atol=1e-5)


#: A sensor offset (N, N m; sensor frame) the scripted observations carry: the tare must take it out (about the
#: tip it reads as 0.25 N m, more than the phase 3 -> 4 bound m0 = 0.1 N m).
OFFSET = np.array([2.0, -1.5, 1.0, 0.03, -0.02, 0.01])


def _obs(z: float, fz: float, fxy=(0.0, 0.0), torque=(0.0, 0.0), t: float = 0.0) -> dict[str, np.ndarray]:
    """A public observation with the peg pointing down at (0.45, 0.10, z) and external force (fxy, fz) (world), read
    through a sensor with :data:`OFFSET`."""
    quat = np.array([0.0, 1.0, 0.0, 0.0])  # tool z down, tool x = base x, tool y = -base y
    f_world = np.array([fxy[0], fxy[1], fz])
    f_tool = np.array([f_world[0], -f_world[1], -f_world[2]])
    # torque given about the tip, tool frame: the sensor torque that produces it
    m_sensor = np.r_[torque, 0.0] + np.cross([0.0, 0.0, SENSOR_TO_TIP], f_tool)
    return {
        "time": np.array([t]),
        "tcp_pos": np.array([0.45, 0.10, z]),
        "tcp_quat": quat,
        "wrench": np.r_[f_tool, m_sensor] + OFFSET,
        "hole_nominal_pos": np.array([0.45, 0.10, 0.10]),
        "hole_nominal_size": np.array([0.010, 0.030]),
    }


def _tared(pol: PegInHolePolicy, st=None, t: float = 0.0, z: float = 0.13):
    """Run the tare in free space from time ``t`` (a new episode when ``st`` is None); the state after it."""
    k = 0
    while True:
        _, st = pol.predict(_obs(z, 0.0, t=t + k * DT), st, st is None)
        k += 1
        if st.phase != Phase.TARE:
            return st


def test_the_tare_removes_the_offset_and_keeps_the_program_limits(policy):
    st = _tared(policy)
    assert st.phase == Phase.APPROACH
    np.testing.assert_allclose(st.tare.offset, OFFSET)
    assert st.tare.count == round((policy.params.tare_time - policy.params.tare_settle) / DT) + 1
    prog = policy.program
    quiet = ContactLimits(prog.touch_threshold, prog.drop_fraction * prog.contact_force, prog.lateral_threshold, 0.1)
    assert st.limits == quiet


def test_contact_limits_rise_above_the_tared_noise(policy):
    """Each threshold keeps k standard deviations of the noise its test sees (raw F_z, the filtered F_z and lateral
    force, the filtered tip torque) away from the quiet reading."""
    std = np.array([1.0, 1.0, 1.0, 0.05, 0.05, 0.05])
    tare = Tare(2, np.zeros(6), std**2)  # two samples: variance m2 / 1
    down = np.diag([1.0, -1.0, -1.0])  # the tool pointing down
    limits = policy.contact_limits(tare, down)
    p, k, c = policy.params, policy.params.noise_factor, np.sqrt(1.5)
    search, torque = lowpass_noise_gain(DT / p.search_filter_time), lowpass_noise_gain(DT / p.torque_filter_time)
    assert limits.touch == pytest.approx(k * c)  # 4.9 N > 1.5 N
    assert limits.drop == pytest.approx(min(3.2, policy.program.contact_force - k * c * search))
    assert limits.lateral == pytest.approx(max(5.0, k * c * np.sqrt(2) * search))
    m = np.sqrt(2 * 0.05**2 + 2 * SENSOR_TO_TIP**2)
    assert limits.m0 == pytest.approx(k * c * m * torque)
    assert limits.m0 > p.m0


def test_phases_follow_a_scripted_force_and_torque_trace(policy):
    pol = policy.with_controller("D")
    pol.reset(0)
    _, st = pol.predict(_obs(0.13, 0.0), None, True)
    assert st.phase == Phase.TARE
    st = _tared(pol, st, DT)
    assert st.phase == Phase.APPROACH
    _, st = pol.predict(_obs(0.1005, 3.0, t=1.0), st)  # touch: press in place
    assert st.phase == Phase.PRESS
    _, st = pol.predict(_obs(0.1005, 8.0, t=1.2), st)
    assert st.phase == Phase.PRESS
    _, st = pol.predict(_obs(0.1005, 8.0, t=1.4), st)  # settled: spiral search
    assert st.phase == Phase.SPIRAL
    for k, fz in enumerate([10.0, 2.5, 9.0] * 5):  # the peg chatters on the face: a trough is no drop
        _, st = pol.predict(_obs(0.1005, fz, t=1.4 + k * DT), st)
    assert st.phase == Phase.SPIRAL and st.s > 0
    st = _drop(pol, st, 1.6)  # F_z drops and stays down: the peg fell into the mouth
    assert st.phase == Phase.MACRO
    for k in range(20):  # a large torque about the tip: macro adjustment goes on
        _, st = pol.predict(_obs(0.099, 8.0, torque=(1.0, 0.0), t=1.6 + k * DT), st)
    assert st.phase == Phase.MACRO
    for k in range(60):  # the torque fades (filtered): micro adjustment
        _, st = pol.predict(_obs(0.098, 8.0, torque=(0.01, 0.0), t=2.0 + k * DT), st)
    assert st.phase == Phase.MICRO
    _, st = pol.predict(_obs(0.106, 0.0, t=3.0), st)  # out of the hole: back above the mouth, search again
    assert st.phase == Phase.RETREAT
    for k in range(200):
        obs = _obs(float(st.pos[2]), 0.0, t=3.0 + k * DT)
        obs["tcp_pos"] = st.pos.copy()  # the servo follows its target
        _, st = pol.predict(obs, st)
        if st.phase != Phase.RETREAT:
            break
    assert st.phase == Phase.TARE  # tared again before the next search
    np.testing.assert_allclose(st.pos, [0.45, 0.10, 0.11])  # retry_lift above the nominal mouth
    assert (k + 2) * DT == pytest.approx(0.004 / 0.02, abs=DT)  # 4 mm up at retreat_speed (steps: retry + k + 1)
    st = _tared(pol, st, 3.0 + (k + 1) * DT, z=0.11)
    assert st.phase == Phase.APPROACH


def _drop(pol: PegInHolePolicy, st, t: float):
    """Feed the spiral a lasting drop of F_z to 1 N (10 steps, the peg in the mouth); the state after it."""
    for k in range(10):
        _, st = pol.predict(_obs(0.099, 1.0, t=t + k * DT), st)
        if st.phase != Phase.SPIRAL:
            break
    return st


def test_the_peg_sliding_across_the_face_is_no_insertion(policy):
    """Phases 3-4 hand back to the search when the tip moves a hole diameter across the peg from where the spiral
    stopped (sliding over the block face), but not when it moves that far along the peg (inserting)."""
    pol = policy.with_controller("D")
    st = _tared(pol)
    for obs in [_obs(0.1005, 3.0, t=1.0), _obs(0.1005, 8.0, t=1.4)]:
        _, st = pol.predict(obs, st)
    st = _drop(pol, st, 1.5)
    assert st.phase == Phase.MACRO
    deeper = _obs(0.099 - 0.011, 8.0, t=1.7)
    _, inserting = pol.predict(deeper, st)
    assert inserting.phase in (Phase.MACRO, Phase.MICRO)  # adjusting goes on
    across = _obs(0.099, 8.0, t=1.7)
    across["tcp_pos"] = st.anchor + [0.011, 0.0, 0.0]
    _, sliding = pol.predict(across, st)
    assert sliding.phase == Phase.RETREAT


def test_macro_phase_turns_the_peg_with_the_torque(policy):
    """Phase 3: the orientation target turns at 3 Sigma_B = 0.3 rad/s about the axis of the tip torque (yielding)."""
    pol = policy.with_controller("D")
    st = _tared(pol)
    for obs in [_obs(0.1005, 3.0, t=1.0), _obs(0.1005, 8.0, t=1.4)]:
        _, st = pol.predict(obs, st)
    st = _drop(pol, st, 1.5)
    q0 = st.quat.copy()
    for k in range(10):
        _, st = pol.predict(_obs(0.099, 8.0, torque=(2.0, 0.0), t=1.5 + k * DT), st)
    assert st.phase == Phase.MACRO
    from policies.models import quaternion

    R0, R1 = quaternion.to_matrix(q0), quaternion.to_matrix(st.quat)
    rot = 2 * quaternion.log(quaternion.from_matrix(R1 @ R0.T))  # base frame
    tool_rot = R0.T @ rot
    assert tool_rot[0] == pytest.approx(10 * DT * 0.3, rel=1e-3)  # +x: the sign of M_x
    assert abs(tool_rot[1]) < 1e-9


@pytest.mark.parametrize("controller", ["C"])
def test_policy_inserts_the_peg(policy, controller):
    env = _env()
    ep = rollout(
        env,
        policy.with_controller(controller),
        seed=3,
        options={"hole_offset": (0.003, -0.002), "hole_tilt": (10.0, -5.0)},
    )
    assert ep.success, ep.info
    assert ep.info["completion_time"] < 20.0


def test_controller_c_inserts_through_a_biased_noisy_sensor(policy):
    """An OptoForce-like sensor (0.2 N, 3 mN m noise) with a per-episode offset (2 N, 0.03 N m: about the tip
    0.25 N m, beyond m0): the tare takes the offset out of the touch test, the lateral force loop and M."""
    noise = FTNoise(noise_std=(0.2,) * 3 + (0.003,) * 3, bias_std=(2.0,) * 3 + (0.03,) * 3)
    env = _env(ft_noise=noise)
    ep = rollout(env, policy, seed=4, options={"hole_offset": (-0.003, 0.002), "hole_tilt": (-10.0, 5.0)})
    assert ep.success, ep.info
    assert ep.info["completion_time"] < 20.0


def test_stochastic_controllers_replay_bit_for_bit(policy):
    env = _env(max_episode_seconds=6.0)  # long enough for the micro phase, where the controllers draw

    def trace(obs, info):
        return obs["tcp_quat"].copy()

    pol = policy.with_controller("C")
    first = rollout(env, pol, seed=5, on_step=trace)
    again = rollout(env, pol, seed=5, on_step=trace)
    assert first.steps == again.steps
    np.testing.assert_array_equal(np.array(first.trace), np.array(again.trace))
    # the draws depend on reset's seed
    for controller in ("A", "B", "C"):
        pol = policy.with_controller(controller)
        draws = []
        for seed in (1, 1, 2):
            pol.reset(seed)
            draws.append(pol.omega_hat(np.array([0.1, -0.1])))
        np.testing.assert_array_equal(draws[0], draws[1])
        assert not np.array_equal(draws[0], draws[2])


def test_save_load_round_trip_gives_identical_actions(policy, tmp_path):
    env = _env()
    observations = []
    obs, _ = env.reset(seed=1)
    pol = policy.with_controller("A")
    pol.reset(7)
    state = None
    for k in range(300):
        observations.append(public_observation(obs))
        action, state = pol.predict(observations[-1], state, k == 0)
        obs, *_ = env.step(action)
    for controller in CONTROLLERS:
        pol = policy.with_controller(controller)
        copy = load(save(pol, tmp_path / controller))
        assert isinstance(copy, PegInHolePolicy) and copy.controller == controller
        pol.reset(7)
        copy.reset(7)
        s1 = s2 = None
        for k, o in enumerate(observations):
            a1, s1 = pol.predict(o, s1, k == 0)
            a2, s2 = copy.predict(o, s2, k == 0)
            np.testing.assert_array_equal(a1, a2)


def test_policy_reads_only_its_public_keys(policy):
    env = _env(privileged=True)
    obs, _ = env.reset(seed=0)
    assert any(k.startswith("priv_") for k in obs)
    assert not any(k.startswith("priv_") for k in POLICY_KEYS)
    minimal = {k: obs[k] for k in POLICY_KEYS}
    action, _ = policy.predict(minimal)
    assert env.action_space.contains(action)


def test_registry_and_experiment_pieces():
    assert [s.name for s in CARD.policies] == list(CONTROLLERS)
    assert set(policies_of("peg_in_hole")) == set(CONTROLLERS)
    assert {"peg_table2", "peg_table3"} <= set(experiments())
    assert [e.name for e in CARD.experiments] == ["peg_table2", "peg_table3"]
    grid = trial_grid(5)
    assert len(grid) == 25 and len({str(g) for g in grid}) == 25
    offsets = np.array([g["hole_offset"] for g in grid])
    tilts = np.array([g["hole_tilt"] for g in grid])
    assert offsets.min() == pytest.approx(-0.006) and offsets.max() == pytest.approx(0.006)
    assert tilts.min() == pytest.approx(-20.0) and tilts.max() == pytest.approx(20.0)
    assert paper_metrics(PAPER_TABLE2["C"])["success_rate"] == pytest.approx(0.88)
    infos = [
        {
            "is_success": True,
            "completion_time": 10.0,
            "contact_force_mean": 8.0,
            "contact_force_std": 2.0,
            "energy": 5.0,
        },
        {
            "is_success": False,
            "completion_time": 30.0,
            "contact_force_mean": 12.0,
            "contact_force_std": 4.0,
            "energy": float("nan"),
        },
    ]
    m = row_metrics(infos)
    assert m == {
        "success_rate": 0.5,
        "completion_time_s": 10.0,
        "contact_force_mean_n": 10.0,
        "contact_force_std_n": 3.0,
        "energy_j": 5.0,
    }


def test_grid_teacher_demonstrates_on_the_grid_starts():
    grid = [{"hole_offset": (0.004, -0.004), "hole_tilt": (12.0, 0.0)}]
    run, env, successes = grid_teacher(grid)("floating", 1, 0)
    starts = []

    class Spy(gym.Wrapper):
        def reset(self, **kw):
            obs, info = self.env.reset(**kw)
            starts.append(self.env.unwrapped.task.hole_pos.copy())  # the teacher's own env is not privileged
            return obs, info

    run(Spy(env))
    np.testing.assert_allclose(starts[0][:2], np.array([0.45, 0.10]) + [0.004, -0.004])
    assert successes == [True]
