"""The RL report across tasks: rl-compare files in, the "RL report" JSON contract (docs/design.md "Result files"),
a markdown table, learning-curve figures and performance profiles out. ``force-envs rl-report`` is its command line.

Per task and method (a method trained with a demos count ``details["demos"]`` is its own method, labelled
``method@demos``): the learning curve across seeds, at every env-steps value all the method's runs evaluated, as the
mean and a 95 % bootstrap interval (:func:`policies.rl.statistics.curve_band`) of the success rate and of the task's
**main metric**; and the env steps to 80 % of the teacher's success (median over seeds of each run's first curve
point with ``success_rate >= 0.8 * teacher``, :func:`policies.rl.compare.steps_to_reach`; ``"> N"`` when the median
run never reached it within its budget of N env steps).

The main metric is the first of the task's card's ``metrics`` (:func:`policies.tasks.registry.card`), or, when the
runs do not carry that key (files from before a card's keys changed, a task without a card), the first metric the
runs' ``final`` holds after ``success_rate`` (train.py writes them in the card's order), with a note. Its direction
(:func:`policies.tasks.card.higher_is_better`): keys ending in ``_rate`` or ``_fraction`` are in [0, 1] and higher
is better (docs/design.md "Result files"); every other key (an RMSE, a time, an error, a force) is lower-is-better.

Aggregate (Agarwal et al. 2021, :mod:`policies.rl.statistics`): each run's score is its kept model's main metric
(``final``, the validation-selected model on the evaluation episodes) normalised between scratch's mean ``final``
and the teacher's, higher is better (:func:`~policies.rl.statistics.normalise`: 0 scratch, 1 teacher). A task
where that scale is undefined (no scratch runs, no teacher value, teacher equal to scratch) is left out of the
aggregate, and so is a run whose metric is NaN; the markdown notes name both. Per method: the IQM and the mean of
the scores pooled over runs x tasks and the probability of improvement over scratch (all scratch runs of the task,
any demos count) and over the LfD policy (the file's ``lfd`` line, one value per task), each with a 95 %
stratified-bootstrap interval; a method that is the reference itself (scratch; ``lfd``, the LfD line's own entry)
has ``null`` there. The LfD line has one evaluation per task and no seeds, so its interval is a point.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from force_envs.atomic_file import atomic_open, write_json, write_text
from policies.rl import statistics as st
from policies.rl.compare import steps_to_reach
from policies.tasks.card import higher_is_better

#: Env steps of the markdown table's columns.
AT_STEPS = (0, 10_000, 25_000, 50_000)
#: The share of the teacher's success rate that ``steps_to_80pct_teacher`` waits for.
TEACHER_SHARE = 0.8
#: The aggregate entry of the LfD line (and the label of the reference of ``p_beats_lfd``).
LFD = "lfd"
SCRATCH = "scratch"


def method_label(method: str, demos: int | None) -> str:
    """A method's label: its name, with ``@demos`` when its runs record a demos count."""
    return method if demos is None else f"{method}@{demos}"


def run_demos(run: dict[str, Any]) -> int | None:
    """The demos count a run records (``run["demos"]`` or ``run["details"]["demos"]``), ``None`` if none."""
    return run.get("demos", run.get("details", {}).get("demos"))


def _number(value: Any) -> float:
    return math.nan if value is None else float(value)


@dataclass(frozen=True)
class TaskResult:
    """One task's rl-compare output (the runs of several files of that task merged), and where it came from."""

    task: str
    runs: list[dict[str, Any]]
    lfd: dict[str, Any]
    teacher: dict[str, Any]
    sources: list[str]


def result_files(paths: Sequence[str | Path]) -> list[Path]:
    """``paths`` with each folder replaced by its ``*.json`` files (sorted)."""
    files: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            files += sorted(p.glob("*.json"))
        elif p.is_file():
            files.append(p)
        else:
            raise FileNotFoundError(f"{p}: no such file or folder")
    if not files:
        raise FileNotFoundError(f"no rl-compare JSON files in {[str(p) for p in paths]}")
    return files


