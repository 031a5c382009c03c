"""Seed 002's gluing skill from one demonstration (policies/tasks/glue): segmentation, goal modulation, force ramp,
success on a seeded episode, save/load, no privileged reads, the experiment's metrics."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from observations import KeyLog

import force_envs  # noqa: F401 - registers the envs
import policies
from force_envs.tasks.glue import BOARD_TOP, GlueTask
from policies.experiments import cached_dataset
from policies.protocol import public_observation
from policies.tasks.glue import experiments as E
from policies.tasks.glue.data import demo_from_episode
from policies.tasks.glue.fit import fit, fit_demo
from policies.tasks.glue.policy import STAGES
from policies.tasks.registry import experiments, get_policy

ROBOT = "floating"


@pytest.fixture(scope="module")
def dataset(shared_datasets):
    return cached_dataset(shared_datasets, "glue", ROBOT, 1, 0, quiet=True)


@pytest.fixture(scope="module")
def demo(dataset):
    return demo_from_episode(next(iter(dataset.iterate_episodes())).observations)


@pytest.fixture(scope="module")
def policy(dataset):
    return fit({"glue": dataset})


@pytest.fixture(scope="module")
def episode(policy):
    """One seeded episode at the demonstration's workpiece offset on a privileged env; the policy is handed the
    full observation (priv_* keys included) through a recorder."""
    env = gym.make(
        "force_envs/Glue-v0", robot=ROBOT, control="impedance", control_hz=policy.control_hz, privileged=True
    )
    obs, _ = env.reset(seed=3, options={"offset": tuple(E.demo_offset(policy, "pcb"))})
    seen: set[str] = set()
    log = {"obs": [], "action": [], "stage": [], "goal": [], "force": [], "contact": []}
    state, start = None, True
    while True:
        action, state = policy.predict(KeyLog(obs, seen), state=state, episode_start=start)
        log["obs"].append(public_observation(obs))
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        for key, value in (
            ("action", action),
            ("stage", policy.stage),
            ("goal", policy.goal.copy()),
            ("force", policy.target_force),
            ("contact", info["in_contact"]),
        ):
            log[key].append(value)
        if terminated or truncated:
            env.close()
            return log, info, seen


def test_demo_is_segmented_at_the_cusum_contact(demo):
    k = demo.contact_index
    assert not demo.in_contact[:k].any() and demo.in_contact[k]
    assert abs(demo.pos[k, 2] - BOARD_TOP) < 0.002  # the approach ends on the board
    normals = demo.process_normals()
    assert np.isfinite(normals).all() and len(normals) == len(demo.pos) - k
    assert np.degrees(np.arccos(-normals[:, 2])).max() < 3.0  # flat board: the inward normal points down
    assert demo.pos[-1, 2] > demo.pos[k, 2] + 0.015  # the process phase includes the retraction (>= 20 mm)
    assert not demo.in_contact[-1]


def test_a_contact_detected_at_the_start_of_the_recording_is_refused(demo):
    """A detector that fires on sensor noise a few samples in leaves an approach too short for its DMP at the
    demonstration's rate (it would diverge on the first steps): the fit says so instead of emitting inf targets."""
    k = demo.contact_index
    flags, normals = demo.in_contact.copy(), demo.normals.copy()
    flags[4:k], normals[4:k] = True, demo.normals[k]  # in contact from the 5th sample on
    early = dataclasses.replace(demo, contact_index=4, in_contact=flags, normals=normals)
    with pytest.raises(ValueError, match="approach segment lasts 8 ms"):
        fit_demo(early)
    late = dataclasses.replace(early, contact_index=k - 40)  # a detection 80 ms early leaves a long approach
    late.in_contact[: k - 40] = False
    assert fit_demo(late).control_hz == fit_demo(demo).control_hz


def test_policy_glues_the_pcb_from_one_demo(episode):
    _, info, _ = episode
    assert info["is_success"], info
    assert info["impact_force"] < 9.0 and abs(info["mean_force"] - 5.0) < 0.5


def test_stages_follow_seed_002_fig_4(episode):
    log, _, _ = episode
    stages = [s for i, s in enumerate(log["stage"]) if i == 0 or log["stage"][i - 1] != s]
    assert stages == list(STAGES)
    first_touch, detected = log["contact"].index(True), log["stage"].index("ramp")
    assert detected - first_touch <= 25  # CUSUM within 50 ms of the touch
    assert not any(log["contact"][: log["stage"].index("modulate")])  # the raised goal keeps the approach off


