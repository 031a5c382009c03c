"""Named sensor readers (dm_control's ``physics.named.data.sensordata[name]``): a sensor is looked up by name once,
when the compiled model is bound, and read through a typed method; no task slices ``data.sensordata`` by address.

The ground-truth contact sensors the tasks add (:func:`add_net_contact_sensor`) are read by
:class:`NetContactSensor` (one sensor) and :class:`NetContactSensors` (several, read in one gather);
:func:`sensor_slice` gives any named sensor's span of ``sensordata`` (the F/T sensor binds its channels with it).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

#: Outputs of a net contact sensor: found (1), net force (3), contact centroid (3).
NET_CONTACT_DIM = 7
_FORCE = slice(1, 4)  # offsets within one net contact sensor's outputs
_CENTROID = slice(4, 7)


def add_net_contact_sensor(spec: mujoco.MjSpec, name: str, subtree1: str, body2: str) -> None:
    """A MuJoCo ``contact`` sensor giving the net contact force between a subtree and a body (ground truth).

    Output (:data:`NET_CONTACT_DIM` numbers): found (> 0 if in contact), net force (3, world frame; MuJoCo's sign:
    the contact normal points from the first object to the second, so the force on ``subtree1`` is its negative),
    contact centroid (3, m, world). Read it with :class:`NetContactSensor`. Used for rewards and metrics, never for
    observations: a robot only senses its F/T sensor.
    """
    sensor = spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_CONTACT)
    sensor.objtype = mujoco.mjtObj.mjOBJ_XBODY
    sensor.objname = subtree1
    sensor.reftype = mujoco.mjtObj.mjOBJ_BODY
    sensor.refname = body2
    sensor.intprm[0] = 1 | 2 | 16  # data fields: found, force, pos
    sensor.intprm[1] = 3  # reduce = netforce
    sensor.intprm[2] = 1  # num


def sensor_slice(model: mujoco.MjModel, name: str, dim: int | None = None) -> slice:
    """The span of ``data.sensordata`` that sensor ``name`` writes.

    Raises ``KeyError`` naming the model's sensors if there is no sensor ``name``, and ``ValueError`` if ``dim`` is
    given and the sensor has another number of outputs.
    """
    try:
        sensor = model.sensor(name)
    except KeyError:
        names = [model.sensor(i).name for i in range(model.nsensor)]
        raise KeyError(f"no sensor {name!r} in the model; its sensors: {names}") from None
    adr, n = int(sensor.adr[0]), int(sensor.dim[0])
    if dim is not None and n != dim:
        raise ValueError(f"sensor {name!r} has {n} outputs, expected {dim}")
    return slice(adr, adr + n)


class NetContactSensor:
    """One sensor made by :func:`add_net_contact_sensor`, bound by name to a compiled model.

    Forces are on ``subtree1`` (the tool, in every task) from ``body2``, N, world frame; the centroid in m, world.
    Readings come from the ``data`` passed in, as of its last ``mj_step`` / ``mj_forward``.
    """

    def __init__(self, model: mujoco.MjModel, name: str) -> None:
        span = sensor_slice(model, name, NET_CONTACT_DIM)
        self.name = name
        self._span = span
        self._found = span.start
        self._force = slice(span.start + _FORCE.start, span.start + _FORCE.stop)

    def in_contact(self, data: mujoco.MjData) -> bool:
        """Whether the two objects touch."""
        return bool(data.sensordata[self._found] > 0)

    def force(self, data: mujoco.MjData) -> np.ndarray:
        """Net contact force (3,) on ``subtree1`` (N, world frame); zero out of contact."""
        return -data.sensordata[self._force]

    def read(self, data: mujoco.MjData) -> tuple[bool, np.ndarray, np.ndarray]:
        """(in contact, net contact force (3,) on ``subtree1`` (N, world), contact centroid (3,) (m, world))."""
        raw = data.sensordata[self._span]
        return bool(raw[0] > 0), -raw[_FORCE], raw[_CENTROID].copy()


class NetContactSensors:
    """Several sensors made by :func:`add_net_contact_sensor`, bound by name and read in one gather."""

    def __init__(self, model: mujoco.MjModel, names: Sequence[str]) -> None:
        starts = np.array([sensor_slice(model, n, NET_CONTACT_DIM).start for n in names], dtype=int)
        self.names = tuple(names)
        self._index = starts[:, None] + np.arange(_FORCE.stop)  # found, force (3,) of each sensor

    def read(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(in contact (n,) bool, net contact forces (n, 3) on each ``subtree1`` (N, world)), in ``names`` order."""
        raw = data.sensordata[self._index]
        return raw[:, 0] > 0, -raw[:, _FORCE]
