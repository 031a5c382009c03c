"""Glue-v0: the seed 002 teacher succeeds with the paper's phases, variants change the scene, metrics, bad keywords."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401 - registers the envs
from demos import glue_teacher
from demos.glue_teacher import GlueTeacherParams, teach
from demos.teaching import teacher_env
from force_envs.control.admittance import AdmittanceParams
from force_envs.tasks.glue import BOARD_TOP, MEMBRANE_BASE, MEMBRANE_HEIGHT, membrane_surface

PHASES = ["transfer", "descend", "press", "glide", "hold", "lift"]


def _env(**kwargs) -> gym.Env:
    kwargs.setdefault("robot", "floating")
    return gym.make("force_envs/Glue-v0", control="impedance", control_hz=glue_teacher.RATE_HZ, **kwargs)


def _demo(seed: int, **kwargs) -> tuple[dict, list]:
    trace: list = []
    info = teach(_env(**kwargs), np.random.default_rng(seed), GlueTeacherParams(), seed=seed, trace=trace)
    return info, trace


@pytest.fixture(scope="module")
def pcb_demo():
    return _demo(0)


def _assert_success(info: dict) -> None:
    assert info["is_success"], info
    assert info["glue_coverage"] >= 0.9 and info["force_rmse"] <= 1.0 and info["impact_force"] <= 10.0
    assert info["component_contact_steps"] == 0 and info["retracted"]


def test_teacher_glues_the_pcb(pcb_demo):
    info, _ = pcb_demo
    _assert_success(info)
    assert abs(info["mean_force"] - 5.0) < 0.5 and info["path_error_max"] < 0.0025


def test_demonstration_has_the_papers_phases_and_gain_schedule(pcb_demo):
    _, trace = pcb_demo
    phases = [p for i, (p, *_) in enumerate(trace) if i == 0 or trace[i - 1][0] != p]
    assert phases == PHASES
    touching = np.array([t[3] > 0 for t in trace])
    detected = np.array([t[1] for t in trace])
    first_touch, first_alarm = int(np.argmax(touching)), int(np.argmax(detected))
    assert 0 <= first_alarm - first_touch <= 10  # CUSUM (eq. 8) within 20 ms of the impact
    p = AdmittanceParams()
    boost = trace[first_alarm + 5][2]
    assert boost.min() > p.boost_damping - 20.0  # all axes damped on impact (seed 002 Fig. 7)
    glide = np.array([t[2] for t in trace if t[0] == "glide" and t[1]])
    assert np.median(glide[:, 2]) > 5 * np.median(glide[:, :2])  # the normal axis keeps the high damping
    assert np.all(trace[-1][2] < 2 * p.damping) and not trace[-1][1]  # lifted off: free-air damping again


def test_teacher_glues_the_membrane():
    info, _ = _demo(1, workpiece="membrane")
    _assert_success(info)


def test_teacher_glues_on_the_jaco():
    info, _ = _demo(2, robot="jaco")
    _assert_success(info)


def test_teacher_glues_through_the_papers_sensor():
    """Seed 002's UR10e (``ft_noise="paper"``: 1 N of noise, a 2.75 N bias, drift), seen through the teacher's
    zeroed view (as every recording is, :func:`demos.teaching.teacher_env`): the teaching controller's CUSUM and
    release are designed for that noise and the person notices a touch above it, so most demonstrations meet the
    task's bounds (with the ideal sensor's detector it false-alarmed 0.2 s in, never released, the impact reached
    13 N and none did: the robustness table's 0/20)."""
    rate = glue_teacher.RATE_HZ
    paper = {"ft_noise": "paper"}
    env = teacher_env(glue_teacher.ENV_ID, paper, robot="floating", control="impedance", control_hz=rate)
    infos = [teach(env, np.random.default_rng(seed), GlueTeacherParams(), seed=seed) for seed in range(5)]
    met = [bool(i["is_success"]) for i in infos]
    assert sum(met) >= 3, [(i["force_rmse"], i["impact_force"], i["glue_coverage"]) for i in infos]
    assert all(i["impact_force"] <= 10.0 for i in infos)


