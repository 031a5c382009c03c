"""Seed 004 sec. IV: relation distances, the box example's relation tree (Fig. 3), exploration paths, and
GMM/GMR + DMP per skill, on synthetic key-points and skills with known answers."""

import numpy as np
import pytest

from policies.models.segmentation import Label, Skill
from policies.models.serialization import load, save
from policies.models.skill_tree import (
    ROOT,
    ExplorationPath,
    RelationTree,
    SkillLearningParams,
    SkillTree,
    build_relation_tree,
    choose_parents,
    exploration_motion,
    exploration_path,
    fit_skill_tree,
    gmr_trajectory,
    relation_distances,
)

Q_DOWN = np.array([0.0, 1.0, 0.0, 0.0])
PLACE = np.array([0.3, 0.4, 0.1])
FIG3_PARENTS = [ROOT, 0, 1, ROOT, 3]  # HE0 <- root, HE1 <- HE0, GC2 <- HE1, GO3 <- root, MF4 <- GO3


def _box_keypoints(rng: np.random.Generator) -> np.ndarray:
    """Key-points (5 skills, 2 demos, 3) of the box experiment of seed 004 sec. V: demo A touches a stack of
    two boxes at x = 0.6 m, demo B a single box at x = 0.5 m; side touch (HE0), top touch (HE1), grasp below
    the top (GC2), place at a fixed point (GO3), retreat above it (MF4). Noise ~1 mm."""
    boxes = [(0.6, 0.20), (0.5, 0.10)]  # (x, top height) per demo, m
    K = np.empty((5, 2, 3))
    for i, (x, top) in enumerate(boxes):
        K[0, i] = [x - 0.05, 0.0, 0.05]
        K[1, i] = [x, 0.0, top]
        K[2, i] = K[1, i] + [0.0, 0.0, -0.03]
        K[3, i] = PLACE
    K[:4] += 1e-3 * rng.standard_normal((4, 2, 3))
    K[2] = K[1] + [0.0, 0.0, -0.03] + 2e-4 * rng.standard_normal((2, 3))  # the grasp follows the touched top
    K[4] = K[3] + [0.0, 0.0, 0.15] + 2e-4 * rng.standard_normal((2, 3))  # the retreat follows the place point
    return K


@pytest.mark.parametrize("seed", range(5))
def test_box_example_gives_the_fig3_tree(seed):
    K = _box_keypoints(np.random.default_rng(seed))
    parents = choose_parents(relation_distances(K))
    np.testing.assert_array_equal(parents, FIG3_PARENTS)
    tree, shifts = build_relation_tree(K, parents)
    assert tree.children(ROOT) == [0, 3] and tree.children(0) == [1] and tree.children(3) == [4]
    for r in range(5):  # learned goals are the mean key-points
        np.testing.assert_allclose(tree.goal(r), K[r].mean(axis=0), atol=1e-12)
    # Alg. 2: HE1 re-anchored at HE0's mean spreads only vertically (stack height), no longer along x.
    spread = (K[1] + shifts[1]).std(axis=0)
    assert spread[2] > 0.04 and spread[0] < 5e-3
    # Alg. 3: a new side contact moves HE1 and GC2 with it, not the place and retreat.
    before = [tree.goal(r) for r in range(5)]
    contact = K[0].mean(axis=0) + [0.07, 0.0, 0.0]
    tree.update(0, contact)
    np.testing.assert_allclose(tree.goal(0), contact)
    for r, moved in [(1, True), (2, True), (3, False), (4, False)]:
        np.testing.assert_allclose(tree.goal(r) - before[r], [0.07, 0, 0] if moved else 0.0, atol=1e-12)


