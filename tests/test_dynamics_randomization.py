"""Dynamics randomisation (``randomize_dynamics``, :mod:`force_envs.randomization`): off changes nothing and draws
nothing; on draws seeded factors within their ranges, replays bit for bit, restores the nominal model each reset,
has the documented effect on the model and on the controller, survives the EnvSpec round trip, refuses bad input."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec

import force_envs  # noqa: F401
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.randomization import (
    DEFAULT_DYNAMICS,
    DynamicsFactors,
    DynamicsRandomization,
    DynamicsScaler,
    DynamicsTargets,
)
from force_envs.sim.robot import JointParams

#: Model fields the randomisation writes.
FIELDS = ("geom_friction", "jnt_stiffness", "dof_damping", "body_mass", "body_inertia", "body_subtreemass")
FIELDS += ("actuator_gainprm", "actuator_biasprm", "dof_armature", "dof_frictionloss")


def _make(task: str = "Button", **kwargs) -> force_envs.ForceEnv:
    kwargs.setdefault("robot", "floating")
    return gym.make(f"force_envs/{task}-v0", **kwargs).unwrapped


def _model_fields(env) -> dict[str, np.ndarray]:
    return {f: getattr(env.model, f).copy() for f in FIELDS}


def _rollout(env, seed: int, steps: int = 15) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(7)
    out = [np.concatenate([obs["tcp_pos"], obs["wrench_raw"]])]
    for _ in range(steps):
        obs = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))[0]
        out.append(np.concatenate([obs["tcp_pos"], obs["wrench_raw"]]))
    return out


def test_off_draws_nothing_and_writes_nothing(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("called with randomisation off")

    monkeypatch.setattr(DynamicsRandomization, "sample", refuse)
    for name in ("restore", "scale"):
        monkeypatch.setattr(DynamicsScaler, name, refuse)
    env = _make(randomize_dynamics=False)
    before = _model_fields(env)
    plain = _make()
    assert env.dynamics is None and env.dynamics_targets is None
    a, b = _rollout(env, 3), _rollout(plain, 3)
    np.testing.assert_array_equal(np.array(a), np.array(b))
    assert env.priv_dynamics is None
    for field, value in before.items():
        if field not in ("actuator_gainprm", "actuator_biasprm"):  # the controller writes its servo gains
            np.testing.assert_array_equal(getattr(env.model, field), value, err_msg=field)


def test_factors_in_range_seeded_and_replayed_bit_for_bit():
    env = _make(randomize_dynamics=True)
    draws = {}
    for seed in (0, 1, 2):
        env.reset(seed=seed)
        f = env.priv_dynamics
        assert isinstance(f, DynamicsFactors)
        d = DEFAULT_DYNAMICS
        for name, (lo, hi) in [("friction", d.friction), ("stiffness", d.stiffness), ("damping", d.damping),
                               ("mass", d.mass), ("gain_pos", d.gain), ("gain_rot", d.gain)]:  # fmt: skip
            assert lo <= getattr(f, name) <= hi, name
        draws[seed] = dataclasses.astuple(f)
    assert len(set(draws.values())) == 3
    again = _make(randomize_dynamics=True)
    first, second = _rollout(env, 1), _rollout(again, 1)
    np.testing.assert_array_equal(np.array(first), np.array(second))
    assert dataclasses.astuple(again.priv_dynamics) == draws[1]
    assert set(env.observation_space) == set(_make().observation_space)  # hidden: the observation is unchanged


def test_nominal_restored_every_reset():
    env = _make("Door", randomize_dynamics=True)
    env.reset(seed=5)
    first = _model_fields(env)
    env.reset(seed=6)
    assert not np.array_equal(env.model.dof_damping, first["dof_damping"])
    env.reset(seed=5)
    for field, value in first.items():
        np.testing.assert_array_equal(getattr(env.model, field), value, err_msg=field)


def test_button_spring_detent_and_cap_scale_by_the_draw():
    nominal = _make().model
    env = _make(randomize_dynamics=True)
    names = env.dynamics_targets.names(env.model)
    assert names["jnt_stiffness"] == ["button_slide"] and names["actuator_force"] == ["button_detent"]
    assert names["body_mass"] == ["button_cap"] and "tool_pad_1" in names["geom_friction"]  # both sides of a contact
    assert "tool_pad_slide" not in names["dof_damping"]  # the tool's own pad stays calibrated
    env.reset(seed=4)
    f, m = env.priv_dynamics, env.model
    j, a, cap = m.joint("button_slide"), m.actuator("button_detent").id, m.body("button_cap").id
    assert m.jnt_stiffness[j.id] == nominal.jnt_stiffness[j.id] * f.stiffness != nominal.jnt_stiffness[j.id]
    assert m.dof_damping[j.dofadr[0]] == nominal.dof_damping[j.dofadr[0]] * f.damping
    assert m.actuator_gainprm[a, 2] == nominal.actuator_gainprm[a, 2] * f.stiffness  # the detent's peak force
    np.testing.assert_array_equal(m.actuator_gainprm[a, [0, 1, 3]], nominal.actuator_gainprm[a, [0, 1, 3]])
    assert m.body_mass[cap] == nominal.body_mass[cap] * f.mass
    assert m.body_subtreemass[cap] == m.body_mass[cap]  # derived constants recomputed
    pad = m.geom("tool_pad_1").id
    np.testing.assert_array_equal(m.geom_friction[pad], nominal.geom_friction[pad] * f.friction)
    tool = m.body("tool").id
    assert m.body_mass[tool] == nominal.body_mass[tool] and env.sensor.mass == _make().sensor.mass


def test_door_spring_composes_with_the_tasks_own_draw():
    env = _make("Door", randomize_dynamics=True)
    nominal = _make("Door").model
    env.reset(seed=2)
    f, m, task = env.priv_dynamics, env.model, env.task
    bar, hinge = m.joint("door_bar"), m.joint("door_hinge")
    assert m.jnt_stiffness[bar.id] == task.mech.spring * task.spring_scale * f.stiffness
    assert m.dof_damping[hinge.dofadr[0]] == nominal.dof_damping[hinge.dofadr[0]] * f.damping
    assert env.dynamics_targets.names(m)["body_mass"] == ["door", "door_bar"]


def _static_deflection(env, seed: int) -> tuple[float, float]:
    """Floating robot in free space, impedance mode: TCP deflection (m) under a 4 N push along x and rotation (rad)
    under a 0.3 N m twist about z, target held, 1000 N/m and 30 N m/rad commanded."""
    obs, _ = env.reset(seed=seed)
    pos, quat = obs["tcp_pos"].copy(), obs["tcp_quat"].copy()
    command = ImpedanceCommand(pos=pos, quat=quat, stiffness_pos=np.full(3, 1000.0), stiffness_rot=np.full(3, 30.0),
                               wrench=np.array([4.0, 0, 0, 0, 0, 0.3]))  # fmt: skip
    action = impedance_action(command)
    for _ in range(250):  # 2 s at 125 Hz: settled
        obs = env.step(action)[0]
    rel = np.empty(3)
    mujoco.mju_subQuat(rel, obs["tcp_quat"], quat)
    return float(obs["tcp_pos"][0] - pos[0]), float(np.linalg.norm(rel))


def test_realised_stiffness_differs_from_the_commanded_by_the_gain_factor():
    kwargs = {"task": "Polish", "control": "impedance", "control_hz": 125.0, "ft_range": None}
    dx0, da0 = _static_deflection(_make(**kwargs), 0)
    np.testing.assert_allclose([dx0, da0], [4.0 / 1000.0, 0.3 / 30.0], rtol=2e-3)
    env = _make(**kwargs, randomize_dynamics=True)
    dx, da = _static_deflection(env, 0)
    f = env.priv_dynamics
    np.testing.assert_allclose([dx0 / dx, da0 / da], [f.gain_pos, f.gain_rot], rtol=2e-3)
    assert abs(f.gain_pos - 1.0) > 0.01 and abs(f.gain_rot - 1.0) > 0.01  # the seed draws a visible error


def test_joint_parameters_compose_with_randomize_joints():
    nominal, _, _ = JointParams().arrays()

    def armature(**kwargs) -> np.ndarray:
        env = _make("Polish", robot="jaco", **kwargs)
        env.reset(seed=9)
        return env.model.dof_armature[env._dofs].copy()

    joints_only = armature(randomize_joints=True)
    assert not np.array_equal(joints_only, nominal)
    np.testing.assert_array_equal(armature(randomize_dynamics=True), joints_only)  # the same single draw, first
    both = armature(randomize_dynamics=True, randomize_joints=True)
    np.testing.assert_array_equal(both, joints_only)
    np.testing.assert_array_equal(armature(randomize_dynamics={"joints": False}), nominal)
    np.testing.assert_array_equal(armature(randomize_dynamics={"joints": False}, randomize_joints=True), joints_only)


def test_box_masses_and_arm_left_alone():
    env = _make("BoxPick", robot="jaco", randomize_dynamics=True)
    names = env.dynamics_targets.names(env.model)
    assert names["body_mass"] == ["box_p11", "box_p12", "box_p21", "box_p22"]
    assert not any(n.startswith("jaco/") for n in names["geom_friction"])
    assert {"gripper_left_pad", "box_p11", "table"} <= set(names["geom_friction"])
    env.reset(seed=0)
    box = env.model.body("box_p11").id
    assert env.model.body_mass[box] == env.task.box_mass * env.priv_dynamics.mass


def test_spec_round_trip():
    custom = DynamicsRandomization(friction=(0.5, 1.5), gain=(1.0, 1.0), joints=False)
    env = gym.make("force_envs/Button-v0", robot="floating", randomize_dynamics=custom)
    for again in (gym.make(env.spec), gym.make(EnvSpec.from_json(env.spec.to_json()))):
        assert again.unwrapped.dynamics == custom
        a, _ = env.reset(seed=3)
        b, _ = again.reset(seed=3)
        np.testing.assert_array_equal(a["tcp_pos"], b["tcp_pos"])
        assert again.unwrapped.priv_dynamics == env.unwrapped.priv_dynamics
        assert again.unwrapped.priv_dynamics.gain_pos == 1.0
    assert DynamicsRandomization.from_dict(dataclasses.asdict(DEFAULT_DYNAMICS)) == DEFAULT_DYNAMICS


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        ("yes", TypeError, "randomize_dynamics must be True, False, a DynamicsRandomization or a dict"),
        (None, TypeError, "randomize_dynamics must be True, False"),
        ({"frictoin": (0.9, 1.1)}, TypeError, r"unknown DynamicsRandomization field\(s\) \['frictoin'\]; fields"),
        ({"friction": (1.2, 0.8)}, ValueError, "friction must be a range .* 0 < low <= high"),
        ({"mass": (0.0, 1.2)}, ValueError, "mass must be a range"),
        ({"gain": (float("nan"), 1.1)}, ValueError, "gain must be a range"),
        ({"damping": (0.8, float("inf"))}, ValueError, "damping must be a range"),
        ({"stiffness": (0.9,)}, TypeError, "stiffness must be a range"),
        ({"stiffness": ("0.9", 1.1)}, TypeError, "stiffness must be a range"),
        ({"stiffness": (True, 1.1)}, TypeError, "stiffness must be a range"),
        ({"joints": "no"}, TypeError, "joints must be True or False"),
    ],
)
def test_bad_values_are_clear_errors(value, error, match):
    with pytest.raises(error, match=match):
        _make(randomize_dynamics=value)


def test_gain_error_refuses_nonsense():
    env = _make()
    for pos, rot in ((float("nan"), 1.0), (1.0, 0.0), (-1.0, 1.0), (1.0, float("inf"))):
        with pytest.raises(ValueError, match="gain errors must be finite and > 0"):
            env.controller.set_gain_error(pos, rot)


#: A robot (hinge ``j``, link, tool below it), a floor, a box and a sprung flap driven by a position actuator, with
#: explicit contact pairs: the search by kinematic tree, and the scaling of pairs and of a linear force element.
_XML = """
<mujoco>
  <worldbody>
    <body name="base"><joint name="j"/><geom name="link" size=".1"/>
      <body name="tool" pos="0 0 -.3"><joint name="pad" type="slide" stiffness="100"/><geom name="tip" size=".05"/>
      </body>
    </body>
    <geom name="floor" type="plane" size="1 1 .1"/>
    <geom name="ghost" size=".1" pos="0 1 0" contype="0" conaffinity="0"/>
    <body name="box" pos="1 0 .1"><freejoint/><geom name="box" type="box" size=".1 .1 .1"/></body>
    <body name="flap" pos="-1 0 .1"><joint name="flap" stiffness="2" damping="0.5"/><geom name="flap" size=".1"/></body>
  </worldbody>
  <actuator><position name="flap_spring" joint="flap" kp="10" kv="1"/><motor name="j" joint="j"/></actuator>
  <contact>
    <pair name="tip_floor" geom1="tip" geom2="floor" friction="0.5 0.5 0.005 0.0001 0.0001"/>
    <pair name="link_floor" geom1="link" geom2="floor"/>
  </contact>
