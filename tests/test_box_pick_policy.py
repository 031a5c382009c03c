"""BoxPick skill policy (seed 004): the tree learned from the two recorded demos, contact-triggered HE stops that
re-parameterise the children, the tare and the touch test derived from its noise, touch-only execution on an unseen
arrangement (ideal and biased, noisy sensor), save/load, the quick experiment."""

from __future__ import annotations

from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
import policies
from force_envs.ft_sensor import FTNoise
from policies.experiments import Context, cached_dataset
from policies.models.segmentation import Label
from policies.models.skill_tree import ROOT, SkillTree
from policies.models.tare import Tare, lowpass_alpha, lowpass_noise_gain
from policies.protocol import public_observation
from policies.tasks.box_pick.card import CARD
from policies.tasks.box_pick.data import load_episodes
from policies.tasks.box_pick.fit import learn
from policies.tasks.box_pick.policy import BoxPickPolicy

ROBOT = "floating"


@pytest.fixture(scope="module")
def data_root(shared_datasets) -> object:
    root = shared_datasets
    cached_dataset(root, "box_pick", ROBOT, 2, 0, quiet=True)  # seed 004's demos A and B
    return root


@pytest.fixture(scope="module")
def learned(data_root):
    return learn(load_episodes(cached_dataset(data_root, "box_pick", ROBOT, 2, 0, quiet=True), 2))


def _env(**kwargs) -> gym.Env:
    return gym.make("force_envs/BoxPick-v0", **CARD.policies[0].gym_kwargs(ROBOT, kwargs))


def test_tree_learned_from_the_two_recorded_demos_has_fig3_shape(learned):
    tree = learned.tree
    assert [s.label for s in tree.skills] == [Label.HE, Label.HE, Label.GC, Label.GO]
    # Fig. 3: HE0 and the place skill at the root, HE1 relative to HE0, the grasp relative to HE1.
    np.testing.assert_array_equal(tree.relations.parents, [ROOT, 0, 1, ROOT])
    # Exploration directions by PCA with the force's sign: HE0 sweeps along -y, HE1 goes down.
    np.testing.assert_allclose(tree.skills[0].exploration.direction, [0, -1, 0], atol=0.05)
    np.testing.assert_allclose(tree.skills[1].exploration.direction, [0, 0, -1], atol=0.05)
    # The grasp sits a few mm above the top touch; HE1's column lies one finger reach (~80 mm) beside HE0's touch.
    assert 0.0 < tree.relations.translations[2, 2] < 0.01
    assert -0.09 < tree.relations.translations[1, 1] < -0.07
    he = learned.thresholds[:2]
    assert np.isfinite(he[:, 0]).all() and (he[:, 0] > 0.2).all() and np.isnan(learned.thresholds[2:]).all()


#: A sensor offset (N, N m; sensor frame) the scripted observations carry: the tare must take it out.
OFFSET = np.array([2.0, -3.0, 1.5, 0.1, -0.2, 0.05])


def _obs(pos, force=(0.0, 0.0, 0.0), opening: float = 0.09) -> dict[str, np.ndarray]:
    """The tool pointing down (tool x = base x, tool y = -base y, tool z = -base z), external force ``force``
    (base frame, N), read through a sensor with :data:`OFFSET`."""
    f = np.asarray(force, dtype=float) * [1.0, -1.0, -1.0]
    return {
        "tcp_pos": np.asarray(pos, dtype=float),
        "tcp_quat": np.array([0.0, 1.0, 0.0, 0.0]),
        "wrench": np.r_[f, 0.0, 0.0, 0.0] + OFFSET,
        "gripper": np.array([opening]),
    }


def _drive(policy: BoxPickPolicy, state, pos, force=(0.0, 0.0, 0.0)):
    return policy.predict(_obs(pos, force), state)


