"""Every (task, policy, condition, seed) cell of a sweep, on local worker processes or as Ray tasks.

A sweep runs in three stages, each a batch of independent jobs handed to one :class:`Backend`:

1. record: each task's teacher dataset per sensing condition (cached under ``data_root`` by
   :func:`policies.experiments.cached_dataset`);
2. fit: each (task, policy, condition) once, saved to ``work_dir`` (the fit is seeded, so the file is the same on
   every backend);
3. evaluate: each (task, policy, condition, seed) cell, ``episodes`` episodes from env seed ``seed * 1000`` on; where
   a policy fixes its evaluation episodes by reset options (Polish's held-out paths), cell ``seed`` takes episodes
   ``seed * episodes`` onwards, so seeds differ there too.

A condition is a name of :data:`policies.robustness.CONDITIONS` (``ideal``, ``paper_sensor``,
``paper_sensor_randomised``, ``double_noise``): its ``gym.make`` keywords reach every env of its cells, the
teacher's recording included (a demonstration recorded with a noisy sensor is what the papers had); a seed's
episodes have the same env seeds in every condition.

Every job is a pure function of its arguments (seeded recording, fit and episodes; one BLAS thread per worker), so
the local and the Ray backend give identical cells. ``LocalBackend(workers)`` uses a
:class:`concurrent.futures.ProcessPoolExecutor` (spawned processes: MuJoCo state is never forked);
``RayBackend(address)`` runs the same functions as ``ray.remote`` tasks (``address=None`` starts a local Ray, so the
same command runs on a laptop and on a cluster; ``ray`` is the optional ``[scale]`` extra).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from tqdm.auto import tqdm

#: One BLAS / OpenMP thread per worker: the problems are small and the workers already use every core.
SINGLE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class Backend(Protocol):
    """Runs ``fn(*args)`` for each args tuple, returning the results in order."""

    name: str

    def map(self, fn: Callable[..., Any], jobs: Sequence[tuple], desc: str, quiet: bool) -> list[Any]: ...

    def close(self) -> None: ...


def _single_threaded() -> None:
    os.environ.update(SINGLE_THREAD)


class LocalBackend:
    """``workers`` spawned local processes (``workers=1`` runs in this process). The pool is started by the first
    :meth:`map` and kept for the next ones (each worker imports the packages once: ~4 s here), until
    :meth:`close`."""

    name = "local"

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def map(self, fn: Callable[..., Any], jobs: Sequence[tuple], desc: str, quiet: bool) -> list[Any]:
        bar = tqdm(total=len(jobs), desc=desc, disable=True if quiet else None)
        if self.workers == 1:
            out = []
            for job in jobs:
                out.append(fn(*job))
                bar.update()
            bar.close()
            return out
        if self._pool is None:
            ctx = multiprocessing.get_context("spawn")
            self._pool = ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_single_threaded)
        futures = [self._pool.submit(fn, *job) for job in jobs]
        for f in futures:
            f.add_done_callback(lambda _: bar.update())
        out = [f.result() for f in futures]
        bar.close()
        return out

    def close(self) -> None:
        """Stop the worker processes (a later :meth:`map` starts new ones)."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


class RayBackend:
    """The same jobs as Ray tasks on the cluster at ``address`` (``None``: start a local one)."""

    name = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        try:
            import ray
        except ImportError as exc:  # pragma: no cover - depends on the extra
            raise SystemExit("--ray needs the optional extra: pip install 'force_envs[scale]'") from exc
        self._ray = ray
        if not ray.is_initialized():
            root = str(Path(__file__).resolve().parents[1])
            ray.init(
                address=address,
                num_cpus=num_cpus if address is None else None,
                include_dashboard=False,
                log_to_driver=False,
                runtime_env={"env_vars": {**SINGLE_THREAD, "PYTHONPATH": root}},
            )

    def map(self, fn: Callable[..., Any], jobs: Sequence[tuple], desc: str, quiet: bool) -> list[Any]:
        remote = self._ray.remote(fn)
        refs = [remote.remote(*job) for job in jobs]
        bar = tqdm(total=len(refs), desc=desc, disable=True if quiet else None)
        pending = list(refs)
        while pending:
            done, pending = self._ray.wait(pending, num_returns=1)
            bar.update(len(done))
        bar.close()
        return self._ray.get(refs)

    def close(self) -> None:
        """Disconnect from Ray (and stop the local Ray this backend started)."""
        self._ray.shutdown()


@dataclass(frozen=True)
class Sweep:
    """What to run: ``tasks`` x their ``policies`` (names; ``None`` = all registered) x ``conditions`` (names of
    :data:`policies.robustness.CONDITIONS`) x ``seeds`` (0..seeds-1), ``episodes`` per cell, on ``robot``; datasets
    of ``demos`` demonstrations (``None``: the policy's quick size when ``quick`` else the paper's number) cached
    under ``data_root``; fitted policies saved under ``work_dir``."""

    tasks: tuple[str, ...]
    policies: tuple[str, ...] | None
    seeds: int
    episodes: int
    robot: str
    data_root: Path
    work_dir: Path
    quick: bool = False
    conditions: tuple[str, ...] = ("ideal",)


