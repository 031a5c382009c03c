"""Seed 001's ironing experiments: Fig. 7 (force tracking with the table at, below and without), Fig. 10 (the
learned stiffness ellipsoids) and the ironing task with and without the force profile.

Privileged data, for metrics only: the true normal force on the garment (``info["contact_force_true"]``, the
simulator's contact sensor; seed 001 measured it with an F/T sensor on the table) and the task's own success and
pressed-state map (``info``). The policies and the Fig. 7 controller read only public observations.

Fig. 7 and its three statements (issue 26). Seed 001 sec. 3.2 says the controller of eqs. 8-9 tracks eq. 10's
force "very closely" with the table at the demonstrated height (``F^P = 0``), loses "a slight reduction" of it with
the table 5 cm lower (``F^P > 0``) and, with the table removed, keeps the end-effector off the floor ("withheld by
the upward force F^P"). Eq. 9 adds ``F^P`` and ``F^F``, so in statics ``F^P`` is a spring ``k`` to the fixed
reference height and the three statements bound ``k`` (:func:`spring_bounds`, which the Jaco runs of
``k_vertical_sweep`` follow): tracking within 3 N at the demonstrated height needs ``k`` <= ~480 N/m (our iron's
4000 N/m mount compresses under the push and ``F^P`` takes ``k`` times that back: 5.45 N RMSE, 79 % of the force,
at the learned ``k_z`` = 994 N/m); keeping 80 % of the force 5 cm lower needs ``k`` <= 92 N/m (5 cm x k off a
25 N mean; measured 0.87 at 60 N/m, 0.80 at 90, 0.68 at 150, 0 at the learned 994: the iron never reaches the
board); holding the iron above the table without a board needs ``k`` >= 46.2 N / 0.20 m = 228 N/m (eq. 10 peaks at
46.2 N and our table is 0.20 m below the reference; measured: on the table at 60-150 N/m, 1 cm above it at 230).
The last two exclude each other in our scene: the iron would need 46.2 N / 92 N/m = 0.50 m of room below the
reference. Seed 001's WAM had it (its reference is X3 = -0.235 m below the robot base and the whole table was taken
away, leaving the floor well over half a metre below), so its Fig. 7 is consistent with a soft vertical spring of
order 46.2 N / gap ... 92 N/m (66-92 N/m for a 0.7 m gap), a tenth of the stiffness its learned ironing profile
gives vertically (Fig. 10: stiff vertically, ~k_max): sec. 3.2 calls these "preliminary experiments" of the
controller, not reproductions of the learned task, and does not give their stiffness. We keep the learned ``Khat``
(the rows) and report the sweep and the bounds beside it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from force_envs.control.command import ImpedanceCommand, impedance_action
from force_envs.sim.scene import TABLE_TOP_Z
from force_envs.tasks.iron import BOARD_CENTER, IRON, SURFACE_Z, eq10_force
from policies.evaluation import evaluate_policy, evaluate_teacher
from policies.experiments import Context, Experiment, Row
from policies.models.pd_mixture import PDMixture
from policies.skills.pd_mixture_force_profile.policy import ForceProfilePDPolicy, stiffness_axes

TASK = "iron"
#: Iron-v0's task metrics: result key -> the env's episode metric (the card's mapping; ``iron_task`` reports them).
METRICS = {
    "pressed_fraction": "pressed_fraction",
    "progress_fraction": "progress",
    "path_error_m": "path_error",
    "mean_force_forward_n": "mean_force_forward",
    "mean_force_backward_n": "mean_force_backward",
}
#: (label, table_offset) of seed 001 Figs. 4 and 7.
FIG7_CASES: tuple[tuple[str, float | None], ...] = (("table_0", 0.0), ("table_minus_5cm", -0.05), ("no_table", None))
FIG7_SECONDS = 12.0  # the span of seed 001 Fig. 7
FIG7_FROM = 1.0  # s: metrics from here on (the iron is lowered from 25-35 mm onto the garment first)
EVAL_SEED = 100  # evaluation episodes use env seeds context.seed + EVAL_SEED + i, never a demonstration's


def _policy(context: Context, name: str) -> ForceProfilePDPolicy:
    """Fit ``name`` on the seed 001 protocol's datasets: 6 kinesthetic and 3 force demonstrations (sec. 3.1;
    quick: 3 and 1)."""
    from policies.tasks.registry import get_policy

    spec = get_policy(TASK, name)
    n_pos, n_force = (3, 1) if context.quick else (6, 3)
    datasets = {"iron_positional": context.dataset("iron_positional", n_pos), "iron": context.dataset("iron", n_force)}
    return spec.fit_from(datasets, seed=context.seed)


def _profile(model: PDMixture, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The deterministic reproduction's targets ``(T, 3)`` (m), stiffness ``(T, 3, 3)`` (N/m) and enveloped force
    ``(T, 3)`` (N) at every control step (on a copy of ``model``)."""
    copy = PDMixture.from_arrays(model.to_arrays())
    _, cmd = copy.rollout(dt, int(round(model.duration / dt)))
    return cmd.target, cmd.stiffness, cmd.force


