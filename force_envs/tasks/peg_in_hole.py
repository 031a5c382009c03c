"""PegInHole-v0: insert a peg on a compliant mount into a tight, 30 mm deep hole (seed 000 sec. 4.2).

Scene: a steel block with a blind round hole 30 mm deep (seed 000 sec. 4.2: "holes are with the same depth of 30
mm"), its mouth nominally at :data:`HOLE_NOMINAL_POS` = (0.45, 0.10, 0.10) m, on a pedestal. The hole is a ring of
:data:`N_WALLS` = 8 boxes whose inner faces form a regular octagon with the hole's radius as apothem (the
round peg touches flat faces, so the clearance is (2a - d) across faces and 8 % more across corners), each box 20
mm thick radially, plus a floor box; no concave meshes. The tool is a peg on a passive compliant mount below the F/T
sensor (seed 000 Fig. 13b, the "elastic mechanism ... of rectilinear motion": :class:`CompliantPad` sliding along tool
z, 3000 N/m, 15 mm travel): a capsule of the peg's diameter and 60 mm length, whose hemispherical end stands in for
the peg's chamfer. The TCP is the peg tip (unloaded mount); the sensor is 0.11 m above it.

Fits (keyword ``fit``, seed 000 Table 1 and Table 3's pairs, ISO 286 h6 pegs): ``"peg1_hole1"`` (default, the
demonstration pair), ``"peg1_hole2"``, ``"peg1_hole3"``, ``"peg1_hole4"``, ``"peg2_hole5"``, ``"peg3_hole6"``:

=========  ======  ================  ==================  ======================  ==========================
fit        d (mm)  hole (Table 1)    peg (Table 1)       diametral clearance     simulated (x4, default)
=========  ======  ================  ==================  ======================  ==========================
peg1_hole1 10      H7 +0 / +0.015    h6 -0.009 / 0       0 - 0.024, mean 0.012   0.048 mm
peg1_hole2 10      F7 +0.013/+0.028  h6                  0.013 - 0.037, 0.025    0.100 mm
peg1_hole3 10      E7 +0.025/+0.040  h6                  0.025 - 0.049, 0.037    0.148 mm
peg1_hole4 10      D7 +0.040/+0.055  h6                  0.040 - 0.064, 0.052    0.208 mm
peg2_hole5 8       H7 +0 / +0.015    h6 -0.009 / 0       0 - 0.024, 0.012        0.048 mm
peg3_hole6 12      H7 +0 / +0.018    h6 -0.011 / 0       0 - 0.029, 0.0145       0.058 mm
=========  ======  ================  ==================  ======================  ==========================

(Table 1 prints F7 as -0.013/+0.028; ISO 286 F7 at 10 mm is +0.013/+0.028, which we use.) The simulated clearance
is the mean clearance of the tolerance zones times ``clearance_scale`` (default 4), so the order and ratios of the
paper's fits are kept. Why scaled: the walls are as hard as MuJoCo keeps stable, and they still give about 1 um per N
(:data:`STEEL`); insertion presses them with 2-30 N, i.e. 3-25 um, as much as the paper's clearances themselves
(0-64 um). At the paper's values the simulation stays stable down to 0.01 um (no divergence; an aligned peg pushed
down at 8 N with its orientation held at 30 N m/rad enters fully on both robots, a 20 degree misaligned one jams 4
mm deep at every clearance), but the fit is then set by the contact softness rather than by the clearance, and the
scripted teacher on the Jaco succeeds less and more slowly: 94 % (scale 1, 12 um; 9.9 s mean completion), 94 %
(scale 2; 8.5 s), 98 % (scale 4; 7.0 s), over seeds 0-49. With the default the tightest fit (48 um) is about twice
the largest wall penetration. ``clearance_scale=1`` gives the paper's values.

Per episode (seed 000 sec. 4.2.1): the hole's mouth is offset from the nominal position by dx, dy ~ U[-6, 6] mm and
the block is tilted about its mouth by theta_x, theta_y ~ U[-20, 20] deg (the paper's position and rotation errors
between peg and hole). The robot starts 30 mm above the nominal mouth with the peg vertical, so the errors are
exactly those. The hole rather than the peg is tilted so that the error stays hidden: a tilted start pose would be
readable from ``tcp_quat`` against a hole known to be vertical.
``reset(options={"hole_offset": (dx, dy) m, "hole_tilt": (tx, ty) deg})`` sets them (within +-30 mm and +-30 deg).

Observation: the base env's keys (see :mod:`force_envs.env`; torque M = ``wrench[3:]``, angular velocity omega =
``tcp_angvel``, the quantities seed 000 sec. 4.2.1 records) plus

======================  =====  ==========================================================================
``hole_nominal_pos``    (3,)   where the fixture is supposed to put the hole mouth (m, base frame)
``hole_nominal_size``   (2,)   nominal diameter and depth of the hole (m), from the drawing
======================  =====  ==========================================================================

and with ``privileged=True``: ``priv_hole_pos`` (3,) the actual mouth centre (m), ``priv_hole_axis`` (3,) the hole
axis (unit, out of the hole), ``priv_insertion_depth`` (1,) (m), ``priv_clearance`` (1,) simulated diametral
clearance (m).

Action: see :mod:`force_envs.control.action_modes`.

Reward (per control step), the sum of four terms, each also in ``info`` (keyword defaults in brackets):

* ``reward_progress``: ``reward_progress_weight`` (10) x the gain in insertion progress (depth / 30 mm clipped to
  [0, 1]; it counts only while the tip is inside the hole radius);
* ``reward_lateral``: -``reward_lateral_weight`` (0.05) x min(tip distance from the hole axis /
  ``reward_lateral_scale`` (10 mm), 1);
* ``reward_force``: -``reward_force_weight`` (0.05) x max(|F| - F_lim, 0) / F_lim, the excess true contact force
  over F_lim = ``reward_force_limit`` (30 N; the teacher peaks at 25 N);
* ``reward_success``: +``reward_success_weight`` (10) on success.

Episode end: terminated on success (the peg tip at least :data:`INSERTED_DEPTH` = 27 mm, 90 % of the depth, below
the mouth along the hole axis and inside the hole); truncated at ``max_episode_seconds`` (30 s), on physics
divergence or on a protective stop (the true force on the tool above ``max_contact_force`` = 150 N; the teacher
peaks at 25 N).

``info`` per step: ``is_success``, ``insertion_depth`` (m), ``tip_lateral`` (m, from the hole axis),
``contact_force_true`` (N, norm of the net contact force between tool and block, MuJoCo contact sensor), the reward
terms ``reward_progress``, ``reward_lateral``, ``reward_force``, ``reward_success`` (their sum is the reward). At the
episode end (seed 000 Tables 2-3): ``success``, ``completion_time`` (s, time of success; the episode time if
not), ``contact_force_mean``/``contact_force_std`` (N, true contact-force norm over the steps from the first
contact), ``max_depth`` (m), and the env's ``energy`` (J, seed 000 eq. 10).

Keywords: ``fit`` (above), ``clearance_scale`` (float > 0, default 4), ``position_error`` (m, in [0, 0.012], default
0.006) and ``tilt_error`` (deg, in [0, 30], default 20): the half-widths of the uniform draws (seed 000 sec. 4.2.1's
6 mm and 20 degrees); the reward's plain-float ``reward_progress_weight`` (10.0), ``reward_lateral_weight``
(0.05), ``reward_lateral_scale`` (0.01 m), ``reward_force_weight`` (0.05), ``reward_force_limit`` (30.0 N) and
``reward_success_weight`` (10.0) (see "Reward"; weights >= 0, each enters with the sign shown, the scale and the
limit > 0). Bad values raise ``ValueError``.

Version history: v0 (this file) initial.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from force_envs.checks import check_real, check_vector
from force_envs.sim.contact import (
    BIT_ARM,
    BIT_TOOL,
    BIT_WORLD,
    VISUAL,
    ContactProfile,
    set_contact,
)
from force_envs.sim.rotations import quat_mul, quat_to_mat, rotvec_to_quat
from force_envs.sim.sensors import NetContactSensor, add_net_contact_sensor
from force_envs.sim.tool import PAD_BODY, TOOL_BODY, CompliantPad, Tool, ToolGeom
from force_envs.tasks.base import StepState, Task, reward_sum

HOLE_DEPTH = 0.030
HOLE_NOMINAL_POS = (0.45, 0.10, 0.10)
MAX_HOLE_OFFSET = 0.03  # m: the most ``options["hole_offset"]`` may move the mouth per axis (the peg starts above it)
MAX_TILT_DEG = 30.0  # deg: the largest tilt ``tilt_error`` and ``options["hole_tilt"]`` may give
N_WALLS = 8
WALL_THICKNESS = 0.020
PEG_LENGTH = 0.060
MOUNT_OFFSET = 0.050  # m: peg mount (pad body) below the sensor
START_HEIGHT = 0.030  # m: the TCP starts this far above the nominal mouth
INSERTED_DEPTH = 0.027
BLOCK_BODY = "hole_block"
CONTACT_SENSOR = "peg_block_contact"
#: The peg points straight down, tool x along base x (half a turn about x).
DOWN_QUAT = (0.0, 1.0, 0.0, 0.0)

#: Steel on steel, as hard as MuJoCo keeps stable at the 2 ms step: a time constant of twice the step (MuJoCo's
#: floor), impedance 0.99-0.999 from zero penetration. Measured wall stiffness: about 1 N per um of penetration
#: (2 / 10 / 30 N pressing an inserted peg sideways: 3 / 9 / 25 um, on both robots; d = 0.9999 changed nothing, the
#: time constant sets it). Friction 0.1, lubricated steel: at 0.2 the Jaco teacher jammed more (92 % of 50
#: demonstrations against 98 %). The block's geoms get priority 1 so the peg-hole pair uses these parameters, not a
#: mix with the tool's softer default.
STEEL = ContactProfile(
    solref=(0.004, 1.0),
    solimp=(0.99, 0.999, 0.0001, 0.5, 2.0),
    friction=(0.1, 0.005, 0.0001),
    condim=3,
    contype=BIT_WORLD,
    conaffinity=BIT_TOOL | BIT_ARM,
)


@dataclass(frozen=True)
class Fit:
    """A peg/hole pair of seed 000 Table 1: nominal diameter (m) and the tolerance zones (m, ISO 286)."""

    diameter: float
    hole_zone: tuple[float, float]
    peg_zone: tuple[float, float]

    @property
    def mean_clearance(self) -> float:
        """Diametral clearance (m) between the middles of the hole's and the peg's tolerance zones."""
        return float(np.mean(self.hole_zone) - np.mean(self.peg_zone))


H6_10 = (-0.000009, 0.0)
FITS: dict[str, Fit] = {
    "peg1_hole1": Fit(0.010, (0.0, 0.000015), H6_10),  # H7/h6
    "peg1_hole2": Fit(0.010, (0.000013, 0.000028), H6_10),  # F7/h6
    "peg1_hole3": Fit(0.010, (0.000025, 0.000040), H6_10),  # E7/h6
    "peg1_hole4": Fit(0.010, (0.000040, 0.000055), H6_10),  # D7/h6
    "peg2_hole5": Fit(0.008, (0.0, 0.000015), H6_10),  # H7/h6, 8 mm
    "peg3_hole6": Fit(0.012, (0.0, 0.000018), (-0.000011, 0.0)),  # H7/h6, 12 mm
}


def peg_tool(diameter: float) -> Tool:
    """The peg of ``diameter`` (m) on its sprung mount below the F/T sensor (tool frame, +z toward the tip)."""
    r = diameter / 2
    return Tool(
        name=f"peg_{diameter * 1000:.0f}mm",
        geoms=(
            ToolGeom("cylinder", (0.03, 0.004), pos=(0, 0, 0.004), mass=0.05, rgba=(0.2, 0.2, 0.2, 1)),  # sensor
            ToolGeom("cylinder", (0.018, 0.02), pos=(0, 0, 0.028), mass=0.2, collides=False),  # mount housing
        ),
        tcp=(0.0, 0.0, MOUNT_OFFSET + PEG_LENGTH),
        pad=CompliantPad(
            offset=(0.0, 0.0, MOUNT_OFFSET),
            stiffness=3000.0,
            damping=30.0,
            travel=0.015,
            preload=1.0,
            geoms=(
                ToolGeom(
                    "capsule",
                    (r, PEG_LENGTH / 2 - r),
                    pos=(0, 0, PEG_LENGTH / 2),
                    mass=7800.0 * np.pi * r * r * PEG_LENGTH,  # steel
                    rgba=(0.75, 0.75, 0.8, 1),
                ),
            ),
        ),
    )


def _box(n: int) -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)


class PegInHoleTask(Task):
    """See the module docstring."""

    paper_sensor = "optoforce_hex70"  # seed 000 sec. 4.2: UR-3 + OptoForce
    max_episode_seconds = 30.0
    reset_options = ("hole_offset", "hole_tilt")

    def __init__(
        self,
        fit: str = "peg1_hole1",
        clearance_scale: float = 4.0,
        position_error: float = 0.006,
        tilt_error: float = 20.0,
        reward_progress_weight: float = 10.0,
        reward_lateral_weight: float = 0.05,
        reward_lateral_scale: float = 0.01,
        reward_force_weight: float = 0.05,
        reward_force_limit: float = 30.0,
        reward_success_weight: float = 10.0,
    ) -> None:
        if not isinstance(fit, str) or fit not in FITS:
            raise ValueError(f"fit must be one of {sorted(FITS)}, got {fit!r}")
        clearance_scale = check_real("clearance_scale", clearance_scale, 0.0, low_open=True)
        position_error = check_real("position_error", position_error, 0.0, 0.012, unit="m")
        tilt_error = check_real("tilt_error", tilt_error, 0.0, MAX_TILT_DEG, unit="deg")
        self.reward_progress_weight = check_real("reward_progress_weight", reward_progress_weight, 0.0)
        self.reward_lateral_weight = check_real("reward_lateral_weight", reward_lateral_weight, 0.0)
        self.reward_lateral_scale = check_real(
            "reward_lateral_scale", reward_lateral_scale, 0.0, low_open=True, unit="m"
        )
        self.reward_force_weight = check_real("reward_force_weight", reward_force_weight, 0.0)
        self.reward_force_limit = check_real("reward_force_limit", reward_force_limit, 0.0, low_open=True, unit="N")
        self.reward_success_weight = check_real("reward_success_weight", reward_success_weight, 0.0)
        self.fit_name = fit
        self.fit = FITS[fit]
        self.clearance = self.fit.mean_clearance * clearance_scale
        self.peg_radius = self.fit.diameter / 2
        self.hole_radius = self.peg_radius + self.clearance / 2
        self.tool = peg_tool(self.fit.diameter)
        self.position_error = position_error
        self.tilt_error = np.deg2rad(tilt_error)
        self.hole_pos = np.array(HOLE_NOMINAL_POS)
        self.hole_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.axis = np.array([0.0, 0.0, 1.0])
        self._nominal = np.array(HOLE_NOMINAL_POS)
        self._size = np.array([self.fit.diameter, HOLE_DEPTH])

    # -- scene -----------------------------------------------------------------------------------------------
    def add_fixtures(self, spec: mujoco.MjSpec) -> None:
        body = spec.worldbody.add_body(name=BLOCK_BODY, pos=HOLE_NOMINAL_POS, mocap=True)
        a, t = self.hole_radius, WALL_THICKNESS
        half_width = (a + t) * np.tan(np.pi / N_WALLS)  # wide enough that the ring's top has no gaps
        steel = (0.5, 0.55, 0.6, 1)
        for i in range(N_WALLS):
            phi = 2 * np.pi * i / N_WALLS
            self._steel_box(
                body, f"hole_wall_{i}", (t / 2, half_width, HOLE_DEPTH / 2), (a + t / 2, phi, -HOLE_DEPTH / 2), steel
            )
        self._steel_box(body, "hole_floor", (a + t, a + t, 0.005), (0.0, 0.0, -HOLE_DEPTH - 0.005), steel)
        pedestal = body.add_geom(
            name="hole_pedestal",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=(0.02, 0.02, 0.05),
            pos=(0, 0, -HOLE_DEPTH - 0.06),
            rgba=(0.3, 0.3, 0.35, 1),
        )
        set_contact(pedestal, VISUAL)
        add_net_contact_sensor(spec, CONTACT_SENSOR, subtree1=TOOL_BODY, body2=BLOCK_BODY)

    @staticmethod
    def _steel_box(body: mujoco.MjsBody, name: str, size: tuple, where: tuple, rgba: tuple) -> None:
        """A box of half-sizes ``size`` (m) centred at polar (radius, angle, z) ``where``, facing the hole axis."""
        radius, phi, z = where
        geom = body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=size,
            pos=(radius * np.cos(phi), radius * np.sin(phi), z),
            quat=(np.cos(phi / 2), 0.0, 0.0, np.sin(phi / 2)),
            rgba=rgba,
        )
        set_contact(geom, STEEL)
        geom.priority = 1

    def bind(self, model: mujoco.MjModel) -> None:
        self._contact = NetContactSensor(model, CONTACT_SENSOR)
        self._mocap = model.body_mocapid[model.body(BLOCK_BODY).id]
        self._pad = model.body(PAD_BODY).id

    # -- Task API --------------------------------------------------------------------------------------------
    def public_spaces(self) -> dict[str, spaces.Box]:
        return {"hole_nominal_pos": _box(3), "hole_nominal_size": _box(2)}

    def privileged_spaces(self) -> dict[str, spaces.Box]:
        return {
            "priv_hole_pos": _box(3),
            "priv_hole_axis": _box(3),
            "priv_insertion_depth": _box(1),
            "priv_clearance": _box(1),
        }

    def reset(self, model, data, rng, options):
        offset = rng.uniform(-self.position_error, self.position_error, 2)
        tilt = rng.uniform(-self.tilt_error, self.tilt_error, 2)
        if "hole_offset" in options:
            offset = check_vector("options['hole_offset']", options["hole_offset"], 2, MAX_HOLE_OFFSET, unit="m")
        if "hole_tilt" in options:
            tilt = np.deg2rad(check_vector("options['hole_tilt']", options["hole_tilt"], 2, MAX_TILT_DEG, unit="deg"))
        self.hole_pos = self._nominal + np.r_[offset, 0.0]
        self.hole_quat = quat_mul(rotvec_to_quat(np.array([tilt[0], 0.0, 0.0])), rotvec_to_quat(np.r_[0.0, tilt[1], 0]))
        self.axis = quat_to_mat(self.hole_quat)[:, 2]
        data.mocap_pos[self._mocap] = self.hole_pos
        data.mocap_quat[self._mocap] = self.hole_quat
        self._depth, self._progress = -START_HEIGHT, 0.0
        self._success_time: float | None = None
        self._max_depth = -np.inf
        self._n = 0
        self._f_sum = self._f_sq = 0.0
        self._touched = False
        self._time = 0.0
        return self._nominal + np.array([0.0, 0.0, START_HEIGHT]), np.array(DOWN_QUAT)

    def public_obs(self) -> dict[str, np.ndarray]:
        return {"hole_nominal_pos": self._nominal.copy(), "hole_nominal_size": self._size.copy()}

    def privileged_obs(self, state: StepState) -> dict[str, np.ndarray]:
        return {
            "priv_hole_pos": self.hole_pos.copy(),
            "priv_hole_axis": self.axis.copy(),
            "priv_insertion_depth": np.array([self._depth]),
            "priv_clearance": np.array([self.clearance]),
        }

    def insertion(self, data: mujoco.MjData) -> tuple[float, float]:
        """(depth (m) of the peg tip below the hole mouth along the hole axis, tip distance (m) from the axis)."""
        tip = data.xpos[self._pad] + data.xmat[self._pad].reshape(3, 3)[:, 2] * PEG_LENGTH
        rel = tip - self.hole_pos
        along = float(rel @ self.axis)
        lateral = rel - along * self.axis
        return -along, float(np.sqrt(lateral @ lateral))

    def true_contact_force(self, data: mujoco.MjData) -> float:
        """Norm (N) of the net contact force between the tool and the block (simulator ground truth)."""
        f = self._contact.force(data)
        return float(np.sqrt(f @ f))

    def after_step(self, state: StepState) -> tuple[float, bool, dict[str, Any]]:
        depth, lateral = self.insertion(state.data)
        force = self.true_contact_force(state.data)
        inside = lateral < self.hole_radius
        progress = min(max(depth, 0.0), HOLE_DEPTH) / HOLE_DEPTH if inside else 0.0
        success = bool(depth >= INSERTED_DEPTH and inside)
        limit = self.reward_force_limit
        terms = {
            "reward_progress": self.reward_progress_weight * (progress - self._progress),
            "reward_lateral": -self.reward_lateral_weight * min(lateral / self.reward_lateral_scale, 1.0),
            "reward_force": -self.reward_force_weight * max(force - limit, 0.0) / limit,
            "reward_success": self.reward_success_weight * success,
        }
        self._progress = progress
        self._depth = depth
        self._max_depth = max(self._max_depth, depth)
        self._touched = self._touched or force > 0.0
        if self._touched:
            self._n += 1
            self._f_sum += force
            self._f_sq += force * force
        if success:
            self._success_time = state.time
        self._time = state.time
        info = {
            "is_success": success,
            "insertion_depth": depth,
            "tip_lateral": lateral,
            "contact_force_true": force,
            **terms,
        }
        return reward_sum(terms), success, info

    def episode_metrics(self) -> dict[str, Any]:
        mean = self._f_sum / self._n if self._n else 0.0
        std = float(np.sqrt(max(self._f_sq / self._n - mean * mean, 0.0))) if self._n else 0.0
        success = self._success_time is not None
        return {
            "success": success,
            "is_success": success,
            "completion_time": self._success_time if success else self._time,
            "contact_force_mean": mean,
            "contact_force_std": std,
            "max_depth": self._max_depth,
        }
