"""Skill relations, haptic exploration paths and per-skill motion encoding (seed 004 sec. IV).

From the skills identified by :mod:`policies.models.segmentation` (``I`` aligned demos each):

1. Relation learning (sec. IV.A): the dimension-wise relation distance of two skills is the variance over
   demos of the difference of their key-points (eq. 1), of a skill to the origin the variance of its own
   key-points (eq. 2), combined by an RMS over the 3 axes (eq. 3, :func:`relation_distances`). Each skill's
   parent is the skill up to itself (causal) of least distance, itself meaning the root (eq. 4,
   :func:`choose_parents`). Algorithm 2 (:func:`build_relation_tree`) turns that into a tree of goal
   translations (:class:`RelationTree`) and re-expresses each child's data with its parent's key-point fixed
   at its mean.
2. Exploration path (sec. IV.B.a, :func:`exploration_path`): the principal eigenvector of the covariance of
   an HE skill's contact key-points, its sign chosen against the mean of the per-demo largest contact forces;
   the HE motion (:func:`exploration_motion`) is the approach path AP followed by the extended exploration
   path EEP through the key-point mean.
3. Motion encoding (sec. IV.B.b, eqs. 5-6, :func:`gmr_trajectory`): a GMM over ``[t, position, quaternion]``
   of all demos (:func:`policies.models.gmr.fit_gmm`, EM with the number of components chosen by BIC), GMR
   conditioned on time, quaternions re-normalised; then a Cartesian DMP (:class:`policies.models.dmp.CartesianDMP`)
   fitted to that single generalised trajectory.

:func:`fit_skill_tree` runs all three; :class:`SkillTree` is the fitted result, with the execution-time goal
look-up and the contact update of Algorithm 3 (sec. IV.C) that a per-task policy needs.

Choices where seed 004 is ambiguous or wrong:

* ``Var`` in eqs. 1-2 is the population variance (``ddof = 0``); only the ordering of distances matters.
  Eq. 4 ties are broken in favour of the root, then of the earliest skill.
* Algorithm 2 transforms the child data with its parent's key-points; when the parent is itself a child, it
  is ambiguous whether those key-points are the parent's original or already transformed ones. We use the
  *original* ones: each child is then expressed relative to where its parent actually ended in every demo,
  which is what the child's execution-time goal (parent's actual goal + translation) assumes, and the
  result does not depend on the order the relations are visited in. The translation of line 5,
  ``mean(K_c - K_p)``, is the same either way.
* Alg. 3 line 4 sets an HE skill's goal to ``get_trafo(O, p) + R_out(end) - R_out(1)``: that assumes the
  motion starts at the parent's goal, and for a root HE skill gives a displacement rather than a point. We
  use ``goal(p) + R_out(end) - mu_p`` with ``mu_p`` the parent's mean key-point, the point the child data were
  re-anchored at by Alg. 2 (``goal(root) = 0`` and ``mu_root = 0``).
* The exploration end points are ``mu_HE -/+ k_e a e_HE`` with ``a = max_i |(K_i - mu_HE) . e_HE|`` the
  largest demonstrated contact offset along the axis. The paper prints ``mu_HE -/+ k_e e_HE`` with a unit
  ``e_HE`` (``k_e`` in m), but also derives "the length of an exploration path ... from the exposed
  variance" (sec. III.A) and wants the path to start "outside of the demonstrated contact points" (sec.
  VI). Scaling by ``a`` makes ``k_e`` dimensionless and ``k_e > 1`` guarantees both; a standard deviation
  would not (with many evenly spread demos ``mu -/+ sigma`` lies inside the demonstrated range).
* The AP is cut at one index common to all (aligned) demos: the first at which any demo comes within
  ``approach_radius`` of the exploration start point, else the index of the closest approach. The EEP is
  sampled at ``exploration_speed``; the paper gives no sampling.
* The HE key-point is the position at the first in-contact sample (see
  :attr:`policies.models.segmentation.Skill.keypoints`).

Conventions: positions in m, unit quaternions w-first, forces in N (exerted on the tool), base frame; time in
s on the aligned demos' time base.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from policies.models.dmp import CartesianDMP
from policies.models.gmr import fit_gmm
from policies.models.segmentation import Label, Skill
from policies.models.serialization import nest, register, unnest

ROOT = -1


def relation_distances(keypoints: np.ndarray) -> np.ndarray:
    """Relation distance matrix ``V`` (R, R), m, of key-points (R, I, 3): R skills, I demos (eqs. 1-3).

    ``V[m, n]`` (m != n) is the RMS over axes of the variance over demos of ``K_m - K_n`` (eq. 1);
    ``V[m, m]`` that of ``K_m`` itself, the distance to the origin (eq. 2).
    """
    K = _check_keypoints(keypoints)
    v = (K[:, None] - K[None, :]).var(axis=2)  # (R, R, 3), eq. 1
    diagonal = np.arange(len(K))
    v[diagonal, diagonal] = K.var(axis=1)  # eq. 2
    return np.sqrt(v.mean(axis=2))  # eq. 3


def choose_parents(distances: np.ndarray) -> np.ndarray:
    """Eq. 4: each skill's parent ``argmin_{k <= m} V[m, k]``, (R,) ints, :data:`ROOT` where ``k = m``.

    Ties go to the root, then to the earliest skill.
    """
    V = np.asarray(distances, dtype=float)
    if V.ndim != 2 or V.shape[0] != V.shape[1] or not np.isfinite(V).all():
        raise ValueError(f"distances must be a finite square matrix, got shape {V.shape}")
    parents = np.empty(len(V), dtype=int)
    for m in range(len(V)):
        k = int(np.argmin(V[m, : m + 1]))
        parents[m] = ROOT if V[m, m] <= V[m, k] else k
    return parents


@register("skill_relation_tree")
class RelationTree:
    """The relation tree of Fig. 3 / Algorithm 2: each skill's goal as a translation from its parent's.

    Attributes:
        parents: (R,) int, the parent of each skill (:data:`ROOT` or an earlier skill).
        translations: (R, 3) m, ``t_p^c`` from the parent's goal to the skill's goal (from the origin for
            root children), updated online by :meth:`update`.
    """

    def __init__(self, parents: np.ndarray, translations: np.ndarray) -> None:
        self.parents = _check_parents(parents)
        self.translations = np.array(translations, dtype=float)
        if self.translations.shape != (len(self.parents), 3) or not np.isfinite(self.translations).all():
            raise ValueError(f"translations must be finite ({len(self.parents)}, 3), got {self.translations.shape}")

    def children(self, r: int) -> list[int]:
        """The skills whose parent is ``r`` (:data:`ROOT` for the skills attached to the origin)."""
        return np.flatnonzero(self.parents == r).tolist()

    def goal(self, r: int) -> np.ndarray:
        """``get_trafo(O, r)``: the goal point (3,) of skill ``r``, m; ``(0, 0, 0)`` for :data:`ROOT`."""
        point = np.zeros(3)
        while r != ROOT:
            point += self.translations[r]
            r = int(self.parents[r])
        return point

    def update(self, r: int, contact: np.ndarray) -> None:
        """Alg. 3 lines 12-13: after skill ``r`` reached ``contact`` (3,), m, its goal becomes that point, and
        every descendant's goal moves with it."""
        contact = np.asarray(contact, dtype=float)
        if contact.shape != (3,) or not np.isfinite(contact).all():
            raise ValueError(f"contact must be a finite (3,) point, got {contact.shape}")
        self.translations[r] = contact - self.goal(int(self.parents[r]))

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"parents": self.parents, "translations": self.translations}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> RelationTree:
        return cls(arrays["parents"], arrays["translations"])


