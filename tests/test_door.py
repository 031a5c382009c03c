"""Door-v0: both mechanisms, their latches, the two teachers, seed 001's "fails without the force profile" claim and
the episode metrics (seed 003 Table I RMSEs against a reference)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from demos.door_teacher import (
    DoorTeacherParams,
    position_profile,
    record_lever_handle,
    record_push_bar,
    replay_with_haptic_input,
    teach_lever_handle,
    teach_push_bar,
)
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.reference import DemoReference
from force_envs.tasks.door import (
    DEG,
    FORK_CLEARANCE,
    LEVER_HANDLE,
    LEVER_RADIUS,
    PUSH_BAR,
    TINE_RADIUS,
    TINE_SPACING,
    tool_down_quat,
)

ENV_ID = "force_envs/Door-v0"
METRICS = {
    "mechanism_angle_max_deg",
    "door_angle_max_deg",
    "unlatched",
    "time_to_unlatch",
    "peak_force",
    "mean_force",
    "pos_rmse",
    "rot_rmse_deg",
    "force_rmse_demo",
    "is_success",
}


def _env(mechanism: str, **kw) -> gym.Env:
    return gym.make(ENV_ID, mechanism=mechanism, robot="floating", control="impedance", control_hz=125, **kw)


def _press(grasp: np.ndarray, depth: float, force: float) -> np.ndarray:
    """A stiff-as-seed-001-allows (1000 N/m) target ``depth`` (m) below the grasp point plus a downward push (N)."""
    return impedance_action(
        ImpedanceCommand(
            pos=grasp - [0.0, 0.0, depth],
            quat=tool_down_quat(),
            stiffness_pos=np.full(3, 1000.0),
            stiffness_rot=np.full(3, 30.0),
            wrench=np.array([0.0, 0.0, -force, 0.0, 0.0, 0.0]),
        )
    )


def _run(env: gym.Env, action: np.ndarray, steps: int) -> dict:
    info: dict = {}
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return {**info, "obs": obs}


def test_mechanisms_build_and_differ():
    bar, lever = _env("push_bar", privileged=True), _env("lever_handle", privileged=True)
    mb, ml = bar.unwrapped.model, lever.unwrapped.model
    names = lambda m: {m.joint(i).name for i in range(m.njnt)}  # noqa: E731
    assert {"door_hinge", "door_bar"} <= names(mb) and "door_lever" not in names(mb)
    assert "door_lever" in names(ml) and "door_hinge" not in names(ml)
    assert mb.neq == 1 and ml.neq == 0  # only the push-bar door has a latch constraint
    assert bar.unwrapped.max_episode_seconds == 10.0 and lever.unwrapped.max_episode_seconds == 8.0
    ob, _ = bar.reset(seed=0)
    ol, _ = lever.reset(seed=0)
    np.testing.assert_allclose(ob["priv_grasp_point"], PUSH_BAR.grasp, atol=1e-3)
    np.testing.assert_allclose(ol["priv_grasp_point"], LEVER_HANDLE.grasp, atol=1e-3)
    # The TCP starts 6 cm (+-1 cm) behind the grasp point; angles are hidden unless privileged.
    assert 0.04 <= ob["priv_grasp_point"][0] - ob["tcp_pos"][0] <= 0.08
    assert not [k for k in _env("push_bar").reset(seed=0)[0] if "angle" in k]


def test_fork_clearance_is_where_the_tilted_lever_touches_both_tines():
    # At the clearance tilt the distance between a tine's axis and the lever's axis through the gap centre is the sum
    # of their radii (the lever just fits); the lever's full travel needs the hand to turn by the rest.
    assert (TINE_SPACING / 2) * np.cos(FORK_CLEARANCE) == pytest.approx(TINE_RADIUS + LEVER_RADIUS)
    assert np.rad2deg(FORK_CLEARANCE) == pytest.approx(35.1, abs=0.05)
    assert FORK_CLEARANCE < LEVER_HANDLE.stop


def test_bad_mechanism_raises():
    with pytest.raises(ValueError, match="mechanism must be one of"):
        gym.make(ENV_ID, mechanism="revolving_door")


def test_push_bar_latch_needs_force_and_re_engages():
    env = _env("push_bar", privileged=True)
    obs, _ = env.reset(seed=1)
    grasp = obs["priv_grasp_point"].copy()
    out = _run(env, _press(grasp, 0.0, 0.0), 150)  # onto the bar
    out = _run(env, _press(grasp, 0.04, 0.0), 150)  # 4 cm below it at 1000 N/m: not enough
    assert out["mechanism_angle_deg"] < PUSH_BAR.latch_angle / DEG / 2 and not out["unlatched"]
    out = _run(env, _press(grasp, 0.04, 35.0), 150)  # + a 35 N push: unlatched
    assert out["unlatched"] and out["obs"]["priv_unlatched"][0] == 1.0
    out = _run(env, _press(grasp, -0.01, 0.0), 150)  # let go with the door still shut: the bolt re-engages
    assert not out["unlatched"] and out["door_angle_deg"] < 0.5 and env.unwrapped.task.unlatched_ever


@pytest.fixture(scope="module")
def push_bar_profile():
    kin = gym.make(ENV_ID, mechanism="push_bar", robot="floating", control="kinesthetic", control_hz=125)
    taught = [teach_push_bar(kin, 10000 + j, DoorTeacherParams()) for j in range(3)]
    assert all(ok for _, ok in taught), "every kinesthetic demonstration opens the door"
    return position_profile([t for t, _ in taught])


def test_push_bar_position_replay_alone_does_not_unlock(push_bar_profile):
    """Seed 001 sec. 3.4: with f^F removed from eq. 9 the door does not open; with the haptic force it does."""
    env = _env("push_bar")
    params = DoorTeacherParams()
    alone = replay_with_haptic_input(env, push_bar_profile, 3, params, haptic=False)
    assert not alone["unlatched"] and not alone["is_success"]
    assert alone["mechanism_angle_max_deg"] < PUSH_BAR.latch_angle / DEG
    with_force = replay_with_haptic_input(env, push_bar_profile, 3, params)
    assert with_force["is_success"] and with_force["door_angle_max_deg"] >= 30.0
    assert with_force["peak_force"] > 30.0  # the bar needed the large push (seed 001: "larger force")


def test_push_bar_teacher_records_successful_phase2_episodes():
    run, env, successes = record_push_bar("floating", 2, seed=0, position_demos=3)
    steps = []

    class Count(gym.Wrapper):
        def step(self, action):
            steps.append(np.asarray(action).shape)
            return self.env.step(action)

    run(Count(env))
    assert successes == [True, True]
    assert set(steps) == {(24,)}  # the recorded episodes are impedance replays (pose, stiffness, force input)


def test_lever_teacher_succeeds_floating_and_jaco():
    for robot, n in (("floating", 3), ("jaco", 1)):
        run, env, successes = record_lever_handle(robot, n, seed=0)
        run(env)
        assert successes == [True] * n, robot


class Tape(gym.Wrapper):
    """Keeps every observation (reset included) and action of the episodes run through it."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.obs, self.actions = [obs], []
        return obs, info

    def step(self, action):
        out = self.env.step(action)
        self.obs.append(out[0])
        self.actions.append(np.array(action))
        return out