def _record(data_root: str, task: str, robot: str, episodes: int, options: tuple, condition: str) -> str:
    from policies.experiments import cached_dataset
    from policies.robustness import condition as keywords

    cached_dataset(Path(data_root), task, robot, episodes, 0, keywords(condition), True, **dict(options))
    return task


def _fit(
    data_root: str, work_dir: str, task: str, name: str, robot: str, episodes: int, options: tuple, condition: str
) -> str:
    import policies
    from policies.experiments import cached_dataset
    from policies.robustness import condition as keywords
    from policies.tasks.registry import get_policy

    spec = get_policy(task, name)
    datasets = {
        d: cached_dataset(Path(data_root), d, robot, episodes, 0, keywords(condition), True, **dict(options))
        for d in spec.datasets
    }
    path = Path(work_dir) / f"{task}_{name}_{condition}.npz"
    return str(policies.save(spec.fit_from(datasets, seed=0), path, label=spec.key))


def _evaluate(
    policy_file: str,
    task: str,
    name: str,
    condition: str,
    seed: int,
    episodes: int,
    robot: str,
    data_root: str,
    demos: int,
    options: tuple,
) -> dict[str, Any]:
    import policies
    from policies.evaluation import evaluate_policy
    from policies.experiments import cached_dataset
    from policies.robustness import condition as keywords
    from policies.robustness import evaluation_spec
    from policies.tasks.registry import card

    # the task's per-episode options (seed 003's demonstration reference) come from its own recording
    own = {task: cached_dataset(Path(data_root), task, robot, demos, 0, keywords(condition), True, **dict(options))}
    spec = evaluation_spec(card(task), card(task).policy(name), own)
    ev, _ = evaluate_policy(
        spec,
        policies.load(policy_file),
        episodes,
        seed * 1000,
        robot,
        keywords(condition),
        quiet=True,
        first_episode=seed * episodes,
    )
    return {
        "task": task,
        "policy": name,
        "condition": condition,
        "seed": seed,
        "episodes": episodes,
        "success_rate": ev.success_rate,
        "metrics": ev.metrics,
    }


def run_sweep(sweep: Sweep, backend: Backend, quiet: bool = False) -> list[dict[str, Any]]:
    """Record, fit and evaluate every cell of ``sweep`` on ``backend``; the cells in (task, policy, condition, seed)
    order."""
    from demos.teachers import TEACHERS
    from policies.robustness import condition as keywords
    from policies.tasks.registry import policies_of

    if not sweep.conditions:
        raise ValueError("a sweep needs at least one sensing condition")
    for condition in sweep.conditions:
        keywords(condition)  # ValueError naming the known ones
    conditions = tuple(dict.fromkeys(sweep.conditions))
    pairs = []
    for task in sweep.tasks:
        specs = policies_of(task)
        names = list(specs) if sweep.policies is None else [n for n in sweep.policies if n in specs]
        if not names:
            raise ValueError(
                f"task {task!r} has none of the policies {list(sweep.policies or [])}; registered: {sorted(specs)}"
            )
        pairs += [specs[n] for n in names]
    sizes = {}
    for spec in pairs:
        demos = spec.quick_episodes if sweep.quick else TEACHERS[spec.task].paper_episodes
        options = spec.quick_teacher_options if sweep.quick else ()
        for d in spec.datasets:
            sizes[(spec.task, d)] = (demos, options)
    data, work = str(sweep.data_root), str(sweep.work_dir)
    sweep.work_dir.mkdir(parents=True, exist_ok=True)
    datasets = sorted({(d, *sizes[(t, d)]) for t, d in sizes})
    backend.map(_record, [(data, d, sweep.robot, n, o, c) for d, n, o in datasets for c in conditions], "record", quiet)
    fits = [(s, c) for s in pairs for c in conditions]
    files = backend.map(
        _fit,
        [(data, work, s.task, s.name, sweep.robot, *sizes[(s.task, s.datasets[0])], c) for s, c in fits],
        "fit",
        quiet,
    )
    cells = [
        (f, s.task, s.name, c, seed, sweep.episodes, sweep.robot, data, *sizes[(s.task, s.task)])
        for f, (s, c) in zip(files, fits, strict=True)
        for seed in range(sweep.seeds)
    ]
    return backend.map(_evaluate, cells, "evaluate", quiet)


def markdown_table(cells: Sequence[dict[str, Any]]) -> str:
    """One row per cell: task, policy, condition, seed, episodes, success rate and the task's main metrics (its
    card's ``metrics``, under their result keys; ``-`` where a cell's task has not that one). Every other metric
    stays in the cell's ``metrics`` (the JSON)."""
    from policies.tasks.registry import card

    keys = list(dict.fromkeys(k for c in cells for k in card(c["task"]).metrics))
    head = "| task | policy | condition | seed | episodes | success_rate | " + " | ".join(keys) + " |"
    rule = "|" + "---|" * (6 + len(keys))
    rows = []
    for c in cells:
        main = card(c["task"]).main_metrics(c["metrics"])
        values = [f"{main[k]:.4g}" if k in main else "-" for k in keys]
        rows.append(
            f"| {c['task']} | {c['policy']} | {c.get('condition', 'ideal')} | {c['seed']} | {c['episodes']} | "
            f"{c['success_rate']:.3f} | " + " | ".join(values) + " |"
        )
    return "\n".join([head, rule, *rows]) + "\n"
