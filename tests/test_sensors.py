"""Named sensor readers (:mod:`force_envs.sim.sensors`): looked up by name and checked once, reading what
``sensordata`` holds with the force on the tool's side."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.sim.sensors import NetContactSensor, NetContactSensors, sensor_slice
from force_envs.sim.tool import FORCE_SENSOR
from force_envs.tasks.button import BUTTON_POS, CAP_CONTACT, PANEL_CONTACT, TOOL_QUAT


@pytest.fixture(scope="module")
def pressed():
    """A Button env (floating) with the pen pressing on the cap at ~5 N (well below the click), after 1 s."""
    env = gym.make("force_envs/Button-v0", robot="floating", control="impedance", control_hz=125)
    env.reset(seed=0)
    target = np.asarray(BUTTON_POS) - (0.0, 0.0, 0.005)  # 5 mm into the cap at 1500 N/m
    action = impedance_action(ImpedanceCommand(pos=target, quat=TOOL_QUAT, stiffness_pos=[1500.0] * 3))
    for _ in range(125):
        env.step(action)
    return env.unwrapped


def test_unknown_or_mismatched_sensors_raise(pressed):
    model = pressed.model
    with pytest.raises(KeyError, match=CAP_CONTACT):  # the message lists the model's sensors
        NetContactSensor(model, "no_such_sensor")
    with pytest.raises(ValueError, match="3 outputs, expected 7"):
        NetContactSensor(model, FORCE_SENSOR)
    span = sensor_slice(model, FORCE_SENSOR, 3)
    assert span.stop - span.start == 3 and span.start == model.sensor(FORCE_SENSOR).adr[0]


def test_net_contact_reader_gives_the_force_on_the_tool(pressed):
    data = pressed.data
    cap = NetContactSensor(pressed.model, CAP_CONTACT)
    raw = data.sensordata[sensor_slice(pressed.model, CAP_CONTACT)]
    found, force, centroid = cap.read(data)
    assert found and cap.in_contact(data) and raw[0] > 0
    np.testing.assert_array_equal(force, -raw[1:4])
    np.testing.assert_array_equal(cap.force(data), force)
    np.testing.assert_array_equal(centroid, raw[4:7])
    assert not np.shares_memory(centroid, data.sensordata)  # a reading, not a view that the next step changes
    # The cap pushes the pen up: the same force the F/T sensor's true external force on the tool shows at rest.
    assert 3.0 < force[2] < 10.0
    np.testing.assert_allclose(force, pressed.sensor.true_force(data), atol=0.2)


def test_group_reader_matches_single_readers(pressed):
    names = (PANEL_CONTACT, CAP_CONTACT)
    found, forces = NetContactSensors(pressed.model, names).read(pressed.data)
    assert found.tolist() == [False, True]
    for i, name in enumerate(names):
        single = NetContactSensor(pressed.model, name)
        assert found[i] == single.in_contact(pressed.data)
        np.testing.assert_array_equal(forces[i], single.force(pressed.data))
