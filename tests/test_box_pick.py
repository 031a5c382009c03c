"""BoxPick-v0 (seed 004 sec. V): arrangements, stable stacks, the gripper, the touch-driven teacher, its recording."""

from __future__ import annotations

import inspect

import gymnasium as gym
import numpy as np
import pytest

import demos.box_pick_teacher as teacher
import force_envs  # noqa: F401
from demos.recorder import write_dataset
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.tasks.box_pick import NAMES, cell_center, target_of, valid_arrangements

ENV = "force_envs/BoxPick-v0"


def _hold_action(obs: dict, gripper: float) -> np.ndarray:
    cmd = ImpedanceCommand(pos=obs["tcp_pos"], quat=obs["tcp_quat"], stiffness_pos=[1000.0] * 3)
    return np.r_[impedance_action(cmd), gripper].astype(np.float32)


@pytest.fixture(scope="module")
def floating_demos(tmp_path_factory):
    """Seed 004's two demonstrations and two random arrangements on the floating robot, recorded to Minari."""
    run, env, successes = teacher.record("floating", 4, seed=0)
    ds = write_dataset(env, run, "force_envs/box_pick/test-v0", tmp_path_factory.mktemp("ds"), description="test")
    return ds, successes


def test_paper_names_and_valid_arrangements():
    arrangements = valid_arrangements()
    assert len(arrangements) == 8 and ("p11", "p12", "p21", "p22") in arrangements
    assert all(("p12" not in a or "p11" in a) and ("p22" not in a or "p21" in a) for a in arrangements)
    # Demo A picks the upper box of column 2, demo B the residual box, Fig. 9's unseen set the bottom of column 2.
    assert target_of(("p11", "p21", "p22")) == "p22" and target_of(("p11",)) == "p11"
    assert target_of(("p11", "p12", "p21")) == "p21"
    assert cell_center("p22")[2] > cell_center("p21")[2] and cell_center("p21")[1] > cell_center("p11")[1]


def test_arrangement_keyword_and_reset_option_place_the_boxes():
    env = gym.make(ENV, robot="floating", privileged=True, arrangement=("p11", "p21", "p22"))
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs["priv_box_present"], [1, 0, 1, 1])
    for i in (0, 2, 3):
        assert np.linalg.norm(obs["priv_box_pos"][i] - cell_center(NAMES[i])) < 0.006
    assert obs["priv_box_pos"][1][2] < -0.1  # absent: parked under the table
    assert obs["priv_target"][0] == NAMES.index("p22")
    obs, _ = env.reset(seed=0, options={"arrangement": ["p11"]})
    np.testing.assert_array_equal(obs["priv_box_present"], [1, 0, 0, 0])
    _, _, _, _, info = env.step(env.action_space.sample())
    assert info["arrangement"] == ("p11",) and info["target"] == "p11"


def test_default_draws_random_valid_arrangements():
    env = gym.make(ENV, robot="floating")
    seen = set()
    for seed in range(12):
        env.reset(seed=seed)
        seen.add(env.unwrapped.task.current)
    assert len(seen) >= 4 and seen <= set(valid_arrangements())


@pytest.mark.parametrize(
    "kwargs",
    [
        {"arrangement": ("p12",)},
        {"arrangement": ("p11", "p33")},
        {"arrangement": ()},
        {"arrangement": ("p11", "p11")},
        {"arrangement": "p11"},
        {"box_mass": 2.0},
        {"placement_noise": -0.001},
    ],
)
def test_bad_keywords_raise(kwargs):
    with pytest.raises(ValueError):
        gym.make(ENV, robot="floating", **kwargs)


def test_bad_reset_option_raises():
    env = gym.make(ENV, robot="floating")
    with pytest.raises(ValueError, match="p22"):
        env.reset(seed=0, options={"arrangement": ("p11", "p22")})


def test_untouched_stacks_stay_put_and_gripper_closes():
    env = gym.make(ENV, robot="floating", control="impedance", control_hz=25, privileged=True)
    obs, _ = env.reset(seed=1, options={"arrangement": NAMES})
    assert env.action_space.shape == (25,) and obs["gripper"][0] == pytest.approx(0.09)
    base = env.unwrapped
    assert base.sensor.mass == pytest.approx(0.43)  # sensor, palm and both fingers below the F/T sensor
    hold = _hold_action(obs, 1.0)
    for _ in range(12):  # settle 0.5 s
        obs = env.step(hold)[0]
    settled = obs["priv_box_pos"].copy()
    for _ in range(500):  # 20 s
        obs = env.step(hold)[0]
    assert np.abs(obs["priv_box_pos"] - settled).max() < 1e-4
    assert np.abs(obs["wrench"][:3]).max() < 0.05  # gripper weight compensated
    for _ in range(13):  # 0.5 s with the pedal pressed
        obs = env.step(_hold_action(obs, -1.0))[0]
    assert obs["gripper"][0] < 0.002 and np.abs(obs["wrench"][:3]).max() < 0.05


def test_gripper_dimension_in_every_mode():
    for control, dim in (("delta_pose", 7), ("variable_impedance", 13), ("kinesthetic", 7)):
        env = gym.make(ENV, robot="floating", control=control)
        assert env.action_space.shape == (dim,)
        assert env.action_space.low[-1] == -1.0 and env.action_space.high[-1] == 1.0
        assert "gripper" in env.observation_space.spaces


def test_doing_nothing_fails_with_metrics():
    env = gym.make(ENV, robot="floating", max_episode_seconds=1.0)
    env.reset(seed=0)
    info: dict = {}
    truncated = False
    while not truncated:
        _, _, _, truncated, info = env.step(np.zeros(7, dtype=np.float32))
    assert not info["is_success"] and np.isnan(info["completion_time"]) and info["touches"] == 0
    assert {"picked", "placed", "arrangement", "time", "boxes_disturbed", "energy"} <= set(info)


def test_teacher_explores_by_touch_only():
    """The teacher never reads the arrangement or box poses (no task state), only observations."""
    source = inspect.getsource(teacher)
    assert "unwrapped.task" not in source and "priv_" not in source and "step_state" not in source


def test_teacher_solves_paper_and_random_arrangements(floating_demos):
    ds, successes = floating_demos
    assert successes == [True] * 4
    eps = list(ds.iterate_episodes())
    assert len(eps) == 4
    for ep in eps:
        pedal = ep.infos["pedal"][:, 0]
        # One close (GC) then one open (GO), recorded as seed 004's pedal signal and in the action's last dim.
        assert pedal[0] == 1.0 and pedal.min() == -1.0 and pedal[-1] == 1.0
        assert np.count_nonzero(np.diff(pedal)) == 2
        np.testing.assert_array_equal(ep.actions[:, -1], pedal[1:])  # info t + 1 belongs to action t
        assert ep.infos["action_delta_pose"].shape[1] == 7
        # Touches are in the sensed wrench: at least one horizontal (y) and one vertical (z) force over 1 N.
        f = ep.observations["wrench_world"][:, :3]
        assert f[:, 1].max() > 1.0 and f[:, 2].max() > 1.0
        held = ep.observations["gripper"][1:, 0][pedal[1:] < 0]
        assert 0.045 < np.median(held) < 0.05  # the fingers close on the 50 mm box, not on air


def test_one_jaco_demonstration():
    run, env, successes = teacher.record("jaco", 1, seed=0)
    run(env)
    assert successes == [True]