def test_workpiece_variants_change_the_scene_and_the_path():
    pcb, membrane = _env(), _env(workpiece="membrane")
    obs_p, _ = pcb.reset(seed=0)
    obs_m, _ = membrane.reset(seed=0)
    names = lambda env: {env.unwrapped.model.body(i).name for i in range(env.unwrapped.model.nbody)}  # noqa: E731
    assert "pcb_components" in names(pcb) and "pcb_components" not in names(membrane)
    assert pcb.unwrapped.model.nhfield == 0 and membrane.unwrapped.model.nhfield == 1
    np.testing.assert_allclose(obs_p["path_points"][:, 2], BOARD_TOP)
    np.testing.assert_allclose(obs_p["path_normals"], np.tile([0.0, 0.0, 1.0], (32, 1)))
    z = obs_m["path_points"][:, 2]
    assert z[0] == pytest.approx(MEMBRANE_BASE) and z.max() > MEMBRANE_BASE + 0.015  # flat start, onto the peak
    assert obs_p["process_force"][0] == 5.0
    assert _env(process_force=3.0).reset(seed=0)[0]["process_force"][0] == 3.0


def test_membrane_is_flat_in_the_missing_quadrant_and_peaks_at_20_mm():
    u = np.linspace(0.001, 0.1, 50)
    np.testing.assert_array_equal(membrane_surface(u, -u[::-1]), 0.0)
    g = np.linspace(-0.1, 0.1, 201)
    h = membrane_surface(*np.meshgrid(g, g))
    assert h.max() == pytest.approx(MEMBRANE_HEIGHT, rel=0.01) and h.min() >= 0.0
    assert np.abs(np.diff(h, axis=0)).max() < 0.001  # continuous (1 mm grid)


def test_offset_moves_the_workpiece_and_the_path():
    env = _env()
    a, _ = env.reset(seed=0, options={"offset": (0.0, 0.0)})
    b, _ = env.reset(seed=0, options={"offset": (0.006, -0.004)})
    np.testing.assert_allclose(b["path_points"] - a["path_points"], np.tile([0.006, -0.004, 0.0], (32, 1)))
    body = env.unwrapped.model.body("workpiece").id
    np.testing.assert_allclose(env.unwrapped.model.body_pos[body][:2], [0.466, -0.004])


def test_glue_model_spreads_dwell_along_the_path():
    env = _env()
    env.reset(seed=0)
    task = env.unwrapped.task
    ds = 0.0005
    for s in np.arange(0.0, task.length / 2, ds):  # constant speed over the first half
        task._deposit(float(s), 0.01)
        task._prev_s = float(s)
    stats = task.glue_statistics()
    assert stats["glue_coverage"] == pytest.approx(0.5, abs=0.02)
    first = task._glue[task._interior][: int(task.length / 2 / 0.002) - 5]
    assert first.std() / first.mean() < 0.02  # even bead where the speed was even
    assert task._glue.sum() == pytest.approx(0.01 * len(np.arange(0.0, task.length / 2, ds)))


def test_metrics_at_episode_end_and_no_success_without_work():
    env = _env(max_episode_seconds=0.05)
    obs, _ = env.reset(seed=0)
    hold = np.r_[obs["tcp_pos"], obs["tcp_quat"], [3000] * 3, [1, 0, 0, 0], [50] * 3, [1], [0] * 6]
    done, info = False, {}
    while not done:
        _, _, term, trunc, info = env.step(hold.astype(np.float32))
        done = term or trunc
    for key in ("impact_force", "force_rmse", "path_error", "glue_coverage", "bead_cv", "bead_width", "retracted"):
        assert key in info
    assert not info["is_success"] and info["glue_coverage"] == 0.0


@pytest.mark.parametrize("kwargs", [{"workpiece": "wood"}, {"process_force": 0.0}, {"process_force": 50.0}])
def test_bad_keywords_raise(kwargs):
    with pytest.raises(ValueError, match="workpiece|process_force"):
        gym.make("force_envs/Glue-v0", robot="floating", **kwargs)