def _check(data: Any, source: Path) -> None:
    """A ``ValueError`` naming ``source`` unless ``data`` is an rl-compare result with runs."""
    missing = {"task", "runs", "lfd", "teacher"} - set(data) if isinstance(data, dict) else {"an object"}
    if missing:
        raise ValueError(f"{source}: not an rl-compare result (missing {sorted(missing)})")
    if not data["runs"]:
        raise ValueError(f"{source}: no runs")
    for run in data["runs"]:
        lacks = {"method", "seed", "curve", "final"} - set(run)
        if lacks or not run["curve"]:
            raise ValueError(f"{source}: a run lacks {sorted(lacks) or ['curve points']}")


def load_results(paths: Sequence[str | Path]) -> list[TaskResult]:
    """Every task's rl-compare result from ``paths`` (files or folders), in order of first appearance.

    Files of one task are merged when no (method, demos, seed) run appears twice and their ``lfd`` and ``teacher``
    lines agree; otherwise a ``ValueError`` names the files (pass one of them)."""
    out: dict[str, TaskResult] = {}
    for source in result_files(paths):
        data = json.loads(source.read_text())
        _check(data, source)
        task = data["task"]
        if task not in out:
            out[task] = TaskResult(task, list(data["runs"]), data["lfd"], data["teacher"], [str(source)])
            continue
        known = out[task]
        keys = {(r["method"], run_demos(r), r["seed"]) for r in known.runs}
        repeated = sorted(str(k) for k in keys & {(r["method"], run_demos(r), r["seed"]) for r in data["runs"]})
        if repeated or (known.lfd, known.teacher) != (data["lfd"], data["teacher"]):
            why = f"both hold runs {repeated[:3]}" if repeated else "their lfd / teacher lines differ"
            raise ValueError(f"{task}: {source} and {known.sources[0]} are two comparisons ({why}); pass one")
        known.runs.extend(data["runs"])
        known.sources.append(str(source))
    return list(out.values())


def main_metric(result: TaskResult) -> tuple[str, str | None]:
    """The task's main metric (module docstring) and a note when it is not the card's first metric."""
    from policies.tasks.registry import card

    try:
        wanted: str | None = next(iter(card(result.task).metrics))
    except (KeyError, StopIteration):
        wanted = None
    if wanted is not None and all(wanted in r["final"] for r in result.runs):
        return wanted, None
    own = next((k for k in result.runs[0]["final"] if k != "success_rate"), None)
    if own is None or not all(own in r["final"] for r in result.runs):
        raise ValueError(f"{result.task}: the runs carry no common metric besides success_rate")
    why = "has no card" if wanted is None else f"runs lack the card's main metric {wanted!r}"
    return own, f"{result.task}: {why}; main metric {own!r}, the runs' first"