def build_relation_tree(keypoints: np.ndarray, parents: np.ndarray) -> tuple[RelationTree, np.ndarray]:
    """Algorithm 2: the relation tree and the per-demo shifts (R, I, 3), m, that re-anchor each child.

    For a child ``c`` of ``p``: ``shift_c = mu_p - K_p`` (line 2, original parent key-points, see the module
    docstring) is added to the child's key-points and data (lines 3-4), and ``t_p^c = mean(K_c - K_p)``
    (line 5). Root children get no shift and ``t = mean(K_c)``.
    """
    K = _check_keypoints(keypoints)
    parents = _check_parents(parents)
    if len(parents) != len(K):
        raise ValueError(f"{len(parents)} parents for {len(K)} skills")
    means = K.mean(axis=1)
    shifts = np.zeros_like(K)
    translations = means.copy()
    for c, p in enumerate(parents):
        if p != ROOT:
            shifts[c] = means[p] - K[p]
            translations[c] = means[c] - means[p]
    return RelationTree(parents, translations), shifts


@dataclass(frozen=True)
class ExplorationPath:
    """The linear extended exploration path (EEP) of an HE skill, seed 004 sec. IV.B.a; all (3,), m.

    Attributes:
        start: ``x_sp``; end: ``x_ep``; direction: unit main exploration vector ``e_HE`` (start -> end).
    """

    start: np.ndarray
    end: np.ndarray
    direction: np.ndarray