# -- Fig. 7 --------------------------------------------------------------------------------------------------------
def fig7_action(t: float, target: np.ndarray, stiffness: np.ndarray, quat: np.ndarray, rot: float) -> np.ndarray:
    """Seed 001 Fig. 7's command at ``t`` (s): eq. 9 with ``F^P`` the learned impedance about a fixed ``target`` (m)
    and ``F^F = (0, 0, F3(t))`` of eq. 10 (A = 25 N) instead of the learned force profile."""
    k, frame = stiffness_axes(stiffness)
    command = ImpedanceCommand(
        pos=target,
        quat=quat,
        stiffness_pos=k,
        stiffness_frame=frame,
        stiffness_rot=np.full(3, rot),
        wrench=np.array([0.0, 0.0, float(eq10_force(t)), 0.0, 0.0, 0.0]),
    )
    return impedance_action(command)


def _fig7_episode(context: Context, offset: float | None, seed: int, policy: ForceProfilePDPolicy, target, stiffness):
    """One Fig. 7 run: times (s), true force on the garment (N), TCP height (m)."""
    env = gym.make(
        "force_envs/Iron-v0",
        robot=context.robot,
        control="impedance",
        control_hz=policy.control_hz,
        **context.variant(max_episode_seconds=FIG7_SECONDS, table_offset=offset),
    )
    try:
        env.reset(seed=seed)
        rows = []
        for k in range(int(round(FIG7_SECONDS * policy.control_hz))):
            t = k / policy.control_hz
            obs, _, terminated, truncated, info = env.step(
                fig7_action(t, target, stiffness, policy.quat, policy.stiffness_rot)
            )
            rows.append((t + 1.0 / policy.control_hz, info["contact_force_true"], float(obs["tcp_pos"][2])))
            if terminated or truncated:
                break
    finally:
        env.close()
    return np.array(rows).T


def fig7_metrics(runs: list[np.ndarray], has_table: bool) -> dict[str, float]:
    """The four Fig. 7 metrics over runs of ``(t, force, z)``: force RMSE (N) against eq. 10 and mean force ratio
    measured / reference from :data:`FIG7_FROM` on (NaN without a table: nothing to press on), the lowest TCP height
    (m, base frame) and the fraction of runs that stayed above the table under the board (the floor)."""
    rmse, ratio, low = [], [], []
    for t, force, z in runs:
        window = t >= FIG7_FROM
        reference = -eq10_force(t[window])
        rmse.append(float(np.sqrt(np.mean((force[window] - reference) ** 2))))
        ratio.append(float(force[window].mean() / reference.mean()))
        low.append(float(z.min()))
    return {
        "force_rmse_n": float(np.mean(rmse)) if has_table else float("nan"),
        "force_ratio": float(np.mean(ratio)) if has_table else float("nan"),
        "min_tcp_height_m": float(np.min(low)),
        "above_floor_rate": float(np.mean([z > TABLE_TOP_Z for z in low])),
    }


#: Vertical stiffnesses (N/m) also run in the full experiment (one episode each, in the row's ``k_vertical_sweep``),
#: spanning the bounds of :func:`spring_bounds` on the Jaco scene: 60 and 90 (at or below the largest k that keeps 80 %
#: of the force with the board 5 cm lower), 150, 230 (the smallest that holds the iron above the table without a
#: board), 300 (the Iron docstring's :data:`force_envs.tasks.iron.FIG7_STIFFNESS`) and 500 (about the largest that
#: tracks within 3 N at the demonstrated height).
FIG7_K_SWEEP = (60.0, 90.0, 150.0, 230.0, 300.0, 500.0)
#: Seed 001 Fig. 7's three statements as the numbers issue 26 holds them to: "track the force profile very closely"
#: (force RMSE at most 3 N with the board at the demonstrated height), "a slight reduction" (at least 80 % of eq. 10's
#: mean force with the board 5 cm lower) and "does not collide with the floor" (without a board the iron stays above
#: the table it stands on).
FIG7_RMSE_TARGET = 3.0
FIG7_RATIO_TARGET = 0.8