def _groups(runs: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Runs by method label, in order of first appearance."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for run in runs:
        groups.setdefault(method_label(run["method"], run_demos(run)), []).append(run)
    return groups


def steps_to_teacher(runs: Sequence[dict[str, Any]], teacher_success: float) -> int | str | None:
    """``steps_to_80pct_teacher``: the median over ``runs`` of the env steps to ``TEACHER_SHARE`` of the teacher's
    success; ``"> N"`` (N the runs' budget) when the median run never reached it; ``None`` without a teacher value."""
    if not math.isfinite(teacher_success):
        return None
    median = float(np.median([steps_to_reach(r["curve"], TEACHER_SHARE * teacher_success) for r in runs]))
    if math.isfinite(median):
        return int(median)
    return f"> {max(int(r.get('steps', r['curve'][-1]['env_steps'])) for r in runs)}"


def method_entry(
    runs: Sequence[dict[str, Any]], metric: str, teacher_success: float, *, n_resamples: int, rng: np.random.Generator
) -> dict[str, Any]:
    """One ``methods`` entry of the contract: the curve's means and intervals at the env steps every run has."""
    by_steps = [{row["env_steps"]: row for row in r["curve"]} for r in runs]
    steps = sorted(set.intersection(*(set(rows) for rows in by_steps)))
    if not steps:
        label = method_label(runs[0]["method"], run_demos(runs[0]))
        raise ValueError(f"{runs[0].get('task', '?')}: the {label} runs share no curve point (env steps)")
    point: list[dict[str, Any]] = [{"env_steps": s} for s in steps]
    for key in ("success_rate", metric):
        values = [[_number(rows[s].get(key)) for s in steps] for rows in by_steps]
        band = st.curve_band(values, n_resamples=n_resamples, rng=rng)
        for j, row in enumerate(point):
            row[f"{key}_mean"] = band.value[j]
            row[f"{key}_ci"] = [band.low[j], band.high[j]]
    return {
        "method": runs[0]["method"],
        "demos": run_demos(runs[0]),
        "seeds": len(runs),
        "curve": point,
        "steps_to_80pct_teacher": steps_to_teacher(runs, teacher_success),
    }


@dataclass(frozen=True)
class TaskScores:
    """One task's normalised scores (:mod:`policies.rl.statistics`): per label the finite scores of its runs, those
    of every scratch run, and the LfD line's (``None`` if it has no finite metric)."""

    runs: dict[str, np.ndarray]
    scratch: np.ndarray
    lfd: float | None


def task_scores(result: TaskResult, metric: str) -> tuple[TaskScores | None, list[str]]:
    """The normalised scores of ``result`` (``None`` when the task's scale is undefined) and notes on what was left
    out."""

    def finals(runs: Sequence[dict[str, Any]]) -> np.ndarray:
        return np.array([_number(r["final"][metric]) for r in runs])

    scratch = finals([r for r in result.runs if r["method"] == SCRATCH])
    scratch = scratch[np.isfinite(scratch)]
    teacher = _number(result.teacher.get(metric))
    left_out = f"{result.task}: not in the aggregate"
    if not scratch.size:
        return None, [f"{left_out} (no scratch run with a finite {metric})"]
    if not math.isfinite(teacher):
        return None, [f"{left_out} (the teacher reports no {metric})"]
    m_scratch, higher = float(np.mean(scratch)), higher_is_better(metric)
    try:
        scratch_scores = st.normalise(scratch, m_scratch, teacher, higher)
    except ValueError as exc:
        return None, [f"{left_out} ({exc})"]
    runs, notes = {}, []
    for label, group in _groups(result.runs).items():
        v = finals(group)
        if not np.isfinite(v).all():
            notes.append(
                f"{result.task}: {label}: {int(np.sum(~np.isfinite(v)))} of {v.size} runs with a NaN "
                f"{metric} left out of the aggregate"
            )
        if np.isfinite(v).any():
            runs[label] = st.normalise(v[np.isfinite(v)], m_scratch, teacher, higher)
    lfd = _number(result.lfd.get(metric))
    lfd_score = float(st.normalise(lfd, m_scratch, teacher, higher)) if math.isfinite(lfd) else None
    return TaskScores(runs, scratch_scores, lfd_score), notes


def _json_estimate(e: st.Estimate | None) -> tuple[float | None, list[float | None]]:
    """``(value, [low, high])``, ``None`` throughout for no estimate."""
    return (None, [None, None]) if e is None else (e.value, [e.low, e.high])


@dataclass
class Report:
    """The report: ``contract`` (the JSON), each task's main metric, the aggregate's intervals and performance
    profiles by label, and the notes."""

    contract: dict[str, Any]
    metrics: dict[str, str]
    intervals: dict[str, dict[str, Any]]
    profiles: dict[str, st.Profile]
    notes: list[str] = field(default_factory=list)
    n_resamples: int = st.N_RESAMPLES
    seed: int = 0


def _aggregate_entry(
    label: str,
    strata: dict[str, np.ndarray],
    scores: dict[str, TaskScores],
    *,
    n_resamples: int,
    rng: np.random.Generator,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """One ``aggregate`` entry and its intervals (also those of the probabilities)."""
    kw = {"n_resamples": n_resamples, "rng": rng}
    out: dict[str, Any] = {"tasks": len(strata), "runs": sum(v.size for v in strata.values())}
    if strata:
        out["iqm"] = st.aggregate(strata, "iqm", **kw)
        out["mean"] = st.aggregate(strata, "mean", **kw)
        vs_scratch = [t for t in strata if scores[t].scratch.size]
        if label.partition("@")[0] != SCRATCH and vs_scratch:
            out["p_beats_scratch"] = st.probability_of_improvement(
                {t: strata[t] for t in vs_scratch}, {t: scores[t].scratch for t in vs_scratch}, **kw
            )
        vs_lfd = [t for t in strata if scores[t].lfd is not None]
        if label != LFD and vs_lfd:
            out["p_beats_lfd"] = st.probability_of_improvement(
                {t: strata[t] for t in vs_lfd}, {t: [scores[t].lfd] for t in vs_lfd}, **kw
            )
    iqm, iqm_ci = _json_estimate(out.get("iqm"))
    mean, mean_ci = _json_estimate(out.get("mean"))
    entry = {
        "method": label,
        "iqm": iqm,
        "iqm_ci": iqm_ci,
        "mean": mean,
        "mean_ci": mean_ci,
        "p_beats_scratch": _json_estimate(out.get("p_beats_scratch"))[0],
        "p_beats_lfd": _json_estimate(out.get("p_beats_lfd"))[0],
    }
    return entry, out


def build_report(
    results: Sequence[TaskResult], *, n_resamples: int = st.N_RESAMPLES, seed: int = 0, profile_points: int = 81
) -> Report:
    """The report of ``results`` (module docstring); every interval from one generator seeded with ``seed``, used
    in a fixed order, so the same files and seed give the same report."""
    rng = np.random.default_rng(seed)
    tasks, metrics, notes, scores = [], {}, [], {}
    for result in results:
        metric, note = main_metric(result)
        metrics[result.task] = metric
        notes += [note] if note else []
        teacher_success = _number(result.teacher.get("success_rate"))
        methods = [
            method_entry(runs, metric, teacher_success, n_resamples=n_resamples, rng=rng)
            for runs in _groups(result.runs).values()
        ]
        tasks.append({"task": result.task, "methods": methods, "lfd": result.lfd, "teacher": result.teacher})
        task_score, task_notes = task_scores(result, metric)
        notes += task_notes
        if task_score is not None:
            scores[result.task] = task_score
    labels = list(dict.fromkeys(label for result in results for label in _groups(result.runs)))
    strata_of = {label: {t: s.runs[label] for t, s in scores.items() if label in s.runs} for label in labels}
    strata_of[LFD] = {t: np.array([s.lfd]) for t, s in scores.items() if s.lfd is not None}
    aggregate, intervals, profiles = [], {}, {}
    pooled = np.concatenate([v for strata in strata_of.values() for v in strata.values()] or [np.zeros(0)])
    low, high = np.min(pooled, initial=0.0), np.max(pooled, initial=1.0)  # the scores and [0, 1], and a margin
    taus = np.linspace(low - 0.05 * (high - low), high + 0.05 * (high - low), profile_points)
    for label, strata in strata_of.items():
        entry, intervals[label] = _aggregate_entry(label, strata, scores, n_resamples=n_resamples, rng=rng)
        aggregate.append(entry)
        if strata:
            profiles[label] = st.performance_profile(strata, taus, n_resamples=n_resamples, rng=rng)
    return Report({"tasks": tasks, "aggregate": aggregate}, metrics, intervals, profiles, notes, n_resamples, seed)


def steps_label(steps: int | str | None) -> str:
    """Env steps for a table: ``12.5k``; ``"> 50000"`` as ``> 50k``; ``None`` as ``-``."""
    if steps is None:
        return "-"
    if isinstance(steps, str):
        return "> " + steps_label(int(steps.removeprefix("> ")))
    return f"{steps / 1000:g}k" if steps >= 1000 else str(steps)


def _cell(value: float | None, ci: Sequence[float | None] | None = None, fmt: str = ".3g") -> str:
    if value is None or not math.isfinite(value):
        return "-"
    if ci is None or ci[0] is None or ci[1] is None:
        return format(value, fmt)
    return f"{value:{fmt}} [{ci[0]:{fmt}}, {ci[1]:{fmt}}]"


def _at(curve: Sequence[dict[str, Any]], steps: int) -> dict[str, Any] | None:
    """The last curve point at or below ``steps``; ``None`` before the first point or past the curve's end."""
    rows = [p for p in curve if p["env_steps"] <= steps]
    return rows[-1] if rows and steps <= curve[-1]["env_steps"] else None


def _curve_row(entry: dict[str, Any], metric: str, at_steps: Sequence[int]) -> list[str]:
    points = [_at(entry["curve"], s) for s in at_steps]
    cells = [_cell(p["success_rate_mean"], p["success_rate_ci"], ".2f") if p else "-" for p in points]
    cells += [_cell(p[f"{metric}_mean"], p[f"{metric}_ci"]) if p else "-" for p in points]
    return [str(entry["seeds"]), *cells, steps_label(entry["steps_to_80pct_teacher"])]


def _line_row(line: dict[str, Any], metric: str, at_steps: Sequence[int]) -> list[str]:
    success, value = _number(line.get("success_rate")), _number(line.get(metric))
    return ["-", *[_cell(success, fmt=".2f")] * len(at_steps), *[_cell(value)] * len(at_steps), "-"]


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header), *("| " + " | ".join(r) + " |" for r in rows)]


