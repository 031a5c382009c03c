"""The figures a reader of seed 000 expects, as PNG files: Fig. 9 (GMM/GMR of one path), Fig. 10b (the force map
over the surface) and Fig. 12b (force tracking with the 3-sigma band)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from force_envs.tasks.polish import PATH_R1, WORKPIECE, force_target
from policies.experiments import save_figure


def gmm_gmr(path_model, path: Path) -> str:
    """Fig. 9: the aligned demonstrations of one path, the GMM over (alpha, F), and GMR with its 3-sigma band."""
    aligned, alpha = path_model.aligned, path_model.alpha
    n = aligned.shape[1]
    a_demo = np.arange(1, n + 1) / n
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    for demo in aligned:
        axes[0].plot(a_demo, demo[:, 4], lw=0.8)
    axes[0].set(title=f"{path_model.n_demos} demonstrations (DTW-aligned)", xlabel="alpha", ylabel="normal force (N)")
    gmm = path_model.gmm
    axes[1].scatter(np.tile(a_demo, len(aligned)), aligned[:, :, 4].ravel(), s=1, c="0.7")
    t = np.linspace(0, 2 * np.pi, 60)
    for mean, cov in zip(gmm.means, gmm.covariances, strict=True):
        sub = cov[np.ix_([0, 2], [0, 2])]
        vals, vecs = np.linalg.eigh(sub)
        ring = vecs @ (2.0 * np.sqrt(np.maximum(vals, 0))[:, None] * np.array([np.cos(t), np.sin(t)]))
        axes[1].plot(mean[0] + ring[0], mean[2] + ring[1], "b", lw=1)
        axes[1].plot(mean[0], mean[2], "g+", ms=10, mew=2)
    axes[1].set(title=f"GMM, K = {gmm.n_components} by BIC", xlabel="alpha")
    f, s = path_model.force, path_model.sigma
    axes[2].fill_between(alpha, f - 3 * s, f + 3 * s, color="tab:blue", alpha=0.3, label="3-sigma")
    axes[2].plot(alpha, f, "k", lw=1.5, label="GMR F_hat(alpha)")
    axes[2].set(title="GMR", xlabel="alpha")
    axes[2].legend(fontsize=8)
    fig.suptitle("GMM and GMR of one polishing path (cf. seed 000 Fig. 9)")
    return save_figure(fig, path)


def force_tracking(trace: np.ndarray, path: Path) -> str:
    """Fig. 12b: contact force of the LfD policy on a held-out path, the planned F_hat and its 3-sigma band.

    ``trace`` rows: (time s, true contact force N, F* N, F_hat N, sigma N).
    """
    t, f, f_star, f_hat, sigma = np.asarray(trace).T
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.fill_between(t, f_hat - 3 * sigma, f_hat + 3 * sigma, color="tab:blue", alpha=0.25, label="3-sigma band")
    ax.plot(t, f_hat, "k", lw=1.5, label="planned F_hat")
    ax.plot(t, f, "r", lw=1, label="contact force (LfD policy)")
    ax.plot(t, f_star, "g--", lw=1, label="worker's F*")
    ax.set(xlabel="time (s)", ylabel="normal force (N)", title="Force tracking on a held-out path (cf. Fig. 12b)")
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def force_map(policy, path: Path) -> str:
    """Fig. 10b: the GP map F_hat(x) over the polished disc, beside the hidden F* it was learned from."""
    g = np.linspace(-PATH_R1, PATH_R1, 60)
    xx, yy = np.meshgrid(g + WORKPIECE.center[0], g + WORKPIECE.center[1])
    xy = np.column_stack([xx.ravel(), yy.ravel()])
    inside = np.hypot(*(xy - WORKPIECE.center).T) <= PATH_R1
    learned = np.where(inside, np.asarray(policy.surface_map.profile_at(xy))[:, 1], np.nan).reshape(xx.shape)
    truth = np.where(inside, force_target(WORKPIECE, xy), np.nan).reshape(xx.shape)
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ax, img, title in ((axes[0], learned, "GP force map F_hat (N)"), (axes[1], truth, "worker's F* (hidden)")):
        im = ax.pcolormesh(xx, yy, img, shading="auto", vmin=np.nanmin(truth), vmax=np.nanmax(truth))
        ax.set(title=title, xlabel="x (m)", ylabel="y (m)", aspect="equal")
        fig.colorbar(im, ax=ax)
    fig.suptitle("Force map over the surface (cf. seed 000 Fig. 10b)")
    return save_figure(fig, path)
