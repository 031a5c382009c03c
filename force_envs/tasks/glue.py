"""Glue-v0: dispense a glue bead along a path with a constant normal process force (seed 002, the PCB gluing task).

Scene (``workpiece="pcb"``, default; seed 002 sec. 5 and Fig. 6): a mock-up printed circuit board, 160 x 110 x
1.6 mm (green), on an 18 mm fixture plate, so the board top is at z = 19.6 mm; its centre is 0.46 m in front of the
robot. Three box components stand on it: an IC (24 x 16 x 4 mm), a relay (14 x 14 x 10 mm) and a connector (30 x 8
x 7 mm). The glue path is a polyline on the board top of three straight runs (73, 40, 37 mm; 150 mm) with two
right-angle corners: along the IC's lower edge (7 mm from it), down the relay's left side (10 mm) and along its
bottom (13 mm), as glue fillets are laid along components. Contact parameters: board, components and the dispenser tip
:data:`GLUE_CONTACT` / :data:`TIP_CONTACT` (stiffer than the default, friction 0.1; the comments there say why);
the fixture plate :data:`force_envs.sim.contact.RIGID_FIXTURE`.

``workpiece="membrane"`` (seed 002 sec. 5.1.3, Fig. 8: the surface the paper tests its normal estimator on): a
200 x 200 mm height field (41 x 41 samples, 5 mm spacing) shaped like the first eigenfunction of the L-shaped
membrane (MATLAB's ``membrane(1)``), 20 mm high, on a 20 mm base, centred at the same place. Flat (height 0) in the
quadrant u > 0, v < 0 (the L's missing quadrant), smooth over the other three. We use the analytic approximation
``phi = ((r^2 + e^2)^(1/3) - e^(2/3)) sin(2 theta / 3) cos(pi x / 2) cos(pi y / 2)`` on x = u / 0.1 m, y = v / 0.1 m,
theta in [0, 3 pi / 2] measured from +x over the L, e = 0.1, scaled to a 20 mm peak (at x = y ~ 0.4): the
corner-singular term r^(2/3) sin(2 theta / 3) of the true eigenfunction, softened within e of the re-entrant
corner, times a factor vanishing on the outer edges. Like the true surface it is zero with a slope discontinuity
(13 degrees where the path crosses) on the edges of the flat quadrant. The path (172 mm) starts on the flat quadrant,
crosses onto the curved part and runs over the peak region ("starting on the planar quadrant and moving onto and
along the surface peak"); slopes along it reach 16 degrees. Derivatives come from central differences of the
analytic function (1e-5 m steps).

Tool (:data:`GLUE_DISPENSER`, 0.3 kg below the sensor): a syringe-barrel dispenser with a conical needle (a 1.5 mm
sphere tip below a 2.5 mm capsule) on a 10 kN/m compliant mount (``CompliantPad``: 0.1 kg moving part, 60 N s/m,
about critical; 5 mm travel, 0.5 N preload), seed 002's 3D-printed conical tip made compliant as docs/design.md requires
(a rigid tip chatters on the Jaco). The TCP is the unloaded tip's lowest point,
106 mm below the sensor. The tool points straight down (its tip is a sphere, so it presses along the surface normal
at any tilt the 16 degree slopes need).

Each reset shifts the workpiece by an offset drawn uniformly in +-10 mm (x and y; ``options={"offset": (dx, dy)}``
fixes it, each within +-50 mm); the path moves with it. The TCP starts 40 mm above the path start along its
normal, 15 mm back along the path, in free air.

Observation: the base env's keys (see :mod:`force_envs.env`) plus the task's public inputs (as a CAD path gives):

=================  =======  ==========================================================================
``path_points``    (32, 3)  waypoints on the surface (m, base frame), start to end (the polyline's corners included)
``path_normals``   (32, 3)  outward unit surface normals at the waypoints
``process_force``  (1,)     the set process force F_set (N), the user's input of seed 002 sec. 4.3
=================  =======  ==========================================================================

and with ``privileged=True``: ``priv_contact_force`` (1,) the true normal contact force (N),
``priv_workpiece_offset`` (2,) the workpiece offset (m), ``priv_glue_front`` (1,) the glued arc length (m).

Reward (per control step, dense), the sum of five terms, each also in ``info`` (keyword defaults in brackets):

* ``reward_progress``: ``reward_progress_weight`` (20) x the glue front gained / path length;
* ``reward_path``: -``reward_path_weight`` (0.1) x min(path error / ``reward_path_scale`` (5 mm), 1);
* ``reward_component``: -``reward_component_weight`` (1) while the tool touches a component;
* ``reward_force``: ``reward_force_weight`` (10) x (1 - min(|F_n - F_set| / F_set, 1)) x the glue front gained /
  path length, F_n the true normal contact force: the force is paid per fraction of the path glued;
* ``reward_success``: +``reward_success_weight`` (10) on the step the episode terminates successfully.

The force term sums to at most its weight over the path, whatever the episode's length and the control rate: paid
per step in contact (this reward's first form, 0.1 a step), pressing at the path start without moving earned 44 at
25 Hz and 220 at 125 Hz, and leaving the tip on the board at the path end 64 and 238, against 37 and 104 for gluing
the path and retracting; now the retraction pays most (issue 25, tests/test_reward_exploits.py).

Glue model: a constant-flow dispenser (:data:`GLUE_FLOW` = 10 mm^3/s) lays glue wherever the tip is in contact with
the workpiece; glue within :data:`PATH_TOLERANCE` (2.5 mm) of the path lands on it, the rest is off the path. The
path is divided into 2 mm bins of arc length; each control step in contact spreads its dwell time over the bins
between the previous and the current contact point's projection (the glue per bin is flow x dwell). The linear
amount is dwell per metre (s/m); the bead's cross-section is flow x dwell per metre and its width that of a
semicircular bead, 2 sqrt(2 A / pi). Paths and distances are measured in the table plane (for the membrane the
xy-distance understates the in-surface one by <= 4 %).

Episode end: terminated when the glue front (the farthest arc length glued, advancing at most 10 mm a step) is
within 5 mm of the path end and the tip has retracted, out of contact, 20 mm above the path end; truncated at
``max_episode_seconds`` (20 s), on physics divergence or on a protective stop (the true force on the tool above
``max_contact_force`` = 150 N; the teacher peaks at 6 N).

Metrics (``info`` at the episode end; all from the simulator's contact sensors (``contact_force_true`` per step),
never from the F/T reading a policy sees):

* ``impact_force`` (N): the peak true contact force within 0.25 s of first contact.
* ``force_rmse`` (N): RMS of F_n - F_set over the process: steps after first contact, before the front reaches the
  path end, whose (contact or TCP) projection lies on the path more than 5 mm from either end (the approach, force
  build-up and unloading happen there); a lift-off counts as F_n = 0. ``mean_force`` over the same steps in contact.
* ``path_error`` / ``path_error_max`` (m): mean / largest distance of the contact point from the path there.
* ``glue_coverage``: fraction of the path's bins holding at least a quarter of the path's mean glue per metre (the
  fraction of the path glued in contact); ``bead_cv``: coefficient of variation of glue per metre over the bins
  more than 5 mm from either end (a blob where the tip dwells at the start or end is not counted against the bead);
  ``bead_width`` (m): mean bead width there; ``glue_off_path``: fraction of the glue laid off the path.
* ``component_contact_steps``: control steps in which the tool touched a component (pcb).
* ``contact_fraction``: process steps in contact; ``retracted``.

Success (``is_success``): terminated (path done and retracted), glue_coverage >= 0.9, force_rmse <= 0.2 F_set
(1 N at 5 N), impact_force <= 2 F_set (10 N; seed 002 Fig. 14 reports ~9 N on impact during execution) and no
component touched.

Keywords: ``workpiece`` (``"pcb"`` | ``"membrane"``, default ``"pcb"``): seed 002 Fig. 6 / Fig. 8;
``process_force`` (N, default 5.0, in (0, 20]): seed 002 sec. 5.2 uses 5 N; the reward's plain floats (see
"Reward"): ``reward_progress_weight`` (20.0), ``reward_path_weight`` (0.1), ``reward_component_weight`` (1.0),
``reward_force_weight`` (10.0), ``reward_success_weight`` (10.0), all >= 0 (each enters with the sign shown), and
``reward_path_scale`` (0.005 m, > 0).

Teacher (``demos/glue_teacher.py``, seed 002's single kinesthetic demonstration through the adaptive admittance of
:mod:`force_envs.control.admittance`, at 500 Hz), 50 seeded Jaco episodes each (measured 2026-12-12): pcb 50/50
successes, impact 1.24 N (0.94-1.41), force RMSE 0.32 N (0.17-0.56), mean force 5.01 N, path error 0.37 mm (max
1.8 mm), coverage 1.0, bead CV 0.39 (the person's uneven speed), 5962 steps (11.9 s); membrane 50/50, impact
1.22 N, RMSE 0.61 N (0.44-0.81), path error 0.51 mm, coverage 1.0, bead CV 0.38, 6452 steps. On the membrane the
normal estimate errs 0.5 degrees on the flat quadrant, jumps to 13 degrees at its edge and stays at 2-10 degrees
over the curved part (seed 002 Fig. 9: 6, 12, up to 16 degrees).

What does not simulate as in the paper: the tip and surfaces glide at friction 0.1 (the comments at
:data:`GLUE_CONTACT` say why 0.3 did not); the membrane surface is an analytic approximation of the eigenfunction,
not MATLAB's series solution.

Version history: v0 (this file) initial.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from force_envs.checks import check_real, check_vector
from force_envs.sim.contact import (
    BIT_ARM,
    BIT_TOOL,
    BIT_WORLD,
    RIGID_FIXTURE,
    ContactProfile,
    set_contact,
)
from force_envs.sim.heightfield import Workpiece
from force_envs.sim.polyline import Polyline
from force_envs.sim.rotations import frame_quat
from force_envs.sim.sensors import NetContactSensor, add_net_contact_sensor
from force_envs.sim.tool import TOOL_BODY, CompliantPad, Tool, ToolGeom
from force_envs.tasks.base import StepState, Task, reward_sum

N_WAYPOINTS = 32
WORKPIECES = ("pcb", "membrane")
CENTER = (0.46, 0.0)
OFFSET_RANGE = 0.01  # m, uniform +- in x and y
MAX_OFFSET = 0.05  # m: the most ``options["offset"]`` may move the workpiece per axis (it stays on the table)
PATH_TOLERANCE = 0.0025  # m: glue farther than this from the path is off the path
FRONT_STEP = 0.01  # m: the most the glue front can advance in one control step
END_MARGIN = 0.005  # m: the ends of the path excluded from the process force and bead statistics
BIN = 0.002  # m: glue bin length along the path
IMPACT_WINDOW = 0.25  # s after first contact
RETRACT_HEIGHT = 0.02  # m above the path end
GLUE_FLOW = 10e-9  # m^3/s
COVERAGE_FRACTION = 0.25  # of the mean glue per metre
START_HEIGHT, START_BACK = 0.04, 0.015  # m: start pose above and behind the path start
WORKPIECE_BODY = "workpiece"
COMPONENTS_BODY = "pcb_components"
CONTACT_SENSOR = "tool_workpiece_contact"
COMPONENT_SENSOR = "tool_component_contact"
TIP_GEOMS = ("tool_pad_1", "tool_pad_2")  # the cone and the tip sphere (attach_tool's names)
#: Glue tip and the surfaces it presses. Softness: MuJoCo's soft contact is as stiff as the effective mass behind it
#: allows (about 19 m_eff / timeconst^2 at solimp 0.95); the mount's 0.1 kg moving part on the default 0.02 s made a
#: ~5 kN/m contact that let the 1.5 mm tip sink 4.7 mm into the board at 5 N (and through the membrane's height
#: field). At 0.008 s on both sides 5 N sinks it 0.14 mm (~35 kN/m), so the 10 kN/m mount is the compliance, as on
#: the real dispenser; 0.004 s made the tip hop off the board every 20 ms (stick-slip at the mount's 50 Hz
#: resonance). Friction 0.1 (a glue-wetted needle): at 0.3 the position-controlled tip hopped while sliding faster
#: than 3-4 cm/s (5-8 % of steps out of contact); at 0.1 it slides at up to 6 cm/s at 5.0 +- 0.0 N.
GLUE_CONTACT = ContactProfile(
    solref=(0.008, 1.0), friction=(0.1, 0.005, 0.0001), contype=BIT_WORLD, conaffinity=BIT_TOOL | BIT_ARM
)
TIP_CONTACT = ContactProfile(
    solref=(0.008, 1.0), friction=(0.1, 0.005, 0.0001), contype=BIT_TOOL, conaffinity=BIT_WORLD
)
#: The membrane's height field: default softness (0.02 s, mixed with the tip's to 0.014 s, ~11 kN/m), friction 0.1.
#: Its contacts jump from prism to prism as the tip slides; on the stiffer 0.008 s the tip hopped at the cell
#: boundaries (3-5 % of steps out of contact at 2.5 cm/s, 0 % on the pcb's box).
MEMBRANE_CONTACT = ContactProfile(friction=(0.1, 0.005, 0.0001), contype=BIT_WORLD, conaffinity=BIT_TOOL | BIT_ARM)

#: Seed 002 Fig. 6's dispenser: syringe barrel on the sensor, conical needle on a 10 kN/m compliant mount.
GLUE_DISPENSER = Tool(
    name="glue_dispenser",
    geoms=(
        ToolGeom("cylinder", (0.03, 0.004), pos=(0, 0, 0.004), mass=0.05, rgba=(0.2, 0.2, 0.2, 1)),  # sensor plate
        ToolGeom("cylinder", (0.012, 0.035), pos=(0, 0, 0.043), mass=0.15, rgba=(0.85, 0.85, 0.9, 1)),  # barrel
    ),
    tcp=(0.0, 0.0, 0.106),
    pad=CompliantPad(
        offset=(0.0, 0.0, 0.078),
        stiffness=10000.0,
        damping=60.0,
        travel=0.005,
        preload=0.5,
        geoms=(
            ToolGeom("cylinder", (0.006, 0.0025), pos=(0, 0, 0.0025), mass=0.07, collides=False, rgba=(0.2, 0.5, 1, 1)),
            ToolGeom("capsule", (0.0025, 0.006), pos=(0, 0, 0.016), mass=0.02, rgba=(0.2, 0.5, 1, 1)),  # cone
            ToolGeom("sphere", (0.0015,), pos=(0, 0, 0.0265), mass=0.01, rgba=(0.9, 0.6, 0.1, 1)),  # tip
        ),
    ),
)

# -- PCB (board-local u, v in m) --------------------------------------------------------------------------------
BOARD_HALF = (0.08, 0.055, 0.0008)
PLATE_HALF = (0.09, 0.065, 0.009)
BOARD_TOP = 2 * PLATE_HALF[2] + 2 * BOARD_HALF[2]
#: (centre u, v; half sizes) of the IC, the relay and the connector.
COMPONENTS = (
    ((-0.02, 0.015), (0.012, 0.008, 0.002)),
    ((0.035, -0.02), (0.007, 0.007, 0.005)),
    ((0.045, 0.03), (0.015, 0.004, 0.0035)),
)
PCB_PATH = np.array([(-0.055, 0.0), (0.018, 0.0), (0.018, -0.040), (0.055, -0.040)])

# -- L-shaped membrane (seed 002 sec. 5.1.3) ---------------------------------------------------------------------
MEMBRANE_HALF = 0.1
MEMBRANE_HEIGHT = 0.02
MEMBRANE_BASE = 0.02
MEMBRANE_SOFTENING = 0.1
MEMBRANE_PATH = np.array([(0.55, -0.55), (0.55, 0.1), (0.05, 0.45), (-0.4, 0.38)]) * MEMBRANE_HALF
_FD = 1e-5  # m, finite-difference step


def _membrane_shape(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The unscaled eigenfunction approximation phi(x, y) on [-1, 1]^2 (module docstring); 0 on x > 0, y < 0."""
    theta = np.mod(np.arctan2(y, x), 2 * np.pi)
    e = MEMBRANE_SOFTENING
    radial = (x * x + y * y + e * e) ** (1 / 3) - e ** (2 / 3)
    phi = radial * np.sin(2 * theta / 3) * np.cos(np.pi * x / 2) * np.cos(np.pi * y / 2)
    return np.where(theta <= 1.5 * np.pi, np.maximum(phi, 0.0), 0.0)