def markdown(report: Report, at_steps: Sequence[int] = AT_STEPS) -> str:
    """The README tables: per task x method the success and main metric at ``at_steps`` with their intervals and
    the steps to 80 % of the teacher, the LfD and teacher lines below each task; then the aggregate."""
    labels = [e["method"] for e in report.contract["aggregate"] if e["method"] != LFD]
    header = [
        "task",
        "main metric",
        "method",
        "seeds",
        *(f"success @{steps_label(s)}" for s in at_steps),
        *(f"main @{steps_label(s)}" for s in at_steps),
        "steps to 80 % teacher",
    ]
    rows = []
    for task in report.contract["tasks"]:
        metric = report.metrics[task["task"]]
        name = f"{metric} ({'higher' if higher_is_better(metric) else 'lower'} is better)"
        entries = {method_label(e["method"], e["demos"]): e for e in task["methods"]}
        missing = ["-"] * (2 + 2 * len(at_steps))
        for label in labels:
            cells = _curve_row(entries[label], metric, at_steps) if label in entries else missing
            rows.append([task["task"], name, label, *cells])
        rows += [[task["task"], name, line, *_line_row(task[line], metric, at_steps)] for line in (LFD, "teacher")]
    agg_rows = []
    for e in report.contract["aggregate"]:
        i = report.intervals[e["method"]]
        agg_rows.append(
            [
                e["method"],
                str(i["tasks"]),
                str(i["runs"]),
                *(_cell(*_json_estimate(i.get(k)), ".2f") for k in ("iqm", "mean", "p_beats_scratch", "p_beats_lfd")),
            ]
        )
    interval = f"95 % percentile-bootstrap interval; {report.n_resamples} resamples, seed {report.seed}"
    lines = [
        "### Learning curves",
        "",
        *_table(header, rows),
        "",
        f"Mean over seeds [{interval}; seeds resampled], each at the last curve point at or below the column's "
        'env steps ("-": no such method on the task, or its runs end before that step). Steps to 80 % teacher: '
        'the median over seeds of the first curve point with success >= 0.8 x the teacher\'s; "> N": the '
        "median run never reached it within its N env steps. lfd / teacher: one evaluation each, no interval.",
        "",
        "### Aggregate (normalised main metric: 0 scratch, 1 teacher)",
        "",
        *_table(["method", "tasks", "runs", "IQM", "mean", "P(beats scratch)", "P(beats LfD)"], agg_rows),
        "",
        f"Each run's kept model (`final`), its main metric normalised as (m - m_scratch) / |m_teacher - "
        f"m_scratch|, signed so higher is better; IQM and mean pooled over runs x tasks, P(X > Y) the "
        f"Mann-Whitney probability averaged over tasks (Agarwal et al. 2021); [{interval}; stratified: "
        "seeds resampled within each task]. lfd: one evaluation per task, so its interval is a point.",
    ]
    if report.notes:
        lines += ["", "Notes:", *(f"- {n}" for n in report.notes)]
    return "\n".join(lines) + "\n"