def test_metrics_at_episode_end_and_rmse_against_a_reference():
    env = gym.make(ENV_ID, mechanism="lever_handle", robot="floating", control="kinesthetic", control_hz=100)
    tape = Tape(env)
    final = teach_lever_handle(tape, 4, DoorTeacherParams())
    assert METRICS <= set(final) and final["is_success"] and final["unlatched"]
    assert final["mechanism_angle_max_deg"] >= LEVER_HANDLE.latch_angle / DEG
    assert 5.0 < final["peak_force"] < 40.0 and 0.0 < final["mean_force"] <= final["peak_force"]
    assert len(tape.actions) < env.unwrapped.max_episode_seconds * 100  # terminated: unlatched, then let go
    assert all(np.isnan(final[k]) for k in ("pos_rmse", "rot_rmse_deg", "force_rmse_demo"))
    pos, quat = np.array([o["tcp_pos"] for o in tape.obs]), np.array([o["tcp_quat"] for o in tape.obs])
    turned = np.rad2deg(2 * np.arccos(np.abs(quat @ tool_down_quat()).clip(0, 1)))
    # The orientation changes (seed 003) but far less than the lever's 45 deg: the lever turns between the tines.
    assert 4.0 < turned.max() < 20.0
    force = np.array([o["wrench_world"][:3] for o in tape.obs])
    # The same hand wrenches replayed against their own recording (without its reset observation, as
    # reference_from_episodes does): zero error; against a shifted one: the shift.
    for shift in (0.0, 0.01):
        ref = DemoReference((pos[1:] + shift,), (quat[1:],), (force[1:],))
        env.reset(seed=4, options={"reference": ref})
        info = _replay(env, tape.actions)
        assert info["pos_rmse"] == pytest.approx(shift * np.sqrt(3), abs=2e-4)
        assert info["rot_rmse_deg"] < 0.05 and info["force_rmse_demo"] < 0.05


def _replay(env: gym.Env, actions: list[np.ndarray]) -> dict:
    info: dict = {}
    for a in actions:
        _, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            break
    return info
