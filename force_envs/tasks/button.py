"""Button-v0: push a spring-loaded push button past its click with a soft-tipped pen (seed 003 sec. IV-B).

Scene (base frame, m): a horizontal panel (160 x 160 x 10 mm plate) on a 50 x 50 mm column standing on the table,
its top 90 mm above the table, with a push button set in it at (0.42, 0.12) (0.44 m from the base axis: within
the Jaco's reach with the tool pointing down, clear of joint 5's singular circle). Seed 003 pushes "in one
Cartesian direction", tool z (Fig. 7-8); a panel pressed downward along world -z is the layout the Jaco reaches
best, so the pressing axis here is world -z (tool z). The button is a 9 mm radius cap protruding 6 mm above the
plate on a vertical slide joint (:class:`ButtonMechanism`, default :data:`BUTTON`):

* a return spring: 3 N preload, 1000 N/m;
* a snap detent (a tactile dome's force bump): +17 N peaking at 1.8 mm of travel and gone at 2.8 mm, realised by a
  MuJoCo muscle actuator used only as a length-dependent force element (its force-length curve is a smooth bump;
  activation held at 1, no velocity or passive term), so the snap happens inside ``mj_step`` at the physics rate;
* a hard stop (the joint limit) at 4 mm of travel.

The resisting force :meth:`ButtonMechanism.force` rises from 3 N to the click (actuation) force of 21.8 N at
1.8 mm, falls to 5.8 N at 2.8 mm (the snap: pushed past its peak the cap runs to the stop on its own) and is 7 N at
the stop, where the stop takes the rest of the push. Seed 003 does not give its button's figures; its demonstrated
forces reach 20-30 N while "pushing the button" (Fig. 8, 4-6 s) and a reproduction 20 N short of them failed
(Condition 2), so the click needs about 20 N. The click is the button's state, not a force reading: the button is
*pressed* from the moment its travel passes 3.0 mm (past the snap) until it is back above 1.0 mm (*released*);
each press is one click. Travel is measured from the rest position (the preload holds the cap 0.09 mm into the
top stop's soft constraint; that is read as 0).

Tool (:data:`PEN`): a pen (6 mm radius barrel, TCP 125 mm below the sensor) with a softened tip, a 5 mm radius
rubber ball on a 5000 N/m, 12 mm travel compliant mount (seed 003 sec. IV: "a pen with a softened tip").

Keywords:

* ``button_offset`` (m, default 0): moves the whole panel with its button along the pressing axis, positive =
  deeper = lower. Seed 003 Table II / Fig. 7: Condition 4a (2 cm lower) is ``button_offset=0.02``, Condition 4b
  (2 cm higher) ``-0.02``. Within +-0.04. Not observed: the public input stays the nominal button position (where
  the demonstrations were taught); the true height is ``priv_button_height``.
* ``button`` (:class:`ButtonMechanism`, default :data:`BUTTON`): the button's force-travel curve.
* Reward weights and thresholds (plain floats, see "Reward"; weights >= 0, each enters with the sign shown there):
  ``reward_click_weight`` (5.0) paid at the first click and charged for each further one;
  ``reward_success_weight`` (5.0) on the step the episode terminates; ``reward_force_weight`` (0.01, per N) on the
  contact force above ``reward_force_limit`` (40.0 N, >= 0; the demonstrations press 20-30 N, seed 003 Fig. 8);
  the shaping potential's ``reward_approach_weight`` (0.1) over ``reward_approach_distance`` (0.1 m, > 0),
  ``reward_press_weight`` (0.2), ``reward_clicked_potential`` (0.3) and ``reward_retract_weight`` (0.1).

Each reset the TCP starts 30 mm behind (-x) and 100 mm above the nominal button, pointing down, jittered uniformly
by +-5 mm per axis from the env's RNG. ``reset(options={"reference": DemoReference})`` sets the demonstrations the
episode is measured against (seed 003 Table II, :mod:`force_envs.reference`; kept until another is given, ``None``
clears it).

Observation: the base env's keys (see :mod:`force_envs.env`) plus

==================  =====  ====================================================================================
``button_nominal``  (3,)   top centre of the button cap at rest at the demonstrated (nominal) place (m)
==================  =====  ====================================================================================

and with ``privileged=True``: ``priv_button_height`` (1,) true cap top height at rest (m), ``priv_button_depth``
(1,) current travel (m), ``priv_contact_force`` (1,) the true contact force on the tool (N), ``priv_pressed`` (1,)
1 while pressed.

Reward (per control step), the sum of four terms, each also in ``info`` (defaults in brackets):

* ``reward_click``: +``reward_click_weight`` (5) at the first click, -``reward_click_weight`` for each further click;
* ``reward_force``: -``reward_force_weight`` (0.01 per N) x the contact force over ``reward_force_limit`` (40 N);
* ``reward_shaping``: potential-based shaping (Ng et al. 1999), the change of
  Phi = w_a (1 - min(d / d_a, 1)) + w_p min(travel / 3 mm, 1) before the first click (d the TCP's distance from the
  cap top; w_a = ``reward_approach_weight`` (0.1), d_a = ``reward_approach_distance`` (0.1 m), w_p =
  ``reward_press_weight`` (0.2)), Phi_c = ``reward_clicked_potential`` (0.3) after it while pressed, and
  Phi_c + w_r min(h / 30 mm, 1) once released (h the TCP height above the cap top, w_r = ``reward_retract_weight``
  (0.1));
* ``reward_success``: +``reward_success_weight`` (5) at the end (success held still).

The shaping sums to Phi's change over the episode (at most 0.4 by default), so it cannot be farmed and does not
depend on the control rate: a per-step 0.1-0.2 after the release (this reward's first form) paid a residual RL agent
more for hovering until the time limit (up to ~160) than for finishing (+5), and it learned to.

Episode end: terminated when successful with the pen held still (TCP speed below 0.02 m/s), so that demonstrations
end where the person stopped, not on the retraction threshold (an average of demonstrations cut at 30 mm would end
short of it); truncated at ``max_episode_seconds`` (12 s), on physics divergence or on a protective stop (the true
force on the tool above ``max_contact_force`` = 150 N; the teacher peaks at 31 N).

Success (``is_success``): the button clicked exactly once (a second click toggles it back), was released, and the
tool is retracted: out of contact with the button and panel, TCP at least 30 mm above the cap top. The approach,
push, release and retraction of seed 003's demonstrations.

Per-step ``info``: ``pressed``, ``clicks``, ``button_depth`` (travel, m), ``contact_force_true`` (N, net contact
force of button and panel on the tool, from MuJoCo contact sensors), ``peak_force`` (N, so far), and the reward terms
``reward_click``, ``reward_force``, ``reward_shaping``, ``reward_success`` (their sum is the reward).
Metrics (``info`` at the episode end): ``clicks``, ``clicked``, ``click_time`` (s, NaN if none), ``peak_force``
(N), ``max_depth`` (m), and against the reference (NaN without one) ``pos_rmse`` (m), ``rot_rmse_deg`` (deg),
``force_rmse_demo`` (N): seed 003 Table II's position, orientation and force RMSE, by time from the episode start
without alignment (:meth:`force_envs.reference.ReproductionLog.rmse`; one row per control step).

Version history: v0 (this file) initial.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from force_envs.checks import check_real
from force_envs.reference import DemoReference, ReproductionLog, reference_from_options
from force_envs.sim.contact import RIGID_FIXTURE, VISUAL, ContactProfile, set_contact
from force_envs.sim.rotations import frame_quat
from force_envs.sim.sensors import NetContactSensor, add_net_contact_sensor
from force_envs.sim.tool import TOOL_BODY, CompliantPad, Tool, ToolGeom, add_preloaded_slide
from force_envs.tasks.base import StepState, Task, reward_sum

PANEL_BODY = "button_panel"
CAP_BODY = "button_cap"
BUTTON_JOINT = "button_slide"
DETENT_ACTUATOR = "button_detent"
CAP_CONTACT = "pen_button_contact"
PANEL_CONTACT = "pen_panel_contact"

#: Nominal top centre of the button cap at rest (m, base frame).
BUTTON_POS = (0.42, 0.12, 0.096)
CAP_RADIUS = 0.009
CAP_HALF_HEIGHT = 0.006
PROTRUSION = 0.006  # m: cap top above the plate at rest
PLATE_HALF = (0.08, 0.08, 0.005)
COLUMN_HALF = 0.025
#: TCP start relative to the nominal cap top (m), and the jitter (m, uniform per axis).
START_OFFSET = (-0.03, 0.0, 0.10)
START_JITTER = 0.005
RETRACT_HEIGHT = 0.03  # m above the cap top that counts as retracted
REST_SPEED = 0.02  # m/s: the retracted pen is held still below this speed, which ends the episode
MAX_OFFSET = 0.04
#: Tool pointing down (tool z = world -z), tool x along the base x axis.
TOOL_QUAT = frame_quat(np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0]))

#: A hard plastic cap: stiffer and grippier than the default fixture, so a 20-30 N push sinks the rubber tip
#: into it by well under a millimetre and does not slide off the cap.
CAP_PROFILE = ContactProfile(
    solref=(0.004, 1.0),
    solimp=(0.97, 0.995, 0.001, 0.5, 2.0),
    friction=(0.8, 0.005, 0.0001),
    contype=RIGID_FIXTURE.contype,
    conaffinity=RIGID_FIXTURE.conaffinity,
)

#: Contact priority of the cap: MuJoCo uses the higher-priority geom's solref, solimp, friction and condim
#: outright, so the cap's stiff profile, not the soft pad profile of the pen tip, governs the tip-cap contact
#: (averaged, a 25 N push sank the 5 mm tip 10 mm into the cap). The tip's friction (0.3) is below the cap's, so
#: the contact's friction is the cap's 0.8 as MuJoCo's max rule gave before (MuJoCo 4.0's ``solmix`` weighting,
#: removed in 4.1, did the same with weight 1000:1).
CAP_PRIORITY = 1
#: Hard stop of the button's travel (and its rest against the top of it): stiff joint-limit constraint.
STOP_SOLREF = (0.004, 1.0)
STOP_SOLIMP = (0.99, 0.999, 0.0005, 0.5, 2.0)

#: Seed 003 sec. IV: a pen with a softened tip. Rubber ball on a 5000 N/m mount (a rigid tip chatters on the Jaco).
PEN = Tool(
    name="soft_pen",
    geoms=(
        ToolGeom("cylinder", (0.03, 0.004), pos=(0, 0, 0.004), mass=0.05, rgba=(0.2, 0.2, 0.2, 1)),  # sensor
        ToolGeom("cylinder", (0.006, 0.05), pos=(0, 0, 0.058), mass=0.04, rgba=(0.1, 0.2, 0.6, 1)),  # barrel
    ),
    tcp=(0.0, 0.0, 0.125),
    pad=CompliantPad(
        offset=(0.0, 0.0, 0.108),
        stiffness=5000.0,
        damping=30.0,
        travel=0.012,
        preload=0.5,
        geoms=(
            ToolGeom("cylinder", (0.003, 0.006), pos=(0, 0, 0.006), mass=0.01, collides=False),
            ToolGeom("sphere", (0.005,), pos=(0, 0, 0.012), mass=0.01, rgba=(0.8, 0.2, 0.2, 1)),  # rubber tip
        ),
    ),
)


@dataclass(frozen=True)
class ButtonMechanism:
    """Force-travel curve of the push button (travel x >= 0 downward, m; forces N).

    Resisting force F(x) = preload + stiffness x + detent_force B(x) up to the hard stop at ``travel``, with B a
    smooth bump (MuJoCo's muscle force-length curve) rising from 0 at x = 0 to 1 at ``detent_peak`` and back to 0
    at ``detent_end``. ``click_depth`` / ``release_depth``: travel past which the button is pressed / above which it
    is released again. ``armature`` (kg): the effective moving mass of cap and switch, raised above a real cap's
    few grams: a cap let go at the stop flies back into the top stop's soft constraint and overshoots it for a
    moment by 7 mm at 5 g, by 1.4 mm at 50 g (the default). ``damping`` N s/m.
    """

    travel: float = 0.004
    preload: float = 3.0
    stiffness: float = 1000.0
    detent_force: float = 17.0
    detent_peak: float = 0.0018
    detent_end: float = 0.0028
    click_depth: float = 0.003
    release_depth: float = 0.001
    armature: float = 0.05
    damping: float = 2.0

    def __post_init__(self) -> None:
        if not 0 < self.detent_peak < self.detent_end < self.click_depth < self.travel:
            raise ValueError("need 0 < detent_peak < detent_end < click_depth < travel")
        if not 0 < self.release_depth < self.detent_peak:
            raise ValueError("need 0 < release_depth < detent_peak")
        if min(self.preload, self.stiffness, self.detent_force, self.armature) <= 0 or self.damping < 0:
            raise ValueError("preload, stiffness, detent_force, armature must be > 0 and damping >= 0")

    @property
    def click_force(self) -> float:
        """The actuation force (N): F at the detent peak."""
        return float(self.force(self.detent_peak)[0])

    def muscle_prm(self) -> tuple[np.ndarray, np.ndarray]:
        """(lengthrange (2,) m, gainprm (10,)) of the detent actuator: length = travel, the bump's lmin at x = 0,
        its peak (normalised length 1) at ``detent_peak``, its lmax at ``detent_end``; no velocity dependence."""
        lmin = 0.5
        per_m = (1.0 - lmin) / self.detent_peak  # normalised length per metre of travel
        lmax = 1.0 + (self.detent_end - self.detent_peak) * per_m
        r1 = lmin + self.travel * per_m
        gain = np.array([lmin, r1, self.detent_force, 1.0, lmin, lmax, 1e6, 1e-9, 1.0, 0.0])
        return np.array([0.0, self.travel]), gain

    def force(self, x: float | np.ndarray) -> np.ndarray:
        """Resisting force F(x) (N) at travel ``x`` (m) in [0, travel], the static curve the simulation realises."""
        lr, prm = self.muscle_prm()
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        bump = np.array([-mujoco.mju_muscleGain(xi, 0.0, lr, 1.0, prm[:9]) for xi in xs])
        return self.preload + self.stiffness * xs + bump


BUTTON = ButtonMechanism()


class ButtonTask(Task):
    """See the module docstring. Keywords: ``button_offset`` (m), ``button`` (:class:`ButtonMechanism`), the reward's
    ``reward_*`` weights and thresholds."""

    paper_sensor = "ati_mini45"  # seed 003 sec. IV: ATI Mini45
    tool = PEN
    reset_options = ("reference",)
    max_episode_seconds = 12.0

    def __init__(
        self,
        button_offset: float = 0.0,
        button: ButtonMechanism = BUTTON,
        reward_click_weight: float = 5.0,
        reward_success_weight: float = 5.0,
        reward_force_weight: float = 0.01,
        reward_force_limit: float = 40.0,
        reward_approach_weight: float = 0.1,
        reward_approach_distance: float = 0.1,
        reward_press_weight: float = 0.2,
        reward_clicked_potential: float = 0.3,
        reward_retract_weight: float = 0.1,
    ) -> None:
        offset = check_real("button_offset", button_offset, -MAX_OFFSET, MAX_OFFSET, unit="m")
        if not isinstance(button, ButtonMechanism):
            raise ValueError(f"button must be a ButtonMechanism, got {type(button).__name__}")
        self.button_offset = offset
        self.button = button
        self.reward_click_weight = check_real("reward_click_weight", reward_click_weight, 0.0)
        self.reward_success_weight = check_real("reward_success_weight", reward_success_weight, 0.0)
        self.reward_force_weight = check_real("reward_force_weight", reward_force_weight, 0.0, unit="per N")
        self.reward_force_limit = check_real("reward_force_limit", reward_force_limit, 0.0, unit="N")
        self.reward_approach_weight = check_real("reward_approach_weight", reward_approach_weight, 0.0)
        self.reward_approach_distance = check_real(
            "reward_approach_distance", reward_approach_distance, 0.0, low_open=True, unit="m"
        )
        self.reward_press_weight = check_real("reward_press_weight", reward_press_weight, 0.0)
        self.reward_clicked_potential = check_real("reward_clicked_potential", reward_clicked_potential, 0.0)
        self.reward_retract_weight = check_real("reward_retract_weight", reward_retract_weight, 0.0)
        self.nominal = np.array(BUTTON_POS)
        #: True top centre of the cap at rest (m): the nominal one moved along the pressing axis (world -z).
        self.cap_top = self.nominal - np.array([0.0, 0.0, offset])
        self.reference: DemoReference | None = None
        self.log = ReproductionLog(int(self.max_episode_seconds * 125) + 1)
        self._zeros3 = np.zeros(3)
        self._new_episode()

    # -- scene -----------------------------------------------------------------------------------------------
    def add_fixtures(self, spec: mujoco.MjSpec) -> None:
        top = self.cap_top
        plate_top = top[2] - PROTRUSION
        panel = spec.worldbody.add_body(name=PANEL_BODY, pos=(top[0], top[1], 0.0))
        plate = panel.add_geom(
            name="button_plate",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=PLATE_HALF,
            pos=(0.0, 0.0, plate_top - PLATE_HALF[2]),
            rgba=(0.75, 0.75, 0.72, 1),
        )
        column_half_height = (plate_top - 2 * PLATE_HALF[2]) / 2
        column = panel.add_geom(
            name="button_column",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=(COLUMN_HALF, COLUMN_HALF, column_half_height),
            pos=(0.0, 0.0, column_half_height),
            rgba=(0.4, 0.4, 0.42, 1),
        )
        for geom in (plate, column):
            set_contact(geom, RIGID_FIXTURE)
        self._add_button(spec, panel, top[2] - CAP_HALF_HEIGHT)
        add_net_contact_sensor(spec, CAP_CONTACT, subtree1=TOOL_BODY, body2=CAP_BODY)
        add_net_contact_sensor(spec, PANEL_CONTACT, subtree1=TOOL_BODY, body2=PANEL_BODY)

    def _add_button(self, spec: mujoco.MjSpec, panel: mujoco.MjsBody, cap_z: float) -> None:
        """The cap on its slide joint (spring, hard stop) and the detent actuator (see :class:`ButtonMechanism`)."""
        b = self.button
        cap = panel.add_body(name=CAP_BODY, pos=(0.0, 0.0, cap_z))
        # q = -travel below the rest position; the spring rests above it so the cap is preloaded against q = 0.
        add_preloaded_slide(
            cap, BUTTON_JOINT, b.stiffness, b.preload, b.travel, b.damping, b.armature,
            solref_limit=STOP_SOLREF, solimp_limit=STOP_SOLIMP,
        )  # fmt: skip
        geom = cap.add_geom(
            name="button_cap",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=(CAP_RADIUS, CAP_HALF_HEIGHT, 0.0),
            rgba=(0.85, 0.1, 0.1, 1),
        )
        geom.mass = 0.005
        set_contact(geom, CAP_PROFILE)
        geom.priority = CAP_PRIORITY
        ring = panel.add_geom(
            name="button_bezel",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=(CAP_RADIUS + 0.004, 0.0015, 0.0),
            pos=(0.0, 0.0, cap_z + CAP_HALF_HEIGHT - PROTRUSION + 0.0015),
            rgba=(0.2, 0.2, 0.2, 1),
        )
        set_contact(ring, VISUAL)
        lengthrange, gain = b.muscle_prm()
        spec.add_actuator(
            name=DETENT_ACTUATOR,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            target=BUTTON_JOINT,
            gear=(-1, 0, 0, 0, 0, 0),
            dyntype=mujoco.mjtDyn.mjDYN_NONE,
            gaintype=mujoco.mjtGain.mjGAIN_MUSCLE,
            biastype=mujoco.mjtBias.mjBIAS_NONE,
            gainprm=gain,
            lengthrange=lengthrange,
            ctrlrange=(0.0, 1.0),
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )

    def bind(self, model: mujoco.MjModel) -> None:
        self._cap = NetContactSensor(model, CAP_CONTACT)
        self._panel = NetContactSensor(model, PANEL_CONTACT)
        self._qadr = model.jnt_qposadr[model.joint(BUTTON_JOINT).id]
        self._detent_ctrl = model.actuator_ctrladr[model.actuator(DETENT_ACTUATOR).id]

    # -- Task API --------------------------------------------------------------------------------------------
    def public_spaces(self) -> dict[str, spaces.Box]:
        return {"button_nominal": spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64)}

    def privileged_spaces(self) -> dict[str, spaces.Box]:
        one = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float64)
        return {"priv_button_height": one, "priv_button_depth": one, "priv_contact_force": one, "priv_pressed": one}

    def _new_episode(self) -> None:
        self.pressed = False
        self.clicks = 0
        self.click_time = float("nan")
        self.peak_force = 0.0
        self.max_depth = 0.0
        self.depth = 0.0
        self.force_true = 0.0
        self._success = False
        self._potential: float | None = None  # Phi of the previous step (None before the first)

    def reset(self, model, data, rng, options):
        self.reference = reference_from_options(options, self.reference)
        self._new_episode()
        data.ctrl[self._detent_ctrl] = 1.0  # the detent's "activation": always on
        start = self.nominal + np.array(START_OFFSET) + rng.uniform(-START_JITTER, START_JITTER, 3)
        self.log.reset()
        return start, TOOL_QUAT.copy()

    def public_obs(self) -> dict[str, np.ndarray]:
        return {"button_nominal": self.nominal.copy()}

    def privileged_obs(self, state: StepState) -> dict[str, np.ndarray]:
        return {
            "priv_button_height": np.array([self.cap_top[2]]),
            "priv_button_depth": np.array([self.depth]),
            "priv_contact_force": np.array([self.force_true]),
            "priv_pressed": np.array([float(self.pressed)]),
        }

    def true_contact(self, data: mujoco.MjData) -> tuple[bool, np.ndarray]:
        """(in contact with button or panel, net contact force (3,) on the tool (N, world)) from the simulator."""
        cap, panel = self._cap, self._panel
        return cap.in_contact(data) or panel.in_contact(data), cap.force(data) + panel.force(data)

    def after_step(self, state: StepState) -> tuple[float, bool, dict[str, Any]]:
        in_contact, force = self.true_contact(state.data)
        self.force_true = f = float(np.sqrt(force @ force))
        self.peak_force = max(self.peak_force, f)
        self.depth = depth = max(-float(state.data.qpos[self._qadr]), 0.0)
        self.max_depth = max(self.max_depth, depth)
        self.log.append(state.tcp_pos, state.tcp_quat, state.wrench_world[:3])
        click = self._update_clicks(depth, state.time)
        height = float(state.tcp_pos[2] - self.cap_top[2])
        released = self.clicks >= 1 and not self.pressed
        self._success = success = self.clicks == 1 and released and not in_contact and height >= RETRACT_HEIGHT
        terminated = success and float(np.sqrt(state.tcp_linvel @ state.tcp_linvel)) < REST_SPEED
        potential = self._potential_of(state.tcp_pos, depth, height, released)
        shaping = 0.0 if self._potential is None else potential - self._potential
        self._potential = potential
        terms = {
            "reward_click": click,
            "reward_force": -self.reward_force_weight * max(f - self.reward_force_limit, 0.0),
            "reward_shaping": shaping,
            "reward_success": self.reward_success_weight * terminated,
        }
        info = {
            "is_success": success,
            "pressed": self.pressed,
            "clicks": self.clicks,
            "button_depth": depth,
            "contact_force_true": f,
            "peak_force": self.peak_force,
            **terms,
        }
        return reward_sum(terms), terminated, info

    def _update_clicks(self, depth: float, time: float) -> float:
        """Advance the pressed/released state (hysteresis) on the travel ``depth`` (m); the click reward term."""
        if not self.pressed and depth >= self.button.click_depth:
            self.pressed = True
            self.clicks += 1
            if self.clicks == 1:
                self.click_time = time
                return self.reward_click_weight
            return -self.reward_click_weight
        if self.pressed and depth <= self.button.release_depth:
            self.pressed = False
        return 0.0

    def _potential_of(self, tcp_pos: np.ndarray, depth: float, height: float, released: bool) -> float:
        """The shaping potential Phi (module docstring): toward and into the button before the click, up and away
        once released after it."""
        if self.clicks == 0:
            d = float(np.linalg.norm(tcp_pos - self.cap_top))
            approach = self.reward_approach_weight * (1.0 - min(d / self.reward_approach_distance, 1.0))
            return approach + self.reward_press_weight * min(depth / self.button.click_depth, 1.0)
        if released:
            retract = min(max(height, 0.0) / RETRACT_HEIGHT, 1.0)
            return self.reward_clicked_potential + self.reward_retract_weight * retract
        return self.reward_clicked_potential

    def episode_metrics(self) -> dict[str, Any]:
        return {
            "clicks": self.clicks,
            "clicked": self.clicks >= 1,
            "click_time": self.click_time,
            "peak_force": self.peak_force,
            "max_depth": self.max_depth,
            **self.log.rmse(self.reference),
            "is_success": self._success,
        }
