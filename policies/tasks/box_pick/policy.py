"""Adaptive task execution of seed 004 (sec. IV.C, Algorithm 3): the learned skill tree run on BoxPick-v0.

:class:`BoxPickPolicy` runs the skills of a fitted :class:`policies.models.skill_tree.SkillTree` in their
demonstrated order, each as its DMP from the robot's current pose (``x_s = get_robot_pos()``, Alg. 3 line 8) to
the goal the relation tree gives under the contacts found so far (lines 2-7):

* HE skills follow their DMP (approach path, then the extended exploration path) until the sensed force or torque
  norm crosses its threshold (learned, :attr:`BoxPickPolicy.thresholds`, :func:`policies.tasks.box_pick.fit.
  contact_thresholds`, and raised to the sensor's noise floor: "Sensing" below): the motion stops where the TCP
  is, and that contact point updates the skill's translation in the tree (lines 10-14), moving the goals of all
  its descendants (HE1 relative to HE0, GC2 relative to HE1).
* GO / GC skills run their DMP to the goal, then release / close the gripper (the env's trailing action dimension,
  seed 004's pedal) and wait until the fingers stop moving (the ``gripper`` observation); MF skills just move.

The commanded pose goes to the env's ``impedance`` mode with constant stiffness (seed 004 sec. V: "Cartesian
impedance control with constant stiffness"). Only ``tcp_pos``, ``tcp_quat``, ``wrench`` and ``gripper`` are read:
the arrangement and the box poses are never seen.

Sensing (docs/design.md, "Sensing and randomisation"): the wrench is tared, and the touch test derived from the
noise seen during the tare (:mod:`policies.models.tare`):

* Tare: the robot first holds its start pose, in free space above the boxes, for :attr:`ExecutionParams.tare_time`;
  the mean of the sensor-frame ``wrench`` over that window (its first :attr:`ExecutionParams.tare_settle` left
  out) is the offset subtracted from every later reading, and its spread the sensor's noise, from which the test
  below is derived. Before each HE skill's exploration path the offset is taken again, over the last ``tare_time``
  of the skill's approach path: seed 004 sec. IV.B starts the exploration path outside the demonstrated contacts,
  so the approach's end is free space, moving at about the exploration's speed (the re-tare takes in the arm's
  own dynamic reading there, 0.1-0.2 N on the Jaco), and Alg. 3 runs HE1's approach from HE0's contact without a
  stop, so there is no still pose before the second touch. Without the re-tare a joint-torque estimate's drift
  (``lwr4_joint_torque``: 0.003 N m/sqrt(s), ~0.017 N m in the ~11 s to HE1's touch) took 40 % of the raised
  torque threshold and stopped HE1 in free air in 1 of 10 Jaco episodes. Seed 004 states no tare; its JR3
  receiver's offsets are reset at start-up. The sensor frame is tared, not the base frame: an offset stays put in
  the sensor frame while the tool turns, and the touch test reads norms, which both frames share.
* Thresholds: per HE skill and modality, ``max(learned, k * noise)`` with ``noise`` the RMS norm of the tared
  noise (:func:`policies.models.tare.noise_threshold`, ``k`` = :attr:`ExecutionParams.noise_factor`), never the
  learned one below the noise floor (the learned ones sit at 0.7-1.2 N: an ideal sensor's free-motion reading is
  0.1-0.3 N, a joint-torque wrench estimate's noise about 1 N).
* Filter: seed 004 III.B.a smooths the wrench by a 1 Hz first-order Butterworth for its segmentation and says
  nothing of the run-time test. Where the noise floor lies above a learned threshold, the tared wrench is low-pass
  filtered (first order) just enough to bring the floor down to it (:func:`policies.models.tare.smoothing_for`),
  but never more than seed 004's 1 Hz (:attr:`ExecutionParams.min_filter_hz`): the lag costs force at a touch
  (~0.16 s at 1 Hz, the force rising ~50 N/s against a box), while a lone box slides at 2.45 N, which an
  unfiltered test above a 1 N noise never sees. An ideal sensor measures no noise: no filter, the learned
  thresholds.

Choices where seed 004 is silent:

* Contacts are watched for on the extended exploration path only (from ``x_sp`` on, seed 004 Fig. 4: the approach
  path "reach[es] the exploration area", the exploration happens inside it): HE1 starts at HE0's contact, still
  pressing, and its approach path moves fast through free space; watching there would stop it on the old contact
  or on its own inertial forces. A contact is then a rising edge over the threshold (as in Alg. 1).
* An HE skill whose exploration path ends without a contact aborts the task: the robot holds where it is. Alg. 3
  has no such branch (every demonstrated exploration found something).
* A non-HE skill ends when its DMP time ``tau`` has passed and the TCP is within ``goal_tolerance`` of the goal,
  or at ``tau + settle_time`` at the latest.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from force_envs.control.command import ImpedanceCommand, impedance_action
from policies.models.dmp import CartesianDMP
from policies.models.segmentation import Label
from policies.models.serialization import nest, register, unnest
from policies.models.skill_tree import RelationTree, SkillTree
from policies.models.tare import Tare, lowpass_alpha, lowpass_noise_gain, noise_threshold, norm_std, smoothing_for
from policies.protocol import Observation

GRIPPER_OPEN, GRIPPER_CLOSED = 1.0, -1.0


@dataclass(frozen=True)
class ExecutionParams:
    """Controller settings of :class:`BoxPickPolicy` (seed 004 gives none).

    Attributes:
        stiffness_pos: N/m, translational stiffness (constant, all axes).
        stiffness_rot: N m/rad, rotational stiffness.
        goal_tolerance: m, TCP-to-goal distance that ends a non-HE skill after its DMP time.
        settle_time: s, the longest a non-HE skill runs past its DMP time.
        explore_grace: s, how long an HE skill may run past its DMP time before it aborts.
        finger_still: m per control step, finger-opening change under which the fingers count as still.
        gripper_min_wait, gripper_max_wait: s, bounds of the wait after a gripper command.
        dmp_substeps: DMP integration steps per control step: a short skill (GC2 lasts ~0.6 s) stepped once per
            40 ms would ring (semi-implicit Euler with ``alpha_y dt / tau`` near 2).
        tare_time: s the robot holds its start pose while the sensor is tared (module docstring, "Sensing").
        tare_settle: s at the start of that window left out of the tare (the reset's transient).
        noise_factor: ``k``, standard deviations of the tared noise a touch threshold keeps above it.
        min_filter_hz: Hz, the lowest cut-off of the run-time low-pass (seed 004 III.B.a's 1 Hz Butterworth).
    """

    stiffness_pos: float = 1500.0
    stiffness_rot: float = 30.0
    goal_tolerance: float = 0.004
    settle_time: float = 1.5
    explore_grace: float = 1.0
    finger_still: float = 2e-4
    gripper_min_wait: float = 0.2
    gripper_max_wait: float = 2.0
    dmp_substeps: int = 10
    tare_time: float = 0.6
    tare_settle: float = 0.1
    noise_factor: float = 4.0
    min_filter_hz: float = 1.0

    def to_array(self) -> np.ndarray:
        return np.array([getattr(self, k) for k in self.__dataclass_fields__], dtype=float)

    @classmethod
    def from_array(cls, values: np.ndarray) -> ExecutionParams:
        fields = cls.__dataclass_fields__.values()
        return cls(*(type(f.default)(v) for f, v in zip(fields, values, strict=True)))


@dataclass
class Execution:
    """The policy's recurrent state over one episode (the ``state`` of :meth:`BoxPickPolicy.predict`).

    Attributes:
        relations: this episode's copy of the relation tree, updated by the contacts.
        dmps: this episode's copies of the skills' DMPs.
        skill: index of the running skill (``len(dmps)`` when all are done).
        phase: ``"start"``, ``"tare"`` (holding the start pose), ``"move"``, ``"gripper"`` (waiting for the
            fingers), ``"done"`` or ``"aborted"``.
        time: s since the episode start; skill_time: s since the running skill (or gripper wait) started.
        armed: whether the running HE skill may register a contact (on its exploration path, below the thresholds
            once; module docstring).
        gripper: the gripper command (+1 open, -1 closed); last_opening: m, the finger opening at the previous step
            of a gripper wait.
        target_p (3,), target_q (4,): the commanded TCP pose.
        log: ``(time s, skill index, event)`` with events ``"start"``, ``"contact"``, ``"end"``, ``"abort"``.
        contacts: skill index -> contact point (3,), m, base frame.
        tare: the still tare at the start (:class:`policies.models.tare.Tare` of the sensor-frame ``wrench``): the
            noise the touch test is derived from.
        offset: (6,) the offset subtracted from ``wrench`` (N, N m): the start tare's, then each HE skill's re-tare.
        retare: the running HE skill's re-tare, accumulating over its approach path's end.
        thresholds: (R, 2) this episode's touch thresholds (N, N m) on the filtered tared force and torque norms:
            the learned ones raised to the tare's noise floor (module docstring).
        alpha: (6,) the low-pass smoothing factor per wrench channel (1: unfiltered).
        filtered: (6,) the low-pass filtered tared wrench (N, N m; sensor frame).
    """

    relations: RelationTree
    dmps: list[CartesianDMP]
    skill: int = 0
    phase: str = "start"
    time: float = 0.0
    skill_time: float = 0.0
    armed: bool = False
    gripper: float = GRIPPER_OPEN
    last_opening: float = float("nan")
    target_p: np.ndarray = field(default_factory=lambda: np.zeros(3))
    target_q: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    log: list[tuple[float, int, str]] = field(default_factory=list)
    contacts: dict[int, np.ndarray] = field(default_factory=dict)
    tare: Tare = field(default_factory=Tare)
    offset: np.ndarray = field(default_factory=lambda: np.zeros(6))
    retare: Tare = field(default_factory=Tare)
    thresholds: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    alpha: np.ndarray = field(default_factory=lambda: np.ones(6))
    filtered: np.ndarray = field(default_factory=lambda: np.zeros(6))


@register("box_pick_skill_tree")
class BoxPickPolicy:
    """Seed 004's adaptive execution (Alg. 3) of a learned skill tree on BoxPick-v0 (module docstring).

    Attributes:
        tree: the fitted skills and relations (never modified: each episode works on copies).
        thresholds: (R, 2) per skill the learned contact thresholds on the force norm (N) and the torque norm
            (N m) of the tared wrench (``inf``: that modality is not used); NaN for non-HE skills. Each episode
            raises them to its sensor's noise floor (:meth:`detection`).
        explore_after: (R,) s, the time into each HE skill's motion at which its exploration path starts (the end
            of its approach path); NaN for non-HE skills.
        params: :class:`ExecutionParams`.
        control_hz: Hz; control: ``"impedance"``.
    """

    control = "impedance"

    def __init__(
        self,
        tree: SkillTree,
        thresholds: np.ndarray,
        explore_after: np.ndarray,
        control_hz: float,
        params: ExecutionParams | None = None,
    ) -> None:
        self.tree = tree
        self.thresholds = np.asarray(thresholds, dtype=float)
        self.explore_after = np.asarray(explore_after, dtype=float)
        n = len(tree.skills)
        if self.thresholds.shape != (n, 2) or self.explore_after.shape != (n,):
            raise ValueError(
                f"need thresholds ({n}, 2) and explore_after ({n},), got {self.thresholds.shape}, "
                f"{self.explore_after.shape}"
            )
        he = np.array([s.label is Label.HE for s in tree.skills])
        he_thresholds = self.thresholds[he]
        if not ((he_thresholds > 0).all() and np.isfinite(he_thresholds).any(axis=1).all()):
            raise ValueError("every HE skill needs positive thresholds, at least one of them finite")
        if not (self.explore_after[he] >= 0).all():
            raise ValueError("every HE skill needs a finite explore_after >= 0")
        self.control_hz = float(control_hz)
        self.params = params or ExecutionParams()

    # -- protocol ----------------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Deterministic policy: nothing to reseed."""

    def new_execution(self) -> Execution:
        """A fresh episode state: copies of the relation tree and the DMPs."""
        relations = RelationTree.from_arrays({k: v.copy() for k, v in self.tree.relations.to_arrays().items()})
        return Execution(relations, [CartesianDMP.from_arrays(s.dmp.to_arrays()) for s in self.tree.skills])

    def predict(
        self,
        observation: Observation,
        state: Execution | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Execution]:
        """One control step: advance the running skill on ``observation`` and command its pose and gripper."""
        ex = self.new_execution() if state is None or bool(np.any(episode_start)) else state
        if ex.phase == "start":
            ex.target_p, ex.target_q = observation["tcp_pos"].astype(float), observation["tcp_quat"].astype(float)
            ex.phase = "tare"
        if ex.phase == "tare":
            self._tare(ex, observation)
        else:
            ex.filtered += ex.alpha * (observation["wrench"] - ex.offset - ex.filtered)
            if ex.phase == "move":
                self._move(ex, observation)
            elif ex.phase == "gripper":
                self._wait_gripper(ex, observation)
        dt = 1.0 / self.control_hz
        ex.time += dt
        ex.skill_time += dt
        p = self.params
        command = ImpedanceCommand(
            pos=ex.target_p,
            quat=ex.target_q,
            stiffness_pos=np.full(3, p.stiffness_pos),
            stiffness_rot=np.full(3, p.stiffness_rot),
        )
        return np.r_[impedance_action(command), ex.gripper].astype(np.float32), ex

    # -- sensing -----------------------------------------------------------------------------------------------
    def detection(self, tare: Tare) -> tuple[np.ndarray, np.ndarray]:
        """This episode's touch test from the tare (module docstring, "Sensing"): the thresholds (R, 2) (N, N m)
        and the low-pass smoothing factor per wrench channel (6,).

        Per modality (force, torque) the noise floor is ``k`` times the RMS norm of the tared noise; the smoothing
        is the weakest that brings that floor under the modality's smallest learned threshold, at most seed 004's
        1 Hz; each threshold is the learned one or the filtered floor, whichever is higher.
        """
        p = self.params
        alpha_min = lowpass_alpha(p.min_filter_hz, 1.0 / self.control_hz)
        std = tare.std
        thresholds, alpha = self.thresholds.copy(), np.ones(6)
        for m, channels in enumerate((slice(0, 3), slice(3, 6))):
            floor = noise_threshold(norm_std(std[channels]), tare.count, p.noise_factor)
            learned = self.thresholds[:, m][np.isfinite(self.thresholds[:, m])]
            if floor == 0.0 or len(learned) == 0:
                continue
            alpha[channels] = smoothing_for(float(learned.min()), floor, alpha_min)
            thresholds[:, m] = np.maximum(thresholds[:, m], floor * lowpass_noise_gain(alpha[channels][0]))
        return thresholds, alpha

    def _tare(self, ex: Execution, obs: Observation) -> None:
        """Hold the start pose and tare the sensor; at the window's end derive the touch test and start HE0."""
        p = self.params
        if ex.time >= p.tare_settle - 1e-9:
            ex.tare = ex.tare.add(obs["wrench"])
        if ex.time >= p.tare_time - 1e-9:
            ex.thresholds, ex.alpha = self.detection(ex.tare)
            ex.offset = ex.tare.offset
            self._start_skill(ex, obs)

    def _retare(self, ex: Execution, obs: Observation) -> None:
        """Re-tare the offset over the last ``tare_time`` of the running HE skill's approach path (free space, its
        first ``tare_settle`` excluded) and apply it where its exploration path starts (module docstring)."""
        p, start = self.params, self.explore_after[ex.skill]
        if max(p.tare_settle, start - p.tare_time) <= ex.skill_time < start:
            ex.retare = ex.retare.add(obs["wrench"])
        elif ex.skill_time >= start and ex.retare.count > 0:
            offset = ex.retare.offset
            ex.filtered -= offset - ex.offset
            ex.offset, ex.retare = offset, Tare()

    # -- Algorithm 3 -------------------------------------------------------------------------------------------
    def _start_skill(self, ex: Execution, obs: Observation) -> None:
        """Lines 2-9: goal from the tree, start at the robot's pose, run the DMP from there."""
        if ex.skill >= len(ex.dmps):
            ex.phase = "done"
            return
        r = ex.skill
        tree = SkillTree(ex.relations, self.tree.skills, self.tree.anchors)
        dmp = ex.dmps[r]
        q = np.asarray(obs["tcp_quat"], dtype=float)
        if q @ dmp.demo_goal[3:] < 0:
            q = -q
        dmp.reset(np.asarray(obs["tcp_pos"], dtype=float), q)
        dmp.set_goal(tree.goal(r), dmp.demo_goal[3:])
        ex.phase, ex.skill_time, ex.armed = "move", 0.0, False
        ex.log.append((ex.time, r, "start"))
        self._move(ex, obs)

    def _move(self, ex: Execution, obs: Observation) -> None:
        """One step of the running skill: an HE skill watches for its contact (lines 10-14); a finished GO / GC
        skill starts its gripper action; otherwise the DMP advances and its pose is commanded."""
        r, p = ex.skill, self.params
        dmp, label = ex.dmps[r], self.tree.skills[r].label
        if label is Label.HE:
            self._retare(ex, obs)
            force = float(np.linalg.norm(ex.filtered[:3]))
            torque = float(np.linalg.norm(ex.filtered[3:]))
            above = force > ex.thresholds[r, 0] or torque > ex.thresholds[r, 1]
            if ex.armed and above:  # lines 10-14: stop, register the contact, re-parameterise the children
                contact = np.asarray(obs["tcp_pos"], dtype=float).copy()
                ex.relations.update(r, contact)
                ex.contacts[r] = contact
                ex.target_p = contact
                ex.log.append((ex.time, r, "contact"))
                self._next_skill(ex, obs)
                return
            ex.armed |= not above and ex.skill_time >= self.explore_after[r]
            if ex.skill_time > dmp.tau + p.explore_grace:
                ex.phase = "aborted"
                ex.target_p = np.asarray(obs["tcp_pos"], dtype=float).copy()
                ex.log.append((ex.time, r, "abort"))
                return
        elif ex.skill_time >= dmp.tau and (
            np.linalg.norm(obs["tcp_pos"] - dmp.goal_p) < p.goal_tolerance or ex.skill_time >= dmp.tau + p.settle_time
        ):
            command = {Label.GO: GRIPPER_OPEN, Label.GC: GRIPPER_CLOSED}.get(label)
            if command is None:
                self._next_skill(ex, obs)
                return
            ex.gripper, ex.phase, ex.skill_time = command, "gripper", 0.0
            ex.last_opening = float(obs["gripper"][0])
            return
        for _ in range(p.dmp_substeps):
            state = dmp.step(1.0 / (self.control_hz * p.dmp_substeps))
        ex.target_p, ex.target_q = state.p, state.q

    def _wait_gripper(self, ex: Execution, obs: Observation) -> None:
        """Hold the pose until the fingers have stopped (or the longest wait has passed)."""
        p = self.params
        opening = float(obs["gripper"][0])
        still = abs(opening - ex.last_opening) < p.finger_still
        ex.last_opening = opening
        if (still and ex.skill_time >= p.gripper_min_wait) or ex.skill_time >= p.gripper_max_wait:
            self._next_skill(ex, obs)

    def _next_skill(self, ex: Execution, obs: Observation) -> None:
        ex.log.append((ex.time, ex.skill, "end"))
        ex.skill += 1
        self._start_skill(ex, obs)

    # -- save / load -------------------------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Fitted state; ``policies.save`` takes finite arrays only, so the unused thresholds (``inf``, NaN) and
        the non-HE ``explore_after`` (NaN) are stored as 0 with the mask ``threshold_used``."""
        used = np.isfinite(self.thresholds)
        return {
            **nest("tree", self.tree.to_arrays()),
            "thresholds": np.where(used, self.thresholds, 0.0),
            "threshold_used": used,
            "explore_after": np.nan_to_num(self.explore_after, nan=0.0),
            "control_hz": np.asarray(self.control_hz),
            "params": self.params.to_array(),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> BoxPickPolicy:
        tree = SkillTree.from_arrays(unnest("tree", arrays))
        he = np.array([s.label is Label.HE for s in tree.skills])
        thresholds = np.where(arrays["threshold_used"], arrays["thresholds"], np.inf)
        thresholds[~he] = np.nan
        explore_after = np.where(he, arrays["explore_after"], np.nan)
        return cls(
            tree, thresholds, explore_after, float(arrays["control_hz"]), ExecutionParams.from_array(arrays["params"])
        )
