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
from demos import glue_teacher
from force_envs.tasks.glue import BOARD_TOP, GlueTask
from policies.experiments import cached_dataset
from policies.protocol import public_observation
from policies.tasks.glue import experiments as E
from policies.tasks.glue.data import contact_and_normals, demo_from_episode, main_contact_onset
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


def _synthetic_log(noise: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray, float, int, int]:
    """A 10 s log at 500 Hz: descent at 1 cm/s in free air, a touch at 2.0 s building up to 5 N over 0.2 s while
    the tool presses on for 0.1 s and stops, a glide at 2 cm/s along x, the push let go over 0.1 s at 7.5 s, then a
    lift; force noise ``noise`` N per axis. Returns velocity, force, dt and the touch and release samples."""
    dt, n = 0.002, 5000
    t = np.arange(n) * dt
    v = np.zeros((n, 3))
    v[t < 2.1, 2] = -0.01
    v[(t >= 2.2) & (t < 7.5), 0] = 0.02
    v[t >= 7.6, 2] = 0.02
    press = np.clip((t - 2.0) / 0.2, 0.0, 1.0) * np.clip((7.6 - t) / 0.1, 0.0, 1.0) * 5.0
    f = np.zeros((n, 3))
    f[:, 2] = press
    f[:, 0] = -0.1 * press * (v[:, 0] > 0)  # friction against the glide
    f += np.random.default_rng(seed).normal(0.0, noise, (n, 3))
    return v, f, dt, int(2.0 / dt), int(7.6 / dt)


@pytest.mark.parametrize("noise", [1.0, 2.0])
def test_a_noisy_log_is_segmented_at_the_touch_and_the_release_with_inward_normals(noise):
    """Through 1 N of noise (the UR10e) or 2 N (twice it) the replayed detector designed for it detects late and
    releases late; the fit moves the contact to where the force arrived and left and starts the normal from the
    pressed force (it pointed out of the surface, initialised from a non-approach velocity, on UR10e recordings). At
    2 N the detector's own release filter (~2 s) would smear the push over the descent before it: the edges are read
    through one no slower than ``EDGE_TIME``."""
    v, f, dt, touch, release = _synthetic_log(noise)
    flags, normals = contact_and_normals(v, f, dt, np.full(3, noise))
    k = main_contact_onset(flags)
    stop = k + int(np.argmin(np.r_[flags[k:], False]))
    assert abs(k - touch) * dt < 0.15 and abs(stop - release) * dt < 0.15, (k * dt, stop * dt)
    inward = np.degrees(np.arccos(np.clip(-normals[k:stop, 2], -1.0, 1.0)))
    assert np.median(inward) < 10.0, np.median(inward)
    quiet_flags, _ = contact_and_normals(*_synthetic_log(0.0)[:3])  # the ideal log: the teacher's own detector
    assert quiet_flags[touch + 25 : release - 25].all() and not quiet_flags[: touch - 5].any()


def test_a_demonstration_recorded_through_the_papers_sensor_teaches_a_policy_that_glues_through_it(tmp_path):
    """Seed 002's UR10e (``ft_noise="paper"``) on the recording and on the run: one demonstration the teacher got
    right (env seed 1; the teacher's own success through this sensor is ~85 %) is segmented at its push and encoded
    with inward normals, and its policy glues the PCB through the same sensor."""
    paper = {"ft_noise": "paper"}
    data = cached_dataset(tmp_path, "glue", ROBOT, 1, 1, env_kwargs=paper, quiet=True)
    policy = fit({"glue": data})
    spec = get_policy("glue", "lfd")
    env = gym.make(spec.task_env_id, **spec.gym_kwargs(ROBOT, paper))
    try:
        episode = policies.rollout(env, policy, seed=10000)
    finally:
        env.close()
    info = episode.info
    assert info["is_success"], {k: info[k] for k in ("force_rmse", "impact_force", "glue_coverage", "retracted")}


def test_the_teacher_repeats_a_failed_demonstration_and_the_fit_takes_the_good_one(tmp_path):
    """Through the UR10e the teacher's first attempt at env seed 0 fails (on the floating tool); the person teaches
    again (:func:`demos.glue_teacher.record`), every attempt is in the dataset, and the fit skips the failed one by
    the recorded verdict."""
    data = cached_dataset(tmp_path, "glue", ROBOT, 1, 0, env_kwargs={"ft_noise": "paper"}, quiet=True)
    verdicts = [bool(np.asarray(ep.infos["is_success"]).reshape(-1)[-1]) for ep in data.iterate_episodes()]
    assert verdicts[0] is False and verdicts[-1] is True and 2 <= len(verdicts) <= glue_teacher.ATTEMPTS
    good = next(ep for ep, ok in zip(data.iterate_episodes(), verdicts, strict=True) if ok)
    expected = fit_demo(demo_from_episode(good.observations))
    np.testing.assert_array_equal(fit({"glue": data}).approach.weights, expected.approach.weights)

    class NoneGood:
        @staticmethod
        def iterate_episodes():
            return (ep for ep, ok in zip(data.iterate_episodes(), verdicts, strict=True) if not ok)

    with pytest.raises(ValueError, match="no successful demonstration"):
        fit({"glue": NoneGood()})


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
    assert seen <= {"tcp_pos", "tcp_quat", "wrench_world", "path_points"}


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