def test_contact_stops_he_and_reparameterises_its_children(learned):
    policy = learned.policy
    start = np.array([0.48, 0.20, 0.12])
    _, state = policy.predict(_obs(start), None, episode_start=True)
    while state.phase == "tare":  # the start pose held while the sensor is tared: its offset is removed
        _, state = _drive(policy, state, start)
    assert state.skill == 0 and state.phase == "move"
    np.testing.assert_allclose(state.offset, OFFSET)
    np.testing.assert_array_equal(state.thresholds[:2], policy.thresholds[:2])  # a quiet sensor: the learned ones
    nominal = SkillTree(state.relations, policy.tree.skills, policy.tree.anchors)  # state.relations: updated below
    nominal_contact, nominal_he1, nominal_gc2, place = (
        nominal.relations.goal(0),
        nominal.goal(1),
        nominal.goal(2),
        nominal.goal(3),
    )
    # Follow HE0's motion in free space past its exploration start: no contact is registered.
    steps = int(np.ceil(policy.explore_after[0] * policy.control_hz)) + 2
    for _ in range(steps):
        _, state = _drive(policy, state, state.target_p)
    assert state.skill == 0 and state.armed
    # A touch 30 mm before the mean demonstrated one (the sweep goes -y), the force against the motion.
    contact = nominal_contact + np.array([0.0, 0.03, 0.0])
    action, state = _drive(policy, state, contact, force=(0.0, 2.0 * policy.thresholds[0, 0], 0.0))
    assert state.skill == 1 and 0 in state.contacts
    np.testing.assert_allclose(state.contacts[0], contact)
    tree = SkillTree(state.relations, policy.tree.skills, policy.tree.anchors)
    shift = contact - nominal_contact
    np.testing.assert_allclose(tree.relations.goal(0), contact)
    np.testing.assert_allclose(tree.goal(1) - nominal_he1, shift, atol=1e-12)  # child follows its parent
    np.testing.assert_allclose(tree.goal(2) - nominal_gc2, shift, atol=1e-12)  # and the grandchild
    np.testing.assert_allclose(tree.goal(3), place)  # the root-relative place skill does not move
    # HE1 starts where the robot is, still pressing on the box: the old contact does not stop it.
    np.testing.assert_allclose(action[:3], contact, atol=0.01)
    _, state = _drive(policy, state, contact, force=(0.0, 2.0 * policy.thresholds[1, 0], 0.0))
    assert state.skill == 1 and not state.armed
    # The fitted policy itself is untouched (each episode works on copies).
    np.testing.assert_allclose(
        SkillTree(policy.tree.relations, policy.tree.skills, policy.tree.anchors).goal(1), nominal_he1
    )


class _KeyLog(dict):
    """An observation that records which keys the policy reads."""

    read: set[str] = set()

    def __getitem__(self, key):
        _KeyLog.read.add(key)
        return super().__getitem__(key)


def _run(env: gym.Env, policy, seed: int, arrangement) -> Iterator[tuple[dict, dict]]:
    obs, _ = env.reset(seed=seed, options={"arrangement": arrangement})
    state = None
    while True:
        action, state = policy.predict(_KeyLog(obs), state, episode_start=state is None)
        obs, _, terminated, truncated, info = env.step(action)
        yield obs, info
        if terminated or truncated:
            return


def test_touch_only_policy_picks_an_unseen_arrangement_reading_no_privileged_key(learned):
    env = _env(privileged=True)  # the policy is handed the privileged keys too, and must not read them
    _KeyLog.read = set()
    try:
        *_, (obs, info) = _run(env, learned.policy, seed=3, arrangement=("p11", "p12", "p21", "p22"))
    finally:
        env.close()
    assert info["is_success"] and info["target"] == "p22" and not info["boxes_disturbed"]
    assert _KeyLog.read == {"tcp_pos", "tcp_quat", "wrench", "gripper"}
    assert any(k.startswith("priv_") for k in obs)


def test_touch_test_is_derived_from_the_tared_noise(learned):
    """The thresholds are the learned ones raised to k times the tared noise's RMS norm, behind the weakest
    first-order low-pass (at most seed 004's 1 Hz) that brings that floor down to the smallest learned one."""
    policy = learned.policy
    rng = np.random.default_rng(0)
    std = np.array([0.7, 0.7, 0.7, 0.05, 0.05, 0.05])
    tare = Tare()
    for sample in rng.normal(OFFSET, std, size=(15, 6)):
        tare = tare.add(sample)
    thresholds, alpha = policy.detection(tare)
    k, n = policy.params.noise_factor, tare.count
    alpha_min = lowpass_alpha(policy.params.min_filter_hz, 1.0 / policy.control_hz)
    for m, channels in enumerate((slice(0, 3), slice(3, 6))):
        floor = k * np.linalg.norm(tare.std[channels]) * np.sqrt(1 + 1 / n)
        assert floor > np.nanmin(policy.thresholds[:, m])  # this noise is above the learned thresholds
        a = alpha[channels][0]
        np.testing.assert_allclose(alpha[channels], a)
        assert alpha_min <= a < 1.0
        filtered = floor * lowpass_noise_gain(a)
        assert filtered == pytest.approx(np.nanmin(policy.thresholds[:, m])) or a == pytest.approx(alpha_min)
        np.testing.assert_allclose(thresholds[:2, m], np.maximum(policy.thresholds[:2, m], filtered))
    assert np.isnan(thresholds[2:]).all()
    # an ideal sensor: no filter, the learned thresholds
    quiet, ones = policy.detection(Tare().add(OFFSET).add(OFFSET))
    np.testing.assert_array_equal(quiet, policy.thresholds)
    np.testing.assert_array_equal(ones, 1.0)


