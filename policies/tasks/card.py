"""A task's card: its whole story in the policy layer, in one place.

Each task package ``policies/tasks/<task>/`` (Door's two mechanisms: ``door/push_bar``, ``door/lever_handle``) has a
``card.py`` whose ``CARD`` is a :class:`TaskCard`: the teacher it learns from (which points at the env id, the
variant and the dataset: :data:`demos.teachers.TEACHERS`), the datasets its policies read, its registered policies
(several where a paper compares controllers), its paper experiments, the metrics its tables and learning curves
report, its RL settings and its bench settings. :mod:`policies.tasks.registry` finds the cards by file name; nothing
else lists tasks, so adding a task is one env file (``force_envs/tasks/<task>.py``), one teacher file
(``demos/<task>_teacher.py``) and one policy package with its card.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from demos.teachers import TEACHERS, Recording, TeacherInfo

if TYPE_CHECKING:
    import gymnasium as gym
    import numpy as np
    from minari import MinariDataset

    from policies.experiments import Experiment
    from policies.protocol import TaskPolicy

FitFunction = Callable[..., "TaskPolicy"]


def higher_is_better(metric: str) -> bool:
    """The direction of a result key (docs/design.md "Result files"), the one rule every table, learning curve,
    model selection and RL report reads: keys ending in ``_rate`` or ``_fraction`` are in [0, 1] and higher is
    better; every other key (an RMSE, a time, an error, a force, an energy) is lower-is-better."""
    return metric.endswith(("_rate", "_fraction"))


@dataclass(frozen=True)
class PolicySpec:
    """One registered policy of a task.

    Attributes:
        task: the task key (a key of ``demos.teachers.TEACHERS``: the teacher the task learns from).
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


@dataclass(frozen=True)
class RLSettings:
    """How RL warm starts use a task (:mod:`policies.rl`).

    Attributes:
        base: the name of the card's policy a residual agent corrects (and the LfD line of the learning curves).
        reset_options: ``(dataset, control_hz) -> options`` every episode of the task needs (given once at the
            first reset; the tasks keep them), e.g. seed 003's demonstration reference; ``None`` for none.
    """

    base: str
    reset_options: Callable[[Any, float], dict[str, Any]] | None = field(default=None, compare=False)


#: A bench workload: ``(robot, control_hz, steps) -> (env, actions)``, the env reset and ready, the actions to time.
Workload = Callable[[str, float, int], "tuple[gym.Env, list[np.ndarray]]"]


@dataclass(frozen=True)
class BenchSettings:
    """How ``force-envs bench`` times a task.

    Attributes:
        workload: a scripted workload timed at each of :attr:`workload_rates` (Polish: a stroke in contact);
            ``None``: the teacher's demonstrations at its own rate, then the first one replayed at
            :attr:`replay_hz` in impedance mode.
        workload_rates: control rates (Hz) of the workload.
        replay_hz: the replay's control rate (Hz): the policy rate the speed targets are set for.
    """

    workload: Workload | None = field(default=None, compare=False)
    workload_rates: tuple[float, ...] = ()
    replay_hz: float = 20.0


@dataclass(frozen=True)
class TaskCard:
    """One task of the policy layer (see the module docstring).

    Attributes:
        key: the task key: the ``demos.teachers.TEACHERS`` key of the teacher the task learns from.
        summary: one line: the paper, its section and the method.
        policies: the registered policies (names unique within the task).
        experiments: the paper experiments (``force-envs reproduce``) that reproduce them.
        metrics: the task's reported metrics, main first: result key (snake_case with its unit, docs/design.md
            "Result files") -> the env's ``info`` key at the episode end. Tables, learning curves and the matrix
            read the env's metrics through this one mapping. The main one is what RL selects models by (after the
            success rate) and its report normalises between scratch and the teacher, in the direction of
            :func:`higher_is_better`: a measure of how well the task was done that doing nothing does not win
            (not a force peak or a touch count), with room beyond success (a residual agent is kept only where it
            beats its base), best also finite on failed episodes (NaN counts as the worst in model selection and
            leaves a run out of the report's aggregate).
        rl: the RL settings, ``None`` where the task is not set up for RL.
        bench: the bench settings.
        main_policies: the names of the policies the cross-task ``robustness`` experiment runs (its paper's main
            ones; a baseline or an ablation is left out); default: the first registered policy.
    """

    key: str
    summary: str
    policies: tuple[PolicySpec, ...]
    experiments: tuple[Experiment, ...] = ()
    metrics: Mapping[str, str] = field(default_factory=dict)
    rl: RLSettings | None = None
    bench: BenchSettings = BenchSettings()
    main_policies: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.key not in TEACHERS:
            raise ValueError(f"TaskCard key {self.key!r} is not a teacher key ({sorted(TEACHERS)})")
        names = [p.name for p in self.policies]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"TaskCard {self.key}: needs policies with unique names, got {names}")
        strays = [p.key for p in self.policies if p.task != self.key]
        if strays:
            raise ValueError(f"TaskCard {self.key}: policies of another task {strays}")
        if not self.main_policies:
            object.__setattr__(self, "main_policies", (names[0],))
        unknown = [n for n in self.main_policies if n not in names]
        if unknown or len(set(self.main_policies)) != len(self.main_policies):
            raise ValueError(
                f"TaskCard {self.key}: main_policies {list(self.main_policies)} must be distinct names "
                f"of its policies {names}"
            )
        if self.rl is not None and self.rl.base not in names:
            raise ValueError(f"TaskCard {self.key}: RL base {self.rl.base!r} is not one of its policies {names}")
        if self.bench.workload is not None and not self.bench.workload_rates:
            raise ValueError(f"TaskCard {self.key}: a bench workload needs its workload_rates")

    @property
    def teacher(self) -> TeacherInfo:
        """The teacher the task learns from (its env id, variant, dataset id and paper's number of demos)."""
        return TEACHERS[self.key]

    @property
    def env_id(self) -> str:
        return self.teacher.env_id

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The variant's ``gym.make`` keywords (e.g. Door's ``mechanism``)."""
        return dict(self.teacher.env_kwargs)

    @property
    def datasets(self) -> tuple[str, ...]:
        """Every teacher dataset the task's policies read, in first-use order."""
        return tuple(dict.fromkeys(d for p in self.policies for d in p.datasets))

    def policy(self, name: str | None = None) -> PolicySpec:
        """The policy ``name`` (the first registered one when ``None``); ``KeyError`` naming the registered ones."""
        if name is None:
            return self.policies[0]
        for spec in self.policies:
            if spec.name == name:
                return spec
        raise KeyError(f"task {self.key!r} has no policy {name!r}; registered: {sorted(p.name for p in self.policies)}")

    def main_metrics(self, info: Mapping[str, Any]) -> dict[str, float]:
        """``info``'s values of :attr:`metrics` under their result keys (NaN where ``info`` lacks one)."""
        return {key: float(info.get(source, float("nan"))) for key, source in self.metrics.items()}