def _save(fig: Any, path: Path) -> str:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=120)
    plt.close(fig)
    return str(path)


def plot_task(report: Report, task: str, path: Path) -> str:
    """``task``'s learning curves: success and main metric vs env steps, per method the mean over seeds with its
    95 % band; dashed the LfD policy, dotted the teacher."""
    import matplotlib.pyplot as plt

    entry = next(t for t in report.contract["tasks"] if t["task"] == task)
    metric = report.metrics[task]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, key in zip(axes, ("success_rate", metric), strict=True):
        for m in entry["methods"]:
            steps = [p["env_steps"] for p in m["curve"]]
            ci = np.array([[_number(v) for v in p[f"{key}_ci"]] for p in m["curve"]])
            ax.plot(
                steps,
                [_number(p[f"{key}_mean"]) for p in m["curve"]],
                label=f"{method_label(m['method'], m['demos'])} ({m['seeds']} seeds)",
            )
            ax.fill_between(steps, ci[:, 0], ci[:, 1], alpha=0.2)
        for line, style in ((LFD, "--"), ("teacher", ":")):
            value = _number(entry[line].get(key))
            if math.isfinite(value):
                ax.axhline(value, color="k", linestyle=style, linewidth=1, label=line)
        ax.set_xlabel("env steps")
        ax.set_ylabel(key)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{task}: mean over seeds, 95 % bootstrap band")
    return _save(fig, path)


