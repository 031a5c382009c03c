"""Iron-v0 (seed 001 secs. 3.2-3.3): the S path, the pressed-state map, the board variants of Fig. 4 / Fig. 7 with
eq. 10's force profile, metrics, and the two-phase teacher."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from demos.iron_teacher import record
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.reference import DemoReference
from force_envs.tasks.iron import (
    BOARD_TOP_Z,
    IRON_QUAT,
    PATH_LENGTH,
    PRESS_FORCE,
    SURFACE_Z,
    eq10_force,
    fig7_command,
    path_waypoints,
    s_path,
)


def _make(**kw) -> gym.Env:
    return gym.make("force_envs/Iron-v0", robot="floating", control="impedance", control_hz=125, **kw)


def _command(pos, force: float = 0.0) -> np.ndarray:
    return impedance_action(
        ImpedanceCommand(pos=pos, quat=IRON_QUAT, stiffness_pos=[2000, 2000, 300], wrench=[0, 0, -force, 0, 0, 0])
    )


@pytest.fixture(scope="module")
def teacher_run():
    """Two phase-2 demonstrations on the floating robot: the episodes' observations and final infos."""
    run, env, successes = record("floating", 2, seed=0)
    episodes: list[dict] = []

    class Log(gym.Wrapper):
        def reset(self, **kw):
            obs, info = self.env.reset(**kw)
            episodes.append({"obs": [obs], "actions": [], "seed": kw.get("seed")})
            return obs, info

        def step(self, action):
            out = self.env.step(action)
            episodes[-1]["obs"].append(out[0])
            episodes[-1]["actions"].append(action)
            episodes[-1]["info"] = out[4]
            return out

    run(Log(env))
    return episodes, successes


def test_s_path_is_an_s_of_forward_backward_forward_legs():
    pts = path_waypoints()
    step = np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1)
    assert np.allclose(step, step.mean(), rtol=0.02) and np.all(pts[:, 2] == SURFACE_Z)
    s = np.linspace(0.0, PATH_LENGTH, 2000)
    xy, tangent = s_path(s)
    assert np.allclose(np.linalg.norm(tangent, axis=1), 1.0)
    assert np.max(np.linalg.norm(np.diff(xy, axis=0), axis=1)) < 1.1 * PATH_LENGTH / 1999  # continuous
    legs = [tangent[(s > a) & (s < b), 0] for a, b in ((0.01, 0.15), (0.22, 0.36), (0.42, 0.57))]
    assert np.all(legs[0] == 1.0) and np.all(legs[1] == -1.0) and np.all(legs[2] == 1.0)


def test_eq10_profile():
    assert eq10_force(0.0) == pytest.approx(0.0, abs=1e-12)
    assert eq10_force(1.0) == pytest.approx(-25.0 * (1 + np.exp(-1 / 6)))
    assert eq10_force(100.0) == pytest.approx(-25.0, abs=1e-5)
    assert eq10_force(np.array([0.0, 2.0])).shape == (2,)
    assert fig7_command(1.0).wrench[2] == pytest.approx(eq10_force(1.0))


def test_table_offset_moves_or_removes_the_board_and_stays_hidden():
    starts, tops = [], {}
    for offset in (0.0, -0.05, None):
        env = _make(table_offset=offset, privileged=True)
        obs, _ = env.reset(seed=4)
        m, task = env.unwrapped.model, env.unwrapped.task
        names = {m.geom(i).name for i in range(m.ngeom)}
        if offset is None:
            assert not {"board_plate", "garment_cloth"} & names
            assert obs["priv_surface_z"][0] == 0.0
        else:
            plate = m.geom("board_plate")
            tops[offset] = plate.pos[2] + plate.size[2]
            cloth = m.geom("garment_cloth")
            assert cloth.pos[2] + cloth.size[2] == pytest.approx(obs["priv_surface_z"][0]) == task.surface_z
        starts.append(obs["tcp_pos"])
        public = gym.make("force_envs/Iron-v0", robot="floating", table_offset=offset).reset(seed=4)[0]
        assert not [k for k in public if k.startswith("priv_")]
        np.testing.assert_array_equal(public["path_points"], path_waypoints())
    assert tops[0.0] == pytest.approx(BOARD_TOP_Z) and tops[-0.05] == pytest.approx(BOARD_TOP_Z - 0.05)
    np.testing.assert_array_equal(starts[0], starts[1])  # the start pose does not reveal the board height
    np.testing.assert_array_equal(starts[0], starts[2])


@pytest.mark.parametrize("bad", [0.5, -0.3, float("nan"), "low"])
def test_bad_table_offset_raises(bad):
    with pytest.raises((ValueError, TypeError), match="table_offset"):
        gym.make("force_envs/Iron-v0", table_offset=bad)


