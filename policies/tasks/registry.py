"""Which skill policies exist for which task, and which paper experiments reproduce them.

Each task package ``policies/tasks/<task>/`` (its module path is in :data:`TASK_PACKAGES`) defines

* ``POLICIES``: a tuple of :class:`PolicySpec`, one per policy a user can fit and evaluate (several where the paper
  compares controllers: seed 000's peg-in-hole A/B/C/D, seed 003's button conditions 1-4);
* ``EXPERIMENTS``: a tuple of :class:`policies.experiments.Experiment` (``force-envs reproduce`` runs them).

The registry imports a package on first use. A task key is a key of :data:`demos.teachers.TEACHERS`.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from demos.teachers import TEACHERS, Recording

if TYPE_CHECKING:
    from minari import MinariDataset

    from policies.experiments import Experiment
    from policies.protocol import TaskPolicy

#: Task key (of ``demos.teachers.TEACHERS``) -> the package holding its policies.
TASK_PACKAGES: dict[str, str] = {
    "polish": "policies.tasks.polish",
    "peg_in_hole": "policies.tasks.peg_in_hole",
    "iron": "policies.tasks.iron",
    "door_push_bar": "policies.tasks.door.push_bar",
    "door_lever_handle": "policies.tasks.door.lever_handle",
    "button": "policies.tasks.button",
    "glue": "policies.tasks.glue",
    "box_pick": "policies.tasks.box_pick",
}

FitFunction = Callable[..., "TaskPolicy"]


@dataclass(frozen=True)
class PolicySpec:
    """One registered policy of a task.

    Attributes:
        task: the task key (``demos.teachers.TEACHERS``).
        name: the policy's name within the task (``"lfd"``, ``"constant_force"``, ``"C"``, ...).
        fit: ``fit(datasets, seed=0, **options) -> TaskPolicy`` with ``datasets`` a mapping from each key of
            :attr:`datasets` to its loaded ``MinariDataset``.
        control, control_hz: the action mode and rate the policy acts in.
        description: one line for ``--help`` and tables (cite the paper's section).
        datasets: the teacher datasets the fit reads (default: the task's own).
        env_kwargs: ``gym.make`` keywords the policy is evaluated with (a variant, e.g. a moved button).
        reset_options: ``reset_options(episode_index) -> options`` for ``env.reset`` in evaluation (e.g. Polish's
            held-out paths); ``None`` for the task's own random draw.
        teacher: ``teacher(robot, episodes, seed, env_kwargs) -> demos.teachers.Recording`` that demonstrates the
            evaluation episodes (same seeds and reset options) for the side-by-side teacher figures; ``None``: the
            task's own ``demos.teachers.record``.
        quick_episodes: demonstrations per dataset for a quick fit (tests, ``--quick``).
        quick_teacher_options: teacher options of that quick recording (e.g. Polish's number of paths).
    """

    task: str
    name: str
    fit: FitFunction
    control: str
    control_hz: float
    description: str
    datasets: tuple[str, ...] = ()
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    reset_options: Callable[[int], dict[str, Any]] | None = field(default=None, compare=False)
    teacher: Callable[..., Recording] | None = field(default=None, compare=False)
    quick_episodes: int = 2
    quick_teacher_options: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        if self.task not in TEACHERS:
            raise ValueError(f"PolicySpec task {self.task!r} is not a teacher task ({sorted(TEACHERS)})")
        unknown = [d for d in self.datasets if d not in TEACHERS]
        if unknown:
            raise ValueError(f"PolicySpec {self.task}/{self.name}: unknown datasets {unknown}")
        if not self.datasets:
            object.__setattr__(self, "datasets", (self.task,))

    @property
    def task_env_id(self) -> str:
        """The registered env id (``force_envs/<Task>-v0``)."""
        return TEACHERS[self.task].env_id

    @property
    def key(self) -> str:
        """``task/name``: the id used by the CLI and stored in saved policies."""
        return f"{self.task}/{self.name}"

    def gym_kwargs(self, robot: str, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """``gym.make`` keywords of the evaluation env: the teacher's variant, this policy's variant, ``extra``."""
        return {
            "robot": robot,
            "control": self.control,
            "control_hz": self.control_hz,
            **dict(TEACHERS[self.task].env_kwargs),
            **dict(self.env_kwargs),
            **dict(extra or {}),
        }

    def fit_from(self, datasets: Mapping[str, MinariDataset], seed: int = 0, **options: Any) -> TaskPolicy:
        missing = [d for d in self.datasets if d not in datasets]
        if missing:
            raise ValueError(f"{self.key} needs the datasets of {missing}")
        return self.fit(datasets, seed=seed, **options)


def _package(task: str) -> Any:
    if task not in registered_tasks():
        raise KeyError(f"no policies registered for task {task!r}; tasks with policies: {registered_tasks()}")
    return importlib.import_module(TASK_PACKAGES[task])


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:  # a parent package is missing
        return False


def registered_tasks() -> list[str]:
    """Task keys with at least one registered policy (their package is installed)."""
    return sorted(task for task, module in TASK_PACKAGES.items() if _installed(module))


def policies_of(task: str) -> dict[str, PolicySpec]:
    """``{name: PolicySpec}`` of ``task`` (``KeyError`` naming the registered tasks for any other)."""
    return {spec.name: spec for spec in _package(task).POLICIES}


def get_policy(task: str, name: str | None = None) -> PolicySpec:
    """The spec of ``task``'s policy ``name`` (its first registered policy when ``None``)."""
    specs = policies_of(task)
    if name is None:
        return next(iter(specs.values()))
    if name not in specs:
        raise KeyError(f"task {task!r} has no policy {name!r}; registered: {sorted(specs)}")
    return specs[name]


def all_policies() -> list[PolicySpec]:
    """Every registered policy of every task."""
    return [spec for task in registered_tasks() for spec in policies_of(task).values()]


def experiments() -> dict[str, Experiment]:
    """Every registered paper experiment, by name."""
    out: dict[str, Experiment] = {}
    for task in registered_tasks():
        for exp in getattr(_package(task), "EXPERIMENTS", ()):
            if exp.name in out:
                raise ValueError(f"experiment {exp.name!r} is registered twice")
            out[exp.name] = exp
    return out