def plot_profiles(report: Report, path: Path) -> str:
    """The performance profiles: per method the fraction of runs whose normalised score exceeds tau, with its 95 %
    stratified-bootstrap band."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for label, profile in report.profiles.items():
        ax.plot(profile.taus, profile.fraction.value, label=label)
        ax.fill_between(profile.taus, profile.fraction.low, profile.fraction.high, alpha=0.2)
    for x in (0.0, 1.0):
        ax.axvline(x, color="k", linewidth=0.8, linestyle=":")
    ax.set_xlabel("normalised main metric tau (0 scratch, 1 teacher)")
    ax.set_ylabel("fraction of runs with score > tau")
    ax.grid(alpha=0.3)
    if report.profiles:
        ax.legend(fontsize=8)
    else:
        ax.set_title("no task with a defined scratch-teacher scale")
    return _save(fig, path)


def figure_files(tasks: Sequence[str], plots: Path) -> list[Path]:
    """Where the figures go: ``rl_report_<task>.png`` per task, then ``rl_report_profile.png``."""
    return [plots / f"rl_report_{task}.png" for task in tasks] + [plots / "rl_report_profile.png"]


def output_files(
    tasks: Sequence[str], json_file: Path | None, markdown_file: Path | None, plots: Path | None
) -> list[Path]:
    """Every file :func:`write_report` writes for ``tasks``."""
    return [p for p in (json_file, markdown_file) if p is not None] + (
        [] if plots is None else figure_files(tasks, plots)
    )


def refuse_overwrite(paths: Sequence[Path], overwrite: bool) -> None:
    """A ``FileExistsError`` naming the ``paths`` that exist, unless ``overwrite``."""
    existing = [str(p) for p in paths if p.exists()]
    if existing and not overwrite:
        raise FileExistsError(f"{', '.join(existing)}: exists; pass --overwrite to replace")


def write_report(
    report: Report,
    json_file: Path | None,
    markdown_file: Path | None,
    plots: Path | None,
    at_steps: Sequence[int] = AT_STEPS,
    overwrite: bool = False,
) -> list[str]:
    """Write the JSON contract, the markdown and the figures (each atomically); returns the paths written.

    Raises:
        FileExistsError: an output exists and not ``overwrite`` (checked before anything is written).
    """
    tasks = [t["task"] for t in report.contract["tasks"]]
    targets = output_files(tasks, json_file, markdown_file, plots)
    refuse_overwrite(targets, overwrite)
    if json_file is not None:
        write_json(str(json_file), report.contract)
    if markdown_file is not None:
        write_text(markdown_file, markdown(report, at_steps))
    if plots is not None:
        figures = figure_files(tasks, plots)
        for task, path in zip(tasks, figures, strict=False):
            plot_task(report, task, path)
        plot_profiles(report, figures[-1])
    return [str(p) for p in targets]
