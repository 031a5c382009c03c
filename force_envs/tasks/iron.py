"""Iron-v0: iron a garment along an S-shaped stroke, pressing harder forward than backward (seed 001 sec. 3.3).

Scene (base frame, m): a tabletop ironing board, a 0.44 x 0.26 x 0.02 plate on two legs with its top at
z = 0.20 + ``table_offset``, centred at (0.44, 0); on it a 0.22 x 0.12 x 0.003 garment (a shirt front's worth:
the Jaco reaches a 40 x 40 cm area with the tool down, docs/design.md) centred at (0.44, 0), its top at
:data:`SURFACE_Z` = 0.203 for ``table_offset=0``. The board is 0.2 m high so that, without it, the Fig. 7 spring
can hold the iron in the air above the table. The iron (:data:`IRON`, 0.6 kg) hangs below the F/T sensor: a
100 x 60 mm flat steel soleplate (a box) and the iron's shell on a 4000 N/m, 40 N s/m compliant mount with 20 mm of
travel (seed 001's WAM holds a real iron; docs/design.md: a rigid tool sliding on the Jaco chatters). The TCP is the
centre of the soleplate's underside (pad unloaded); the soleplate faces down with the tip (tool x) along +x
(:data:`IRON_QUAT`).

Contact: a flat box on a flat box gives up to 4 contact points. With MuJoCo's default impedance (solimp dmin 0.9)
they carried 0.1 mm of penetration, the friction moment rocked the soleplate onto one edge and the iron lost
contact altogether for single steps (force std 3 N at 20 N). The garment therefore has its own
:data:`GARMENT_CONTACT`: solimp dmin 0.5 over a 2 mm width (cloth on a padded board: softer at first touch, 0.9 mm
deep at 20 N) and friction 0.2 (a soleplate gliding on cotton), with MuJoCo priority 1 so that its parameters, not
a mix with the tool's, apply. Sliding at 6 cm/s forward and backward at 5 and 20 N the true force then varied by
+-0.05 N (floating) and +-0.1 N (Jaco, std), with 3-4 contact points at every step: no chatter.

The stroke (seed 001 Figs. 9, 11): an S of three 0.16 m legs along x joined by two half-circle turns of radius
15 mm (0.574 m in all): leg 1 at y = -0.03 forward (+x, the iron's tip direction), leg 2 at y = 0 backward, leg 3
at y = +0.03 forward. Legs 30 mm apart overlap by half the soleplate's width, as people overlap their strokes; the
forward legs alone cover the garment. The iron keeps its orientation (seed 001 sec. 4: "the orientation of the
end-effector was kept constant"). The path is the task's public input: :data:`N_WAYPOINTS` points equally spaced in
arc length at the *nominal* garment height :data:`SURFACE_Z`: the robot is told where the garment should be, not
where the board actually is (the offset is hidden, as the table height in seed 001 Fig. 7).

Pressed-state map (seed 001 sec. 3.3: "while the iron is being moved, it should be pushed down towards the table
top, to press the clothes well ... stronger when the tip of the iron is moving forward, and weaker when the iron is
moving backward, to avoid creating wrinkles"): the garment is a grid of 2 cm cells (6 rows along y x 11 columns
along x), each with a pressed state p in [0, 1]. In every control step in which the soleplate touches the garment
with a true normal force >= :data:`PRESS_FORCE` (12 N), each cell whose centre lies under the soleplate changes by
dt / :data:`PRESS_TIME` (0.3 s): up if the iron moves forward (TCP velocity along the tip > :data:`STROKE_SPEED`,
1 cm/s), down if it moves backward (a hard backward stroke wrinkles what was pressed), not at all if it stands or
moves sideways. A cell counts as pressed at p = 1; at 6 cm/s a cell under the middle of a forward stroke is pressed
after 1.8 cm of travel. Seed 001 gives no model of cloth; this one (one threshold for pressing and wrinkling,
nothing pressed without force or forward motion) is our choice. Replaying the teacher's path with a constant 20 N
instead of its forward/backward profile wrinkles the middle third of the garment (pressed fraction 0.67), with 8 N
nothing is pressed; the teacher presses all of it.

Observation: the base env's keys (see :mod:`force_envs.env`) plus

=================  =======  ==========================================================================
``path_points``    (64, 3)  S-path waypoints (m, base frame) at z = SURFACE_Z, from start to end
=================  =======  ==========================================================================

and with ``privileged=True``: ``priv_surface_z`` (1,) the actual height (m) of the surface under the iron (the
garment top; the table top, 0, without a board), ``priv_contact_force`` (1,) the true normal force on the garment
(N), ``priv_pressed`` (6, 11) the pressed-state map (rows along y from y = -0.05, columns along x from x = 0.34).

Action: any mode of :mod:`force_envs.control.action_modes`. Episode start: the iron 25-35 mm above the *nominal*
garment height over the path start (+-5 mm in x and y), so the start pose does not reveal the board height.

Reward (per control step), the sum of four terms, each also in ``info`` (keyword defaults in brackets):

* ``reward_pressed``: ``reward_pressed_weight`` (10) x the pressed fraction gained (negative when wrinkling);
* ``reward_progress``: ``reward_progress_weight`` (5) x the progress gained;
* ``reward_path``: -``reward_path_weight`` (0.05) x min(path error / ``reward_path_scale`` (20 mm), 1);
* ``reward_success``: ``reward_success_weight`` (10) on the step the episode terminates successfully (the S ironed
  to its end). Without it, ironing 97 % of the S and holding still to the time limit (successful at truncation)
  earned as much as finishing (13.8 against 14.3 per episode, tests/test_reward_exploits.py).

Episode end: terminated when progress >= 0.99 (the S has been ironed to its end: progress is the ironed arc length /
path length, advancing only in contact with the garment within 10 mm of the path and by at most 10 mm a step, so
touching the end of the S does not complete it); truncated at ``max_episode_seconds`` (20 s), on physics divergence
or on a protective stop (the true force on the tool above ``max_contact_force`` = 150 N; the teacher peaks at 20 N).

Metrics (``info`` at the episode end; path and force figures over the steps from the first garment contact on):
``pressed_fraction`` (fraction of garment cells pressed), ``progress``, ``path_error`` (mean horizontal distance (m)
of the TCP from the S path), ``path_error_max``, ``contact_fraction``, ``mean_force_forward`` and
``mean_force_backward`` (mean true normal force (N) while stroking forward / backward in contact) and, against a
:class:`force_envs.reference.DemoReference` given as ``reset(options={"reference": ref})`` (kept until another is
given), ``force_rmse_demo`` (N, the RMSE against the demonstrated force profile), ``pos_rmse`` (m) and
``rot_rmse_deg``; NaN without one. Per step: ``contact_force_true``, ``in_contact``, ``pressed_fraction``,
``progress``, ``path_error`` (now) and the reward terms ``reward_pressed``, ``reward_progress``, ``reward_path``,
``reward_success`` (their sum is the reward). Success (``is_success``): progress >= 0.95, pressed_fraction >=
:data:`PRESSED_MIN` (0.9) and path_error <= :data:`PATH_ERROR_MAX` (10 mm), all from the simulator's ground truth
(contact sensor, TCP pose), never from the F/T reading a policy sees.

Keywords:

* ``table_offset`` (default ``0.0``): board height change (m), the three cases of seed 001 Fig. 4 / Fig. 7: ``0``
  (the board at the demonstrated height), ``-0.05`` (5 cm lower), ``None`` (no board and no garment: nothing to
  iron, the iron is held over the table 0.2 m below). Any number in [-0.10, 0.05] is accepted; others raise
  ``ValueError``.
* The reward's plain floats (see "Reward"): ``reward_pressed_weight`` (10.0), ``reward_progress_weight`` (5.0),
  ``reward_path_weight`` (0.05), ``reward_success_weight`` (10.0), all >= 0 (each enters with the sign shown), and
  ``reward_path_scale`` (0.02 m, > 0).

Fig. 7 (seed 001 sec. 3.2, eq. 10): hold the iron over the garment centre with the vertical reference fixed at the
nominal garment height and feed forward the dynamic profile F3 = -A [1 + e^(-t/6) sin(pi t - pi/2)], A = 25 N
(:func:`eq10_force`), through :func:`fig7_command`::

    env = gym.make("force_envs/Iron-v0", table_offset=-0.05, control="impedance", control_hz=125,
                   max_episode_seconds=12)
    env.reset(seed=0)
    for k in range(1500):
        obs, _, _, _, info = env.step(impedance_action(fig7_command(k / 125)))
        # reference -eq10_force(k / 125); measured info["contact_force_true"] (N), obs["tcp_pos"][2] (m)

The command is seed 001 eq. 9's F^P + F^F: a 300 N/m vertical spring to the fixed reference (2000 N/m horizontally)
plus the feed-forward force. Measured on the Jaco over t = 1-12 s: with the board at the reference height the force
follows the profile 1.9 N low on average (RMSE 2.1 N: the pad's compression, 300/4000 of the force, is seen as a
positional error); 5 cm lower, F^P = 300 N/m x 5 cm pulls it 15.5 N low (the iron lifts off near the profile's
minima); without a board the iron sinks by F3 / 300 N/m, to 5 cm above the table at the 46 N peak, and is held
there. Seed 001 calls the 5 cm case's reduction "slight": its WAM had more room below than the Jaco's table leaves
under our board, and the stiffness that keeps the iron off the table without a board sets the reduction
(k x 5 cm), so ours is larger.

Version history: v0 (this file) initial.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from force_envs.checks import check_real
from force_envs.control.command import ImpedanceCommand
from force_envs.reference import DemoReference, ReproductionLog, reference_from_options
from force_envs.sim.contact import (
    BIT_ARM,
    BIT_TOOL,
    BIT_WORLD,
    RIGID_FIXTURE,
    ContactProfile,
    set_contact,
)
from force_envs.sim.polyline import Polyline
from force_envs.sim.scene import TABLE_TOP_Z
from force_envs.sim.sensors import NetContactSensor, add_net_contact_sensor
from force_envs.sim.tool import TCP_SITE, TOOL_BODY, CompliantPad, Tool, ToolGeom
from force_envs.tasks.base import StepState, Task, reward_sum

# -- scene ---------------------------------------------------------------------------------------------------------
BOARD_TOP_Z = 0.20  # m, board top at table_offset = 0
BOARD_CENTER = (0.44, 0.0)
BOARD_HALF = (0.22, 0.13, 0.01)
GARMENT_HALF = (0.11, 0.06, 0.0015)
#: Nominal height (m) of the garment top: where the robot is told the garment is.
SURFACE_Z = BOARD_TOP_Z + 2 * GARMENT_HALF[2]
OFFSET_RANGE = (-0.10, 0.05)
BOARD_BODY = "ironing_board"
GARMENT_BODY = "garment"
CONTACT_SENSOR = "iron_garment_contact"
#: Cloth on a padded board (see the module docstring): softer at first touch than the default (solimp dmin 0.5 over
#: 2 mm) so the flat soleplate's four contact points stay closed while sliding, and slippery (0.2; the garment geom
#: gets priority 1 so its parameters override the tool's).
GARMENT_CONTACT = ContactProfile(
    solimp=(0.5, 0.95, 0.002, 0.5, 2.0),
    friction=(0.2, 0.005, 0.0001),
    contype=BIT_WORLD,
    conaffinity=BIT_TOOL | BIT_ARM,
)

#: The iron: a sensor flange and mount post (rigid), then the iron shell and a flat steel soleplate on a compliant
#: mount (4000 N/m: 20 N compresses it 5 mm; 20 mm travel holds eq. 10's 46 N peak).
SOLEPLATE_HALF = (0.05, 0.03)
IRON = Tool(
    name="iron",
    geoms=(
        ToolGeom("cylinder", (0.03, 0.004), pos=(0, 0, 0.004), mass=0.05, rgba=(0.2, 0.2, 0.2, 1)),  # sensor
        ToolGeom("box", (0.012, 0.012, 0.025), pos=(0, 0, 0.033), mass=0.1, collides=False),  # mount post
    ),
    tcp=(0.0, 0.0, 0.078),
    pad=CompliantPad(
        offset=(0.0, 0.0, 0.058),
        stiffness=4000.0,
        damping=40.0,
        travel=0.02,
        preload=0.5,
        geoms=(
            ToolGeom(
                "box", (0.045, 0.027, 0.008), pos=(0, 0, 0.008), mass=0.35, collides=False, rgba=(0.8, 0.1, 0.1, 1)
            ),
            ToolGeom("box", (*SOLEPLATE_HALF, 0.002), pos=(0, 0, 0.018), mass=0.1, rgba=(0.75, 0.75, 0.8, 1)),
        ),
    ),
)
#: Soleplate down (tool z = world -z), tip (tool x) along +x.
IRON_QUAT = np.array([0.0, 1.0, 0.0, 0.0])

# -- the S stroke --------------------------------------------------------------------------------------------------
PATH_X0 = 0.36  # m, near end of the legs
LEG = 0.16  # m, leg length along x
SPACING = 0.03  # m, between legs (turn radius SPACING / 2): strokes overlap by the soleplate's half width
N_WAYPOINTS = 64
_R = SPACING / 2
#: Arc length (m) at the ends of leg 1, turn 1, leg 2, turn 2, leg 3.
_BREAKS = np.cumsum([LEG, np.pi * _R, LEG, np.pi * _R, LEG])
PATH_LENGTH = float(_BREAKS[-1])

# -- pressing, progress, success -----------------------------------------------------------------------------------
CELL = 0.02  # m
PRESS_FORCE = 12.0  # N
PRESS_TIME = 0.3  # s of forward ironing at >= PRESS_FORCE that presses a cell
STROKE_SPEED = 0.01  # m/s along the tip: slower is standing still (or moving sideways)
PATH_TOLERANCE = 0.01  # m: under half the leg spacing, so the nearest leg is the right one
PROGRESS_STEP = 0.01  # m
PRESSED_MIN = 0.9
TERMINATE_PROGRESS = 0.99
PATH_ERROR_MAX = 0.01  # m
START_HEIGHT = (0.025, 0.035)  # m above SURFACE_Z
START_JITTER = 0.005  # m

# -- seed 001 eq. 10 / Fig. 7 --------------------------------------------------------------------------------------
EQ10_AMPLITUDE = 25.0  # N
FIG7_STIFFNESS = (2000.0, 2000.0, 300.0)  # N/m


def s_path(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points (..., 2) (m, base frame xy) and unit tangents (..., 2) of the S at arc lengths ``s`` (m), clipped."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, PATH_LENGTH)
    seg = np.searchsorted(_BREAKS, s, side="left").clip(0, 4)
    local = s - np.r_[0.0, _BREAKS[:-1]][seg]
    x1, theta = PATH_X0 + LEG, local / _R
    # per piece (leg 1, turn 1, leg 2, turn 2, leg 3): legs start at (leg_x, leg_y) along +-x; turns go round
    # (cx, cy) from the angle -pi/2, counter-clockwise (sense 1) or clockwise (-1)
    leg_x = np.array([PATH_X0, 0.0, x1, 0.0, PATH_X0])[seg]
    leg_y = np.array([-SPACING, 0.0, 0.0, 0.0, SPACING])[seg]
    leg_dir = np.array([1.0, 0.0, -1.0, 0.0, 1.0])[seg]
    cx = np.array([0.0, x1, 0.0, PATH_X0, 0.0])[seg]
    cy = np.array([0.0, -_R, 0.0, _R, 0.0])[seg]
    sense = np.array([0.0, 1.0, 0.0, -1.0, 0.0])[seg]
    angle = -np.pi / 2 + sense * theta
    is_turn = sense != 0
    px = np.where(is_turn, cx + _R * np.cos(angle), leg_x + leg_dir * local)
    py = np.where(is_turn, cy + _R * np.sin(angle), leg_y)
    tx = np.where(is_turn, -sense * np.sin(angle), leg_dir)
    ty = np.where(is_turn, sense * np.cos(angle), 0.0)
    return np.stack([px, py], axis=-1), np.stack([tx, ty], axis=-1)


def path_waypoints(n: int = N_WAYPOINTS) -> np.ndarray:
    """``n`` S-path points (n, 3) (m) equally spaced in arc length at the nominal garment height."""
    xy, _ = s_path(np.linspace(0.0, PATH_LENGTH, n))
    return np.column_stack([xy, np.full(n, SURFACE_Z)])


def eq10_force(t: np.ndarray | float, amplitude: float = EQ10_AMPLITUDE) -> np.ndarray:
    """Seed 001 eq. 10, F3 = -A [1 + e^(-t/6) sin(pi t - pi/2)] (N, world z; negative pushes down), t in s.

    F3(0) = 0; it oscillates with period 2 s and decaying amplitude about -A, peaking at -46.2 N at t = 1 s.
    """
    t = np.asarray(t, dtype=float)
    return -amplitude * (1.0 + np.exp(-t / 6.0) * np.sin(np.pi * t - np.pi / 2))


def fig7_command(t: float, amplitude: float = EQ10_AMPLITUDE) -> ImpedanceCommand:
    """Seed 001 Fig. 7's command at time ``t`` (s): the iron over the garment centre, vertical reference fixed at
    :data:`SURFACE_Z`, stiffness :data:`FIG7_STIFFNESS`, feed-forward force (0, 0, :func:`eq10_force`)."""
    return ImpedanceCommand(
        pos=np.array([*BOARD_CENTER, SURFACE_Z]),
        quat=IRON_QUAT,
        stiffness_pos=np.asarray(FIG7_STIFFNESS),
        wrench=np.array([0.0, 0.0, float(eq10_force(t, amplitude)), 0.0, 0.0, 0.0]),
    )


class IronTask(Task):
    """See the module docstring. Keywords: ``table_offset`` (m, default 0; ``None``: no board), the reward's
    ``reward_*`` weights and scale."""

    paper_sensor = "ati_mini45"  # seed 001 sec. 3.2: ATI Mini45 SI-580-20
    tool = IRON
    reset_options = ("reference",)
    max_episode_seconds = 20.0

    def __init__(
        self,
        table_offset: float | None = 0.0,
        reward_pressed_weight: float = 10.0,
        reward_progress_weight: float = 5.0,
        reward_path_weight: float = 0.05,
        reward_path_scale: float = 0.02,
        reward_success_weight: float = 10.0,
    ) -> None:
        if table_offset is not None:
            table_offset = check_real("table_offset (or None: no board)", table_offset, *OFFSET_RANGE, unit="m")
        self.reward_pressed_weight = check_real("reward_pressed_weight", reward_pressed_weight, 0.0)
        self.reward_progress_weight = check_real("reward_progress_weight", reward_progress_weight, 0.0)
        self.reward_path_weight = check_real("reward_path_weight", reward_path_weight, 0.0)
        self.reward_path_scale = check_real("reward_path_scale", reward_path_scale, 0.0, low_open=True, unit="m")
        self.reward_success_weight = check_real("reward_success_weight", reward_success_weight, 0.0)
        self.table_offset = table_offset
        self.has_board = table_offset is not None
        #: Actual height (m) of the surface below the iron: garment top, or the table without a board.
        self.surface_z = SURFACE_Z + table_offset if self.has_board else TABLE_TOP_Z
        self._points = path_waypoints()
        self._path = Polyline(self._points[:, :2])
        nx, ny = round(2 * GARMENT_HALF[0] / CELL), round(2 * GARMENT_HALF[1] / CELL)
        gx = BOARD_CENTER[0] - GARMENT_HALF[0] + CELL * (np.arange(nx) + 0.5)
        gy = BOARD_CENTER[1] - GARMENT_HALF[1] + CELL * (np.arange(ny) + 0.5)
        self._cells = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)  # row-major (y rows, x columns)
        self._map_shape = (ny, nx)
        self.pressed = np.zeros(len(self._cells))
        self._reference: DemoReference | None = None
        self._log = ReproductionLog(2048)
        self._reset_counters()

    # -- scene -----------------------------------------------------------------------------------------------
    def add_fixtures(self, spec: mujoco.MjSpec) -> None:
        garment = spec.worldbody.add_body(name=GARMENT_BODY)
        if self.has_board:
            top = BOARD_TOP_Z + self.table_offset
            board = spec.worldbody.add_body(name=BOARD_BODY)
            plate = board.add_geom(
                name="board_plate",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=BOARD_HALF,
                pos=(*BOARD_CENTER, top - BOARD_HALF[2]),
                rgba=(0.55, 0.65, 0.75, 1),
            )
            set_contact(plate, RIGID_FIXTURE)
            leg_half = (top - 2 * BOARD_HALF[2] - TABLE_TOP_Z) / 2
            for i, dx in enumerate((-0.18, 0.18)):
                leg = board.add_geom(
                    name=f"board_leg{i}",
                    type=mujoco.mjtGeom.mjGEOM_BOX,
                    size=(0.01, 0.11, leg_half),
                    pos=(BOARD_CENTER[0] + dx, BOARD_CENTER[1], TABLE_TOP_Z + leg_half),
                    rgba=(0.4, 0.4, 0.45, 1),
                )
                set_contact(leg, RIGID_FIXTURE)
            cloth = garment.add_geom(
                name="garment_cloth",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=GARMENT_HALF,
                pos=(*BOARD_CENTER, top + GARMENT_HALF[2]),
                rgba=(0.9, 0.9, 0.95, 1),
            )
            set_contact(cloth, GARMENT_CONTACT)
            cloth.priority = 1
        # Without a board the garment body is empty: the contact sensor then never fires.
        add_net_contact_sensor(spec, CONTACT_SENSOR, subtree1=TOOL_BODY, body2=GARMENT_BODY)

    def bind(self, model: mujoco.MjModel) -> None:
        self._contact = NetContactSensor(model, CONTACT_SENSOR)
        self._tcp = model.site(TCP_SITE).id

    # -- Task API --------------------------------------------------------------------------------------------
    def public_spaces(self) -> dict[str, spaces.Box]:
        return {"path_points": spaces.Box(-np.inf, np.inf, shape=(N_WAYPOINTS, 3), dtype=np.float64)}

    def privileged_spaces(self) -> dict[str, spaces.Box]:
        one = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float64)
        return {
            "priv_surface_z": one,
            "priv_contact_force": one,
            "priv_pressed": spaces.Box(0.0, 1.0, shape=self._map_shape, dtype=np.float64),
        }

    def _reset_counters(self) -> None:
        self.pressed[:] = 0.0
        self._pressed_fraction = 0.0
        self._progress = 0.0
        self._started = False
        self._n = self._n_contact = self._n_fwd = self._n_back = 0
        self._sum_err = self._max_err = self._sum_fwd = self._sum_back = 0.0
        self._force = 0.0

    def reset(self, model, data, rng, options):
        self._reference = reference_from_options(options, self._reference)
        self._reset_counters()
        start = np.r_[
            self._points[0, :2] + rng.uniform(-START_JITTER, START_JITTER, 2), SURFACE_Z + rng.uniform(*START_HEIGHT)
        ]
        self._log.reset()
        return start, IRON_QUAT.copy()

    def public_obs(self) -> dict[str, np.ndarray]:
        return {"path_points": self._points.copy()}

    def privileged_obs(self, state: StepState) -> dict[str, np.ndarray]:
        return {
            "priv_surface_z": np.array([self.surface_z]),
            "priv_contact_force": np.array([self._force]),
            "priv_pressed": self.pressed.reshape(self._map_shape).copy(),
        }

    def project(self, xy: np.ndarray) -> tuple[float, float]:
        """(arc length s (m) of the closest S-path point to ``xy``, horizontal distance (m) from the path)."""
        return self._path.project(xy)

    def true_contact(self, data: mujoco.MjData) -> tuple[bool, float]:
        """(soleplate touches the garment, true normal force on the garment (N, >= 0)) from the simulator."""
        if not self._contact.in_contact(data):
            return False, 0.0
        return True, float(max(self._contact.force(data)[2], 0.0))

    def _press(self, state: StepState, tip: tuple[float, float], direction: float) -> None:
        """Press (``direction`` +1) or wrinkle (-1) the cells under the soleplate (unit ``tip`` direction, xy) by
        dt / PRESS_TIME."""
        rel = self._cells - state.tcp_pos[:2]
        along = rel[:, 0] * tip[0] + rel[:, 1] * tip[1]
        across = rel[:, 1] * tip[0] - rel[:, 0] * tip[1]
        under = (np.abs(along) <= SOLEPLATE_HALF[0]) & (np.abs(across) <= SOLEPLATE_HALF[1])
        self.pressed[under] = np.clip(self.pressed[under] + direction * state.dt / PRESS_TIME, 0.0, 1.0)
        self._pressed_fraction = float(np.count_nonzero(self.pressed >= 1.0)) / len(self.pressed)

    def after_step(self, state: StepState) -> tuple[float, bool, dict[str, Any]]:
        in_contact, force = self.true_contact(state.data)
        self._force = force
        s, err = self.project(state.tcp_pos[:2])
        xmat = state.data.site_xmat[self._tcp]  # row-major: the tool x axis (the tip) is column 0
        tx, ty = float(xmat[0]), float(xmat[3])
        norm = math.hypot(tx, ty) or 1.0
        tip = (tx / norm, ty / norm)
        speed = float(state.tcp_linvel[0]) * tip[0] + float(state.tcp_linvel[1]) * tip[1]
        before, gained = self._pressed_fraction, 0.0
        if in_contact:
            self._started = True
            if force >= PRESS_FORCE and abs(speed) > STROKE_SPEED:
                self._press(state, tip, 1.0 if speed > 0 else -1.0)
            if err <= PATH_TOLERANCE and s <= self._progress * PATH_LENGTH + PROGRESS_STEP:
                new = max(self._progress, s / PATH_LENGTH)
                gained, self._progress = new - self._progress, new
        if self._started:
            self._n += 1
            self._sum_err += err
            self._max_err = max(self._max_err, err)
            self._n_contact += in_contact
            if in_contact and speed > STROKE_SPEED:
                self._n_fwd += 1
                self._sum_fwd += force
            elif in_contact and speed < -STROKE_SPEED:
                self._n_back += 1
                self._sum_back += force
        self._log.append(state.tcp_pos, state.tcp_quat, state.wrench_world[:3])
        terminated = self._progress >= TERMINATE_PROGRESS
        success = self._success()
        terms = {
            "reward_pressed": self.reward_pressed_weight * (self._pressed_fraction - before),
            "reward_progress": self.reward_progress_weight * gained,
            "reward_path": -self.reward_path_weight * min(err / self.reward_path_scale, 1.0),
            "reward_success": self.reward_success_weight if terminated and success else 0.0,
        }
        info = {
            "is_success": success,
            "contact_force_true": force,
            "in_contact": in_contact,
            "pressed_fraction": self._pressed_fraction,
            "progress": self._progress,
            "path_error": err,
            **terms,
        }
        return reward_sum(terms), terminated, info

    def _mean_error(self) -> float:
        return self._sum_err / self._n if self._n else float("nan")

    def _success(self) -> bool:
        return bool(
            self._progress >= 0.95 and self._pressed_fraction >= PRESSED_MIN and self._mean_error() <= PATH_ERROR_MAX
        )

    def episode_metrics(self) -> dict[str, Any]:
        nan = float("nan")
        return {
            "pressed_fraction": self._pressed_fraction,
            "progress": self._progress,
            "path_error": self._mean_error(),
            "path_error_max": self._max_err if self._n else nan,
            "contact_fraction": self._n_contact / self._n if self._n else 0.0,
            "mean_force_forward": self._sum_fwd / self._n_fwd if self._n_fwd else nan,
            "mean_force_backward": self._sum_back / self._n_back if self._n_back else nan,
            **self._log.rmse(self._reference),
            "is_success": self._success(),
        }
