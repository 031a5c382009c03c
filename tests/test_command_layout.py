"""The ``impedance`` action's one layout (force_envs.control.command.IMPEDANCE_LAYOUT): packing, unpacking, the box."""

import dataclasses

import numpy as np
import pytest

from force_envs.control.action_modes import ModeLimits, make_mode
from force_envs.control.command import IMPEDANCE_LAYOUT, ImpedanceCommand, command_from_action, impedance_action

AT = IMPEDANCE_LAYOUT


def _indices(index: slice | int) -> list[int]:
    return list(range(AT.size)[index]) if isinstance(index, slice) else [index]


def _command() -> ImpedanceCommand:
    """A command whose every field differs from its default and from the others."""
    return ImpedanceCommand(
        pos=[0.4, -0.1, 0.25],
        quat=[0.0, 0.6, 0.8, 0.0],
        stiffness_pos=[800.0, 900.0, 3000.0],
        stiffness_frame=[0.5, 0.5, 0.5, 0.5],
        stiffness_rot=[20.0, 25.0, 35.0],
        damping_ratio=0.7,
        wrench=[1.0, -2.0, -8.0, 0.1, -0.2, 0.3],
    )


def test_the_fields_tile_the_action_in_the_command_order():
    covered = [i for f in dataclasses.fields(ImpedanceCommand) for i in _indices(getattr(AT, f.name))]
    assert covered == list(range(AT.size))
    assert _indices(AT.force) + _indices(AT.torque) == _indices(AT.wrench)


def test_pack_then_unpack_round_trips():
    command = _command()
    action = impedance_action(command)
    assert action.shape == (AT.size,) and action.dtype == np.float32
    back = command_from_action(action)
    for f in dataclasses.fields(ImpedanceCommand):
        np.testing.assert_allclose(getattr(back, f.name), getattr(command, f.name), rtol=1e-6, atol=1e-7)
    np.testing.assert_array_equal(impedance_action(back), action)


def test_unpack_refuses_a_wrong_shape_and_an_invalid_command():
    with pytest.raises(ValueError, match=r"shape \(24,\)"):
        command_from_action(np.zeros(25))
    action = impedance_action(_command())
    action[AT.stiffness_rot] = -1.0
    with pytest.raises(ValueError, match="stiffness_rot"):
        command_from_action(action)


def test_the_action_box_lines_up_with_the_layout():
    lim = ModeLimits()
    space = make_mode("impedance", 0.008, lim).space
    low, high = space.low, space.high
    f32 = lambda x: np.float32(x)  # noqa: E731
    np.testing.assert_array_equal(low[AT.pos], np.float32(lim.workspace_low))
    np.testing.assert_array_equal(high[AT.pos], np.float32(lim.workspace_high))
    for quat in (AT.quat, AT.stiffness_frame):
        assert (low[quat] == -1).all() and (high[quat] == 1).all()
    assert (low[AT.stiffness_pos] == 0).all() and (high[AT.stiffness_pos] == f32(lim.max_stiffness_pos)).all()
    assert (low[AT.stiffness_rot] == 0).all() and (high[AT.stiffness_rot] == f32(lim.max_stiffness_rot)).all()
    assert low[AT.damping_ratio] == f32(lim.min_damping_ratio) and high[AT.damping_ratio] == 2
    assert (low[AT.force] == -f32(lim.max_force)).all() and (high[AT.force] == f32(lim.max_force)).all()
    assert (low[AT.torque] == -f32(lim.max_torque)).all() and (high[AT.torque] == f32(lim.max_torque)).all()


def test_the_impedance_mode_reads_each_field_from_its_place():
    mode = make_mode("impedance", 0.008)
    command = _command()
    mode.reset(command.pos, command.quat)  # already at the target: no rate limit in the way
    got = mode.command(impedance_action(command).astype(np.float64), command.pos, command.quat)
    for name in ("stiffness_pos", "stiffness_rot", "stiffness_frame", "damping_ratio", "wrench"):
        np.testing.assert_allclose(getattr(got, name), getattr(command, name), rtol=1e-6, atol=1e-7)
