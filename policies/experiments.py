"""Paper experiments end to end (record if the dataset is missing, fit, evaluate), printed beside the paper.

An :class:`Experiment` is registered by its task package (``EXPERIMENTS`` in ``policies/tasks/<task>/``) and run by
``force-envs reproduce NAME``. Its ``run(context) -> list[Row]`` does the work; :func:`result` shapes the rows into the
result-file contract (README, "Result files")::

    {"experiment", "seed_paper", "source", "quick", "wall_s", "plots": [...],
     "rows": [{"label", "variant": {gym.make keywords}, "episodes", "ours": {metric: value},
               "paper": {metric: value}, ...extra row fields such as "seen"}]}

``"paper"`` holds only what the paper prints. Metric keys are snake_case with the unit as suffix (``_s``, ``_m``,
``_mm``, ``_deg``, ``_n``, ``_j``); rates and fractions lie in [0, 1] and end in ``_rate`` / ``_fraction``.

Every experiment also runs under a sensing condition (``force-envs reproduce E --ft-noise paper``, docs/design.md
"Sensing and randomisation"): :attr:`Context.env_kwargs`, extra ``gym.make`` keywords that reach every env the
experiment builds (recordings, policy and teacher evaluations, its own envs) through :meth:`Context.variant` and
:meth:`Context.dataset`, and appear in every row's ``variant``. Without one the run is the paper's protocol.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from demos.provenance import recording_key
from demos.recorder import load_dataset, write_dataset
from demos.teachers import TEACHERS, record


@dataclass
class Context:
    """What an experiment run is given.

    Attributes:
        quick: a small version for tests and smoke runs (few demos and episodes), else the paper's protocol.
        data_root: folder of cached teacher datasets (recorded on first use, reused after).
        plots_dir: folder for figures (``None``: draw none).
        robot: ``"jaco"`` or ``"floating"``.
        seed: base seed of recordings and evaluations.
        quiet: no progress bars.
        plots: paths of the figures written (experiments append to it).
        env_kwargs: the sensing condition the whole run is under: extra ``gym.make`` keywords of every env the
            experiment builds, the teachers' recordings included (e.g. ``{"ft_noise": "paper"}``,
            ``{"ft_noise": "paper", "randomize_dynamics": True}``, ``{"ft_noise": "paper", "ft_noise_scale":
            2.0}``; empty, the default: the env's defaults, an ideal sensor and nominal dynamics). Experiments
            never read it directly: they pass every env's keywords through :meth:`variant` and record through
            :meth:`dataset`, and each row's ``variant`` comes from :meth:`variant` too, so it names the condition.
        tasks: the task cards a cross-task experiment (``robustness``) runs; ``None``, the default: its own default
            set. A single-task experiment refuses it (``force-envs reproduce --tasks``).
    """

    quick: bool
    data_root: Path
    plots_dir: Path | None = None
    robot: str = "jaco"
    seed: int = 0
    quiet: bool = False
    plots: list[str] = field(default_factory=list)
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    tasks: tuple[str, ...] | None = None

    def variant(self, task_variant: Mapping[str, Any] | None = None, **keywords: Any) -> dict[str, Any]:
        """The ``gym.make`` keywords of one env (or one row's ``variant``) under the run's condition:
        ``{**env_kwargs, **task_variant, **keywords}``. The experiment's own keywords win: a row that sets its own
        sensor (Glue's ``pcb_noisy``) keeps it, and the condition's ``ft_noise_scale`` then scales that one. With
        no condition it is the experiment's keywords alone (a new dict)."""
        return {**dict(self.env_kwargs), **dict(task_variant or {}), **keywords}

    def dataset(self, task: str, episodes: int, env_kwargs: Mapping[str, Any] | None = None, **options: Any) -> Any:
        """The ``MinariDataset`` of ``task``'s teacher with these settings, recorded under the run's condition
        (``env_kwargs`` merged by :meth:`variant`, so each condition's recording is cached apart): loaded from
        :attr:`data_root` when an identical recording is cached there, else recorded now (into its own folder,
        named by the settings)."""
        return cached_dataset(
            self.data_root, task, self.robot, episodes, self.seed, self.variant(env_kwargs), self.quiet, **options
        )

    def plot(self, name: str) -> Path | None:
        """Where to write the figure ``name`` (``None`` when plots are off); the path is listed in the result."""
        if self.plots_dir is None:
            return None
        path = self.plots_dir / name
        path.parent.mkdir(parents=True, exist_ok=True)
        self.plots.append(str(path))
        return path


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> str:
    """Lay out, write (PNG, ``dpi``) and close the matplotlib figure ``fig``; returns the path."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return str(path)


@dataclass(frozen=True)
class Row:
    """One table row: ``label``, the ``gym.make`` ``variant``, episodes run, our and the paper's metrics, and
    row fields of the experiment's own (``extra``, e.g. ``{"seen": True}``)."""

    label: str
    variant: dict[str, Any]
    episodes: int
    ours: dict[str, float]
    paper: dict[str, float] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "variant": self.variant,
            "episodes": self.episodes,
            "ours": self.ours,
            "paper": self.paper,
            **self.extra,
        }


@dataclass(frozen=True)
class Experiment:
    """A paper table or figure: ``name`` (the CLI argument), its ``task`` key, ``seed_paper`` (``"000"``...),
    ``source`` (the section, table or figure it reproduces), a one-line ``description`` and ``run``.

    ``table``: the experiment's own printed table of its rows (``None``: :func:`format_table`'s ours-beside-paper
    one). ``takes_condition``: whether ``run`` honours :attr:`Context.env_kwargs`; ``False`` for an experiment that
    sets the conditions itself (``robustness``), which ``force-envs reproduce`` then refuses a condition for."""

    name: str
    task: str
    seed_paper: str
    source: str
    description: str
    run: Callable[[Context], list[Row]]
    table: Callable[[Sequence[Row]], str] | None = None
    takes_condition: bool = True


def result(experiment: Experiment, rows: Sequence[Row], context: Context, wall_s: float) -> dict[str, Any]:
    """The result-file object of a finished run (see the module docstring)."""
    return {
        "experiment": experiment.name,
        "seed_paper": experiment.seed_paper,
        "source": experiment.source,
        "quick": context.quick,
        "wall_s": wall_s,
        "plots": list(context.plots),
        "rows": [r.as_dict() for r in rows],
    }


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int, float)):
        if not math.isfinite(value):
            return "nan"
        return f"{value:.3g}" if abs(value) < 1e4 else f"{value:.3e}"
    return str(value)


