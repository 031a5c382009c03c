"""Methods x seeds of :func:`policies.rl.training.train_agent` on one task, beside the LfD policy and the teacher.

:func:`compare` records (or finds) the task's teacher dataset, fits the task's LfD policy once (the residual's base
and the LfD line), evaluates it and the teacher on the evaluation episodes every run uses, and hands each
(method, seed) run that is not finished yet to a :class:`policies.matrix.Backend` (local spawned workers, one torch
/ BLAS thread each, or Ray). It resumes: a run whose JSON object in ``work_dir`` was written by a comparison with
the same run settings (:meth:`Comparison.run_settings`) is finished and read back instead of trained again, and the
base is the one saved beside it (the finished residual runs' own).
:func:`summary_rows` reduces the curves to the issue's table: success at chosen env steps, the main metrics at the
end, and the env steps to reach 80 % of the teacher's success. :func:`plot_curves` draws the learning curves.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from policies.evaluation import evaluate_teacher
from policies.rl.setup import RLTask, rl_task
from policies.rl.training import EVAL_SEED, METHODS, RESIDUAL_METHODS, SACSettings, evaluate, train_agent


@dataclass(frozen=True)
class Comparison:
    """What to run: ``methods`` x ``seeds`` (0 .. seeds - 1) of ``steps`` env steps each on ``task``, curve points
    every ``eval_every`` steps of ``eval_episodes`` episodes; demos: ``demos`` teacher episodes on ``robot``, cached
    under ``data_root``; fitted base and checkpoints under ``work_dir``."""

    task: str
    methods: tuple[str, ...]
    seeds: int
    steps: int
    eval_every: int
    eval_episodes: int
    demos: int
    robot: str
    data_root: Path
    work_dir: Path
    agent_hz: float

    def __post_init__(self) -> None:
        unknown = sorted(set(self.methods) - set(METHODS))
        if unknown:
            raise ValueError(f"unknown methods {unknown}; choose from {list(METHODS)}")
        rl_task(self.task)

    def run_settings(self) -> dict[str, Any]:
        """What makes a run of this comparison the same run (the JSON object keeps it under
        ``details["comparison"]``): task, budget, evaluation, demos, robot, rate and the SAC settings."""
        fields = ("task", "steps", "eval_every", "eval_episodes", "demos", "robot", "agent_hz")
        settings = {k: getattr(self, k) for k in fields} | {"sac": asdict(SACSettings())}
        return json.loads(json.dumps(settings))  # as read back from a run file (tuples become lists)


def _dataset(c: Comparison) -> Any:
    from policies.experiments import cached_dataset

    return cached_dataset(c.data_root, c.task, c.robot, c.demos, 0, quiet=True)


def _base_datasets(c: Comparison) -> dict[str, Any]:
    """Every recording the base's fit reads: the task's own (``c.demos`` demos) and any other of its spec's
    ``datasets`` at the paper's number (Iron's and the push-bar Door's positional demos)."""
    from demos.teachers import TEACHERS
    from policies.experiments import cached_dataset

    keys = rl_task(c.task).spec.datasets
    return {
        key: _dataset(c)
        if key == c.task
        else cached_dataset(c.data_root, key, c.robot, TEACHERS[key].paper_episodes, 0, quiet=True)
        for key in keys
    }


def run_files(c: Comparison, method: str, seed: int) -> tuple[Path, Path]:
    """Where run (``method``, ``seed``) keeps its SB3 checkpoint (``.zip``) and its train.py JSON object."""
    stem = c.work_dir / f"{c.task}-{method}-seed{seed}"
    return stem.with_suffix(".zip"), stem.with_suffix(".json")


def finished_run(c: Comparison, method: str, seed: int) -> dict[str, Any] | None:
    """Run (``method``, ``seed``)'s JSON object if this comparison finished it (:func:`_train` writes the object
    last, so a run without one is not finished: ``None``); ``FileExistsError`` if the object is a run of another
    comparison (other run settings)."""
    record = run_files(c, method, seed)[1]
    if not record.exists():
        return None
    result = json.loads(record.read_text())
    if result.get("details", {}).get("comparison") != c.run_settings():
        raise FileExistsError(f"{record} is a run of a comparison with other settings")
    return result


def _train(c: Comparison, method: str, seed: int, base_file: str) -> dict[str, Any]:
    """One run in a worker: saves its checkpoint and JSON object (so a finished run survives a later failure; the
    object's ``details["comparison"]`` marks whose run it is) and returns the object."""
    import torch

    import policies
    from force_envs.atomic_file import write_json

    torch.set_num_threads(1)
    base = policies.load(base_file) if method in RESIDUAL_METHODS else None
    checkpoint, record = run_files(c, method, seed)
    result = train_agent(
        rl_task(c.task),
        method,
        _dataset(c),
        c.steps,
        seed,
        c.eval_every,
        c.eval_episodes,
        c.agent_hz,
        base,
        checkpoint,
        SACSettings(),
        quiet=True,
    ).to_json()
    result["details"]["comparison"] = c.run_settings()
    write_json(str(record), result)
    return result


def lfd_line(rl: RLTask, dataset: Any, base: Any, episodes: int) -> dict[str, float]:
    """The LfD policy on the evaluation episodes, at its own rate, as the agents are evaluated."""
    env = rl.make_env(dataset, "impedance", base.control_hz)
    try:
        return evaluate(base, env, rl, episodes)
    finally:
        env.close()