_GRID = np.linspace(-1.0, 1.0, 401)
_MEMBRANE_PEAK = float(_membrane_shape(*np.meshgrid(_GRID, _GRID)).max())


def membrane_surface(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Height (m) of the membrane workpiece over its base at local (u, v) (m)."""
    return MEMBRANE_HEIGHT / _MEMBRANE_PEAK * _membrane_shape(u / MEMBRANE_HALF, v / MEMBRANE_HALF)


def membrane_height(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
    """(h, h_u, h_v, h_uu, h_vv, h_uv) of :func:`membrane_surface` by central differences (``HeightFn``)."""
    u, v, d = np.asarray(u, float), np.asarray(v, float), _FD
    f = membrane_surface
    h = f(u, v)
    fu0, fu1, fv0, fv1 = f(u - d, v), f(u + d, v), f(u, v - d), f(u, v + d)
    huv = (f(u + d, v + d) - f(u + d, v - d) - f(u - d, v + d) + f(u - d, v - d)) / (4 * d * d)
    return h, (fu1 - fu0) / (2 * d), (fv1 - fv0) / (2 * d), (fu1 - 2 * h + fu0) / d**2, (fv1 - 2 * h + fv0) / d**2, huv


MEMBRANE = Workpiece(center=CENTER, size=2 * MEMBRANE_HALF, base_height=MEMBRANE_BASE, height=membrane_height)


def polyline_points(vertices: np.ndarray, n: int) -> np.ndarray:
    """``n`` points (n, 2) along a polyline that include its vertices, evenly spaced within each segment."""
    seg = np.linalg.norm(np.diff(vertices, axis=0), axis=1)
    counts = np.maximum(1, np.round(seg / seg.sum() * (n - 1)).astype(int))
    counts[np.argmax(counts)] += (n - 1) - counts.sum()
    parts = [vertices[i] + np.linspace(0, 1, c, endpoint=False)[:, None] * (vertices[i + 1] - vertices[i])
             for i, c in enumerate(counts)]  # fmt: skip
    return np.vstack([*parts, vertices[-1:]])


def tool_quat() -> np.ndarray:
    """The dispenser points straight down, tool x along the base x axis."""
    return frame_quat(np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0]))


class GlueTask(Task):
    """See the module docstring. Keywords: ``workpiece`` ("pcb" | "membrane"), ``process_force`` (N), the reward's
    ``reward_*`` weights and scale."""

    paper_sensor = "ur10e"  # seed 002 sec. 5: the UR10e's built-in sensor
    tool = GLUE_DISPENSER
    max_episode_seconds = 20.0
    reset_options = ("offset",)

    def __init__(
        self,
        workpiece: str = "pcb",
        process_force: float = 5.0,
        reward_progress_weight: float = 20.0,
        reward_path_weight: float = 0.1,
        reward_path_scale: float = 0.005,
        reward_component_weight: float = 1.0,
        reward_force_weight: float = 10.0,
        reward_success_weight: float = 10.0,
    ) -> None:
        if workpiece not in WORKPIECES:
            raise ValueError(f"workpiece must be one of {WORKPIECES}, got {workpiece!r}")
        self.process_force = check_real("process_force", process_force, 0.0, 20.0, low_open=True, unit="N")
        self.reward_progress_weight = check_real("reward_progress_weight", reward_progress_weight, 0.0)
        self.reward_path_weight = check_real("reward_path_weight", reward_path_weight, 0.0)
        self.reward_path_scale = check_real("reward_path_scale", reward_path_scale, 0.0, low_open=True, unit="m")
        self.reward_component_weight = check_real("reward_component_weight", reward_component_weight, 0.0)
        self.reward_force_weight = check_real("reward_force_weight", reward_force_weight, 0.0)
        self.reward_success_weight = check_real("reward_success_weight", reward_success_weight, 0.0)
        self.workpiece = workpiece
        self._vertices = PCB_PATH if workpiece == "pcb" else MEMBRANE_PATH
        self._table = MEMBRANE.table() if workpiece == "membrane" else None
        self.offset = np.zeros(2)
        self._origin = np.asarray(CENTER, dtype=float)
        self._path = Polyline(self._vertices)  # in the workpiece's frame (m, relative to its origin)
        self.length = self._path.length
        self._n_bins = int(np.ceil(self.length / BIN))
        self._interior = slice(int(END_MARGIN / BIN), self._n_bins - int(END_MARGIN / BIN))
        self._points = np.zeros((N_WAYPOINTS, 3))
        self._normals = np.zeros((N_WAYPOINTS, 3))

    # -- scene -----------------------------------------------------------------------------------------------
    def add_fixtures(self, spec: mujoco.MjSpec) -> None:
        for name in TIP_GEOMS:
            set_contact(spec.geom(name), TIP_CONTACT)
        if self.workpiece == "membrane":
            MEMBRANE.add_to(spec, WORKPIECE_BODY)
            set_contact(spec.geom(f"{WORKPIECE_BODY}_geom"), MEMBRANE_CONTACT)
        else:
            self._add_pcb(spec)
            add_net_contact_sensor(spec, COMPONENT_SENSOR, subtree1=TOOL_BODY, body2=COMPONENTS_BODY)
        add_net_contact_sensor(spec, CONTACT_SENSOR, subtree1=TOOL_BODY, body2=WORKPIECE_BODY)

    @staticmethod
    def _add_pcb(spec: mujoco.MjSpec) -> None:
        box = mujoco.mjtGeom.mjGEOM_BOX
        board = spec.worldbody.add_body(name=WORKPIECE_BODY, pos=(*CENTER, 0.0))
        plate = board.add_geom(name="pcb_plate", type=box, size=PLATE_HALF, pos=(0, 0, PLATE_HALF[2]))
        plate.rgba = (0.35, 0.35, 0.38, 1)
        set_contact(plate, RIGID_FIXTURE)
        top = board.add_geom(name="pcb_board", type=box, size=BOARD_HALF, pos=(0, 0, BOARD_TOP - BOARD_HALF[2]))
        top.rgba = (0.1, 0.45, 0.2, 1)
        set_contact(top, GLUE_CONTACT)
        parts = spec.worldbody.add_body(name=COMPONENTS_BODY, pos=(*CENTER, 0.0))
        for i, ((u, v), half) in enumerate(COMPONENTS):
            geom = parts.add_geom(name=f"pcb_component_{i}", type=box, size=half, pos=(u, v, BOARD_TOP + half[2]))
            geom.rgba = (0.15, 0.15, 0.15, 1)
            set_contact(geom, GLUE_CONTACT)

    def bind(self, model: mujoco.MjModel) -> None:
        self._contact = NetContactSensor(model, CONTACT_SENSOR)
        self._components = NetContactSensor(model, COMPONENT_SENSOR) if self.workpiece == "pcb" else None
        bodies = [WORKPIECE_BODY] + ([COMPONENTS_BODY] if self.workpiece == "pcb" else [])
        self._bodies = [model.body(b).id for b in bodies]
        self._body_pos0 = [model.body_pos[b].copy() for b in self._bodies]

    # -- surface and path ------------------------------------------------------------------------------------
    def surface_z(self, xy: np.ndarray) -> np.ndarray:
        """Workpiece surface height (m, base frame) above ``xy`` (..., 2) with the current offset."""
        xy = np.asarray(xy, float)
        if self.workpiece == "pcb":
            return np.full(xy.shape[:-1], BOARD_TOP)
        return MEMBRANE.surface_z(xy - self.offset)

    def surface_normal(self, xy: np.ndarray) -> np.ndarray:
        """Outward unit normal(s) (..., 3) of the workpiece above ``xy`` (..., 2) (analytic; use for paths)."""
        xy = np.asarray(xy, float)
        if self.workpiece == "pcb":
            return np.broadcast_to(np.array([0.0, 0.0, 1.0]), (*xy.shape[:-1], 3)).copy()
        return MEMBRANE.normal(xy - self.offset)

    def path(self, n: int = N_WAYPOINTS) -> tuple[np.ndarray, np.ndarray]:
        """``n`` points (m) on the surface along the path (corners included) and the normals there."""
        xy = polyline_points(self._vertices, n) + self._origin
        return np.column_stack([xy, self.surface_z(xy)]), self.surface_normal(xy)

    def corners(self) -> np.ndarray:
        """The path's interior polyline vertices (k, 3) on the surface (m, base frame)."""
        xy = self._vertices[1:-1] + self._origin
        return np.column_stack([xy, self.surface_z(xy)])

    def project(self, p: np.ndarray) -> tuple[float, float]:
        """(arc length s (m) of the closest path point to ``p`` in the table plane, distance (m) from the path)."""
        return self._path.project(p[:2] - self._origin)

    def true_contact(self, data: mujoco.MjData) -> tuple[bool, np.ndarray, np.ndarray]:
        """(in contact, net contact force on the tool (N, world), contact centroid (m)) from the simulator."""
        return self._contact.read(data)

    def _normal_at(self, point: np.ndarray) -> np.ndarray:
        if self._table is None:
            return np.array([0.0, 0.0, 1.0])
        return self._table.lookup(point[0] - self.offset[0], point[1] - self.offset[1])[0]

    # -- Task API --------------------------------------------------------------------------------------------
    def public_spaces(self) -> dict[str, spaces.Box]:
        box = spaces.Box(-np.inf, np.inf, shape=(N_WAYPOINTS, 3), dtype=np.float64)
        return {"path_points": box, "path_normals": box, "process_force": spaces.Box(0.0, 20.0, (1,), np.float64)}

    def privileged_spaces(self) -> dict[str, spaces.Box]:
        def box(n: int) -> spaces.Box:
            return spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)

        return {"priv_contact_force": box(1), "priv_workpiece_offset": box(2), "priv_glue_front": box(1)}

    def reset(self, model, data, rng, options):
        offset = options.get("offset")
        drawn = rng.uniform(-OFFSET_RANGE, OFFSET_RANGE, 2)
        if offset is not None:
            offset = check_vector("options['offset']", offset, 2, MAX_OFFSET, unit="m")
        self.offset = drawn if offset is None else offset
        self._origin = np.asarray(CENTER) + self.offset
        for body, pos0 in zip(self._bodies, self._body_pos0, strict=True):
            model.body_pos[body] = pos0 + np.r_[self.offset, 0.0]
        self._points, self._normals = self.path()
        self._glue = np.zeros(self._n_bins)
        self._off_path = 0.0
        self._front = 0.0
        self._prev_s: float | None = None
        self._t = 0.0
        self._t_contact: float | None = None
        self._impact = 0.0
        self._sq_err, self._n_process, self._n_process_contact, self._force_sum = 0.0, 0, 0, 0.0
        self._err_sum, self._err_max = 0.0, 0.0
        self._component_steps = 0
        self._done_path = self._retracted = False
        self._f_n = 0.0
        start_dir = self._points[1] - self._points[0]
        start = self._points[0] + START_HEIGHT * self._normals[0] - START_BACK * start_dir / np.linalg.norm(start_dir)
        return start, tool_quat()

    def public_obs(self) -> dict[str, np.ndarray]:
        return {
            "path_points": self._points.copy(),
            "path_normals": self._normals.copy(),
            "process_force": np.array([self.process_force]),
        }

    def privileged_obs(self, state: StepState) -> dict[str, np.ndarray]:
        return {
            "priv_contact_force": np.array([self._f_n]),
            "priv_workpiece_offset": self.offset.copy(),
            "priv_glue_front": np.array([self._front]),
        }

    def _deposit(self, s: float, dt: float) -> None:
        """Spread ``dt`` (s of dwell) over the bins between the previous and the current arc length ``s``."""
        s0 = s if self._prev_s is None else self._prev_s
        lo, hi = min(s0, s), max(s0, s)
        i0, i1 = min(int(lo / BIN), self._n_bins - 1), min(int(hi / BIN), self._n_bins - 1)
        if i0 == i1:
            self._glue[i0] += dt
            return
        edges = np.clip(np.arange(i0, i1 + 2) * BIN, lo, hi)
        self._glue[i0 : i1 + 1] += dt * np.diff(edges) / (hi - lo)

    def after_step(self, state: StepState) -> tuple[float, bool, dict[str, Any]]:
        dt, f_set = state.dt, self.process_force
        self._t += dt
        in_contact, force, centroid = self.true_contact(state.data)
        point = centroid if in_contact else state.tcp_pos
        s, err = self.project(point)
        f_n = float(force @ self._normal_at(point)) if in_contact else 0.0
        self._f_n = f_n
        touching_part = self._components is not None and self._components.in_contact(state.data)
        self._component_steps += touching_part
        if in_contact and self._t_contact is None:
            self._t_contact = self._t
        if self._t_contact is not None and self._t - self._t_contact <= IMPACT_WINDOW:
            self._impact = max(self._impact, float(np.linalg.norm(force)))
        gained = 0.0
        if in_contact and err <= PATH_TOLERANCE:
            self._deposit(s, dt)
            self._prev_s = s
            if s <= self._front + FRONT_STEP:
                gained, self._front = max(0.0, s - self._front), max(self._front, s)
            self._done_path = self._done_path or s >= self.length - END_MARGIN
        else:
            self._off_path += dt * in_contact
            self._prev_s = None
        if self._t_contact is not None and not self._done_path and END_MARGIN <= s <= self.length - END_MARGIN:
            self._sq_err += (f_n - f_set) ** 2
            self._n_process += 1
            if in_contact:
                self._n_process_contact += 1
                self._force_sum += f_n
                self._err_sum += err
                self._err_max = max(self._err_max, err)
        end = self._points[-1]
        self._retracted = self._done_path and not in_contact and state.tcp_pos[2] >= end[2] + RETRACT_HEIGHT
        terminated = self._retracted
        success = bool(terminated and self._succeeded(self.episode_metrics()))
        terms = {
            "reward_progress": self.reward_progress_weight * gained / self.length,
            "reward_path": -self.reward_path_weight * min(err / self.reward_path_scale, 1.0),
            "reward_component": -self.reward_component_weight * touching_part,
            "reward_force": self._force_term(f_n) * gained / self.length if gained else 0.0,
            "reward_success": self.reward_success_weight * success,
        }
        info = {
            "is_success": success,
            "contact_force_true": f_n,
            "in_contact": in_contact,
            "glue_front": self._front,
            **terms,
        }
        return reward_sum(terms), terminated, info

    def _force_term(self, f_n: float) -> float:
        """The reward per path glued for pressing the true normal force ``f_n`` (N) against the set process
        force."""
        f_set = self.process_force
        return self.reward_force_weight * (1.0 - min(abs(f_n - f_set) / f_set, 1.0))

    def _succeeded(self, m: dict[str, Any]) -> bool:
        f_set = self.process_force
        return bool(
            m["retracted"]
            and m["glue_coverage"] >= 0.9
            and m["force_rmse"] <= 0.2 * f_set
            and m["impact_force"] <= 2.0 * f_set
            and m["component_contact_steps"] == 0
        )

    def glue_statistics(self) -> dict[str, float]:
        """Coverage, bead CV, bead width (m) and off-path fraction of the glue laid so far (module docstring)."""
        per_m = self._glue / BIN  # s of dwell per metre
        mean = float(per_m.mean())
        coverage = float(np.mean(per_m >= COVERAGE_FRACTION * mean)) if mean > 0 else 0.0
        inner = per_m[self._interior]
        cv = float(inner.std() / inner.mean()) if inner.mean() > 0 else float("nan")
        width = float(np.mean(2.0 * np.sqrt(2.0 * GLUE_FLOW * inner / np.pi)))
        total = float(self._glue.sum()) + self._off_path
        return {
            "glue_coverage": coverage,
            "bead_cv": cv,
            "bead_width": width,
            "glue_off_path": self._off_path / total if total > 0 else 0.0,
        }

    def episode_metrics(self) -> dict[str, Any]:
        n, nc = self._n_process, self._n_process_contact
        metrics = {
            "impact_force": self._impact,
            "force_rmse": float(np.sqrt(self._sq_err / n)) if n else float("nan"),
            "mean_force": self._force_sum / nc if nc else 0.0,
            "path_error": self._err_sum / nc if nc else float("nan"),
            "path_error_max": self._err_max,
            "contact_fraction": nc / n if n else 0.0,
            "component_contact_steps": self._component_steps,
            "retracted": self._retracted,
            **self.glue_statistics(),
        }
        metrics["is_success"] = self._succeeded(metrics) if n else False
        return metrics
