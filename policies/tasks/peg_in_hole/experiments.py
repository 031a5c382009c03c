"""Seed 000 Tables 2 and 3 (sec. 4.2.3) and Fig. 15: controllers A-D on peg 1 / hole 1, controller C on six fits.

Protocol (the paper's): 20 collaborative insertions on peg 1 / hole 1 (:mod:`demos.peg_teacher`), one GMM (K by
BIC), then 25 trials per row with "equally spaced orientation at [-20, 20] deg and position error at [-6, 6] mm"
(:func:`trial_grid`: a 5 x 5 grid, see there). Each table is run at the env's default ``clearance_scale`` (4) and at
``clearance_scale=1`` (the paper's real clearances), with the demonstrations recorded at the same scale; rows carry
the scale in ``variant``. ``peg_table2`` also runs the teacher on the same 25 starts (row ``teacher``).

Metrics per row (from the env's final ``info``, i.e. the simulator's ground truth, never seen by the policy):
``success_rate``; ``completion_time_s``, the mean time to success over the successful trials (NaN when none);
``contact_force_mean_n`` / ``contact_force_std_n``, the means over trials of each trial's mean and standard deviation
of the true contact-force norm from first contact on (Table 2's "norm of contact force mean (std.dev)");
``energy_j``, the mean of eq. 10's energy over all trials (the env integrates joint power to the episode's end).
``--quick``: 2 demonstrations, a 2 x 2 grid, the default clearance only.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from demos.peg_teacher import RATE_HZ, InsertionPerson, RobotProgram, demonstrate
from demos.teachers import TEACHERS, Recording
from demos.teaching import recording, succeeded, teacher_env
from policies.evaluation import evaluate_policy, evaluate_teacher
from policies.experiments import Context, Experiment, Row
from policies.protocol import Episode
from policies.tasks.card import PolicySpec
from policies.tasks.peg_in_hole.data import insertion_data, tip_torque, tool_angvel
from policies.tasks.peg_in_hole.fit import TASK, fit_adjustment_gmm
from policies.tasks.peg_in_hole.policy import CONTROLLERS, PegInHolePolicy

#: Table 2's metrics: result key -> the env's episode metric (the card's mapping; the rows average them over the
#: trials, completion time over the successful ones).
METRICS = {
    "completion_time_s": "completion_time",
    "contact_force_mean_n": "contact_force_mean",
    "contact_force_std_n": "contact_force_std",
    "energy_j": "energy",
}
#: Seed 000 Table 2 (peg 1 / hole 1): success %, completion time s, contact force mean (std) N, energy J.
PAPER_TABLE2 = {
    "A": (64, 20.1, 8.5, 4.5, 1847),
    "B": (56, 30.1, 7.0, 4.6, 2433),
    "C": (88, 15.2, 11.1, 6.2, 1483),
    "D": (40, 38.5, 4.1, 3.5, 2204),
}
#: Seed 000 Table 3 (controller C): rows hole 1-6 and the env's fit of each (Table 1's pairs).
PAPER_TABLE3 = {
    "hole1": ("peg1_hole1", (88, 15.2, 11.0, 6.2, 1483)),
    "hole2": ("peg1_hole2", (76, 14.5, 11.2, 6.3, 1413)),
    "hole3": ("peg1_hole3", (80, 15.4, 10.8, 6.5, 1568)),
    "hole4": ("peg1_hole4", (88, 12.5, 11.7, 6.4, 1336)),
    "hole5": ("peg2_hole5", (88, 14.1, 11.1, 5.7, 1464)),
    "hole6": ("peg3_hole6", (76, 14.5, 11.7, 6.1, 1531)),
}
#: Clearance scales of the full runs: the env's default and the paper's real clearances.
SCALES = (4.0, 1.0)
DEMOS = 20


def paper_metrics(values: Sequence[float]) -> dict[str, float]:
    """A paper row (success %, time s, force mean N, force std N, energy J) under the result keys (``success_rate``
    and :data:`METRICS`)."""
    success, *rest = values
    return dict(zip(["success_rate", *METRICS], (success / 100.0, *rest), strict=True))


def trial_grid(n_side: int = 5) -> list[dict[str, Any]]:
    """``n_side**2`` reset options with the errors equally spaced over +-6 mm and +-20 deg (seed 000 sec. 4.2.3).

    The paper gives only the ranges and "equally spaced"; with two position and two rotation axes we take, for trial
    ``(i, j)``, ``hole_offset = (p_i, p_j)`` and ``hole_tilt = (t_j, -t_i)`` with ``p = linspace(-6, 6, n_side)`` mm
    and ``t = linspace(-20, 20, n_side)`` deg: every trial differs, every grid value of every axis occurs
    ``n_side`` times, and the corners combine the largest errors.
    """
    p = np.linspace(-0.006, 0.006, n_side)
    t = np.linspace(-20.0, 20.0, n_side)
    return [
        {"hole_offset": (float(p[i]), float(p[j])), "hole_tilt": (float(t[j]), float(-t[i]))}
        for i in range(n_side)
        for j in range(n_side)
    ]


class _OptionResets(gym.Wrapper):
    """Resets episode ``k`` of the wrapped env with ``options[k]`` (so the teacher runs on the trial grid)."""

    def __init__(self, env: gym.Env, options: Sequence[Mapping[str, Any]]) -> None:
        super().__init__(env)
        self._options, self._k = list(options), 0

    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None):
        opts = dict(self._options[self._k % len(self._options)])
        self._k += 1
        return self.env.reset(seed=seed, options=opts)


def grid_teacher(options: Sequence[Mapping[str, Any]]) -> Callable[..., Recording]:
    """A :attr:`PolicySpec.teacher`: :mod:`demos.peg_teacher`'s demonstrations on the reset ``options``."""

    def teach(robot: str, episodes: int, seed: int, env_kwargs: Mapping[str, Any] | None = None) -> Recording:
        env = teacher_env(TEACHERS[TASK].env_id, env_kwargs, robot=robot, control="impedance", control_hz=RATE_HZ)

        def demonstrations(recording_env: gym.Env) -> Iterator[bool]:
            wrapped = _OptionResets(recording_env, options)
            for i in range(episodes):
                yield succeeded(demonstrate(wrapped, seed + i, RobotProgram(), InsertionPerson()))

        return recording(env, demonstrations)

    return teach


