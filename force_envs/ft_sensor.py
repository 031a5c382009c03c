"""The wrist force/torque sensor model: raw reading, gravity compensation, noise, bias and low-pass filtering.

Raw channel: MuJoCo's ``force`` and ``torque`` sensors at the ``ft`` site, i.e. the wrench (f, t) the flange exerts
on everything below the sensor, in the sensor frame. A hanging tool of mass m reads f = -R^T m g (docs/design.md).

Compensated channel (docs/design.md, "F/T convention"): the external wrench the environment exerts on the tool,

    F_ext = -R f - m g,        T_ext = -R t - (c - p) x (m g)        (world axes, torque about the sensor origin p)

with R the sensor orientation, m and c the tool's mass and centre of mass from a calibration at build time (as a
real robot's payload setting). Inertial forces are ignored, as in seed 000 eq. 8. Pressing the tool onto a surface
gives F_ext along the surface normal, away from the surface.

Imperfections, all optional and drawn from the env's own seeded RNG so ``reset(seed=s)`` replays bit for bit:
white Gaussian noise per sample, a constant bias per episode, and a first-order low-pass filter with cut-off
``lowpass_hz`` (seed 000 smooths its wrench with a Butterworth filter, seed 004 with a 1 Hz one) applied to the raw
channel at the control rate before compensation.

Range: each channel of the raw sample saturates at the sensor's measuring range (``wrench_range``; default
:data:`MINI45_RANGE`), before filtering, as a real transducer's does; :attr:`FTSensor.saturated` says when it did.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, fields
from typing import Any

import mujoco
import numpy as np

from force_envs.sim.sensors import sensor_slice
from force_envs.sim.tool import FORCE_SENSOR, FT_SITE, TOOL_BODY, TORQUE_SENSOR

#: Measuring range (N, N, N, N m, N m, N m) of an ATI Mini45 with SI-580-20 calibration (ATI's data sheet): +-580 N
#: in x and y, +-1160 N along z, +-20 N m about each axis. The teachers' raw readings peak at 50 N and 8 N m.
MINI45_RANGE = (580.0, 580.0, 1160.0, 20.0, 20.0, 20.0)


@dataclass(frozen=True)
class FTNoise:
    """Sensor imperfections. Units: force channels N, torque channels N m; ``lowpass_hz`` in Hz (None: off).

    Defaults are an ideal sensor. An ATI Mini45-class sensor is roughly ``noise_std=(0.05,)*3 + (0.002,)*3``.
    """

    noise_std: tuple[float, ...] = (0.0,) * 6
    bias_std: tuple[float, ...] = (0.0,) * 6
    lowpass_hz: float | None = None

    def __post_init__(self) -> None:
        for name in ("noise_std", "bias_std"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (6,) or np.any(value < 0) or not np.all(np.isfinite(value)):
                raise ValueError(f"FTNoise.{name} must be 6 finite values >= 0, got {getattr(self, name)}")
        if self.lowpass_hz is not None and not self.lowpass_hz > 0:
            raise ValueError(f"FTNoise.lowpass_hz must be > 0 or None, got {self.lowpass_hz}")

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> FTNoise:
        """The inverse of ``dataclasses.asdict`` (which is how ``EnvSpec.to_json`` stores an ``FTNoise``; JSON turns
        its tuples into lists). Unknown keys raise ``TypeError`` naming the fields."""
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise TypeError(f"unknown FTNoise field(s) {unknown}; fields: {names}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


class FTSensor:
    """Reads, corrupts, filters and gravity-compensates the wrist wrench once per control step."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        noise: FTNoise,
        sample_dt: float,
        wrench_range: np.ndarray | None = None,
    ) -> None:
        """``wrench_range`` (6,): the saturation limit per raw channel (N, N m; default :data:`MINI45_RANGE`)."""
        self.noise = noise
        self._range = np.asarray(MINI45_RANGE if wrench_range is None else wrench_range, dtype=float)
        self._neg_range = -self._range
        self._range_list = self._range.tolist()  # a Python loop over 6 floats beats numpy's reductions here
        #: Whether the latest raw sample reached the range on any channel (it is then clipped there).
        self.saturated = False
        self._site = model.site(FT_SITE).id
        self._force = sensor_slice(model, FORCE_SENSOR, 3)
        self._adr = np.r_[self._force, sensor_slice(model, TORQUE_SENSOR, 3)]  # (6,): one gather per sample
        self._std = np.asarray(noise.noise_std, dtype=float)
        self._bias_std = np.asarray(noise.bias_std, dtype=float)
        self._noisy = bool(np.any(self._std > 0))
        self._alpha = 1.0 - np.exp(-2.0 * np.pi * noise.lowpass_hz * sample_dt) if noise.lowpass_hz else 1.0
        self._gravity = model.opt.gravity.copy()
        self.mass, self.com_sensor = self._calibrate(model, data)
        self._weight = self.mass * self._gravity
        self._weight_xyz = tuple(self._weight.tolist())
        self._weight_norm = float(np.linalg.norm(self._weight))
        self._bias = np.zeros(6)
        self._state = np.zeros(6)
        self.raw = np.zeros(6)
        self.world = np.zeros(6)
        self.sensor = np.zeros(6)

    def _calibrate(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, np.ndarray]:
        """Tool mass (kg) and centre of mass (m, sensor frame) from the model at its current configuration."""
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        tool = model.body(TOOL_BODY).id
        mass = float(model.body_subtreemass[tool])
        rot = data.site_xmat[self._site].reshape(3, 3)
        com = rot.T @ (data.subtree_com[tool] - data.site_xpos[self._site])
        return mass, com

    def reset(self, data: mujoco.MjData, rng: np.random.Generator) -> None:
        """Draw this episode's bias and start the filter at the current (noise-free) reading."""
        self._bias = rng.normal(0.0, self._bias_std) if np.any(self._bias_std > 0) else np.zeros(6)
        self._state = self._saturate(data.sensordata[self._adr] + self._bias)
        self._compensate(data)

    def update(self, data: mujoco.MjData, rng: np.random.Generator) -> None:
        """Take one sample (after ``mj_step``) and refresh :attr:`raw`, :attr:`world`, :attr:`sensor`."""
        sample = data.sensordata[self._adr] + self._bias
        if self._noisy:
            sample = sample + rng.normal(0.0, self._std)
        self._state += self._alpha * (self._saturate(sample) - self._state)
        self._compensate(data)

    def _saturate(self, sample: np.ndarray) -> np.ndarray:
        """Clip ``sample`` (6,) in place to the range and set :attr:`saturated`; in range nothing changes."""
        self.saturated = any(map(operator.ge, map(abs, sample.tolist()), self._range_list))
        if self.saturated:
            np.minimum(np.maximum(sample, self._neg_range, out=sample), self._range, out=sample)
        return sample

    def true_force_exceeds(self, data: mujoco.MjData, limit: float) -> bool:
        """Whether the true external force on the tool (the noise-free, unsaturated, unfiltered reading,
        gravity-compensated; inertial forces included) exceeds ``limit`` (N) in magnitude.

        |F_ext| <= |f| + m g, so the compensation is computed only when the raw force comes within the tool's
        weight of the limit.
        """
        fx, fy, fz = data.sensordata[self._force].tolist()
        margin = limit - self._weight_norm
        if margin > 0 and fx * fx + fy * fy + fz * fz <= margin * margin:
            return False
        ext = self.true_force(data)
        return bool(ext @ ext > limit * limit)

    def true_force(self, data: mujoco.MjData) -> np.ndarray:
        """The true external force on the tool (3,), N, base frame: ``F_ext = -R f - m g`` from the noise-free,
        unsaturated, unfiltered reading (inertial forces included, as in the compensated channel)."""
        return -(data.site_xmat[self._site].reshape(3, 3) @ data.sensordata[self._force]) - self._weight

    def _compensate(self, data: mujoco.MjData) -> None:
        rot = data.site_xmat[self._site].reshape(3, 3)
        self.raw = self._state.copy()
        lx, ly, lz = (rot @ self.com_sensor).tolist()  # Python floats: cheaper than numpy scalars, same values
        wx, wy, wz = self._weight_xyz
        world = np.empty(6)
        world[:3] = -rot @ self._state[:3] - self._weight
        world[3:] = -rot @ self._state[3:] - (ly * wz - lz * wy, lz * wx - lx * wz, lx * wy - ly * wx)
        self.world = world
        self.sensor = (rot.T @ world.reshape(2, 3).T).T.reshape(6)