def spring_bounds(z_ref: float, pad_stiffness: float, surface_z: float, floor_z: float) -> dict[str, float]:
    """The three Fig. 7 cases for a pure vertical spring ``k`` to the reference height ``z_ref`` (m) plus eq. 10's
    feed-forward, in statics (eq. 9's ``F^P + F^F``, no dynamics), and the range of ``k`` each statement allows.

    With the board at height ``surface_z`` (m) the iron's mount (``pad_stiffness``, N/m) compresses under the contact
    force ``R``, the TCP sinks ``R / k_pad`` below the surface and ``F^P`` takes ``k`` times that back:
    ``R = (|F3| - k (z_ref - surface_z)) / (1 + k / k_pad)``; 5 cm lower the same with ``z_ref - surface_z + 0.05``;
    without a board the iron sinks to ``z_ref - max |F3| / k``, which must stay above ``floor_z``. Over eq. 10 from
    :data:`FIG7_FROM` to :data:`FIG7_SECONDS` this gives the largest ``k`` that tracks within
    :data:`FIG7_RMSE_TARGET`, the largest that keeps :data:`FIG7_RATIO_TARGET` of the force 5 cm lower, the smallest
    that holds the iron above the floor, and the floor gap (m, below ``z_ref``) the last two would need together.
    The Jaco sweep (``k_vertical_sweep``) follows this model within ~0.02 in ratio and ~0.4 N in RMSE.
    """
    t = np.arange(FIG7_FROM, FIG7_SECONDS, 1e-3)
    f = -eq10_force(t)
    peak = float(-np.min(eq10_force(np.arange(0.0, FIG7_SECONDS, 1e-3))))  # 46.2 N at t = 1 s
    ks = np.geomspace(10.0, 5000.0, 2000)
    gap0 = z_ref - surface_z
    r0 = np.maximum(f[None] - ks[:, None] * gap0, 0.0) / (1.0 + ks[:, None] / pad_stiffness)
    r5 = np.maximum(f[None] - ks[:, None] * (gap0 + 0.05), 0.0) / (1.0 + ks[:, None] / pad_stiffness)
    rmse = np.sqrt(np.mean((r0 - f[None]) ** 2, axis=1))
    ratio = r5.mean(axis=1) / f.mean()
    k_rmse = float(ks[rmse <= FIG7_RMSE_TARGET].max())
    k_ratio = float(ks[ratio >= FIG7_RATIO_TARGET].max())
    k_floor = float(peak / (z_ref - floor_z))
    return {
        "k_max_for_rmse_target_n_per_m": k_rmse,
        "k_max_for_ratio_target_n_per_m": k_ratio,
        "k_min_above_floor_n_per_m": k_floor,
        "floor_gap_m": float(z_ref - floor_z),
        "floor_gap_needed_m": float(peak / k_ratio),
        "all_three_possible": bool(k_floor <= min(k_rmse, k_ratio)),
    }


FIG7_CLAIMS = {
    "table_0": "close tracking: F^P = 0 at the demonstrated height",
    "table_minus_5cm": "F^P > 0 compensates the positional error: a slight reduction of the exerted force",
    "no_table": "no contact; the end-effector is held above the floor by the upward F^P",
}