def row_metrics(infos: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """Table 2's metrics of a row from the trials' final infos (see the module docstring)."""

    def mean(values: Sequence[float]) -> float:
        finite = [float(v) for v in values if math.isfinite(float(v))]
        return float(np.mean(finite)) if finite else float("nan")

    success = [bool(i.get("is_success", False)) for i in infos]
    out = {"success_rate": float(np.mean(success))}
    for key, source in METRICS.items():
        counted = [i for i, s in zip(infos, success, strict=True) if s] if key == "completion_time_s" else infos
        out[key] = mean([i[source] for i in counted])
    return out


def phase_trace(obs: Mapping[str, np.ndarray], info: Mapping[str, Any]) -> tuple[float, float]:
    """``on_step`` for Fig. 15 (right): ``(Mx, wx)`` of the step, from the public observation (N m, rad/s)."""
    return float(tip_torque(obs["wrench"])[0]), float(tool_angvel(obs["tcp_angvel"], obs["tcp_quat"])[0])


def _settings(
    context: Context, n_side: int | None, scales: Sequence[float] | None
) -> tuple[int, list[dict[str, Any]], tuple[float, ...]]:
    """(demonstrations, trial grid, clearance scales): the paper's protocol, the quick one, or the overrides."""
    demos, side, default_scales = (2, 2, SCALES[:1]) if context.quick else (DEMOS, 5, SCALES)
    return demos, trial_grid(n_side or side), tuple(scales or default_scales)


def _fit(context: Context, scale: float, demos: int) -> tuple[PegInHolePolicy, Any]:
    """Controller C on the GMM of ``demos`` peg 1 / hole 1 insertions at ``clearance_scale=scale``; the data."""
    dataset = context.dataset(TASK, demos, env_kwargs={"clearance_scale": scale})  # under the run's condition
    data = insertion_data(dataset.iterate_episodes())
    gmm = fit_adjustment_gmm(data, random_state=context.seed)
    return PegInHolePolicy(gmm, "C", float(np.mean(data.push))), data


def _evaluate(
    context: Context, policy: PegInHolePolicy, variant: dict[str, Any], grid: list[dict[str, Any]]
) -> tuple[list[Episode], dict[str, float]]:
    """``policy`` on the trial ``grid`` with the row's ``variant`` under the run's condition."""
    spec = _grid_spec(policy.controller, grid)
    env_kwargs = context.variant(variant)
    _, episodes = evaluate_policy(
        spec, policy, len(grid), context.seed, context.robot, env_kwargs, on_step=phase_trace, quiet=context.quiet
    )
    return episodes, row_metrics([e.info for e in episodes])


def _grid_spec(controller: str, grid: list[dict[str, Any]]) -> PolicySpec:
    from policies.tasks.registry import get_policy

    spec = get_policy(TASK, controller)
    return dataclasses.replace(spec, reset_options=lambda i: grid[i % len(grid)], teacher=grid_teacher(grid))


def run_table2(context: Context, n_side: int | None = None, scales: Sequence[float] | None = None) -> list[Row]:
    """Seed 000 Table 2: controllers A-D and the teacher on peg 1 / hole 1 (Fig. 15 from controller C).

    ``n_side`` (trial grid side) and ``scales`` (clearance scales) override the protocol for reduced runs."""
    demos, grid, scales = _settings(context, n_side, scales)
    rows = []
    for scale in scales:
        variant = context.variant(clearance_scale=scale)
        policy, data = _fit(context, scale, demos)
        for controller in CONTROLLERS:
            episodes, ours = _evaluate(context, policy.with_controller(controller), variant, grid)
            extra = {"n_components": policy.gmm.n_components, "demos": data.n_demos}
            rows.append(Row(controller, variant, len(grid), ours, paper_metrics(PAPER_TABLE2[controller]), extra))
            if controller == "C":
                _plot_fig15(context, policy, data, episodes, scale)
        teacher = evaluate_teacher(
            _grid_spec("C", grid), len(grid), context.seed, context.robot, context.variant(variant)
        )
        rows.append(Row("teacher", variant, len(grid), row_metrics(teacher.per_episode)))
    return rows


def run_table3(context: Context, n_side: int | None = None, scales: Sequence[float] | None = None) -> list[Row]:
    """Seed 000 Table 3: controller C learned on peg 1 / hole 1 only, on the six fits of Table 1 (overrides as
    :func:`run_table2`)."""
    demos, grid, scales = _settings(context, n_side, scales)
    labels = list(PAPER_TABLE3)[:2] if context.quick else list(PAPER_TABLE3)
    rows = []
    for scale in scales:
        policy, data = _fit(context, scale, demos)
        for label in labels:
            fit, paper = PAPER_TABLE3[label]
            variant = context.variant(fit=fit, clearance_scale=scale)
            _, ours = _evaluate(context, policy, variant, grid)
            extra = {"n_components": policy.gmm.n_components, "demos": data.n_demos}
            rows.append(Row(label, variant, len(grid), ours, paper_metrics(paper), extra))
    return rows


def _plot_fig15(
    context: Context, policy: PegInHolePolicy, data: Any, episodes: Sequence[Episode], scale: float
) -> None:
    """Seed 000 Fig. 15: left, the GMM's 3-sigma ellipses over {Mx, wx} on the demonstration points; right, the
    phase diagram (Mx, wx) of one execution (the first successful trial, else the first)."""
    path = context.plot(f"peg_fig15_clearance{scale:g}.png")
    if path is None:
        return
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    left.scatter(data.M[:, 0], data.omega[:, 0], s=2, c="0.6", label=f"{data.n_demos} insertions")
    gmm = policy.gmm
    for k in range(gmm.n_components):
        mean = gmm.means[k, [0, 2]]
        cov = gmm.covariances[k][np.ix_([0, 2], [0, 2])]
        w, V = np.linalg.eigh(cov)
        angle = np.degrees(np.arctan2(V[1, 1], V[0, 1]))
        left.add_patch(Ellipse(mean, *(6 * np.sqrt(w[::-1])), angle=angle, fill=False, color="r"))
        left.plot(*mean, "g+", ms=10, mew=2)
    left.set(xlabel="Mx about the peg tip (N m)", ylabel="wx (rad/s)", title=f"GMM, K = {gmm.n_components} (BIC)")
    left.legend(loc="upper right")
    shown = next((e for e in episodes if e.success), episodes[0])
    trace = np.asarray(shown.trace)
    right.plot(trace[:, 0], trace[:, 1], lw=0.6)
    right.plot(*trace[0], "ko", ms=7, label="start")
    right.plot(*trace[-1], "ks", ms=7, label="end")
    right.set(
        xlabel="Mx (N m)",
        ylabel="wx (rad/s)",
        title=f"controller C, one execution ({shown.info['completion_time']:.1f} s)",
    )
    right.legend(loc="upper right")
    fig.suptitle(f"seed 000 Fig. 15, clearance_scale {scale:g}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


EXPERIMENTS = (
    Experiment(
        "peg_table2",
        TASK,
        "000",
        "sec. 4.2.3, Table 2, Fig. 15",
        "peg 1 / hole 1: torque controllers A (uniform), B (Gaussian), C (GMM sampling), D (GMR), and the teacher",
        run_table2,
    ),
    Experiment(
        "peg_table3",
        TASK,
        "000",
        "sec. 4.2.3, Table 3",
        "controller C learned on peg 1 / hole 1, on the six fits of Table 1",
        run_table3,
    ),
)
