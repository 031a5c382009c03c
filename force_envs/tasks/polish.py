"""Polish-v0: polish a curved workpiece along a path with the force a skilled worker would use (seed 000 sec. 4.1).

Scene: a 400 x 400 mm curved aluminium-like workpiece (seed 000 Fig. 6 uses 400 x 400 x 300 mm; ours is 70 mm
high so the whole surface is within the Jaco's reach with the tool normal to it, docs/design.md) centred 0.44 m in
front of the robot. The tool is a polishing head with a hemispherical felt pad on a 5000 N/m passive mount
(:data:`force_envs.sim.tool.POLISHING_HEAD`).

Paths (seed 000 sec. 4.1.1): the surface's intersection with a vertical half-plane through the workpiece's centre
at angle ``path_angle`` (degrees from the base x axis), from 15 mm to 170 mm from the centre. The paper uses 36
planes 10 degrees apart; ``reset(options={"path_angle": a})`` picks one, otherwise an angle is drawn uniformly in
[0, 360). The path is the task's public input: 32 waypoints on the surface and the surface normals there (what a
CAD/VTK path generator gives, seed 000 sec. 4.1.3).

Hidden: the skilled worker's force map F*(x) (N), smooth over the surface, higher on convex (high mean
curvature) regions and rising toward +x. It is what the demonstrations teach; policies never observe it.

Observation: the base env's keys (see :mod:`force_envs.env`) plus

=================  =======  ==========================================================================
``path_points``    (32, 3)  waypoints on the surface (m, base frame), from the path start to its end
``path_normals``   (32, 3)  outward unit surface normals at the waypoints
=================  =======  ==========================================================================

and with ``privileged=True``: ``priv_force_target`` (1,) F* at the contact point (N), ``priv_contact_force`` (1,)
the true normal contact force (N), ``priv_path_angle`` (1,) the path angle (deg).

Reward (per control step, dense), the sum of four terms, each also in ``info`` (keyword defaults in brackets):

* ``reward_progress``: ``reward_progress_weight`` (20) x the progress gained (a fraction of the path);
* ``reward_path``: -``reward_path_weight`` (0.1) x min(path error / ``reward_path_scale`` (0.01 m), 1);
* ``reward_force``: ``reward_force_weight`` (10) x (1 - min(|F_n - F*| / ``reward_force_scale`` (3 N), 1)) x the
  progress gained, with F_n the true normal contact force: the force is paid per fraction of the path polished;
* ``reward_success``: +``reward_success_weight`` (10) on the step the episode terminates successfully.

Terms use hidden state, as rewards may. The force term sums to at most its weight over the path, whatever the
episode's length and the control rate: paid per step in contact (this reward's first form, 0.1 a step), pressing
at the path start without moving earned 26 at 25 Hz and 128 at 125 Hz, and lingering in contact short of the end
44 and 148, against 32 and 79 for polishing to the end; now the end pays most (issue 25, tests/test_reward_exploits.py).

Episode end: terminated when progress >= 0.98 (the pad has polished to the end of the path); truncated at
``max_episode_seconds`` (12 s), on physics divergence or on a protective stop (the true force on the tool above
``max_contact_force`` = 150 N; the teacher peaks at 18 N).

Metrics (``info`` at the episode end; over the contact phase, from the first contact to the end):
``force_in_band`` fraction of steps with |F_n - F*(x)| <= 1.5 N (the worker's tolerance); ``force_rmse`` (N);
``path_error`` mean distance (m) of the contact point from the path; ``progress`` in [0, 1] (polished arc length
/ path length: the front advances only in contact within 15 mm of the path and by at most 10 mm a step, so
touching the end of the path does not complete it); ``contact_fraction``; ``mean_force`` (N).
Success (``is_success``): progress >= 0.95 and force_in_band >= 0.8. All from the simulator's true contact
force (``contact_force_true`` per step), never from the F/T reading a policy sees.

Keywords: ``workpiece`` (a :class:`~force_envs.sim.heightfield.Workpiece`, default :data:`WORKPIECE`, seed 000
Fig. 6's kind of curved part) and the reward's plain-float weights and scales above: ``reward_progress_weight``
(20.0), ``reward_path_weight`` (0.1), ``reward_path_scale`` (0.01 m), ``reward_force_weight`` (10.0),
``reward_force_scale`` (3.0 N), ``reward_success_weight`` (10.0); weights >= 0 (each enters with the sign shown),
scales > 0. Bad values raise ``ValueError`` (``TypeError`` for a non-number).

Version history: v0 (this file) initial.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from force_envs.checks import check_real
from force_envs.sim.heightfield import Workpiece
from force_envs.sim.polyline import Polyline
from force_envs.sim.rotations import frame_quat
from force_envs.sim.sensors import NetContactSensor, add_net_contact_sensor
from force_envs.sim.tool import POLISHING_HEAD, TOOL_BODY
from force_envs.tasks.base import StepState, Task, reward_sum

N_WAYPOINTS = 32
PATH_R0, PATH_R1 = 0.015, 0.17
FORCE_BAND = 1.5
PATH_TOLERANCE = 0.015  # m: contact farther from the path than this does not polish it
PROGRESS_STEP = 0.01  # m: the most the polished front can advance in one control step
APPROACH_HEIGHT = 0.025
WORKPIECE_BODY = "workpiece"
CONTACT_SENSOR = "pad_workpiece_contact"


def polish_height(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
    """Height (m) of the workpiece over its base, and its derivatives: a dome with a gentle ripple."""
    a, s = 0.05, 0.11
    g = a * np.exp(-(u**2 + v**2) / (2 * s**2))
    b, ku, kv, ph = 0.006, 2 * np.pi / 0.16, 2 * np.pi / 0.2, 0.5
    su, cu = np.sin(ku * u + ph), np.cos(ku * u + ph)
    sv, cv = np.sin(kv * v), np.cos(kv * v)
    h = 0.01 + g + b * (1 + su * cv)
    hu = -g * u / s**2 + b * ku * cu * cv
    hv = -g * v / s**2 - b * kv * su * sv
    huu = g * (u**2 / s**4 - 1 / s**2) - b * ku**2 * su * cv
    hvv = g * (v**2 / s**4 - 1 / s**2) - b * kv**2 * su * cv
    huv = g * u * v / s**4 - b * ku * kv * cu * sv
    return h, hu, hv, huu, hvv, huv


WORKPIECE = Workpiece(center=(0.44, 0.0), size=0.4, base_height=0.02, height=polish_height)


def force_target(workpiece: Workpiece, xy: np.ndarray) -> np.ndarray:
    """The skilled worker's normal force F*(x) (N) over the surface: 9 N, more on convex regions, more toward +x."""
    return _force_law(workpiece.local(xy)[0], workpiece.mean_curvature(xy))


