"""``robustness``: every task's main policies and its teacher under four sensing conditions (docs/design.md,
"Sensing and randomisation"; issue 24).

The paper experiments run with an ideal sensor and nominal dynamics; the seed papers' robots had neither. This
experiment asks how much of each task's result survives the paper's own sensor, dynamics randomisation on top of
it, and twice that sensor's noise. Conditions (:data:`CONDITIONS`, extra ``gym.make`` keywords of every env of a
cell, the teachers' recordings included: a demonstration recorded with a noisy sensor is what the papers had):

=============================  ==============================================================================
``ideal``                      ``{}``: the env's defaults (ideal sensor, nominal dynamics)
``paper_sensor``               ``{"ft_noise": "paper"}``: each task's own paper's F/T sensor
                               (:mod:`force_envs.sensor_profiles`)
``paper_sensor_randomised``    that sensor and ``randomize_dynamics=True`` (FORGE's set,
                               :mod:`force_envs.randomization`)
``double_noise``               ``{"ft_noise": "paper", "ft_noise_scale": 2.0}``: twice its noise, bias and drift
=============================  ==============================================================================

Cells. For every task card (:func:`policies.tasks.registry.cards`) and condition: the teacher records the paper's
number of demonstrations of every dataset the card's :attr:`~policies.tasks.card.TaskCard.main_policies` read
(:attr:`demos.teachers.TeacherInfo.paper_episodes`, cached under ``--data`` per condition, so every row of one
condition shares one recording), each main policy is fitted from them (policies whose ``fit`` is the same function
with the same arguments share one fit: Button's Conditions 3, 4a and 4b; PegInHole's A-D differ by their
controller argument and are fitted each), and each policy and the teacher run :data:`EPISODES` seeded episodes
(env seeds ``seed + EVAL_SEED + i``, the same in every condition, so the conditions are paired and no episode
reuses a demonstration's seed) with the policy's own evaluation settings: its ``env_kwargs`` (a moved button), its
``reset_options`` (Polish's held-out paths) and the task's per-episode options (seed 003's demonstration reference,
:attr:`~policies.tasks.card.RLSettings.reset_options`). The teacher runs on the first main policy's settings
(``PolicySpec.teacher`` where it has one, e.g. Polish's held-out paths) with the task's per-episode options too, so
its new demonstrations are measured against the recorded ones as the policies are.

A policy whose fit refuses a condition's recordings (a ``ValueError``: BoxPick's touch thresholds when the
recorded touches do not stand out of the recorded noise) gets success 0 of the cell's episodes, a NaN metric and
the fit's message as the row's ``fit_error``: the method failed there, and the other cells still run.

Rows (docs/design.md "Result files"): ``label`` ``<task>/<policy>|<condition>`` (``<task>/teacher|<condition>``),
``variant`` the condition's keywords, ``ours`` ``success_rate``, ``success_ci_low``, ``success_ci_high`` (the 95 %
Wilson score interval, :func:`wilson_interval`) and the task's main metric (its card's first ``metrics`` entry, the
mean over the episodes with a finite value), ``paper`` empty (no paper prints these). ``--quick``: the policies'
quick datasets (:attr:`~policies.tasks.card.PolicySpec.quick_episodes`), :data:`QUICK_EPISODES` episodes a cell and
the tasks of :data:`QUICK_TASKS` only.

Why the Wilson interval: with 20 episodes a cell and rates that sit at or near 0 or 1 (a teacher at 20/20), the
normal approximation ``p +- z sqrt(p (1 - p) / n)`` collapses to a zero-width interval at 0/20 and 20/20 (as if
one run settled the rate), leaves [0, 1] next to them and covers the true rate far less often than 95 % at small
``n``. The Wilson interval inverts the score test instead: it stays inside [0, 1], is never empty, and keeps close
to its nominal coverage at these sizes (Brown, Cai and DasGupta 2001 recommend it for ``n`` <= 40).

References:
    E. B. Wilson, "Probable inference, the law of succession, and statistical inference", Journal of the American
    Statistical Association 22(158), 1927, doi:10.1080/01621459.1927.10502953.
    L. D. Brown, T. T. Cai, A. DasGupta, "Interval estimation for a binomial proportion", Statistical Science
    16(2), 2001, doi:10.1214/ss/1009213286.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from statistics import NormalDist
from typing import Any

from demos.teachers import TEACHERS
from policies.evaluation import Evaluation, evaluate_policy, evaluate_teacher
from policies.experiments import Context, Experiment, Row
from policies.tasks.card import PolicySpec, TaskCard

#: Sensing condition name -> the ``gym.make`` keywords it adds to every env (module docstring).
CONDITIONS: dict[str, dict[str, Any]] = {
    "ideal": {},
    "paper_sensor": {"ft_noise": "paper"},
    "paper_sensor_randomised": {"ft_noise": "paper", "randomize_dynamics": True},
    "double_noise": {"ft_noise": "paper", "ft_noise_scale": 2.0},
}
#: Evaluation episodes a cell (full run; docs/design.md: never 5, where one success is 20 points) and ``--quick``.
EPISODES, QUICK_EPISODES = 20, 2
#: The tasks of a ``--quick`` run: the lever-handle Door (one policy, the demonstration reference) and Button (three
#: main policies sharing one fit, one of them with its own ``env_kwargs``).
QUICK_TASKS = ("door_lever_handle", "button")
#: Evaluation env seeds start here (above every teacher's demonstration seeds: Polish's reach 1000 x paths).
EVAL_SEED = 100_000
CONFIDENCE = 0.95
SUCCESS_KEYS = ("success_rate", "success_ci_low", "success_ci_high")


def wilson_interval(successes: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval ``(low, high)`` of a success rate: ``successes`` of ``trials`` (module docstring):

    .. math::
        \\frac{\\hat p + z^2 / 2n \\pm z \\sqrt{\\hat p (1 - \\hat p) / n + z^2 / 4n^2}}{1 + z^2 / n}

    with ``z`` the standard normal quantile at ``(1 + confidence) / 2`` (1.96 at 95 %) [1]_.

    References:
        .. [1] E. B. Wilson (1927), see the module docstring.
    """
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must lie in [0, trials = {trials}], got {successes}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p, n = successes / trials, trials
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denominator
    # at 0 and n successes the bound is exactly 0 (1): the closed form's roundoff would leave 1e-17 there
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def condition(name: str) -> dict[str, Any]:
    """The ``gym.make`` keywords of condition ``name``; ``ValueError`` naming the known ones otherwise."""
    if name not in CONDITIONS:
        raise ValueError(f"unknown sensing condition {name!r}; known: {', '.join(CONDITIONS)}")
    return dict(CONDITIONS[name])