def test_bad_reference_raises():
    with pytest.raises(ValueError, match="DemoReference"):
        _make().reset(seed=0, options={"reference": [np.zeros((3, 3))]})


def test_fig7_force_tracking_in_the_three_cases():
    """Seed 001 Fig. 7: eq. 10 tracked on the board, reduced 5 cm lower, and the iron held in the air without it."""
    results = {}
    for offset in (0.0, -0.05, None):
        env = _make(table_offset=offset, max_episode_seconds=4.0)
        env.reset(seed=0)
        err, z = [], []
        for k in range(375):
            obs, _, _, _, info = env.step(impedance_action(fig7_command(k / 125)))
            if k >= 125:
                err.append(info["contact_force_true"] + eq10_force(k / 125))
                z.append(obs["tcp_pos"][2])
        results[offset] = (np.array(err), np.array(z))
    assert abs(np.mean(results[0.0][0])) < 3.0 and np.std(results[0.0][0]) < 1.5
    assert -20.0 < np.mean(results[-0.05][0]) < -10.0  # F^P = 300 N/m x 5 cm pulls up
    err, z = results[None]
    assert np.allclose(err, eq10_force(np.arange(125, 375) / 125))  # no contact force at all
    assert SURFACE_Z - 0.16 < z.min() < SURFACE_Z - 0.12  # sunk by F3 / 300 N/m, held off the table


def test_pressed_map_needs_contact_force_and_forward_motion():
    env = _make(privileged=True)
    env.reset(seed=0)
    task = env.unwrapped.task
    phases = [  # (x from, x to, target height above the garment (m), push (N), in contact, presses)
        (0.36, 0.46, 0.02, 0.0, False, False),  # forward in the air
        (0.46, 0.46, 0.0, 6.0, None, None),  # set it down
        (0.46, 0.36, 0.0, 6.0, True, False),  # in contact, but below PRESS_FORCE
        (0.36, 0.36, 0.0, 20.0, True, False),  # hard, but standing still
        (0.36, 0.46, 0.0, 20.0, True, True),  # forward and hard: presses
    ]
    for x0, x1, dz, push, touching, presses in phases:
        before = task.pressed.copy()
        for x in np.linspace(x0, x1, 250):
            obs, _, _, _, info = env.step(_command([x, -0.03, SURFACE_Z + dz], push))
        if touching is not None:
            assert info["in_contact"] == touching
            assert (task.pressed != before).any() == presses
    assert info["contact_force_true"] > PRESS_FORCE and info["pressed_fraction"] > 0.1
    pressed = task.pressed.copy()
    for x in np.linspace(0.46, 0.36, 250):  # backward and hard: wrinkles what was pressed
        obs, _, _, _, info = env.step(_command([x, -0.03, SURFACE_Z], 20.0))
    assert np.all(task.pressed <= pressed) and task.pressed.sum() < pressed.sum() - 1.0
    np.testing.assert_array_equal(obs["priv_pressed"].ravel(), task.pressed)


def test_teacher_succeeds_and_presses_harder_forward(teacher_run):
    episodes, successes = teacher_run
    assert successes == [True, True]
    for ep in episodes:
        info = ep["info"]
        assert info["pressed_fraction"] >= 0.9 and info["path_error"] < 0.005 and info["progress"] >= 0.99
        assert info["mean_force_forward"] > 2.5 * info["mean_force_backward"] > 5.0
        assert np.isnan(info["force_rmse_demo"])  # no reference given
    assert not np.array_equal(episodes[0]["actions"][200], episodes[1]["actions"][200])


def test_force_rmse_against_the_demonstrations(teacher_run):
    """A replay of demo 0's actions matches demo 0 exactly and differs from demo 1 by a few newtons."""
    episodes, _ = teacher_run
    logged = [
        {k: np.array([o[k] for o in ep["obs"][1:]]) for k in ("tcp_pos", "tcp_quat", "wrench_world")} for ep in episodes
    ]
    pos, quat = tuple(e["tcp_pos"] for e in logged), tuple(e["tcp_quat"] for e in logged)
    force = tuple(e["wrench_world"][:, :3] for e in logged)
    env = _make()
    for n_demos, (low, high) in ((1, (0.0, 0.0)), (2, (0.2, 4.0))):
        ref = DemoReference(pos[:n_demos], quat[:n_demos], force[:n_demos])
        env.reset(seed=episodes[0]["seed"], options={"reference": ref})
        for action in episodes[0]["actions"]:
            info = env.step(action)[4]
        assert low <= info["force_rmse_demo"] <= high and info["pos_rmse"] < 0.01


def test_one_jaco_teacher_episode():
    run, env, successes = record("jaco", 1, seed=3)
    run(env)
    assert successes == [True]
