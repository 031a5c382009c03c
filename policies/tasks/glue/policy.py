"""Seed 002's execution (secs. 4.4.1-4.4.2, Figs. 4-5): approach DMP with proactive goal modulation, CUSUM contact,
force ramp, process DMP with encoded normals under parallel force/position control.

Stages of one episode (:attr:`GluePolicy.stage`; seed 002 Fig. 4's flow, with the two additions marked *):

``approach``
    the approach DMP (eqs. 20-26) from the current TCP pose to the demonstrated contact pose *raised* by
    :attr:`GlueParams.raise_height` along the encoded contact normal (sec. 4.4.1: "raising its goal a preset
    distance in the direction normal to the initial contact point"). Pure position control (the force gains are
    zero before contact, sec. 4.4.2). The first :attr:`GlueParams.tare_time` seconds also zero the F/T sensor (*,
    as a UR program does before a force task) and measure its noise.
``modulate``
    once the DMP has reached the raised goal (its duration ``tau`` has passed and it is within
    :attr:`GlueParams.reach_tolerance` of the goal) the goal moves into the surface along the normal at
    :attr:`GlueParams.modulation_speed` ("slowly moved down along the direction of the surface normal into the
    surface"), until the CUSUM of seed 002 eq. 8 (:class:`force_envs.control.cusum.Cusum` on ``phi = v . f``)
    alarms. The approach DMP then runs without its forcing term (eq. 20 with ``f = 0``: a spring-damper after the
    moving goal; ours, the paper does not say): the demonstration's phase is over, and past it the normalised basis
    holds the last weight instead of decaying (eq. 23 decays only with ``x``). Learned from a demonstration taught
    at twice the UR10e's noise, whose approach ends pressed on the board, that weight drove the tool 6.5 mm along
    the path within 0.6 s of the modulation's start (14 mm/s sideways).
``ramp``
    at the contact the process DMP is restarted at the robot's pose ("the starting point of the process DMP will be
    modulated to coincide with the robot position at contact"), the gains switch to the contact values (force
    control along the encoded normal, position control across it, damping raised) and the force target rises
    linearly from 0 to the process force over :attr:`GlueParams.ramp_time` ("ramped up slowly to avoid sudden
    overshoots", Fig. 14). The process DMP waits at its start meanwhile: we read sec. 4.4.1's "Finally, the process
    DMP will be run in parallel with the target forces" as *after* the ramp (the paper's ramp, ~3 s in Fig. 14,
    is longer than the rest a person makes before gliding).
``process``
    the process DMP runs; the force target is ``f_d(x) = F_in n_c,d(x)`` (sec. 4.3) with the encoded normal of
    eq. 27 at the DMP's phase, tracked by the parallel force/position PI law below.
``retract`` (*)
    seed 002 sec. 5.2 notes the robot keeps pushing during the retraction because the process phase includes it
    ("it would suffice with setting either the target force or the force control gains to zero"). We encode the
    demonstration's contact flag on the same RBFs; where it falls below 1/2 the force gains and the target go to
    zero and the retraction is position controlled.

Parallel force/position control (sec. 4.4.2, Siciliano et al. 2009 sec. 9.4.3, PI force loop with velocity damping:
"PIV"), realised through the env's impedance mode. With ``n`` the encoded inward unit normal, the gain frame ``R``
has ``n`` as its z axis (the "gain scheduler" of Fig. 5)::

    stiffness  R diag(k_t, k_t, k_n) R^T,  target  p_d(x) (the DMP),  damping ratio zeta_contact
    wrench     n (F_d + k_p e + k_i int e dt),   e = F_d - F_m,   F_m = -n . f_lowpass

so the position loop acts on all axes (stiff across the normal, soft along it) and the force loop, whose integral
prevails at steady state, along the normal only. ``f`` is the tared compensated wrench (``wrench_world``), low-pass
filtered for the force loop; the CUSUM sees the unfiltered tared force (eq. 8 assumes independent samples).

CUSUM design (the recipe of :mod:`force_envs.control.cusum`): during the modulation the goal moves at ``v_m``
(:attr:`GlueParams.modulation_speed`) into the surface, and eq. 8's ``p_dot_tip`` is read as that commanded
velocity, ``v_m n``: ``phi = v_m n . f``. A contact of :attr:`GlueParams.detect_force` drops ``phi`` by ``shift =
v_m F_detect``: drift ``shift / 2``, standard deviation ``v_m sigma_f`` (``sigma_f`` the
force noise measured during the tare, at least :data:`FORCE_NOISE_FLOOR`), threshold for a mean run length of
:attr:`GlueParams.false_alarm_samples` samples between false alarms (0 where the noise is so far below the drift that
even a zero threshold has that run length). Why the commanded velocity and not the measured one (ours, not the
paper's; seed 002 does not say which): the design needs ``phi``'s noise to be ``v_m sigma_f``, and only the
commanded velocity keeps it there. The measured tip moves faster than ``v_m`` while it catches up with the goal at
the modulation's start (its ``phi`` noise then exceeds the design and, at twice the UR10e's noise, the chart
false-alarmed 27 steps in, 8 mm above the board: 0/20 episodes), and it stops on the board, where the measured
power returns to ~0 while the force builds: a chart designed for a noisy sensor then never fires. The commanded
power keeps falling with the force, so the alarm comes at the designed delay. The detector is armed in the
``modulate`` stage only (the raised goal keeps the approach DMP off the surface; at its speed the sensor noise would
swamp ``phi``).

Reads only ``tcp_pos``, ``tcp_quat``, ``wrench_world`` and ``path_points`` (public). The CAD path
(``path_points``, the task's public input) registers the demonstration to the workpiece: both DMPs are translated
by the shift of its first waypoint from the demonstration's (zero when the workpiece has not moved).

Units: m, s, N, N/m; base frame; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.control.cusum import Cusum, cusum_arl, cusum_threshold
from policies.models.dmp import CartesianDMP
from policies.models.serialization import nest, register, unnest
from policies.models.tare import Tare
from policies.protocol import Observation

#: The smallest force noise (N) the CUSUM design assumes (an ideal sensor still shows inertial ripple).
FORCE_NOISE_FLOOR = 0.02
STAGES = ("approach", "modulate", "ramp", "process", "retract")
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def normal_frame_quat(normal: np.ndarray) -> np.ndarray:
    """Quaternion (4,) of a gain frame whose z axis is the unit ``normal`` (3,) up to sign: the shortest rotation
    of the base z axis onto the upward one of ``+-normal`` (closed form; the tangent axes share one gain, so their
    direction in the plane does not matter)."""
    m = -normal if normal[2] < 0 else normal
    q = np.array([1.0 + m[2], -m[1], m[0], 0.0])
    return q / np.sqrt(q @ q)


@dataclass(frozen=True)
class GlueParams:
    """Execution settings (seed 002 gives no numbers but the process force; ours are stated with their reason).

    Attributes:
        process_force: F_in (N), the user's process force (sec. 4.3; sec. 5.2 uses 5 N).
        raise_height: m the approach goal is raised along the contact normal (sec. 4.4.1, "a preset distance").
        modulation_speed: m/s the raised goal then moves into the surface (trades execution time for impact).
        reach_tolerance: m from the raised goal at which the approach counts as arrived.
        detect_force: N, the contact force the CUSUM is designed to detect (sets its drift).
        false_alarm_samples: in-control mean run length of the CUSUM (samples).
        tare_time: s of the approach start over which the sensor is zeroed and its noise measured.
        ramp_time: s of the linear force ramp from 0 to F_in after the contact (Fig. 14: ~3 s).
        stiffness_free: N/m, position control in free air (the UR is position controlled).
        stiffness_tangent / stiffness_normal: N/m across / along the encoded normal in contact.
        stiffness_rot: N m/rad.
        damping_free / damping_contact: damping ratios, raised at the contact (sec. 4.4.1 "parameters changed to
            appropriate values for the contact state", as the teaching controller's boost, sec. 5.1.1).
        force_kp: N/N, force_ki: N/(N s) of the PI force loop; integral_limit: N.
        force_filter_hz: cut-off (Hz) of the first-order low-pass on the force for the force loop.
    """

    process_force: float = 5.0
    raise_height: float = 0.005
    modulation_speed: float = 0.005
    reach_tolerance: float = 0.001
    detect_force: float = 1.0
    false_alarm_samples: float = 1e6
    tare_time: float = 0.5
    ramp_time: float = 1.0
    stiffness_free: float = 20000.0
    stiffness_tangent: float = 20000.0
    stiffness_normal: float = 500.0
    stiffness_rot: float = 150.0
    damping_free: float = 1.0
    damping_contact: float = 2.0
    force_kp: float = 0.5
    force_ki: float = 10.0
    integral_limit: float = 5.0
    force_filter_hz: float = 20.0

    def __post_init__(self) -> None:
        values = asdict(self)
        if not all(np.isfinite(v) and v >= 0 for v in values.values()):
            raise ValueError(f"GlueParams must be finite and >= 0, got {self}")
        positive = ("process_force", "modulation_speed", "detect_force", "tare_time", "ramp_time", "force_filter_hz")
        if min(values[k] for k in positive) <= 0 or self.false_alarm_samples <= 1:
            raise ValueError(f"GlueParams {positive} must be > 0 and false_alarm_samples > 1, got {self}")


@register("glue_skill_policy")
class GluePolicy:
    """The seed 002 execution pipeline (module docstring) on Glue-v0's ``control="impedance"`` at ``control_hz``.

    Args:
        approach, process: the two Cartesian DMPs; ``process`` encodes 4 signals on its phase (eq. 27): the inward
            normal (3) and the demonstration's contact flag (1).
        path_start: (3,) the demonstration's first CAD waypoint (m).
        control_hz: the rate it was fitted at (the demonstration's, 500 Hz).
        params: the execution settings.
    """

    control = "impedance"

    def __init__(
        self,
        approach: CartesianDMP,
        process: CartesianDMP,
        path_start: np.ndarray,
        control_hz: float,
        params: GlueParams | None = None,
    ) -> None:
        if process.signal_weights.shape[1] != 4:
            shape = process.signal_weights.shape
            raise ValueError(f"the process DMP must encode 4 signals (normal, contact), got {shape}")
        self.approach, self.process = approach, process
        self.path_start = np.asarray(path_start, dtype=float).reshape(3)
        self.control_hz = float(control_hz)
        self.params = params or GlueParams()
        self.dt = 1.0 / self.control_hz
        p = self.params
        self._k_free, self._k_rot = np.full(3, p.stiffness_free), np.full(3, p.stiffness_rot)
        self._k_contact = np.array([p.stiffness_tangent, p.stiffness_tangent, p.stiffness_normal])
        self._alpha = 1.0 - np.exp(-2.0 * np.pi * self.params.force_filter_hz * self.dt)
        self._start_episode()

    # -- encoded signals -----------------------------------------------------------------------------------------
    def encoded_normal(self, x: float | None = None) -> np.ndarray:
        """The inward unit normal n_c,d(x) (3,) encoded on the process phase (eq. 27; default: current phase)."""
        n = self.process.signal(x)[:3]
        return n / np.linalg.norm(n)

    def encoded_contact(self, x: float | None = None) -> float:
        """The demonstration's contact flag encoded on the process phase, clipped to [0, 1]."""
        return float(np.clip(self.process.signal(x)[3], 0.0, 1.0))

    # -- TaskPolicy ----------------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Deterministic: nothing to reseed (the episode state restarts on ``episode_start``)."""

    def _start_episode(self) -> None:
        self.stage = "approach"
        self.t = 0.0
        self.t_contact: float | None = None
        self.shift = np.zeros(3)
        self.goal = self.approach.demo_goal[:3].copy()
        self.target_force = 0.0
        self.normal = self.encoded_normal(1.0)
        self._tare = Tare.of(3)
        self._sigma = FORCE_NOISE_FLOOR
        self._filtered: np.ndarray | None = None
        self._integral = 0.0
        self._cusum: Cusum | None = None

    def _begin(self, obs: Observation) -> None:
        self._start_episode()
        self.shift = np.asarray(obs["path_points"], dtype=float)[0] - self.path_start
        self.goal = self.approach.demo_goal[:3] + self.shift - self.params.raise_height * self.normal
        self.approach.reset(np.asarray(obs["tcp_pos"], float), np.asarray(obs["tcp_quat"], float))
        self.approach.set_goal(self.goal, self.approach.demo_goal[3:])
        self.process.set_goal(self.process.demo_goal[:3] + self.shift, self.process.demo_goal[3:])

    def _sense(self, obs: Observation) -> np.ndarray:
        """The tared force (3,) N; also updates the low-pass and, during the tare, the bias and noise."""
        f = np.asarray(obs["wrench_world"], dtype=float)[:3]
        if self.t < self.params.tare_time:
            self._tare = self._tare.add(f)
            if self._tare.count > 2:
                self._sigma = max(FORCE_NOISE_FLOOR, float(np.sqrt(np.mean(self._tare.std**2))))
        f = self._tare.remove(f)
        self._filtered = f.copy() if self._filtered is None else self._filtered + self._alpha * (f - self._filtered)
        return f

    def _arm_cusum(self) -> Cusum:
        """Seed 002 eq. 8 designed for the modulation speed and the measured noise (module docstring)."""
        p = self.params
        shift = p.modulation_speed * p.detect_force
        drift, sigma = shift / 2.0, p.modulation_speed * self._sigma
        quiet = cusum_arl(0.0, drift, 0.0, sigma) >= p.false_alarm_samples  # noise far below the drift
        threshold = 0.0 if quiet else cusum_threshold(drift, sigma, p.false_alarm_samples)
        return Cusum(drift, threshold, ceiling=10.0 * threshold + 1e-9)

    def predict(
        self,
        observation: Observation,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """One control step of the stage machine (module docstring); ``state`` is the stage name."""
        if state is None or bool(np.any(episode_start)):
            self._begin(observation)
        p, dt = self.params, self.dt
        force = self._sense(observation)
        if self.stage == "approach":
            pose = self.approach.step(dt)
            reached = self.t >= self.approach.tau and np.linalg.norm(pose.p - self.goal) < p.reach_tolerance
            if reached:
                self.stage, self._cusum = "modulate", self._arm_cusum()
        elif self.stage == "modulate":
            self.goal = self.goal + p.modulation_speed * dt * self.normal
            self.approach.set_goal(self.goal)
            pose = self.approach.step(dt, forcing=False)  # the demonstration's phase is over: a moving attractor
            if self._cusum.step(p.modulation_speed * self.normal, force):  # eq. 8 at the commanded velocity
                self.stage, self.t_contact = "ramp", self.t
                pose = self.process.reset(
                    np.asarray(observation["tcp_pos"], float), np.asarray(observation["tcp_quat"], float)
                )
        elif self.stage == "ramp":
            pose = self.process.state
            self.target_force = p.process_force * min(1.0, (self.t - self.t_contact) / p.ramp_time)
            if self.t - self.t_contact >= p.ramp_time - 1e-9:
                self.stage = "process"
        else:
            pose = self.process.step(dt)
            self.normal = self.encoded_normal()
            if self.stage == "process":
                self.target_force = p.process_force
                if self.encoded_contact() < 0.5:
                    self.stage, self.target_force, self._integral = "retract", 0.0, 0.0
        self.t += dt
        return impedance_action(self._command(pose.p, pose.q)), self.stage

    def _command(self, pos: np.ndarray, quat: np.ndarray) -> ImpedanceCommand:
        """The impedance set-point of the current stage (free air: stiff position control; in contact: the
        parallel force/position law of the module docstring)."""
        p = self.params
        if self.stage not in ("ramp", "process"):
            return ImpedanceCommand.trusted(pos, quat, self._k_free, self._k_rot, _IDENTITY, p.damping_free)
        n = self.normal
        error = self.target_force - float(-n @ self._filtered)
        self._integral = float(
            np.clip(self._integral + p.force_ki * error * self.dt, -p.integral_limit, p.integral_limit)
        )
        push = max(0.0, self.target_force + p.force_kp * error + self._integral)
        return ImpedanceCommand.trusted(
            pos,
            quat,
            self._k_contact,
            self._k_rot,
            normal_frame_quat(n),
            p.damping_contact,
            np.r_[push * n, 0.0, 0.0, 0.0],
        )

    # -- save / load ---------------------------------------------------------------------------------------------
    def with_params(self, **changes: Any) -> GluePolicy:
        """A copy with some :class:`GlueParams` changed (e.g. the modulation speed of a sweep)."""
        params = GlueParams(**{**asdict(self.params), **changes})
        return GluePolicy.from_arrays({**self.to_arrays(), **nest("params", asdict(params))})

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            **nest("approach", self.approach.to_arrays()),
            **nest("process", self.process.to_arrays()),
            **nest("params", asdict(self.params)),
            "path_start": self.path_start,
            "control_hz": np.asarray(self.control_hz),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> GluePolicy:
        saved = unnest("params", arrays)
        params = GlueParams(**{f.name: float(saved[f.name]) for f in fields(GlueParams)})
        return cls(
            CartesianDMP.from_arrays(unnest("approach", arrays)),
            CartesianDMP.from_arrays(unnest("process", arrays)),
            arrays["path_start"],
            float(arrays["control_hz"]),
            params,
        )