def run_fig7(context: Context) -> list[Row]:
    """Seed 001 sec. 3.2, Fig. 7 (module docstring); the stiffness is the learned ``Khat`` at mid-stroke (5 episodes
    per case; quick: 1). The full run also repeats each case with the vertical stiffness replaced by each of
    :data:`FIG7_K_SWEEP` (the trade-off between the -5 cm and the no-table cases); every row carries
    :func:`spring_bounds` for the scene (``spring_bounds``: no single spring meets all three statements here)."""
    policy = _policy(context, "position_force")
    targets, stiffness, _ = _profile(policy.model, 1.0 / policy.control_hz)
    mid = len(targets) // 2
    target = np.array([*BOARD_CENTER, targets[mid, 2]])  # the vertical reference: the demonstrated height
    k_mid = stiffness[mid]
    bounds = spring_bounds(float(target[2]), IRON.pad.stiffness, SURFACE_Z, TABLE_TOP_Z)
    episodes = 1 if context.quick else 5
    rows, curves = [], {}
    for label, offset in FIG7_CASES:
        seeds = [context.seed + EVAL_SEED + i for i in range(episodes)]
        runs = [_fig7_episode(context, offset, s, policy, target, k_mid) for s in seeds]
        curves[label] = runs[0]
        sweep = {}
        for k_z in () if context.quick else FIG7_K_SWEEP:
            k = k_mid.copy()
            k[2, :2] = k[:2, 2] = 0.0
            k[2, 2] = k_z
            sweep[str(k_z)] = fig7_metrics(
                [_fig7_episode(context, offset, seeds[0], policy, target, k)], offset is not None
            )
        extra = {
            "paper_claim": FIG7_CLAIMS[label],
            "stiffness_eigen_n_per_m": stiffness_axes(k_mid)[0].tolist(),
            "k_vertical_n_per_m": float(k_mid[2, 2]),
            "reference_height_m": float(target[2]),
            "k_vertical_sweep": sweep,
            "spring_bounds": bounds,
        }
        variant = context.variant(table_offset=offset)
        rows.append(Row(label, variant, episodes, fig7_metrics(runs, offset is not None), {}, extra))
    _plot_fig7(context, curves, float(target[2]))
    return rows


def _plot_fig7(context: Context, curves: Mapping[str, np.ndarray], z_ref: float) -> None:
    path = context.plot("iron_fig7.png")
    if path is None:
        return
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharex=True)
    for ax, (label, offset) in zip(axes, FIG7_CASES, strict=True):
        t, force, z = curves[label]
        if offset is None:
            ax.plot(t, z, "r--", label="TCP height")
            ax.axhline(z_ref, color="k", ls="--", label="reference height")
            ax.axhline(TABLE_TOP_Z, color="grey", label="table (floor)")
            ax.set_ylabel("z (m)")
        else:
            ax.plot(t, -eq10_force(t), "k", label="reference |F3| (eq. 10)")
            ax.plot(t, force, "r", label="measured (true contact)")
            ax.set_ylabel("force (N)")
        ax.set_title(f"{label} (table_offset={offset})")
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=7)
    fig.suptitle("seed 001 Fig. 7: eq. 10 force profile with the learned stiffness")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- Fig. 10: stiffness ----------------------------------------------------------------------------------------