def format_table(experiment: Experiment, rows: Sequence[Row]) -> str:
    """Ours beside the paper's number for every row and metric (``-`` where the paper prints none), or the
    experiment's own :attr:`Experiment.table`."""
    if experiment.table is not None:
        return f"{experiment.name}: {experiment.description} ({experiment.source})\n" + experiment.table(rows)
    metrics = list(dict.fromkeys(m for r in rows for m in [*r.ours, *r.paper]))
    names = _row_names(rows)
    width = max([len(n) for n in names] + [5])
    cols = [max(len(m), 15) for m in metrics]
    head = f"{'row':{width}s}  " + "  ".join(f"{m:>{c}s}" for m, c in zip(metrics, cols, strict=True))
    sub = f"{'':{width}s}  " + "  ".join(f"{'ours | paper':>{c}s}" for c in cols)
    lines = [
        f"{experiment.name}: {experiment.description} ({experiment.source}, seed {experiment.seed_paper})",
        head,
        sub,
    ]
    for r, name in zip(rows, names, strict=True):
        cells = [
            f"{_fmt(r.ours.get(m)) + ' | ' + _fmt(r.paper.get(m)):>{c}s}" for m, c in zip(metrics, cols, strict=True)
        ]
        lines.append(f"{name:{width}s}  " + "  ".join(cells))
    return "\n".join(lines)


def _row_names(rows: Sequence[Row]) -> list[str]:
    """Each row's label, followed by the variant keywords that tell it from the other rows of the same label
    (``C clearance_scale=1.0``), so a table run at several settings prints which row is which."""
    names = []
    for r in rows:
        same = [o.variant for o in rows if o.label == r.label]
        keys = [k for k in r.variant if len({repr(v.get(k)) for v in same}) > 1]
        names.append(" ".join([r.label, *(f"{k}={r.variant[k]}" for k in keys)]))
    return names


def _settings_dir(
    task: str, robot: str, episodes: int, seed: int, env_kwargs: Mapping[str, Any], options: Mapping[str, Any]
) -> str:
    """The cache folder of one recording: its settings and :func:`demos.provenance.recording_key` (the recording
    code and physics versions), hashed."""
    key = json.dumps(
        {"env_kwargs": dict(env_kwargs), "options": dict(options), "recorded_by": recording_key()},
        sort_keys=True,
        default=str,
    )
    return f"{task}-{robot}-{episodes}ep-seed{seed}-{hashlib.sha1(key.encode()).hexdigest()[:8]}"


def cached_dataset(
    data_root: Path,
    task: str,
    robot: str,
    episodes: int,
    seed: int,
    env_kwargs: Mapping[str, Any] | None = None,
    quiet: bool = False,
    **options: Any,
) -> Any:
    """Load ``task``'s teacher dataset for these settings from ``data_root``, recording it first if it is not there.

    Each distinct (task, robot, episodes, seed, variant (a sensing condition's keywords included), teacher
    options) recording lives in its own folder under
    ``data_root``, so a cached dataset is never mixed up with another setting's; the folder name also hashes the
    code and physics versions that recorded it (:func:`demos.provenance.recording_key`), so a dataset recorded by
    an older teacher or another MuJoCo is never reused.
    """
    if task not in TEACHERS:
        raise ValueError(f"task must be one of {sorted(TEACHERS)}, got {task!r}")
    env_kwargs = dict(env_kwargs or {})
    root = Path(data_root) / _settings_dir(task, robot, episodes, seed, env_kwargs, options)
    dataset_id = TEACHERS[task].dataset_id
    with _exclusive(root):  # another process recording the same settings finishes first; this one then loads it
        if (root / dataset_id).exists():
            return load_dataset(dataset_id, root)
        settings = f"{robot}, seed {seed}" + "".join(f", {k}={v}" for k, v in {**env_kwargs, **options}.items())
        if not quiet:
            print(f"recording {task} teacher demonstrations ({settings}) into {root}", flush=True)
        run, env, successes = record(task, robot, episodes, seed, env_kwargs, **options)
        try:
            dataset = write_dataset(
                env,
                run,
                dataset_id,
                root,
                description=f"{TEACHERS[task].description}; "
                f"cached by policies.experiments ({settings}, {episodes} demos per setting)",
            )
        finally:
            env.close()
        if not quiet:
            print(f"recorded {len(successes)} {task} demos, {sum(successes)} successful", flush=True)
        return dataset


@contextmanager
def _exclusive(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``folder`` (created if missing) for the block: an advisory ``flock`` on a lock
    file beside it, released when the block ends or the process dies. Where ``fcntl`` is missing (Windows) it
    does not lock."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(folder.with_name(folder.name + ".lock"), "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
