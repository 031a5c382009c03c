"""Seed 004's figures as PNG files and text: the relation tree (Fig. 3) beside the relation distance matrix (Fig. 8
left), the learned exploration paths with their contact key points (Fig. 7) and one execution's position and force
with the skill boundaries (Fig. 9). Positions in mm, forces in N, base frame."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from policies.experiments import save_figure
from policies.models.segmentation import Label
from policies.models.skill_tree import ROOT, SkillTree
from policies.tasks.box_pick.fit import Learned


def skill_names(tree: SkillTree) -> list[str]:
    """``HE0``, ``HE1``, ``GC2``, ...: label and demonstrated order, as seed 004 names its skills."""
    return [f"{s.label.value}{r}" for r, s in enumerate(tree.skills)]


def format_tree(tree: SkillTree) -> str:
    """The relation tree as indented text, each node with its goal translation from the parent (mm)."""
    names = skill_names(tree)
    lines = ["root (origin O)"]

    def visit(parent: int, indent: str) -> None:
        children = tree.relations.children(parent)
        for k, c in enumerate(children):
            last = k == len(children) - 1
            t = tree.relations.translations[c] * 1e3
            branch = "└── " if last else "├── "
            lines.append(f"{indent}{branch}{names[c]}  t = ({t[0]:+.1f}, {t[1]:+.1f}, {t[2]:+.1f}) mm")
            visit(c, indent + ("    " if last else "│   "))

    visit(ROOT, "")
    return "\n".join(lines)


def relation_tree(learned: Learned, path: Path) -> str:
    """Fig. 3 (the tree, arrows from parent to child goal, labelled with the translation) and Fig. 8 left (``V``
    with each skill's chosen relation boxed in red)."""
    tree, V = learned.tree, learned.distances
    names = skill_names(tree)
    parents = tree.relations.parents
    depth = [0] * len(names)
    for r, p in enumerate(parents):
        depth[r] = 1 if p == ROOT else depth[p] + 1
    fig, (ax, axv) = plt.subplots(1, 2, figsize=(11, 4.5))
    columns: dict[int, int] = {}
    xy = {ROOT: (0.0, 0.0)}
    for r in range(len(names)):
        xy[r] = (float(columns.get(depth[r], 0)), -float(depth[r]))
        columns[depth[r]] = columns.get(depth[r], 0) + 1
    for r, p in enumerate(parents):
        (x0, y0), (x1, y1) = xy[int(p)], xy[r]
        ax.annotate("", (x1, y1 + 0.12), (x0, y0 - 0.12), arrowprops={"arrowstyle": "->", "lw": 1.5})
        t = tree.relations.translations[r] * 1e3
        ax.text((x0 + x1) / 2 + 0.05, (y0 + y1) / 2, f"({t[0]:.0f}, {t[1]:.0f}, {t[2]:.0f}) mm", fontsize=8)
    for node, (x, y) in xy.items():
        label = "root" if node == ROOT else names[node]
        ax.text(x, y, label, ha="center", va="center", bbox={"boxstyle": "round", "fc": "w"}, fontsize=11)
    ax.set_xlim(-0.6, max(columns.values()) + 0.6)
    ax.set_ylim(-max(depth) - 0.5, 0.5)
    ax.axis("off")
    ax.set_title("relation tree (seed 004 Fig. 3)")
    im = axv.imshow(V * 1e3, cmap="Blues")
    for r, p in enumerate(parents):
        c = r if p == ROOT else int(p)
        axv.add_patch(plt.Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, ec="red", lw=2))
    axv.set_xticks(range(len(names)), names)
    axv.set_yticks(range(len(names)), names)
    fig.colorbar(im, ax=axv, label="V (mm)")
    axv.set_title("relation distance V, eq. 3 (seed 004 Fig. 8 left)")
    return save_figure(fig, path)


