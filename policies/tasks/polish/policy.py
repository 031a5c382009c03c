"""Seed 000's polishing policy: the planner over the GP surface map and the adaptive hybrid PI of eq. 9.

* **Planner** (:meth:`PolishPolicy.plan`, sec. 4.1.3): for any path (the observation's 32 ``path_points``), the
  map's prediction at the waypoints, interpolated along arc length.
* **Execution** (:meth:`PolishPolicy.predict`): approach the path start along its normal until contact, then move
  the reference ``X_d`` along the path at ``v_hat`` and run the adaptive hybrid force/position PI of eq. 9 along the
  surface normal (selection ``S = diag(0, 0, 1, 0, 0, 0)`` in the surface frame)::

      X_c = X_d + X_e,   X_e = Kp dF + Ki int dF dt,   Kp = Kp0 / sigma_F,   dF = F_d - F_n      (9a-c)

  with ``X_e`` a displacement into the surface (along ``-normal``), ``F_d = F_hat``. ``X_c`` is sent as the target
  of the env's ``impedance`` action mode with a moderate stiffness, so the offset produces the force through the
  arm's and the pad's compliance (eq. 9 is a position-based force controller).

Choices where the paper is silent or does not fit our setting (each one deliberate):

* Kp0 and Ki. The paper's values (Kp0 = 1.6e-4, Kp = 3e-4 m/N on a UR with its own velocity loop) do not transfer
  to our impedance-controlled arm; the defaults (:class:`ControllerParams`) were tuned on ``Polish-v0`` (floating
  robot, 125 Hz, hand-set constant target): ``Kp0 = 2e-4 m`` and ``Ki = 0.02 m/(N s)``. The loop oscillates at the
  arm's ~6 Hz impedance resonance for ``Kp >= 1.6e-3 m/N`` or ``Ki >= 0.03``; ``sigma_F`` is floored at
  ``sigma_min = 0.3 N`` so ``Kp <= 6.7e-4 m/N``. ``X_e`` and its integral part are clipped to ``max_offset``
  (anti-windup).
* Sensing (docs/design.md, "Sensing and randomisation"; :mod:`policies.models.tare`): the robot first holds the
  approach's start pose for ``tare_settle + tare_time`` and tares the sensor-frame wrench over the last
  ``tare_time`` of it (a UR program's ``zero_ftsensor`` before a force task; seed 000 states no tare). Every later
  ``F_n`` is read from the tared wrench, and contact is ``F_n > max(contact_threshold, k sigma)`` with ``sigma`` the
  RMS norm of the tared force channels' noise (:func:`policies.models.tare.noise_threshold`, ``k =
  noise_factor``): never a threshold at or below the noise floor. With the ideal sensor the tare reads no noise and
  the threshold is ``contact_threshold``.
* Contact hand-over: at the first sample with ``F_n`` above the contact threshold the integral part is initialised
  to the approach target's current depth, so ``X_c`` is continuous; ``F_d`` ramps up over ``ramp_time`` and the path
  parameter starts advancing ``settle_time`` later (the force has risen by then).
* Orientation: tool z = -normal (normals linearly interpolated and renormalised), tool x as close to the base x axis
  as possible (the head is axisymmetric; the env starts it so). ``orient_to_normal=False`` keeps the tool pointing
  straight down instead (the task's ``tool_quat``); untuned, and worse on the floating robot (force in band 0.72 vs
  0.90 on held-out paths), since the pad's contact point then moves off the TCP on slopes. The translational
  stiffness is always expressed in the surface frame: ``stiffness_tangent`` along the surface (path tracking),
  ``stiffness_normal`` along the normal (the force loop's plant).
* Constant-force baseline (the paper's implicit alternative; Fig. 12 has only the learned profile): the same
  controller with ``F_d``, ``sigma_F`` and ``v`` the means of the per-path GMR profiles over ``alpha`` (time averages
  over the medoid demonstrations) and no map: :meth:`PolishPolicy.as_constant_force`.

Units: m, s, N; base frame. The policy reads only :data:`POLICY_KEYS` of one unbatched observation.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from force_envs.control.command import ImpedanceCommand, impedance_action
from policies.models import quaternion
from policies.models.serialization import nest, register, unnest
from policies.models.tare import Tare, noise_threshold, norm_std
from policies.tasks.polish.data import SurfacePath, path_key, sensed_normal_force
from policies.tasks.polish.surface_map import SurfaceMap

#: Observation keys the policy reads (never ``priv_*``).
POLICY_KEYS = ("time", "tcp_pos", "tcp_quat", "wrench", "path_points", "path_normals")
#: The rate the policy runs at (Hz): seed 000's 125 Hz.
CONTROL_HZ = 125.0


APPROACH, CONTACT = 0, 1


class PolishState(NamedTuple):
    """The policy's recurrent state (returned by :meth:`PolishPolicy.predict`).

    ``phase`` 0 approach / 1 in contact; ``s`` path parameter (arc length, m); ``integral`` the PI integral part
    ``Ki int dF dt`` (m, into the surface); ``height`` the approach target's height above the path start along
    its normal (m, NaN before the first step); ``t_prev`` last observed time (s, NaN at start); ``t_contact``
    time of first contact (s, NaN before); ``t_start`` the episode's first observed time (s, NaN at start);
    ``tare`` the free-space tare of the sensor-frame wrench (N, N m; module docstring, "Sensing");
    ``threshold`` the contact threshold on the tared ``F_n`` (N; NaN until the tare is complete).
    """

    phase: int
    s: float
    integral: float
    height: float
    t_prev: float
    t_contact: float
    t_start: float = float("nan")
    tare: Tare = Tare()
    threshold: float = float("nan")


def initial_state() -> PolishState:
    return PolishState(APPROACH, 0.0, 0.0, float("nan"), float("nan"), float("nan"))


class Plan(NamedTuple):
    """Planned ``(v_hat, F_hat, sigma_F)`` at the waypoints of one path (sec. 4.1.3), against arc length."""

    path: SurfacePath
    speed: np.ndarray
    force: np.ndarray
    sigma: np.ndarray

    def at(self, s: float) -> tuple[float, float, float]:
        c = self.path.cumulative
        return (
            float(np.interp(s, c, self.speed)),
            float(np.interp(s, c, self.force)),
            float(np.interp(s, c, self.sigma)),
        )


@dataclass(frozen=True)
class ControllerParams:
    """Gains, stiffness and limits of the eq. 9 controller (see the module docstring for how they were chosen).

    Attributes:
        kp0: m; ``Kp = kp0 / sigma_F`` (m/N), eq. 9b.
        ki: m / (N s), eq. 9b.
        sigma_min: N; floor on ``sigma_F`` (bounds ``Kp <= kp0 / sigma_min``).
        stiffness_normal, stiffness_tangent: N/m, along the surface normal / in the tangent plane.
        stiffness_rot: N m / rad.
        damping_ratio: of the impedance controller.
        contact_threshold: N; the tared ``F_n`` above it (or above the tare's noise floor, if higher) is contact.
        tare_time: s of the start pose's hold the sensor is tared over (module docstring, "Sensing").
        tare_settle: s at the start of the hold left out of the tare (the reset's transient).
        noise_factor: ``k``, standard deviations of the tared noise the contact threshold keeps above it.
        approach_speed: m/s along the normal towards the path start.
        ramp_time: s; ``F_d`` ramps from the contact threshold to ``F_hat`` after first contact.
        settle_time: s after first contact before the reference starts moving.
        max_offset: m; ``|X_e|`` and ``|integral|`` limit (anti-windup).
        speed_min, speed_max: m/s; limits on the planned speed.
        force_min, force_max: N; limits on the planned force.
        dt: s; the period used when consecutive time stamps are unavailable.
        orient_to_normal: tool z = -normal (seed 000) or straight down (the task's ``tool_quat``).
    """

    kp0: float = 2e-4
    ki: float = 0.02
    sigma_min: float = 0.3
    stiffness_normal: float = 2500.0
    stiffness_tangent: float = 3000.0
    stiffness_rot: float = 40.0
    damping_ratio: float = 1.0
    contact_threshold: float = 1.0
    tare_time: float = 0.2
    tare_settle: float = 0.1
    noise_factor: float = 4.0
    approach_speed: float = 0.03
    ramp_time: float = 0.05
    settle_time: float = 0.15
    max_offset: float = 0.02
    speed_min: float = 0.005
    speed_max: float = 0.1
    force_min: float = 0.5
    force_max: float = 40.0
    dt: float = 1.0 / CONTROL_HZ
    orient_to_normal: bool = True

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.type == "bool":
                if not isinstance(value, (bool, np.bool_)):
                    raise TypeError(f"ControllerParams.{f.name} must be a bool, got {value!r}")
            elif not np.isfinite(value) or value < 0:
                raise ValueError(f"ControllerParams.{f.name} must be finite and >= 0, got {value!r}")

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {f.name: np.asarray(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> ControllerParams:
        names = [f.name for f in dataclasses.fields(cls)]
        missing = [n for n in names if n not in arrays]
        if missing:
            raise ValueError(f"controller parameters {missing} missing")
        return cls(**{f.name: (bool if f.type == "bool" else float)(arrays[f.name]) for f in dataclasses.fields(cls)})


_X_AXIS = np.array([1.0, 0.0, 0.0])
_Z_AXIS = np.array([0.0, 0.0, 1.0])


@register("polish_policy")
class PolishPolicy:
    """Seed 000 polishing policy for ``Polish-v0`` with ``control="impedance"`` at 125 Hz: planner + adaptive PI
    (eq. 9). A :class:`policies.protocol.TaskPolicy`.

    Args:
        surface_map: the GP map (``None`` allowed only with ``use_map=False``).
        constant: ``(3,)`` ``[v, F, sigma]`` used by the constant-force baseline (means of the GMR profiles).
        use_map: plan from the GP map (LfD) or use ``constant`` everywhere (baseline).
        path_components: per demonstrated path, the K chosen by BIC (kept for inspection).
        params: the controller's gains, stiffness and limits.
    """

    control = "impedance"
    control_hz = CONTROL_HZ

    def __init__(
        self,
        surface_map: SurfaceMap | None,
        constant: np.ndarray,
        use_map: bool = True,
        path_components: np.ndarray | None = None,
        params: ControllerParams | None = None,
    ) -> None:
        if use_map and surface_map is None:
            raise ValueError("use_map=True needs a surface_map")
        self.surface_map = surface_map
        self.constant = np.asarray(constant, dtype=float).reshape(3)
        if not np.isfinite(self.constant).all():
            raise ValueError(f"constant [v, F, sigma] must be finite, got {self.constant}")
        self.use_map = bool(use_map)
        self.path_components = np.asarray([] if path_components is None else path_components, dtype=np.int64)
        self.params = ControllerParams() if params is None else params
        self._plan_cache: tuple[bytes, Plan] | None = None

    # -- variants ------------------------------------------------------------------------------------------------
    def as_constant_force(self) -> PolishPolicy:
        """The constant-force baseline: same controller, ``F_d, sigma_F, v`` = demonstrated means, no map."""
        return PolishPolicy(self.surface_map, self.constant, False, self.path_components, self.params)

    # -- planner (sec. 4.1.3) -------------------------------------------------------------------------------------
    def plan(self, path_points: np.ndarray, path_normals: np.ndarray) -> Plan:
        """Predict ``(v_hat, F_hat, sigma_F)`` at the waypoints of any path (clipped to the parameter limits); the
        last path's plan is cached (an episode's path is constant)."""
        points, normals = np.asarray(path_points, dtype=float), np.asarray(path_normals, dtype=float)
        key = path_key(points) + path_key(normals)
        if self._plan_cache is not None and self._plan_cache[0] == key:
            return self._plan_cache[1]
        path = SurfacePath(points, normals)
        if self.use_map:
            pred = self.surface_map.profile_at(path.vertices[:, :2])
        else:
            pred = np.tile(self.constant, (len(path.vertices), 1))
        p = self.params
        plan = Plan(
            path,
            np.clip(pred[:, 0], p.speed_min, p.speed_max),
            np.clip(pred[:, 1], p.force_min, p.force_max),
            np.maximum(pred[:, 2], p.sigma_min),
        )
        self._plan_cache = (key, plan)
        return plan

    # -- control (eq. 9) ---------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Nothing to reseed: the policy is deterministic."""

    def predict(
        self,
        observation: Mapping[str, np.ndarray],
        state: PolishState | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, PolishState]:
        """One control step: ``(action (24,) float32 for the impedance mode, new state)`` (SB3 signature).

        The state is reset when ``state`` is ``None``, ``episode_start`` is true or ``time`` went back.
        ``deterministic`` is accepted for compatibility; the policy is deterministic.
        """
        p = self.params
        t = float(np.asarray(observation["time"]).reshape(-1)[0])
        if state is None or (episode_start is not None and bool(np.any(episode_start))) or t < state.t_prev:
            state = initial_state()  # a new episode (also detected by the clock going back)
        tcp = np.asarray(observation["tcp_pos"], dtype=float)
        plan = self.plan(observation["path_points"], observation["path_normals"])
        path = plan.path
        dt = t - state.t_prev
        if not (np.isfinite(dt) and 0.0 < dt < 0.5):
            dt = p.dt
        phase, s, integral, height, t_contact = state.phase, state.s, state.integral, state.height, state.t_contact
        t_start = t if not np.isfinite(state.t_start) else state.t_start
        tare, threshold = state.tare, state.threshold

        if phase == APPROACH:
            p0, n0 = path.vertices[0], path.normal_at(0.0)
            if not np.isfinite(height):
                height = float(np.dot(tcp - p0, n0))
            held = t - t_start
            if held < p.tare_settle + p.tare_time:  # hold the start pose while the sensor is tared
                if held >= p.tare_settle:
                    tare = tare.add(np.asarray(observation["wrench"], dtype=float))
                return self._action(p0 + height * n0, n0), PolishState(
                    APPROACH, 0.0, 0.0, height, t, t_contact, t_start, tare, threshold
                )
            if not np.isfinite(threshold):
                floor = noise_threshold(norm_std(tare.std[:3]), tare.count, p.noise_factor)
                threshold = max(p.contact_threshold, floor)
            if self._tared_force(observation, tare, n0) > threshold:
                phase, t_contact = CONTACT, t
                integral = float(np.clip(-height, -p.max_offset, p.max_offset))
            else:
                height -= p.approach_speed * dt
                return self._action(p0 + height * n0, n0), PolishState(
                    APPROACH, 0.0, 0.0, height, t, t_contact, t_start, tare, threshold
                )

        # In contact: move X_d along the path at v_hat once settled, and run the PI of eq. 9.
        f_n = self._tared_force(observation, tare, path.normal_at(s))
        v_hat, f_d, sigma = plan.at(s)
        if t - t_contact >= p.settle_time:
            s = min(s + v_hat * dt, path.length)
        ramp = min(1.0, (t - t_contact) / p.ramp_time) if p.ramp_time > 0 else 1.0
        f_d = threshold + ramp * (f_d - threshold)
        d_f = f_d - f_n  # eq. 9c, S selects the normal axis
        kp = p.kp0 / sigma  # eq. 9b
        integral = float(np.clip(integral + p.ki * d_f * dt, -p.max_offset, p.max_offset))
        x_e = float(np.clip(kp * d_f + integral, -p.max_offset, p.max_offset))
        n = path.normal_at(s)
        target = path.point_at(s) - x_e * n  # eq. 9a: X_c = X_d + X_e, X_e into the surface
        return self._action(target, n), PolishState(
            CONTACT, s, integral, height, t, t_contact, t_start, tare, threshold
        )

    @staticmethod
    def _tared_force(observation: Mapping[str, np.ndarray], tare: Tare, normal: np.ndarray) -> float:
        """``F_n`` (N) along the outward ``normal`` from the tared sensor-frame wrench."""
        return float(sensed_normal_force(tare.remove(observation["wrench"]), observation["tcp_quat"], normal))

    def _action(self, target: np.ndarray, normal: np.ndarray) -> np.ndarray:
        p = self.params
        surface = quaternion.frame(-normal, _X_AXIS)  # z into the surface
        quat = surface if p.orient_to_normal else quaternion.frame(-_Z_AXIS, _X_AXIS)
        return impedance_action(
            ImpedanceCommand(
                pos=target,
                quat=quat,
                stiffness_pos=np.array([p.stiffness_tangent, p.stiffness_tangent, p.stiffness_normal]),
                stiffness_frame=surface,
                stiffness_rot=np.full(3, p.stiffness_rot),
                damping_ratio=p.damping_ratio,
            )
        )

    # -- serialization ----------------------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        arrays = {
            "constant": self.constant,
            "use_map": np.asarray(self.use_map),
            "path_components": self.path_components,
            "has_map": np.asarray(self.surface_map is not None),
            **nest("params", self.params.to_arrays()),
        }
        if self.surface_map is not None:
            arrays.update(nest("map", self.surface_map.to_arrays()))
        return arrays

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> PolishPolicy:
        missing = [k for k in ("constant", "use_map", "path_components", "has_map") if k not in arrays]
        if missing:
            raise ValueError(f"a polish_policy needs the arrays {missing}")
        smap = SurfaceMap.from_arrays(unnest("map", arrays)) if bool(arrays["has_map"]) else None
        params = ControllerParams.from_arrays(unnest("params", arrays))
        return cls(smap, arrays["constant"], bool(arrays["use_map"]), arrays["path_components"], params)
