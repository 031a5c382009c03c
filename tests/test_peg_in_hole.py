"""PegInHole-v0 (seed 000 sec. 4.2): fits, per-episode errors, hidden hole pose, metrics, and the teacher."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from demos.peg_teacher import RATE_HZ, InsertionPerson, RobotProgram, demonstrate, record
from force_envs.tasks.peg_in_hole import FITS, HOLE_NOMINAL_POS, INSERTED_DEPTH, PegInHoleTask

ENV = "force_envs/PegInHole-v0"


def _env(**kw) -> gym.Env:
    return gym.make(ENV, robot="floating", control="impedance", control_hz=RATE_HZ, **kw)


@pytest.fixture(scope="module")
def demo_infos():
    """Three teacher demonstrations on the floating robot and their final infos."""
    env = _env(privileged=True)
    return [demonstrate(env, seed, RobotProgram(), InsertionPerson()) for seed in (0, 1, 2)]


def test_teacher_inserts_the_peg(demo_infos):
    for info in demo_infos:
        assert info["is_success"] and info["success"]
        assert info["insertion_depth"] >= INSERTED_DEPTH
        assert info["tip_lateral"] < PegInHoleTask().hole_radius
        assert 0.0 < info["completion_time"] < 30.0


def test_teacher_inserts_the_peg_on_the_jaco():
    env = gym.make(ENV, robot="jaco", control="impedance", control_hz=RATE_HZ)
    info = demonstrate(env, 0, RobotProgram(), InsertionPerson())
    assert info["is_success"] and info["completion_time"] < 15.0


def test_episode_metrics_at_the_end(demo_infos):
    for info in demo_infos:
        for key in ("completion_time", "contact_force_mean", "contact_force_std", "max_depth", "energy"):
            assert np.isfinite(info[key]), key
        assert 2.0 < info["contact_force_mean"] < 30.0  # the teacher presses with ~8 N
        assert info["contact_force_std"] > 0.0
        assert info["energy"] > 0.0


def test_fits_keep_the_papers_order():
    clearances = [PegInHoleTask(fit=f).clearance for f in ("peg1_hole1", "peg1_hole2", "peg1_hole3", "peg1_hole4")]
    assert np.all(np.diff(clearances) > 0)
    # ISO 286 mean clearance of H7/h6 at 10 mm is 12 um; the default scale is 4, scale 1 gives the paper's value.
    assert PegInHoleTask(clearance_scale=1.0).clearance == pytest.approx(12e-6)
    assert PegInHoleTask().clearance == pytest.approx(48e-6)


def test_fit_changes_the_scene():
    sizes = {}
    for fit in ("peg1_hole1", "peg2_hole5", "peg3_hole6"):
        env = _env(fit=fit)
        obs, _ = env.reset(seed=0)
        model = env.unwrapped.model
        peg = model.geom("tool_pad_0")
        wall = model.geom("hole_wall_0")
        sizes[fit] = (2 * model.geom_size[peg.id][0], obs["hole_nominal_size"][0])
        # The wall's inner face sits at the hole radius: the peg radius plus half the clearance.
        task = env.unwrapped.task
        inner = np.linalg.norm(model.geom_pos[wall.id][:2]) - model.geom_size[wall.id][0]
        assert inner == pytest.approx(task.peg_radius + task.clearance / 2, abs=1e-9)
    assert sizes["peg1_hole1"] == pytest.approx((0.010, 0.010))
    assert sizes["peg2_hole5"] == pytest.approx((0.008, 0.008))
    assert sizes["peg3_hole6"] == pytest.approx((0.012, 0.012))


def test_errors_are_drawn_within_the_papers_ranges_and_hidden():
    env = _env(privileged=True)
    offsets, tilts = [], []
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        offsets.append(obs["priv_hole_pos"][:2] - np.array(HOLE_NOMINAL_POS[:2]))
        tilts.append(np.degrees(np.arccos(obs["priv_hole_axis"][2])))
        np.testing.assert_allclose(obs["hole_nominal_pos"], HOLE_NOMINAL_POS)
    offsets = np.asarray(offsets)
    assert np.abs(offsets).max() <= 0.006 and np.abs(offsets).max() > 0.004
    assert max(tilts) <= 20.0 * np.sqrt(2) and max(tilts) > 10.0
    public, _ = _env().reset(seed=3)
    assert not [k for k in public if k.startswith("priv_")]


def test_reset_options_set_the_errors():
    env = _env(privileged=True)
    obs, _ = env.reset(seed=0, options={"hole_offset": (0.002, -0.001), "hole_tilt": (0.0, 10.0)})
    np.testing.assert_allclose(obs["priv_hole_pos"], np.array(HOLE_NOMINAL_POS) + [0.002, -0.001, 0.0])
    np.testing.assert_allclose(obs["priv_hole_axis"], [np.sin(np.radians(10.0)), 0.0, np.cos(np.radians(10.0))])


def test_tilted_peg_jams_and_an_aligned_one_goes_in():
    """The fit is tight: pushed straight down, an aligned peg enters, a 20 degree misaligned one jams at the mouth."""
    from force_envs.control.command import ImpedanceCommand, impedance_action

    depths = {}
    for tilt in (0.0, 20.0):
        env = _env()
        obs, _ = env.reset(seed=0, options={"hole_offset": (0.0, 0.0), "hole_tilt": (tilt, 0.0)})
        hold = ImpedanceCommand(
            pos=obs["tcp_pos"], quat=obs["tcp_quat"], stiffness_pos=[2000, 2000, 0], wrench=[0, 0, -8, 0, 0, 0]
        )
        for _ in range(int(2 * RATE_HZ)):
            _, _, terminated, _, info = env.step(impedance_action(hold))
            if terminated:
                break
        depths[tilt] = info["insertion_depth"]
    assert depths[0.0] >= INSERTED_DEPTH
    assert depths[20.0] < 0.01


@pytest.mark.parametrize(
    "kwargs",
    [{"fit": "hole1"}, {"fit": "peg1_hole5"}, {"clearance_scale": 0.0}, {"position_error": -0.001}, {"tilt_error": 45}],
)
def test_bad_keywords_raise(kwargs):
    with pytest.raises(ValueError):
        PegInHoleTask(**kwargs)


def test_every_fit_is_listed():
    assert sorted(FITS) == ["peg1_hole1", "peg1_hole2", "peg1_hole3", "peg1_hole4", "peg2_hole5", "peg3_hole6"]


def test_record_interface_repeats_bit_for_bit():
    def rollout() -> tuple[list[bool], list[np.ndarray]]:
        run, env, successes = record("floating", 1, seed=4)
        wrenches: list[np.ndarray] = []

        class Log(gym.Wrapper):
            def step(self, action):
                out = self.env.step(action)
                wrenches.append(out[0]["wrench"])
                return out

        run(Log(env))
        return successes, wrenches

    (s1, w1), (s2, w2) = rollout(), rollout()
    assert s1 == s2 == [True]
    np.testing.assert_array_equal(np.asarray(w1), np.asarray(w2))