def test_goal_moves_along_the_normal_at_the_set_speed_until_contact(episode, policy):
    log, _, _ = episode
    modulating = [i for i, s in enumerate(log["stage"]) if s == "modulate"]
    goals = np.array([log["goal"][i] for i in modulating])
    step = np.diff(goals, axis=0)
    expected = policy.params.modulation_speed / policy.control_hz * policy.encoded_normal(1.0)
    np.testing.assert_allclose(step, np.broadcast_to(expected, step.shape), atol=1e-12)
    assert log["stage"][modulating[-1] + 1] == "ramp"


def test_force_target_ramps_from_zero_after_contact(episode, policy):
    log, _, _ = episode
    ramp = np.array([f for f, s in zip(log["force"], log["stage"], strict=True) if s == "ramp"])
    assert ramp[0] < 0.05 * policy.params.process_force
    assert np.all(np.diff(ramp) > 0)
    np.testing.assert_allclose(
        np.diff(ramp), policy.params.process_force / (policy.params.ramp_time * policy.control_hz), rtol=1e-6
    )
    assert len(ramp) == pytest.approx(policy.params.ramp_time * policy.control_hz, abs=1.5)  # + the detection step
    process = [f for f, s in zip(log["force"], log["stage"], strict=True) if s == "process"]
    np.testing.assert_allclose(process, policy.params.process_force, rtol=1e-9)  # held after the ramp
    assert log["force"][-1] == 0.0  # retraction: the force target is off


def test_policy_reads_no_privileged_key(episode):
    _, _, seen = episode
    assert seen and not any(k.startswith("priv_") for k in seen)
    assert seen <= {"tcp_pos", "tcp_quat", "tcp_linvel", "wrench_world", "path_points"}


def test_save_load_gives_identical_actions(episode, policy, tmp_path):
    log, _, _ = episode
    loaded = policies.load(policies.save(policy, tmp_path / "glue"))
    n = log["stage"].index("process") + 200  # through approach, modulation, ramp and into the process
    state = None
    for k in range(n):
        action, state = loaded.predict(log["obs"][k], state=state, episode_start=k == 0)
        np.testing.assert_array_equal(action, log["action"][k])


def test_registered_and_moved_offsets_stay_in_range(policy):
    assert get_policy("glue").fit is fit and "glue_execution" in experiments()
    home = E.demo_offset(policy, "pcb")
    offsets = E.moved_offsets(home, 10)
    assert all(np.all(np.abs(o) <= 0.01) for o in offsets)
    moved = [np.linalg.norm(o - home) for o in offsets]
    assert max(moved) <= E.MOVE + 1e-12 and np.mean(moved) > 0.5 * E.MOVE


def test_membrane_parts_and_episode_metrics():
    task = GlueTask("membrane")
    task.offset = np.zeros(2)
    cx, cy = E.CENTER
    assert E.membrane_part(task, np.array([cx + 0.05, cy - 0.05])) == "flat"
    assert E.membrane_part(task, np.array([cx + 0.05, cy + 0.005])) == "edge"
    assert E.membrane_part(task, np.array([cx - 0.05, cy + 0.05])) == "curved"
    steps = [E._Step("approach", False, 0.0, 0.0, float("nan"), "")] * 3 + [
        E._Step("ramp", True, 2.0, 0.5, 4.0, "flat"),
        E._Step("process", True, 5.5, 0.1, 6.0, "flat"),
        E._Step("process", True, 3.0, 0.1, 12.0, "edge"),
        E._Step("process", False, 0.0, 0.0, float("nan"), ""),
    ]
    m = E.episode_metrics(steps, {"path_error": 0.001, "is_success": True}, 0.002, 5.0)
    assert m["impact_force_n"] == 5.5 and m["impact_tangential_n"] == 0.5
    assert m["process_force_mean_n"] == pytest.approx(8.5 / 3) and m["process_in_band_fraction"] == pytest.approx(1 / 3)
    assert m["normal_error_flat_deg"] == 5.0 and m["normal_error_edge_deg"] == 12.0
    assert "normal_error_curved_deg" not in m and m["path_error_mm"] == pytest.approx(1.0)
    assert m["execution_time_s"] == pytest.approx(7 * 0.002)