def _fit_identity(spec: PolicySpec) -> Any:
    """What a fit depends on besides the data and the seed: the function and its bound arguments (a
    ``functools.partial``'s), so policies with equal identities share one fit."""
    fit = spec.fit
    if hasattr(fit, "func") and hasattr(fit, "keywords"):
        return (fit.func, tuple(fit.args), tuple(sorted(fit.keywords.items())), spec.datasets)
    return (fit, spec.datasets)


def _datasets(context: Context, specs: Sequence[PolicySpec]) -> dict[str, Any]:
    """Every dataset ``specs`` read, recorded under ``context``'s condition: the paper's number of demonstrations,
    or with ``--quick`` the first spec's quick size and teacher options."""
    out = {}
    for key in dict.fromkeys(d for spec in specs for d in spec.datasets):
        if context.quick:
            out[key] = context.dataset(key, specs[0].quick_episodes, **dict(specs[0].quick_teacher_options))
        else:
            out[key] = context.dataset(key, TEACHERS[key].paper_episodes)
    return out


def task_options(card: TaskCard, spec: PolicySpec, datasets: Mapping[str, Any]) -> dict[str, Any]:
    """The task's per-episode reset options (``card.rl.reset_options``, e.g. seed 003's demonstration reference)
    for ``spec`` on ``datasets``; empty where the task has none."""
    if card.rl is None or card.rl.reset_options is None:
        return {}
    return dict(card.rl.reset_options(datasets[card.key], spec.control_hz) or {})