def _force_law(u: np.ndarray | float, kappa: np.ndarray | float) -> np.ndarray:
    """F* (N) from the workpiece-frame coordinate ``u`` (m, toward +x) and the mean curvature ``kappa`` (1/m)."""
    return 9.0 + 2.5 * np.tanh(kappa / 4.0) + 1.5 * (u / 0.2)


def tool_quat(normal: np.ndarray) -> np.ndarray:
    """The polishing head's orientation: pointing straight down, tool x along the base x axis, whatever ``normal``.

    The hemispherical felt touches the surface along its normal at any tilt up to the workpiece's 25 degrees, so
    the head need not follow the normal; and the Jaco cannot tilt it toward the base near the workpiece centre
    (inverse kinematics fails for paths at 140-210 degrees with the tool z along -normal). ``normal`` is accepted so
    callers state what they are placing the tool on; the sensed normal force is ``wrench_world[:3] @ normal``.
    """
    del normal
    return frame_quat(np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0]))


def sensed_normal_force(wrench_world: np.ndarray, normal: np.ndarray) -> float:
    """Pressing force (N) along the outward surface ``normal`` from the compensated base-frame wrench (6,)."""
    return float(np.dot(wrench_world[:3], normal))


class PolishTask(Task):
    """See the module docstring. Keywords: ``workpiece`` (a :class:`Workpiece`, default the seed-000-like one), the
    reward's ``reward_*`` weights and scales."""

    paper_sensor = "optoforce_hex70"  # seed 000 sec. 4: UR + OptoForce
    tool = POLISHING_HEAD
    max_episode_seconds = 12.0
    reset_options = ("path_angle",)

    def __init__(
        self,
        workpiece: Workpiece = WORKPIECE,
        reward_progress_weight: float = 20.0,
        reward_path_weight: float = 0.1,
        reward_path_scale: float = 0.01,
        reward_force_weight: float = 10.0,
        reward_force_scale: float = 3.0,
        reward_success_weight: float = 10.0,
    ) -> None:
        if not isinstance(workpiece, Workpiece):
            raise TypeError(f"workpiece must be a force_envs.sim.heightfield.Workpiece, got {workpiece!r}")
        self.workpiece = workpiece
        self.reward_progress_weight = check_real("reward_progress_weight", reward_progress_weight, 0.0)
        self.reward_path_weight = check_real("reward_path_weight", reward_path_weight, 0.0)
        self.reward_path_scale = check_real("reward_path_scale", reward_path_scale, 0.0, low_open=True, unit="m")
        self.reward_force_weight = check_real("reward_force_weight", reward_force_weight, 0.0)
        self.reward_force_scale = check_real("reward_force_scale", reward_force_scale, 0.0, low_open=True, unit="N")
        self.reward_success_weight = check_real("reward_success_weight", reward_success_weight, 0.0)
        self._surface = workpiece.table()
        self.path_angle = 0.0
        self._points = np.zeros((N_WAYPOINTS, 3))
        self._normals = np.zeros((N_WAYPOINTS, 3))

    # -- scene -----------------------------------------------------------------------------------------------
    def add_fixtures(self, spec: mujoco.MjSpec) -> None:
        self.workpiece.add_to(spec, WORKPIECE_BODY)
        add_net_contact_sensor(spec, CONTACT_SENSOR, subtree1=TOOL_BODY, body2=WORKPIECE_BODY)

    def bind(self, model: mujoco.MjModel) -> None:
        self._contact = NetContactSensor(model, CONTACT_SENSOR)

    # -- paths -----------------------------------------------------------------------------------------------
    def path(self, angle_deg: float, n: int = N_WAYPOINTS) -> tuple[np.ndarray, np.ndarray]:
        """``n`` points (m) and outward normals of the path at ``angle_deg``, start to end."""
        r = np.linspace(PATH_R0, PATH_R1, n)
        a = np.deg2rad(angle_deg)
        xy = np.column_stack([self.workpiece.center[0] + r * np.cos(a), self.workpiece.center[1] + r * np.sin(a)])
        pts = np.column_stack([xy, self.workpiece.surface_z(xy)])
        return pts, self.workpiece.normal(xy)

    @property
    def pad_radius(self) -> float:
        """Radius (m) of the polishing head's spherical felt (its last pad geom)."""
        return float(self.tool.pad.geoms[-1].size[0])

    def force_target(self, xy: np.ndarray) -> np.ndarray:
        """F*(x) (N) at surface points above ``xy`` (..., 2): hidden from policies, used by teachers and metrics."""
        return force_target(self.workpiece, xy)

    # -- Task API --------------------------------------------------------------------------------------------
    def public_spaces(self) -> dict[str, spaces.Box]:
        box = spaces.Box(-np.inf, np.inf, shape=(N_WAYPOINTS, 3), dtype=np.float64)
        return {"path_points": box, "path_normals": box}

    def privileged_spaces(self) -> dict[str, spaces.Box]:
        one = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float64)
        return {"priv_force_target": one, "priv_contact_force": one, "priv_path_angle": one}

    def reset(self, model, data, rng, options):
        angle = options.get("path_angle")
        angle = rng.uniform(0.0, 360.0) if angle is None else check_real("options['path_angle']", angle, unit="deg")
        self.path_angle = float(angle) % 360.0
        self._points, self._normals = self.path(self.path_angle)
        self._path = Polyline(self._points)
        self.length = self._path.length
        self._progress = 0.0
        self._contact_started = False
        self._log: list[tuple[float, float, float, bool]] = []  # (F_n, F*, path error, in contact)
        self._n_in_band = 0
        self._last = (0.0, float(self.force_target(self._points[0, :2])), 0.0, False)
        start = self._points[0] + APPROACH_HEIGHT * self._normals[0]
        return start, self.start_quat()

    def start_quat(self) -> np.ndarray:
        """Tool orientation at the path start: :func:`tool_quat` at the first waypoint."""
        return tool_quat(self._normals[0])

    def public_obs(self) -> dict[str, np.ndarray]:
        return {"path_points": self._points.copy(), "path_normals": self._normals.copy()}

    def privileged_obs(self, state: StepState) -> dict[str, np.ndarray]:
        f_n, f_star, _, _ = self._last
        return {
            "priv_force_target": np.array([f_star]),
            "priv_contact_force": np.array([f_n]),
            "priv_path_angle": np.array([self.path_angle]),
        }

    def project(self, p: np.ndarray) -> tuple[float, float]:
        """(arc length s (m) of the closest path point to ``p``, distance (m) of ``p`` from the path)."""
        return self._path.project(p)

    def true_contact(self, data: mujoco.MjData) -> tuple[bool, np.ndarray, np.ndarray]:
        """(in contact, net contact force on the tool (N, world), contact centroid (m)) from the simulator."""
        return self._contact.read(data)

    def after_step(self, state: StepState) -> tuple[float, bool, dict[str, Any]]:
        in_contact, force, centroid = self.true_contact(state.data)
        point = centroid if in_contact else state.tcp_pos
        s, err = self.project(point)
        x, y = point[:2].tolist()  # Python floats: cheaper arithmetic than numpy scalars, same values
        normal, kappa = self._surface.lookup(x, y)
        f_n = float(force @ normal) if in_contact else 0.0
        f_star = float(_force_law(x - self.workpiece.center[0], kappa))
        gained = 0.0
        if in_contact:
            self._contact_started = True
            # Progress is polished arc length: it advances only where the pad touches within PATH_TOLERANCE of
            # the path and no further than PROGRESS_STEP beyond the polished front (touching the path's end
            # directly does not complete it).
            if err <= PATH_TOLERANCE and s <= self._progress * self.length + PROGRESS_STEP:
                new = max(self._progress, s / self.length)
                gained, self._progress = new - self._progress, new
        if self._contact_started:
            self._log.append((f_n, f_star, err, in_contact))
            self._n_in_band += abs(f_n - f_star) <= FORCE_BAND
        self._last = (f_n, f_star, err, in_contact)
        terminated = self._progress >= 0.98
        success = bool(terminated and self._in_band() >= 0.8)
        terms = {
            "reward_progress": self.reward_progress_weight * gained,
            "reward_path": -self.reward_path_weight * min(err / self.reward_path_scale, 1.0),
            "reward_force": self._force_term(f_n, f_star) * gained if gained else 0.0,
            "reward_success": self.reward_success_weight * success,
        }
        info = {
            "is_success": success,
            "contact_force_true": f_n,
            "force_target": f_star,
            "in_contact": in_contact,
            "progress": self._progress,
            **terms,
        }
        return reward_sum(terms), terminated, info

    def _force_term(self, f_n: float, f_star: float) -> float:
        """The reward per path polished for pressing the true normal force ``f_n`` (N) where the worker presses
        ``f_star`` (N)."""
        return self.reward_force_weight * (1.0 - min(abs(f_n - f_star) / self.reward_force_scale, 1.0))

    def _in_band(self) -> float:
        return self._n_in_band / len(self._log) if self._log else 0.0

    def episode_metrics(self) -> dict[str, Any]:
        if not self._log:
            return {
                "force_in_band": 0.0,
                "force_rmse": float("nan"),
                "path_error": float("nan"),
                "progress": 0.0,
                "contact_fraction": 0.0,
                "mean_force": 0.0,
                "is_success": False,
            }
        log = np.asarray(self._log)
        in_band = self._in_band()
        return {
            "force_in_band": in_band,
            "force_rmse": float(np.sqrt(np.mean((log[:, 0] - log[:, 1]) ** 2))),
            "path_error": float(np.mean(log[:, 2])),
            "progress": self._progress,
            "contact_fraction": float(np.mean(log[:, 3])),
            "mean_force": float(np.mean(log[log[:, 3] > 0, 0])) if np.any(log[:, 3] > 0) else 0.0,
            "is_success": bool(self._progress >= 0.95 and in_band >= 0.8),
        }