def exploration_path(keypoints: np.ndarray, max_forces: np.ndarray, extent: float = 1.5) -> ExplorationPath:
    """The EEP from an HE skill's contact key-points (I, 3), m, and per-demo largest contact forces (I, 3), N.

    ``e_HE`` is the principal eigenvector of ``Cov(K)`` (``ddof = 1``), inverted when ``mean(F) . e_HE > 0``:
    the environment pushes back against the motion. The path runs ``mu -/+ extent a e_HE``, ``a`` the largest
    contact offset from ``mu`` along ``e_HE`` (module docstring): ``extent > 1`` starts it before the first
    demonstrated contact.
    """
    K = np.asarray(keypoints, dtype=float)
    F = np.asarray(max_forces, dtype=float)
    if K.ndim != 2 or K.shape[1] != 3 or len(K) < 2 or F.shape != K.shape:
        raise ValueError(f"need keypoints (I >= 2, 3) and max_forces of the same shape, got {K.shape}, {F.shape}")
    if not (np.isfinite(K).all() and np.isfinite(F).all() and extent > 0):
        raise ValueError("keypoints and max_forces must be finite and extent > 0")
    direction = np.linalg.eigh(np.cov(K.T))[1][:, -1]
    mean_force = F.mean(axis=0)
    alignment = float(mean_force @ direction)
    if abs(alignment) <= 1e-9 * max(np.linalg.norm(mean_force), 1e-300):
        raise ValueError("the mean contact force is orthogonal to the key-point spread: no exploration sign")
    if alignment > 0:
        direction = -direction
    mu = K.mean(axis=0)
    half = extent * np.abs((K - mu) @ direction).max() * direction
    return ExplorationPath(start=mu - half, end=mu + half, direction=direction)