def evaluation_spec(card: TaskCard, spec: PolicySpec, datasets: Mapping[str, Any]) -> PolicySpec:
    """``spec`` with the task's per-episode options (:func:`task_options`) added to its own ``reset_options`` (its
    own win)."""
    base = task_options(card, spec, datasets)
    if not base:
        return spec
    own = spec.reset_options
    return dataclasses.replace(spec, reset_options=lambda i: {**base, **(own(i) if own is not None else {})})


def _row(card: TaskCard, name: str, condition_name: str, evaluation: Evaluation) -> Row:
    """A cell from an evaluation: the interval over the episodes it ran (a teacher that repeats a failed
    demonstration, Glue's, runs more episodes than were asked for: each attempt counts)."""
    trials = len(evaluation.per_episode)
    successes = sum(bool(e.get("is_success", 0.0)) for e in evaluation.per_episode)
    low, high = wilson_interval(successes, trials)
    ours = {"success_rate": evaluation.success_rate, "success_ci_low": low, "success_ci_high": high}
    ours |= dict(list(card.main_metrics(evaluation.metrics).items())[:1])
    return Row(f"{card.key}/{name}|{condition_name}", condition(condition_name), trials, ours)


def _unfitted_row(card: TaskCard, name: str, condition_name: str, episodes: int, error: Exception) -> Row:
    """The row of a policy whose fit refused this condition's recordings: success 0 of ``episodes`` (the robot
    program cannot be made, so no episode succeeds), the main metric NaN, the fit's message as ``fit_error``."""
    low, high = wilson_interval(0, episodes)
    ours = {"success_rate": 0.0, "success_ci_low": low, "success_ci_high": high, next(iter(card.metrics)): math.nan}
    label = f"{card.key}/{name}|{condition_name}"
    return Row(label, condition(condition_name), episodes, ours, {}, {"fit_error": str(error)})


def task_rows(context: Context, card: TaskCard, condition_name: str, episodes: int) -> list[Row]:
    """One task's rows under one condition: its main policies, then its teacher (module docstring)."""
    run = dataclasses.replace(context, env_kwargs=condition(condition_name))
    specs = [card.policy(name) for name in card.main_policies]
    datasets = _datasets(run, specs)
    fits: list[tuple[Any, Any]] = []
    seed = context.seed + EVAL_SEED
    rows = []
    for spec in specs:
        identity = _fit_identity(spec)
        policy = next((p for i, p in fits if i == identity), None)
        if policy is None:
            try:
                policy = spec.fit_from(datasets, seed=context.seed)
            except ValueError as error:  # the method cannot learn from these recordings: a result, not a crash
                rows.append(_unfitted_row(card, spec.name, condition_name, episodes, error))
                continue
            fits.append((identity, policy))
        evaluation, _ = evaluate_policy(
            evaluation_spec(card, spec, datasets),
            policy,
            episodes,
            seed,
            context.robot,
            run.variant(),
            quiet=context.quiet,
        )
        rows.append(_row(card, spec.name, condition_name, evaluation))
    teacher = evaluate_teacher(
        evaluation_spec(card, specs[0], datasets),
        episodes,
        seed,
        context.robot,
        run.variant(),
        task_options(card, specs[0], datasets),
    )
    rows.append(_row(card, "teacher", condition_name, teacher))
    return rows