def stiffness_split(stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per state (``(K, 3, 3)``, base frame, z up; stiffness N/m or covariance m^2): the vertical entry ``K_zz`` and
    the horizontal one, the mean eigenvalue of the horizontal block ``K[:2, :2]``, each ``(K,)``."""
    return stiffness[:, 2, 2], np.trace(stiffness[:, :2, :2], axis1=1, axis2=2) / 2.0


def run_stiffness(context: Context) -> list[Row]:
    """Seed 001 sec. 3.3.1 and Fig. 10: the learned ``K_i``; the paper finds them stiff vertically and soft
    horizontally ("nearly flat ellipsoids")."""
    from policies.tasks.registry import get_policy

    policy = _policy(context, "position_force")
    systems = policy.model.position
    k_v, k_h = stiffness_split(systems.stiffness)
    n_pos = 3 if context.quick else 6
    ours = {
        "stiffness_ratio_vertical_horizontal": float(np.median(k_v / k_h)),
        "k_vertical_n_per_m": float(np.median(k_v)),
        "k_horizontal_n_per_m": float(np.median(k_h)),
    }
    cov_v, cov_h = stiffness_split(systems.covariances)  # the same split of Sigma_i (m^2)
    extra = {
        "paper_claim": "vertical stiff, horizontal soft (elongated stiffness ellipsoids, Fig. 10)",
        "covariance_ratio_horizontal_vertical": float(np.median(cov_h / cov_v)),
        "ratio_per_state": (k_v / k_h).round(3).tolist(),
        "k_range_n_per_m": list(get_policy(TASK, "position_force").fit.keywords["k_range"]),
    }
    _plot_stiffness(context, policy)
    return [Row("learned", context.variant(), n_pos, ours, {}, extra)]


def _ellipse(ax: Any, centre: np.ndarray, matrix: np.ndarray, semi_axes: Any, **kw: Any) -> None:
    """Draw the ellipse of the symmetric 2x2 ``matrix`` at ``centre``, semi-axes ``semi_axes(eigenvalues)``."""
    from matplotlib.patches import Ellipse

    w, v = np.linalg.eigh(matrix)
    a = semi_axes(np.maximum(w, 0.0))
    angle = float(np.degrees(np.arctan2(v[1, 1], v[0, 1])))
    ax.add_patch(Ellipse(centre, 2 * a[1], 2 * a[0], angle=angle, fill=False, **kw))


def _plot_stiffness(context: Context, policy: ForceProfilePDPolicy) -> None:
    path = context.plot("iron_stiffness.png")
    if path is None:
        return
    import matplotlib.pyplot as plt

    systems = policy.model.position
    mu, cov, k = systems.attractors, systems.covariances, systems.stiffness
    targets, _, _ = _profile(policy.model, 1.0 / policy.control_hz)
    fig, axes = plt.subplots(2, 1, figsize=(11, 8))
    for ax, (i, j), name in zip(axes, ((0, 1), (0, 2)), ("top view (x-y)", "side view (x-z)"), strict=True):
        ax.plot(targets[:, i], targets[:, j], "k-", lw=0.8, label="reproduced target x*")
        sub = np.ix_([i, j], [i, j])
        for m in range(len(mu)):
            _ellipse(ax, mu[m, [i, j]], cov[m][sub], np.sqrt, color="grey", lw=0.6)
            _ellipse(ax, mu[m, [i, j]], k[m][sub], lambda w: 5e-6 * w, color="green", lw=0.8)
        ax.set_title(f"{name}: Sigma_i (grey, 1 std), K_i (green, 1000 N/m = 5 mm)")
        ax.set_xlabel("xyz"[i] + " (m)")
        ax.set_ylabel("xyz"[j] + " (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7)
    fig.suptitle("seed 001 Fig. 10: learned covariances and stiffness along the ironing stroke")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- the ironing task ----------------------------------------------------------------------------------------------
TEACHER_EPISODES = 5  # the Iron teacher records 6 kinesthetic demos per episode: 20 would take ~10 min alone


def run_task(context: Context) -> list[Row]:
    """The ironing task's own success (pressed-state map, progress, path error) for both policies and the teacher
    on the same seeded episodes (20 each for the policies; the teacher on the first :data:`TEACHER_EPISODES`)."""
    from policies.tasks.registry import card

    episodes = 1 if context.quick else 20
    seed = context.seed + EVAL_SEED
    rows = []
    specs = card(TASK).policies
    for spec in specs:
        policy = _policy(context, spec.name)
        evaluation, _ = evaluate_policy(
            spec, policy, episodes, seed, context.robot, context.variant(), quiet=context.quiet
        )
        rows.append(_task_row(context, spec.name, episodes, evaluation.success_rate, evaluation.metrics))
    n_teacher = 1 if context.quick else TEACHER_EPISODES
    teacher = evaluate_teacher(specs[0], n_teacher, seed, context.robot, context.variant())
    rows.append(_task_row(context, "teacher", n_teacher, teacher.success_rate, teacher.metrics))
    return rows


def _task_row(context: Context, label: str, episodes: int, success: float, metrics: Mapping[str, float]) -> Row:
    """``iron_task``'s row: the success, and the task's :data:`METRICS` as row fields (the paper prints none)."""
    extra = {k: metrics.get(v) for k, v in METRICS.items()}
    return Row(label, context.variant(), episodes, {"success_rate": success}, {}, extra)


EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment(
        "iron_fig7",
        TASK,
        "001",
        "sec. 3.2, eq. 10, Figs. 4 and 7",
        "eq. 10 force profile (A = 25 N) tracked with the table at, 5 cm below and without, learned stiffness",
        run_fig7,
    ),
    Experiment(
        "iron_stiffness",
        TASK,
        "001",
        "sec. 3.3.1, Fig. 10",
        "learned stiffness along the ironing stroke (eq. 4): vertical over horizontal",
        run_stiffness,
    ),
    Experiment(
        "iron_task",
        TASK,
        "001",
        "sec. 3.3",
        "ironing success (pressed-state map) with and without the force profile, beside the teacher",
        run_task,
    ),
)
