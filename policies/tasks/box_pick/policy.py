"""Adaptive task execution of seed 004 (sec. IV.C, Algorithm 3): the learned skill tree run on BoxPick-v0.

:class:`BoxPickPolicy` runs the skills of a fitted :class:`policies.models.skill_tree.SkillTree` in their
demonstrated order, each as its DMP from the robot's current pose (``x_s = get_robot_pos()``, Alg. 3 line 8) to
the goal the relation tree gives under the contacts found so far (lines 2-7):

* HE skills follow their DMP (approach path, then the extended exploration path) until the sensed force or torque
  norm crosses its learned threshold (:attr:`BoxPickPolicy.thresholds`, :func:`policies.tasks.box_pick.fit.
  contact_thresholds`): the motion stops where the TCP is, and that contact point updates the skill's translation
  in the tree (lines 10-14), moving the goals of all its descendants (HE1 relative to HE0, GC2 relative to HE1).
* GO / GC skills run their DMP to the goal, then release / close the gripper (the env's trailing action dimension,
  seed 004's pedal) and wait until the fingers stop moving (the ``gripper`` observation); MF skills just move.

The commanded pose goes to the env's ``impedance`` mode with constant stiffness (seed 004 sec. V: "Cartesian
impedance control with constant stiffness"). Only ``tcp_pos``, ``tcp_quat``, ``wrench_world`` and ``gripper`` are
read: the arrangement and the box poses are never seen.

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
        phase: ``"start"``, ``"move"``, ``"gripper"`` (waiting for the fingers), ``"done"`` or ``"aborted"``.
        time: s since the episode start; skill_time: s since the running skill (or gripper wait) started.
        armed: whether the running HE skill may register a contact (on its exploration path, below the thresholds
            once; module docstring).
        gripper: the gripper command (+1 open, -1 closed); last_opening: m, the finger opening at the previous step
            of a gripper wait.
        target_p (3,), target_q (4,): the commanded TCP pose.
        log: ``(time s, skill index, event)`` with events ``"start"``, ``"contact"``, ``"end"``, ``"abort"``.
        contacts: skill index -> contact point (3,), m, base frame.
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


@register("box_pick_skill_tree")
class BoxPickPolicy:
    """Seed 004's adaptive execution (Alg. 3) of a learned skill tree on BoxPick-v0 (module docstring).

    Attributes:
        tree: the fitted skills and relations (never modified: each episode works on copies).
        thresholds: (R, 2) per skill the contact thresholds on the force norm (N) and the torque norm (N m) of
            ``wrench_world`` (``inf``: that modality is not used); NaN for non-HE skills.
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
            self._start_skill(ex, observation)
        elif ex.phase == "move":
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
            force = float(np.linalg.norm(obs["wrench_world"][:3]))
            torque = float(np.linalg.norm(obs["wrench_world"][3:]))
            above = force > self.thresholds[r, 0] or torque > self.thresholds[r, 1]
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