def test_relation_distances_eqs_1_to_3_and_eq4_ties():
    K = np.array([[[0.0, 0, 0], [2.0, 0, 0]], [[1.0, 0, 0], [3.0, 4.0, 0]]])  # 2 skills, 2 demos
    V = relation_distances(K)
    # Var over demos (ddof 0): skill 0 x: 1; skill 1 x: 1, y: 4; difference (1-0): x 0, y 4.
    np.testing.assert_allclose(V, np.sqrt([[1 / 3, 4 / 3], [4 / 3, 5 / 3]]))
    np.testing.assert_array_equal(choose_parents(V), [ROOT, 0])
    np.testing.assert_array_equal(choose_parents(np.ones((3, 3))), [ROOT, ROOT, ROOT])  # ties: root
    with pytest.raises(ValueError, match="parent"):
        RelationTree(np.array([ROOT, 2, 0]), np.zeros((3, 3)))  # non-causal parent
    with pytest.raises(ValueError, match="keypoints"):
        relation_distances(np.zeros((3, 1, 3)))  # one demo: no variance


@pytest.mark.parametrize("n_demos", [2, 5])
def test_exploration_direction_of_collinear_contacts(n_demos):
    rng = np.random.default_rng(n_demos)
    d = np.array([2.0, -1.0, 0.5]) / np.linalg.norm([2.0, -1.0, 0.5])  # the demonstrated search direction
    mu = np.array([0.5, 0.1, 0.2])
    s = np.linspace(-0.04, 0.04, n_demos)  # contacts along d, m
    K = mu + s[:, None] * d
    forces = -6.0 * d + 0.5 * rng.standard_normal((n_demos, 3))  # the object pushes back against the motion
    path = exploration_path(K, forces, extent=1.5)
    np.testing.assert_allclose(path.direction, d, atol=1e-9)
    np.testing.assert_allclose(path.start, mu - 1.5 * 0.04 * d, atol=1e-9)  # before the first contact
    np.testing.assert_allclose(path.end, mu + 1.5 * 0.04 * d, atol=1e-9)
    np.testing.assert_allclose(exploration_path(K, -forces).direction, -d, atol=1e-9)  # sign from the force
    with pytest.raises(ValueError, match="orthogonal"):
        exploration_path(K, np.tile(np.cross(d, [0.0, 0.0, 1.0]), (n_demos, 1)))


def test_exploration_motion_cuts_the_approach_and_appends_the_eep():
    n, rate = 50, 20.0
    x = np.stack([np.linspace(0.0, 0.45, n), np.linspace(0.0, 0.55, n)])  # 2 demos along +x, contact at the end
    position = np.stack([x, np.zeros_like(x), np.full_like(x, 0.05)], axis=2)
    yaw = np.array([0.2, -0.2])  # contact orientations: +-0.2 rad about z, mean: none
    q = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)
    orientation = np.broadcast_to(q[:, None], (2, n, 4))
    path = ExplorationPath(np.array([0.4, 0, 0.05]), np.array([0.6, 0, 0.05]), np.array([1.0, 0, 0]))
    p, o = exploration_motion(position, orientation, n - 1, path, rate, approach_radius=0.01, exploration_speed=0.05)
    cut = int(np.flatnonzero(np.abs(x[1] - 0.4) < 0.01)[0])  # demo 2 (faster) gets there first
    n_eep = int(np.ceil(0.2 / 0.05 * rate)) + 1
    assert p.shape == (2, cut + 1 + n_eep, 3) and o.shape == (2, cut + 1 + n_eep, 4)
    np.testing.assert_allclose(p[:, : cut + 1], position[:, : cut + 1])
    np.testing.assert_allclose(p[:, cut + 1], np.tile(path.start, (2, 1)))
    np.testing.assert_allclose(p[:, -1], np.tile(path.end, (2, 1)))
    np.testing.assert_allclose(np.diff(p[0, cut + 1 :, 0]), 0.05 / rate)  # sampled at the exploration speed
    np.testing.assert_allclose(o[:, -1], np.tile([1.0, 0, 0, 0], (2, 1)), atol=1e-12)  # Markley mean