def exploration_motion(
    position: np.ndarray,
    orientation: np.ndarray,
    contact: int,
    path: ExplorationPath,
    rate_hz: float,
    approach_radius: float,
    exploration_speed: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The HE motion data ``R_HE = [R_AP, R_EEP]`` of every demo (sec. IV.B.a).

    Args:
        position: (I, n, 3) aligned (and re-anchored) HE skill positions, m.
        orientation: (I, n, 4) unit quaternions w-first.
        contact: index of the first in-contact sample.
        path: the skill's :func:`exploration_path`.
        rate_hz: sampling rate, Hz; approach_radius: m; exploration_speed: m/s (module docstring).

    Returns:
        positions (I, m, 3) and orientations (I, m, 4): the AP samples up to the common cut index, then the
        EEP from ``x_sp`` to ``x_ep`` at ``exploration_speed``, at the average contact orientation (Markley).
    """
    position, orientation = np.asarray(position, dtype=float), np.asarray(orientation, dtype=float)
    if position.ndim != 3 or position.shape[2] != 3 or orientation.shape != (*position.shape[:2], 4):
        raise ValueError(
            f"need position (I, n, 3) and orientation (I, n, 4), got {position.shape}, {orientation.shape}"
        )
    if not (approach_radius > 0 and exploration_speed > 0 and rate_hz > 0):
        raise ValueError("approach_radius, exploration_speed and rate_hz must be > 0")
    if not 0 <= contact < position.shape[1]:
        raise ValueError(f"contact index {contact} outside the {position.shape[1]} samples")
    distance = np.linalg.norm(position[:, : contact + 1] - path.start, axis=2).min(axis=0)  # over demos
    inside = np.flatnonzero(distance < approach_radius)
    cut = int(inside[0]) if inside.size else int(np.argmin(distance))
    n_eep = max(2, int(np.ceil(np.linalg.norm(path.end - path.start) / exploration_speed * rate_hz)) + 1)
    eep = np.linspace(path.start, path.end, n_eep)
    q_contact = Rotation.from_quat(orientation[:, contact], scalar_first=True).mean().as_quat(scalar_first=True)
    if q_contact @ orientation[:, cut].mean(axis=0) < 0:
        q_contact = -q_contact  # stay in the hemisphere of the data
    n_demos = len(position)
    positions = np.concatenate([position[:, : cut + 1], np.broadcast_to(eep, (n_demos, *eep.shape))], axis=1)
    orientations = np.concatenate([orientation[:, : cut + 1], np.broadcast_to(q_contact, (n_demos, n_eep, 4))], axis=1)
    return positions, orientations


def gmr_trajectory(
    position: np.ndarray, orientation: np.ndarray, rate_hz: float, k_range: Sequence[int] = range(1, 9)
) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. 5-6: a GMM over ``[t, p, q]`` of all demos, then GMR on ``t``: positions (n, 3), m, and unit
    quaternions (n, 4), w-first.

    Args:
        position: (I, n, 3) m; orientation: (I, n, 4) unit quaternions w-first, sign-consistent across demos.
        rate_hz: Hz, the time vector is ``t = arange(n) / rate_hz``, s.
        k_range: candidate numbers of components, chosen by BIC (:func:`policies.models.gmr.fit_gmm`).
    """
    position, orientation = np.asarray(position, dtype=float), np.asarray(orientation, dtype=float)
    if position.ndim != 3 or position.shape[2] != 3 or orientation.shape != (*position.shape[:2], 4):
        raise ValueError(
            f"need position (I, n, 3) and orientation (I, n, 4), got {position.shape}, {orientation.shape}"
        )
    n_demos, n = position.shape[:2]
    t = np.arange(n) / rate_hz
    data = np.concatenate([np.broadcast_to(t[:, None], (n_demos, n, 1)), position, orientation], axis=2)
    model = fit_gmm(data.reshape(-1, 8), k_range)  # eq. 5
    mean, _ = model.condition(t[:, None], [0], range(1, 8))  # eq. 6
    return mean[:, :3], mean[:, 3:] / np.linalg.norm(mean[:, 3:], axis=1, keepdims=True)


@dataclass(frozen=True)
class SkillLearningParams:
    """Parameters of :func:`fit_skill_tree`.

    Attributes:
        extent: ``k_e``, half-length of the EEP in units of the largest contact offset from the mean.
        approach_radius: m, AP cut distance to ``x_sp``; exploration_speed: m/s, EEP sampling.
        k_range: GMM component counts tried (BIC); n_basis: DMP basis functions.
    """

    extent: float = 1.5
    approach_radius: float = 0.02
    exploration_speed: float = 0.02
    k_range: tuple[int, ...] = tuple(range(1, 9))
    n_basis: int = 30


@dataclass
class LearnedSkill:
    """One skill of a :class:`SkillTree`: its label, its DMP and, for HE skills, its exploration path."""

    label: Label
    dmp: CartesianDMP
    exploration: ExplorationPath | None = None


@register("skill_tree")
class SkillTree:
    """The fitted skills of one task with their relation tree (seed 004 sec. IV).

    Attributes:
        relations: the :class:`RelationTree`.
        skills: one :class:`LearnedSkill` per tree node, in demonstrated order.
        anchors: (R, 3) m, the point each skill's data were re-anchored at: its parent's mean key-point
            (``0`` for root children).
    """

    def __init__(self, relations: RelationTree, skills: Sequence[LearnedSkill], anchors: np.ndarray) -> None:
        self.relations, self.skills = relations, list(skills)
        self.anchors = np.asarray(anchors, dtype=float)
        if len(self.skills) != len(relations.parents) or self.anchors.shape != (len(self.skills), 3):
            raise ValueError("relations, skills and anchors must describe the same number of skills")

    def goal(self, r: int) -> np.ndarray:
        """Alg. 3 lines 2-7: the goal point (3,), m, of skill ``r`` under the current contact updates.

        HE: the parent's goal plus the learned exploration end relative to the anchor (module docstring);
        otherwise ``get_trafo(O, r)``.
        """
        if self.skills[r].label is Label.HE:
            parent = int(self.relations.parents[r])
            return self.relations.goal(parent) + self.skills[r].dmp.demo_goal[:3] - self.anchors[r]
        return self.relations.goal(r)

    def register_contact(self, r: int, contact: np.ndarray) -> None:
        """Alg. 3 lines 10-14: HE skill ``r`` stopped on a contact at ``contact`` (3,), m."""
        if self.skills[r].label is not Label.HE:
            raise ValueError(f"skill {r} is {self.skills[r].label.value}, not HE")
        self.relations.update(r, contact)

    def to_arrays(self) -> dict[str, np.ndarray]:
        arrays = {**nest("relations", self.relations.to_arrays()), "anchors": self.anchors}
        arrays["labels"] = np.array([s.label.value for s in self.skills])
        for r, skill in enumerate(self.skills):
            arrays.update(nest(f"dmp{r}", skill.dmp.to_arrays()))
            if skill.exploration is not None:
                e = skill.exploration
                arrays[f"exploration{r}"] = np.stack([e.start, e.end, e.direction])
        return arrays

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> SkillTree:
        skills = []
        for r, label in enumerate(arrays["labels"].tolist()):
            e = arrays.get(f"exploration{r}")
            exploration = None if e is None else ExplorationPath(e[0], e[1], e[2])
            skills.append(LearnedSkill(Label(label), CartesianDMP.from_arrays(unnest(f"dmp{r}", arrays)), exploration))
        return cls(RelationTree.from_arrays(unnest("relations", arrays)), skills, arrays["anchors"])


def fit_skill_tree(skills: Sequence[Skill], params: SkillLearningParams | None = None) -> SkillTree:
    """Learn relations, exploration paths and one DMP per skill from segmented demos (seed 004 sec. IV)."""
    params = SkillLearningParams() if params is None else params
    if not skills:
        raise ValueError("no skills to learn")
    keypoints = np.stack([s.keypoints for s in skills])
    relations, shifts = build_relation_tree(keypoints, choose_parents(relation_distances(keypoints)))
    means = keypoints.mean(axis=1)
    anchors = np.array([np.zeros(3) if p == ROOT else means[p] for p in relations.parents])
    learned = []
    for skill, shift in zip(skills, shifts, strict=True):
        position, orientation, exploration = skill.position + shift[:, None, :], skill.orientation, None
        if skill.label is Label.HE:
            exploration = exploration_path(skill.keypoints + shift, skill.max_contact_forces, params.extent)
            position, orientation = exploration_motion(
                position,
                orientation,
                skill.contact,
                exploration,
                skill.rate_hz,
                params.approach_radius,
                params.exploration_speed,
            )
        p, q = gmr_trajectory(position, orientation, skill.rate_hz, params.k_range)
        dmp = CartesianDMP.fit(p, q, dt=1.0 / skill.rate_hz, n_basis=params.n_basis)
        learned.append(LearnedSkill(skill.label, dmp, exploration))
    return SkillTree(relations, learned, anchors)


def _check_keypoints(keypoints: np.ndarray) -> np.ndarray:
    K = np.asarray(keypoints, dtype=float)
    if K.ndim != 3 or K.shape[2] != 3 or K.shape[1] < 2 or not np.isfinite(K).all():
        raise ValueError(f"keypoints must be finite (R, I >= 2, 3), got shape {K.shape}")
    return K


def _check_parents(parents: np.ndarray) -> np.ndarray:
    parents = np.asarray(parents)
    if parents.ndim != 1 or not np.issubdtype(parents.dtype, np.integer):
        raise ValueError(f"parents must be a 1-d int array, got {parents.dtype} {parents.shape}")
    for m, p in enumerate(parents.tolist()):
        if not (p == ROOT or 0 <= p < m):
            raise ValueError(f"skill {m} has parent {p}: must be ROOT ({ROOT}) or an earlier skill")
    return parents.astype(int)
