"""The wrist force/torque sensor model: raw reading, gravity compensation, noise, bias, drift, filter, resolution.

Raw channel: MuJoCo's ``force`` and ``torque`` sensors at the ``ft`` site, i.e. the wrench (f, t) the flange exerts
on everything below the sensor, in the sensor frame. A hanging tool of mass m reads f = -R^T m g (docs/design.md).

Compensated channel (docs/design.md, "F/T convention"): the external wrench the environment exerts on the tool,

    F_ext = -R f - m g,        T_ext = -R t - (c - p) x (m g)        (world axes, torque about the sensor origin p)

with R the sensor orientation, m and c the tool's mass and centre of mass from a calibration at build time (as a
real robot's payload setting). Inertial forces are ignored, as in seed 000 eq. 8. Pressing the tool onto a surface
gives F_ext along the surface normal, away from the surface. It is computed from the raw reading below (bias, drift,
noise, filter lag and steps included), as a robot's payload compensation is.

Imperfections (:class:`FTNoise`; named makers' sensors in :mod:`force_envs.sensor_profiles`), all optional and
drawn from the env's own seeded RNG so ``reset(seed=s)`` replays bit for bit. One raw sample per control step k
(period dt), per channel, in this order (a real sensor's signal chain):

1. ``s_k = w_k + b + d_k + n_k``: the true wrench w_k, plus a bias b drawn once per episode (``bias_std``; the offset
   a sensor shows before it is tared), plus a drift d_k, a random walk d_k = d_{k-1} + N(0, drift_std^2 dt) started
   at 0 each episode (temperature and cable motion; ``drift_std`` in N/sqrt(s), N m/sqrt(s)), plus white noise n_k
   (strain-gauge or optical noise at the transducer).
2. Saturation: ``s_k`` is clipped to the measuring range (``wrench_range``), as the transducer's amplifier and ADC
   clip before any processing; :attr:`FTSensor.saturated` says when it did.
3. The internal filter: a first-order low-pass y_k = y_{k-1} + a (s_k - y_{k-1}), a = 1 - exp(-2 pi f_c dt), with
   cut-off ``lowpass_hz`` f_c (None: none), as the sensor's DSP (OptoForce's DAQ, the JR3's cascade, a momentum
   observer's first-order response) filters what it clipped. It starts each episode at the noise-free w_0 + b.
4. Quantisation: the output y_k is rounded to the sensor's output step (``resolution``; 0: none), the last thing a
   digital interface does to the value it sends. Every profile's range is a whole number of its steps.

``noise_std`` is the noise of the *output* (what a maker's noise figure measures, behind its filter): the white
noise n_k is drawn with std ``noise_std * sqrt((2 - a) / a)``, which the filter brings back to ``noise_std`` (the
output step adds its step^2 / 12 of variance on top). A term that is zero draws nothing from the RNG, so the ideal
sensor (the default) consumes none of it and costs nothing: its readings are those of the model before issue 24.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, fields, replace
from typing import Any

import mujoco
import numpy as np

from force_envs.checks import check_real
from force_envs.sim.sensors import sensor_slice
from force_envs.sim.tool import FORCE_SENSOR, FT_SITE, TOOL_BODY, TORQUE_SENSOR

#: Measuring range (N, N, N, N m, N m, N m) of an ATI Mini45 with SI-580-20 calibration (ATI's data sheet): +-580 N
#: in x and y, +-1160 N along z, +-20 N m about each axis. The teachers' raw readings peak at 50 N and 8 N m.
MINI45_RANGE = (580.0, 580.0, 1160.0, 20.0, 20.0, 20.0)


#: The six per-channel fields of :class:`FTNoise` (N for the force channels, N m for the torque channels).
_CHANNEL_FIELDS = ("noise_std", "bias_std", "drift_std", "resolution")


@dataclass(frozen=True)
class FTNoise:
    """Sensor imperfections, per raw channel (fx, fy, fz in N; tx, ty, tz in N m; sensor frame), see the module
    docstring for the order they act in. Defaults are an ideal sensor.

    Attributes:
        noise_std: std of the white noise in the output (behind the filter), N and N m.
        bias_std: std of the constant offset drawn each episode, N and N m.
        drift_std: std of the random-walk drift per sqrt(s), N/sqrt(s) and N m/sqrt(s): after t seconds the drift's
            std is ``drift_std * sqrt(t)``.
        lowpass_hz: cut-off (Hz) of the sensor's first-order internal low-pass filter; ``None``: unfiltered.
        resolution: the output's quantisation step, N and N m; 0: continuous.

    The per-channel fields are stored as tuples of 6 floats (a list or an array is converted), so an ``FTNoise``
    compares by value and ``dataclasses.asdict`` (``EnvSpec.to_json``) stores plain numbers.
    """

    noise_std: tuple[float, ...] = (0.0,) * 6
    bias_std: tuple[float, ...] = (0.0,) * 6
    lowpass_hz: float | None = None
    drift_std: tuple[float, ...] = (0.0,) * 6
    resolution: tuple[float, ...] = (0.0,) * 6

    def __post_init__(self) -> None:
        for name in _CHANNEL_FIELDS:
            given = getattr(self, name)
            try:
                value = np.asarray(given, dtype=float)
            except (TypeError, ValueError) as exc:
                raise TypeError(f"FTNoise.{name} must be 6 finite numbers >= 0, got {given!r}") from exc
            if value.shape != (6,) or not (np.isfinite(value).all() and (value >= 0).all()):
                raise ValueError(f"FTNoise.{name} must be 6 finite numbers >= 0, got {given!r}")
            object.__setattr__(self, name, tuple(value.tolist()))
        if self.lowpass_hz is not None:
            object.__setattr__(
                self,
                "lowpass_hz",
                check_real("FTNoise.lowpass_hz (or None)", self.lowpass_hz, 0.0, low_open=True, unit="Hz"),
            )

    def scaled(self, factor: float) -> FTNoise:
        """This sensor with its noise, bias and drift multiplied by ``factor`` (>= 0; filter and resolution kept):
        ``scaled(2.0)`` is "twice the noise and bias". ``scaled(1.0)`` is this very object."""
        factor = check_real("FTNoise.scaled's factor", factor, 0.0)
        if factor == 1.0:
            return self
        return replace(
            self,
            noise_std=tuple(factor * v for v in self.noise_std),
            bias_std=tuple(factor * v for v in self.bias_std),
            drift_std=tuple(factor * v for v in self.drift_std),
        )

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> FTNoise:
        """The inverse of ``dataclasses.asdict`` (which is how ``EnvSpec.to_json`` stores an ``FTNoise``; JSON turns
        its tuples into lists). Unknown keys raise ``TypeError`` naming the fields; missing ones take their
        defaults (a dict stored before a field existed still loads)."""
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise TypeError(f"unknown FTNoise field(s) {unknown}; fields: {names}")
        return cls(**values)


class FTSensor:
    """Reads, corrupts, filters, quantises and gravity-compensates the wrist wrench once per control step."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        noise: FTNoise,
        sample_dt: float,
        wrench_range: np.ndarray | None = None,
    ) -> None:
        """``sample_dt``: the control period (s) the sensor is read at. ``wrench_range`` (6,): the saturation limit
        per raw channel (N, N m; default :data:`MINI45_RANGE`)."""
        self.noise = noise
        self._range = np.asarray(MINI45_RANGE if wrench_range is None else wrench_range, dtype=float)
        self._neg_range = -self._range
        self._range_list = self._range.tolist()  # a Python loop over 6 floats beats numpy's reductions here
        #: Whether the latest raw sample reached the range on any channel (it is then clipped there).
        self.saturated = False
        self._site = model.site(FT_SITE).id
        self._force = sensor_slice(model, FORCE_SENSOR, 3)
        self._adr = np.r_[self._force, sensor_slice(model, TORQUE_SENSOR, 3)]  # (6,): one gather per sample
        self._alpha = 1.0 - np.exp(-2.0 * np.pi * noise.lowpass_hz * sample_dt) if noise.lowpass_hz else 1.0
        # White noise at the filter's input whose output std is noise_std (module docstring); x1 when unfiltered.
        self._std = np.asarray(noise.noise_std) * np.sqrt((2.0 - self._alpha) / self._alpha)
        self._bias_std = np.asarray(noise.bias_std)
        self._drift_step = np.asarray(noise.drift_std) * np.sqrt(sample_dt)  # random-walk step std per sample
        self._noisy = bool(np.any(self._std > 0))
        self._drifting = bool(np.any(self._drift_step > 0))
        step = np.asarray(noise.resolution)
        self._quantised = step > 0  # (6,) channels with an output step
        self._quantising = bool(self._quantised.any())
        self._step = np.where(self._quantised, step, 1.0)
        self._gravity = model.opt.gravity.copy()
        self.mass, self.com_sensor = self._calibrate(model, data)
        self._weight = self.mass * self._gravity
        self._weight_xyz = tuple(self._weight.tolist())
        self._weight_norm = float(np.linalg.norm(self._weight))
        self._bias = np.zeros(6)
        self._drift = np.zeros(6)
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
        """Draw this episode's bias, zero the drift and start the filter at the current (noise-free) reading."""
        self._bias = rng.normal(0.0, self._bias_std) if np.any(self._bias_std > 0) else np.zeros(6)
        self._drift = np.zeros(6)
        self._state = self._saturate(data.sensordata[self._adr] + self._bias)
        self._compensate(data)

    def update(self, data: mujoco.MjData, rng: np.random.Generator) -> None:
        """Take one sample (after ``mj_step``) and refresh :attr:`raw`, :attr:`world`, :attr:`sensor`.

        RNG draws, only for terms that are on: the drift's step (6), then the white noise (6)."""
        sample = data.sensordata[self._adr] + self._bias
        if self._drifting:  # std * N(0, 1): rng.normal(0, std)'s draws, 6x cheaper (10 vs 64 us)
            self._drift += self._drift_step * rng.standard_normal(6)
            sample += self._drift
        if self._noisy:
            sample += self._std * rng.standard_normal(6)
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

    @property
    def bias(self) -> np.ndarray:
        """(6,) this episode's bias in the raw reading (N, N m; zeros for a sensor without one): what zeroing the
        sensor in free space at the episode's start removes. In the compensated sensor-frame ``wrench`` it reads
        as ``-bias`` (the compensation's sign), in the base frame as ``-R bias`` per three axes."""
        return self._bias.copy()

    def true_force(self, data: mujoco.MjData) -> np.ndarray:
        """The true external force on the tool (3,), N, base frame: ``F_ext = -R f - m g`` from the noise-free,
        unsaturated, unfiltered reading (inertial forces included, as in the compensated channel)."""
        return -(data.site_xmat[self._site].reshape(3, 3) @ data.sensordata[self._force]) - self._weight

    def _compensate(self, data: mujoco.MjData) -> None:
        """Quantise the filter's output into :attr:`raw` and compensate it into :attr:`world` and :attr:`sensor`."""
        rot = data.site_xmat[self._site].reshape(3, 3)
        if self._quantising:  # np.rint: np.round's half-to-even at half its cost
            raw = np.where(self._quantised, np.rint(self._state / self._step) * self._step, self._state)
        else:
            raw = self._state.copy()
        self.raw = raw
        lx, ly, lz = (rot @ self.com_sensor).tolist()  # Python floats: cheaper than numpy scalars, same values
        wx, wy, wz = self._weight_xyz
        world = np.empty(6)
        world[:3] = -rot @ raw[:3] - self._weight
        world[3:] = -rot @ raw[3:] - (ly * wz - lz * wy, lz * wx - lx * wz, lx * wy - ly * wx)
        self.world = world
        self.sensor = (rot.T @ world.reshape(2, 3).T).T.reshape(6)