</mujoco>
"""


def test_targets_by_kinematic_tree_pairs_and_linear_force_elements():
    model = mujoco.MjModel.from_xml_string(_XML)
    targets = DynamicsTargets.find(model, "j", "tool")
    assert targets.names(model) == {
        "geom_friction": ["floor", "tip", "box", "flap"],  # compiled order: world geoms first
        "pair_friction": ["tip_floor"],
        "jnt_stiffness": ["flap"],
        "dof_damping": ["flap"],
        "actuator_force": ["flap_spring"],
        "body_mass": ["box", "flap"],
    }
    scaler = DynamicsScaler(model, targets)
    box, tip_floor, link_floor = model.body("box").id, model.pair("tip_floor").id, model.pair("link_floor").id
    gain, bias, pairs = model.actuator_gainprm[0].copy(), model.actuator_biasprm[0].copy(), model.pair_friction.copy()
    box_mass = model.body_mass[box]
    scaler.restore(model)
    scaler.scale(model, DynamicsFactors(1.0, 1.5, 1.0, 2.0, 1.0, 1.0))
    np.testing.assert_array_equal(model.actuator_gainprm[0], gain * 1.5)  # kp: force = kp (ctrl - q) - kv qdot
    np.testing.assert_array_equal(model.actuator_biasprm[0], bias * 1.5)
    np.testing.assert_array_equal(model.pair_friction, pairs)
    assert model.body_mass[box] == model.body_subtreemass[box] == 2.0 * box_mass
    scaler.restore(model)
    scaler.scale(model, DynamicsFactors(0.5, 1.0, 1.0, 1.0, 1.0, 1.0))
    np.testing.assert_array_equal(model.pair_friction[tip_floor], pairs[tip_floor] * 0.5)
    np.testing.assert_array_equal(model.pair_friction[link_floor], pairs[link_floor])  # the arm's pair: left alone
    np.testing.assert_array_equal(model.actuator_gainprm[0], gain)