def exploration_paths(learned: Learned, path: Path) -> str:
    """Fig. 7: per HE skill the demos' re-anchored positions (grey), key points (x), largest contact forces (arrows),
    the exploration path x_sp -> x_ep and the DMP's motion (green), in the base y-z plane (the boxes' x is fixed)."""
    tree = learned.tree
    names = skill_names(tree)
    he = [r for r, s in enumerate(tree.skills) if s.label is Label.HE]
    fig, axes = plt.subplots(1, len(he), figsize=(6 * len(he), 4.5), squeeze=False)
    for ax, r in zip(axes[0], he, strict=True):
        skill = learned.skills[r]
        parent = int(tree.relations.parents[r])
        shift = np.zeros((len(skill.keypoints), 3))  # Alg. 2 line 2: mu_p - K_p for a child skill
        if parent != ROOT:
            shift = tree.anchors[r] - learned.skills[parent].keypoints
        position, keys = skill.position + shift[:, None, :], skill.keypoints + shift
        for demo in position:
            ax.plot(demo[:, 1] * 1e3, demo[:, 2] * 1e3, ".", color="0.6", ms=2)
        ax.plot(keys[:, 1] * 1e3, keys[:, 2] * 1e3, "kx", ms=10, mew=2, label="contact key points")
        forces = skill.max_contact_forces
        scale = 20.0 / max(np.linalg.norm(forces, axis=1).max(), 1e-9)  # mm per N
        for k, f in zip(keys, forces, strict=True):
            ax.annotate(
                "",
                (k[1] * 1e3 + f[1] * scale, k[2] * 1e3 + f[2] * scale),
                (k[1] * 1e3, k[2] * 1e3),
                arrowprops={"arrowstyle": "->", "color": "k"},
            )
        e = tree.skills[r].exploration
        ax.plot(
            [e.start[1] * 1e3, e.end[1] * 1e3],
            [e.start[2] * 1e3, e.end[2] * 1e3],
            "b-",
            lw=3,
            alpha=0.4,
            label="exploration path x_sp -> x_ep",
        )
        dmp = tree.skills[r].dmp
        dmp.reset()
        motion = dmp.rollout(dmp.tau / 500, 500).p
        ax.plot(motion[:, 1] * 1e3, motion[:, 2] * 1e3, "g-", lw=1.5, label="learned motion (GMR -> DMP)")
        ax.set_xlabel("y (mm)")
        ax.set_ylabel("z (mm)")
        ax.set_title(f"{names[r]}" + ("" if parent == ROOT else f" (relative to {names[parent]}, Alg. 2)"))
        ax.legend(fontsize=7)
    return save_figure(fig, path)


def execution(
    time: np.ndarray,
    position: np.ndarray,
    force: np.ndarray,
    log: list[tuple[float, int, str]],
    names: list[str],
    title: str,
    path: Path,
) -> str:
    """Fig. 9: TCP position (mm) and sensed force (N) over time, a dashed line where each skill ended (the HE
    contacts among them; the last at the episode's end when it ended inside a skill, as at a successful release)."""
    fig, (ax_p, ax_f) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    for k, axis in enumerate("xyz"):
        ax_p.plot(time, position[:, k] * 1e3, label=axis)
        ax_f.plot(time, force[:, k], label=f"f_{axis}")
    ends = [(t, r) for t, r, event in log if event in ("end", "abort")]
    running = [r for _, r, event in log if event == "start"]
    if running and (not ends or ends[-1][1] != running[-1]):  # the episode ended inside a skill (success at release)
        ends.append((float(time[-1]), running[-1]))
    for t, r in ends:
        for ax in (ax_p, ax_f):
            ax.axvline(t, ls="--", color="k", lw=0.8)
        ax_p.text(t, ax_p.get_ylim()[1], f" {names[r]}", va="top", fontsize=8)
    ax_p.set_ylabel("position (mm)")
    ax_f.set_ylabel("force (N)")
    ax_f.set_xlabel("time (s)")
    ax_p.legend(fontsize=8)
    ax_f.legend(fontsize=8)
    ax_p.set_title(title)
    return save_figure(fig, path)