def teacher_line(rl: RLTask, dataset: Any, robot: str, episodes: int) -> dict[str, float]:
    """The scripted teacher on the evaluation seeds, with the task's reset options (seed 003's demonstration
    reference from ``dataset``, so its RMSE is measured as the agents' is): its success and the metrics it
    reports."""
    options = rl.reset_options(dataset, rl.spec.control_hz)
    ev = evaluate_teacher(rl.spec, episodes, seed=EVAL_SEED, robot=robot, reset_options=options)
    return {"success_rate": ev.success_rate, **{k: ev.metrics.get(v, math.nan) for k, v in rl.metrics.items()}}


def compare(c: Comparison, backend: Any, quiet: bool = False, overwrite: bool = False) -> dict[str, Any]:
    """Run the comparison; returns rl_compare.py's JSON contract (docs/design.md "Result files"). Runs finished
    in ``c.work_dir`` by a comparison with the same run settings are read back, not trained again; a run file of
    another comparison makes it refuse (``FileExistsError``) unless ``overwrite``, which trains every run again."""
    import policies

    cells = [(m, s) for m in c.methods for s in range(c.seeds)]
    finished = {} if overwrite else {cell: finished_run(c, *cell) for cell in cells}
    rl = rl_task(c.task)
    dataset = _dataset(c)
    c.work_dir.mkdir(parents=True, exist_ok=True)
    base_file = c.work_dir / f"{c.task}-{rl.spec.name}.npz"
    if any(finished.values()) and base_file.exists():  # resuming: the base the finished runs corrected
        base = policies.load(base_file)
    else:
        base = rl.fit_base(_base_datasets(c), seed=0)
        base_file = policies.save(base, base_file, label=rl.spec.key)
    todo = [cell for cell in cells if finished.get(cell) is None]
    trained = dict(
        zip(
            todo,
            backend.map(_train, [(c, m, s, str(base_file)) for m, s in todo], desc=f"rl {c.task}", quiet=quiet),
            strict=True,
        )
    )
    runs = [finished.get(cell) or trained[cell] for cell in cells]
    return {
        "task": c.task,
        "runs": runs,
        "lfd": {"policy": rl.spec.key, **lfd_line(rl, dataset, base, c.eval_episodes)},
        "teacher": teacher_line(rl, dataset, c.robot, c.eval_episodes),
    }


def steps_to_reach(curve: Sequence[dict[str, Any]], level: float) -> float:
    """The first curve point's env steps with ``success_rate >= level`` (``inf`` if none)."""
    for row in curve:
        if row["success_rate"] is not None and row["success_rate"] >= level:
            return float(row["env_steps"])
    return math.inf


def _at(curve: Sequence[dict[str, Any]], steps: int, key: str) -> float:
    """``key`` at the last curve point at or before ``steps``."""
    rows = [r for r in curve if r["env_steps"] <= steps]
    value = rows[-1].get(key) if rows else None
    return math.nan if value is None else float(value)


def summary_rows(result: dict[str, Any], at_steps: Sequence[int]) -> list[dict[str, Any]]:
    """Per method (mean over seeds): success at each of ``at_steps`` (the learning curve), the success and main
    metrics of the kept model (``final``: the validation-best, see :mod:`policies.rl.training`) and the median env
    steps at which it was kept, the median env steps to 80 % of the teacher's success (``inf``: not within the
    budget) and the mean wall time (s)."""
    level = 0.8 * result["teacher"]["success_rate"]
    methods = list(dict.fromkeys(r["method"] for r in result["runs"]))
    rows = []
    for method in methods:
        runs = [r for r in result["runs"] if r["method"] == method]
        row: dict[str, Any] = {"method": method, "seeds": len(runs)}
        for s in at_steps:
            row[f"success_at_{s}"] = float(np.nanmean([_at(r["curve"], s, "success_rate") for r in runs]))
        for k in runs[0]["final"]:  # success_rate, then the task's metrics
            row[f"kept_{k}"] = float(np.nanmean([np.nan if r["final"][k] is None else r["final"][k] for r in runs]))
        row["kept_at_steps"] = float(np.median([r["details"].get("selected_env_steps", r["steps"]) for r in runs]))
        row["steps_to_80pct_teacher"] = float(np.median([steps_to_reach(r["curve"], level) for r in runs]))
        row["wall_s"] = float(np.mean([r["wall_s"] for r in runs]))
        rows.append(row)
    return rows


def plot_curves(result: dict[str, Any], path: Path) -> str:
    """Success rate and each main metric vs env steps: per method the mean over seeds, shaded from the lowest to the
    highest seed; dashed lines for the LfD policy and the teacher."""
    import matplotlib.pyplot as plt

    from policies.experiments import save_figure

    runs = result["runs"]
    keys = ["success_rate"] + [k for k in runs[0]["final"] if k != "success_rate"]
    fig, axes = plt.subplots(1, len(keys), figsize=(5 * len(keys), 3.6), squeeze=False)
    for ax, key in zip(axes[0], keys, strict=True):
        for method in dict.fromkeys(r["method"] for r in runs):
            curves = [r["curve"] for r in runs if r["method"] == method]
            steps = [row["env_steps"] for row in curves[0]]
            values = np.array([[np.nan if row[key] is None else row[key] for row in c] for c in curves], float)
            ax.plot(steps, np.nanmean(values, axis=0), label=method)
            ax.fill_between(steps, np.nanmin(values, axis=0), np.nanmax(values, axis=0), alpha=0.2)
        for name, style in (("lfd", "--"), ("teacher", ":")):
            value = result[name].get(key)
            if value is not None and np.isfinite(value):
                ax.axhline(value, color="k", linestyle=style, linewidth=1, label=name)
        ax.set_xlabel(f"env steps (agent, {runs[0]['agent_hz']:g} Hz)")
        ax.set_ylabel(key)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{result['task']}: SAC from scratch and warm starts ({len(runs)} runs)")
    return save_figure(fig, path)