def test_gmr_trajectory_recovers_the_mean_demo():
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 60)[:, None]
    base = np.hstack([0.3 * t, 0.03 * np.sin(np.pi * t), 0.2 - 0.1 * t**2])
    offsets = np.array([[0.02, 0, 0], [-0.02, 0, 0], [0, 0.02, 0], [0, -0.02, 0]])  # zero mean, 2 cm
    demos = base + offsets[:, None] + 1e-3 * rng.standard_normal((4, 60, 3))
    angle = 0.3 * t[:, 0]  # rotation about z by 0.3 rad over the motion
    q = np.stack([np.cos(angle / 2), 0 * angle, 0 * angle, np.sin(angle / 2)], axis=1)
    p, q_out = gmr_trajectory(demos, np.broadcast_to(q, (4, 60, 4)), 60.0, range(1, 6))
    assert np.abs(p - base).max() < 3e-3  # the mean, not any one demo (2 cm away)
    np.testing.assert_allclose(np.linalg.norm(q_out, axis=1), 1.0, atol=1e-12)
    assert np.abs(np.abs(np.sum(q_out * q, axis=1)) - 1).max() < 1e-3


def _segment(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def _box_skills(rng: np.random.Generator) -> list[Skill]:
    """Aligned skills (2 demos, 40 samples each) ending at the box key-points; HE skills touch in their last
    10 samples with the object's reaction force (side: -x, top: +z)."""
    K = _box_keypoints(rng)
    starts = np.concatenate([np.tile([[0.0, 0.0, 0.3]], (1, 2, 1)), K[:-1]])
    reactions = {0: [-8.0, 0, 0], 1: [0, 0, 6.0]}
    skills = []
    for r, label in enumerate([Label.HE, Label.HE, Label.GC, Label.GO, Label.MF]):
        position = np.stack([_segment(starts[r, i], K[r, i], 30) for i in range(2)])
        wrench = np.zeros((2, 40, 6))
        contact = None
        if label is Label.HE:  # 10 more samples pressed at the contact point
            contact = 30
            position = np.concatenate([position, np.repeat(position[:, -1:], 10, axis=1)], axis=1)
            wrench[:, 30:, :3] = reactions[r]
        else:
            position = np.concatenate([position, np.repeat(position[:, -1:], 10, axis=1)], axis=1)
        orientation = np.broadcast_to(Q_DOWN, (2, 40, 4))
        skills.append(Skill(label, position, orientation, wrench, contact, rate_hz=20.0))
    return skills


def test_fit_skill_tree_learns_fig3_explores_and_round_trips(tmp_path):
    skills = _box_skills(np.random.default_rng(7))
    params = SkillLearningParams(k_range=(1, 2, 3), approach_radius=0.03, n_basis=15)
    model = fit_skill_tree(skills, params)
    np.testing.assert_array_equal(model.relations.parents, FIG3_PARENTS)
    he0, he1 = model.skills[0].exploration, model.skills[1].exploration
    assert he0.direction[0] > 0.99  # side touch: explore along +x
    assert he1.direction[2] < -0.99  # top touch, relative to the side contact: explore downwards
    assert all(s.exploration is None for s in model.skills[2:])
    # HE goals: the exploration end, relative to the parent (root for HE0), i.e. past the contacts.
    np.testing.assert_allclose(model.goal(0), he0.end, atol=5e-3)
    np.testing.assert_allclose(model.goal(3), skills[3].keypoints.mean(axis=0), atol=1e-12)
    # Online: HE1 finds the top 4 cm lower than on average: the grasp follows, the place does not.
    grasp, place = model.goal(2), model.goal(3)
    model.register_contact(1, model.relations.goal(1) + [0.0, 0.0, -0.04])
    np.testing.assert_allclose(model.goal(2) - grasp, [0.0, 0.0, -0.04], atol=1e-12)
    np.testing.assert_allclose(model.goal(3), place)
    with pytest.raises(ValueError, match="not HE"):
        model.register_contact(2, grasp)
    loaded = load(save(model, tmp_path / "tree"))
    assert isinstance(loaded, SkillTree) and [s.label for s in loaded.skills] == [s.label for s in model.skills]
    for r in range(5):
        np.testing.assert_allclose(loaded.goal(r), model.goal(r))
        a, b = model.skills[r].dmp, loaded.skills[r].dmp
        a.reset(), b.reset()
        np.testing.assert_allclose(a.rollout(0.05, 20).p, b.rollout(0.05, 20).p)
    np.testing.assert_allclose(loaded.skills[1].exploration.start, he1.start)