def run_robustness(
    context: Context,
    tasks: Sequence[str] | None = None,
    conditions: Sequence[str] | None = None,
    episodes: int | None = None,
) -> list[Row]:
    """The experiment (module docstring): rows by task, then condition, then policy (the teacher last).

    ``tasks`` (card keys; default :attr:`Context.tasks`, else every card, :data:`QUICK_TASKS` with ``--quick``),
    ``conditions`` (names of :data:`CONDITIONS`, default all) and ``episodes`` a cell (default :data:`EPISODES`,
    :data:`QUICK_EPISODES` with ``--quick``) narrow a run. ``context.env_kwargs`` must be empty: the
    experiment sets the conditions."""
    from policies.tasks.registry import card, cards

    if context.env_kwargs:
        raise ValueError(
            f"robustness runs its own sensing conditions ({', '.join(CONDITIONS)}); "
            f"it takes no other (got {dict(context.env_kwargs)})"
        )
    if tasks is None:
        tasks = context.tasks
    keys = tuple(tasks) if tasks is not None else (QUICK_TASKS if context.quick else tuple(cards()))
    for key in keys:
        card(key)  # a clear error (naming the cards) before anything runs
    names = tuple(conditions) if conditions is not None else tuple(CONDITIONS)
    for name in names:
        condition(name)  # a clear error before anything runs
    n = episodes if episodes is not None else (QUICK_EPISODES if context.quick else EPISODES)
    if n < 1:
        raise ValueError(f"episodes must be >= 1, got {n}")
    return [row for key in keys for name in names for row in task_rows(context, card(key), name, n)]


def _cell(ours: Mapping[str, float], metric: str | None) -> str:
    rate, low, high = (ours[k] for k in SUCCESS_KEYS)
    value = ours.get(metric, float("nan")) if metric else float("nan")
    shown = "nan" if not math.isfinite(value) else f"{value:.3g}"
    return f"{rate:.2f} [{low:.2f}, {high:.2f}] {shown}"


def format_rows(rows: Sequence[Row]) -> str:
    """The compact table: one line per task/policy, one column per condition, each cell ``success rate [95 %
    interval] main metric``."""
    order = list(dict.fromkeys(r.label.rpartition("|")[0] for r in rows))
    columns = list(dict.fromkeys(r.label.rpartition("|")[2] for r in rows))
    cells = {tuple(r.label.rpartition("|")[::2]): r.ours for r in rows}
    metric = {}
    for r in rows:
        metric.setdefault(r.label.rpartition("|")[0], next((k for k in r.ours if k not in SUCCESS_KEYS), None))
    width = max([len(n) for n in order] + [11])
    mwidth = max([len(m or "-") for m in metric.values()] + [11])
    texts = {key: _cell(ours, metric[key[0]]) for key, ours in cells.items()}
    cwidth = max([len(c) for c in columns] + [len(t) for t in texts.values()])
    episodes = sorted({r.episodes for r in rows})
    lines = [
        f"cells: success rate [{CONFIDENCE:.0%} Wilson interval] main metric (mean over the episodes); "
        f"{'/'.join(map(str, episodes))} episodes a cell",
        f"{'task/policy':{width}s}  {'main metric':{mwidth}s}  " + "  ".join(f"{c:{cwidth}s}" for c in columns),
    ]
    for name in order:
        values = "  ".join(f"{texts.get((name, c), '-'):{cwidth}s}" for c in columns)
        lines.append(f"{name:{width}s}  {metric[name] or '-':{mwidth}s}  {values}")
    return "\n".join(lines)


ROBUSTNESS = Experiment(
    name="robustness",
    task="all",
    seed_paper="000-004",
    source="docs/design.md 'Sensing and randomisation'",
    description="every task's main policies and teacher: ideal, paper sensor, + randomised dynamics, double noise",
    run=run_robustness,
    table=format_rows,
    takes_condition=False,
)

#: The cross-task experiments (:func:`policies.tasks.registry.experiments` adds them to the cards').
EXPERIMENTS: tuple[Experiment, ...] = (ROBUSTNESS,)
