"""The one registry of the policy layer, built from the task cards (:mod:`policies.tasks.card`).

Every ``card.py`` below ``policies/tasks/`` defines ``CARD``, a :class:`~policies.tasks.card.TaskCard`; the registry
finds them by file name and imports them on first use. A task key is the key of the teacher the task learns from
(``demos.teachers.TEACHERS``). Nothing else in the repository lists tasks.
"""

from __future__ import annotations

import functools
import importlib
from pathlib import Path
from typing import TYPE_CHECKING

from policies.tasks.card import PolicySpec, TaskCard

if TYPE_CHECKING:
    from policies.experiments import Experiment

_ROOT = Path(__file__).resolve().parent


def card_modules() -> list[str]:
    """Module names of every ``card.py`` below ``policies/tasks/`` (sorted by path; nothing imported)."""
    return [
        "policies.tasks." + ".".join(path.relative_to(_ROOT).with_suffix("").parts)
        for path in sorted(_ROOT.rglob("card.py"))
        if path.parent != _ROOT
    ]


@functools.lru_cache(maxsize=1)
def cards() -> dict[str, TaskCard]:
    """Every task's card by task key, in the order of :data:`demos.teachers.TEACHERS`."""
    from demos.teachers import TEACHERS

    found: dict[str, TaskCard] = {}
    for module in card_modules():
        card = importlib.import_module(module).CARD
        if not isinstance(card, TaskCard):
            raise TypeError(f"{module}.CARD must be a TaskCard, got {type(card).__name__}")
        if card.key in found:
            raise ValueError(f"task {card.key!r} has two cards ({module} and another)")
        found[card.key] = card
    return {key: found[key] for key in TEACHERS if key in found}


def card(task: str) -> TaskCard:
    """The card of ``task``; a ``KeyError`` naming the tasks with cards otherwise."""
    every = cards()
    if task not in every:
        raise KeyError(f"no task card for {task!r}; tasks with policies: {list(every)}")
    return every[task]


def registered_tasks() -> list[str]:
    """Task keys with a card (every task with at least one policy), sorted."""
    return sorted(cards())


def policies_of(task: str) -> dict[str, PolicySpec]:
    """``{name: PolicySpec}`` of ``task`` (``KeyError`` naming the registered tasks for any other)."""
    return {spec.name: spec for spec in card(task).policies}


def get_policy(task: str, name: str | None = None) -> PolicySpec:
    """The spec of ``task``'s policy ``name`` (its first registered policy when ``None``)."""
    return card(task).policy(name)


def all_policies() -> list[PolicySpec]:
    """Every registered policy of every task."""
    return [spec for c in cards().values() for spec in c.policies]


def experiments() -> dict[str, Experiment]:
    """Every registered experiment, by name: each card's paper experiments, then the cross-task ones, which read
    every card and so belong to none (:data:`policies.robustness.EXPERIMENTS`: ``robustness``)."""
    from policies.robustness import EXPERIMENTS as CROSS_TASK

    out: dict[str, Experiment] = {}
    for exp in (*(e for c in cards().values() for e in c.experiments), *CROSS_TASK):
        if exp.name in out:
            raise ValueError(f"experiment {exp.name!r} is registered twice")
        out[exp.name] = exp
    return out