def test_policy_picks_through_a_biased_noisy_sensor(learned):
    """A wrench estimate's noise (0.7 N, 0.05 N m) and a per-episode offset (3 N, 0.2 N m) far above the learned
    thresholds (0.7-1.2 N): the tare takes the offset out and the touch test clears the noise."""
    noise = FTNoise(noise_std=(0.7,) * 3 + (0.05,) * 3, bias_std=(3.0,) * 3 + (0.2,) * 3)
    env = _env(ft_noise=noise)
    try:
        for seed, arrangement in ((11, ("p11",)), (12, ("p11", "p21", "p22"))):
            *_, (_, info) = _run(env, learned.policy, seed, arrangement)
            assert info["is_success"] and not info["boxes_disturbed"], (seed, info)
    finally:
        env.close()


def test_save_load_round_trip_gives_identical_actions(learned, tmp_path):
    loaded = policies.load(policies.save(learned.policy, tmp_path / "box_pick"))
    assert isinstance(loaded, BoxPickPolicy)
    env = _env()
    try:
        obs, _ = env.reset(seed=5, options={"arrangement": ("p11",)})
        state_a = state_b = None
        for _ in range(120):  # through the approach and into the sweep
            obs = public_observation(obs)
            a, state_a = learned.policy.predict(obs, state_a)
            b, state_b = loaded.predict(obs, state_b)
            np.testing.assert_array_equal(a, b)
            obs, *_ = env.step(a)
    finally:
        env.close()


def test_quick_experiment_rows_and_figures(data_root, tmp_path):
    (experiment,) = CARD.experiments
    ctx = Context(quick=True, data_root=data_root, plots_dir=tmp_path, robot=ROBOT, quiet=True)
    rows = experiment.run(ctx)
    assert [r.label for r in rows] == ["p11", "p11+p21+p22", "p11+p12+p21"]
    assert [r.extra["seen"] for r in rows] == [True, True, False]
    for r in rows:
        assert set(r.ours) == {"success_rate", "touches_mean", "completion_time_s", "peak_force_n", "disturbed_rate"}
        assert r.ours["success_rate"] == 1.0 and r.ours["disturbed_rate"] == 0.0 and r.extra["failures"] == {}
        assert r.ours["touches_mean"] >= 3 and 0.0 < r.ours["peak_force_n"] < 30.0
    assert sorted(p.rsplit("/", 1)[-1] for p in ctx.plots) == [
        "box_pick_fig3_relation_tree.png",
        "box_pick_fig7_exploration.png",
        "box_pick_fig9_execution.png",
    ]
    assert all((tmp_path / p.rsplit("/", 1)[-1]).stat().st_size > 10_000 for p in ctx.plots)


def test_demonstrations_recorded_through_the_papers_sensor_teach_a_working_policy(tmp_path):
    """Seed 004's two demos recorded through its JR3 (``ft_noise="paper"``: noise, a 2-4 N bias, drift): the fit
    tares each over the teacher's start hold and measures its noise there; the free motion's largest norms (noise)
    no longer hide the 1.3 N touches, and the policy picks through the same sensor."""
    data = cached_dataset(tmp_path, "box_pick", ROBOT, 2, 0, quiet=True, env_kwargs={"ft_noise": "paper"})
    learned = learn(load_episodes(data, 2))
    he = np.isfinite(learned.thresholds[:, 0]) | np.isfinite(learned.thresholds[:, 1])
    assert he.sum() == 2  # HE0, HE1: no touch read into the noise
    env = _env(ft_noise="paper")
    try:
        *_, (_, info) = _run(env, learned.policy, 12, ("p11", "p21", "p22"))
        assert info["is_success"] and not info["boxes_disturbed"], info
    finally:
        env.close()
