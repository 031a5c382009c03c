"""Which scripted-human teacher records which task: :data:`TEACHERS`, gathered from the teacher modules.

Every module ``demos/<name>_teacher.py`` is a teacher module: it declares its own entries (``TEACHERS``, a tuple of
:class:`TeacherInfo`) and its place among the others (``ORDER``), and provides the interface of
:mod:`demos.teaching` (also the home of :class:`Recording` and :class:`TeacherInfo`, re-exported here). Adding a
teacher is adding such a file: nothing here names one.

:data:`TEACHERS` finds the modules by file name and imports them on its first use, not at ``import demos.teachers``.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import importlib.util
import itertools
import pkgutil
from collections.abc import Callable, Iterable, Iterator, Mapping
from types import ModuleType

from demos.teaching import TEACHER_KEYWORDS, Recording, TeacherInfo, check_env_kwargs

#: Teacher modules are ``demos/<name><SUFFIX>.py``.
SUFFIX = "_teacher"


def teacher_modules() -> list[str]:
    """The names of the teacher modules (``demos.<name>_teacher``), sorted, found by file name (none is imported)."""
    locations = importlib.util.find_spec(__package__).submodule_search_locations
    return [
        f"{__package__}.{m.name}" for m in pkgutil.iter_modules(locations) if m.name.endswith(SUFFIX) and not m.ispkg
    ]


def _declared(module: ModuleType) -> tuple[int, str, tuple[TeacherInfo, ...]]:
    """``(ORDER, name, TEACHERS)`` of teacher module ``module``; ``TypeError`` naming what it lacks."""
    order, entries = getattr(module, "ORDER", None), getattr(module, "TEACHERS", None)
    if not isinstance(order, int) or not isinstance(entries, tuple) or not entries:
        raise TypeError(f"teacher module {module.__name__} must declare ORDER (an int) and TEACHERS (TeacherInfo, ...)")
    for info in entries:
        if not isinstance(info, TeacherInfo):
            raise TypeError(f"{module.__name__}.TEACHERS holds {info!r}, not a TeacherInfo")
        if not callable(getattr(module, info.function, None)):
            raise TypeError(f"{module.__name__}.TEACHERS: {info.key!r} names {info.function}(), which it lacks")
    return order, module.__name__, entries


def gather(modules: Iterable[ModuleType]) -> dict[str, TeacherInfo]:
    """Key -> :class:`TeacherInfo` (its ``module`` filled in) of the teacher ``modules``, modules by ``ORDER``, each
    module's entries in its own order; ``ValueError`` on an ``ORDER`` or a key declared twice."""
    declared = sorted((_declared(module) for module in modules), key=lambda d: d[:2])
    for (order, first, _), (next_order, second, _) in itertools.pairwise(declared):
        if order == next_order:
            raise ValueError(f"teacher modules {first} and {second} both declare ORDER = {order}")
    found: dict[str, TeacherInfo] = {}
    for _, module, entries in declared:
        for info in entries:
            if info.key in found:
                raise ValueError(f"teacher key {info.key!r} is declared by {found[info.key].module} and {module}")
            found[info.key] = dataclasses.replace(info, module=module)
    return found


@functools.cache
def _load() -> dict[str, TeacherInfo]:
    """:func:`gather` of every teacher module, imported now (once)."""
    return gather(importlib.import_module(name) for name in teacher_modules())


class _Teachers(Mapping[str, TeacherInfo]):
    """The read-only mapping of :data:`TEACHERS`: loads the teacher modules on first access."""

    def __getitem__(self, key: str) -> TeacherInfo:
        return _load()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(_load())

    def __len__(self) -> int:
        return len(_load())

    def __repr__(self) -> str:
        return f"TEACHERS({_load()!r})"


#: Teacher key -> :class:`TeacherInfo`, in the modules' ``ORDER`` (today: polish, peg_in_hole, button, door_push_bar,
#: door_push_bar_positional, door_lever_handle, iron, iron_positional, glue, box_pick).
TEACHERS: Mapping[str, TeacherInfo] = _Teachers()


def record(task: str, robot: str, episodes: int, seed: int, env_kwargs: dict | None = None, **options) -> Recording:
    """Call ``task``'s teacher (a key of :data:`TEACHERS`) with the variant's keywords merged into ``env_kwargs``.

    ``env_kwargs`` must be a dict of ``gym.make`` keywords other than :data:`TEACHER_KEYWORDS` (``ValueError``).
    """
    if task not in TEACHERS:
        raise ValueError(f"task must be one of {sorted(TEACHERS)}, got {task!r}")
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise TypeError(f"env_kwargs must be a dict of gym.make keywords, got {env_kwargs!r}")
    check_env_kwargs(env_kwargs, task)
    info = TEACHERS[task]
    fn: Callable[..., Recording] = getattr(importlib.import_module(info.module), info.function)
    return fn(robot, episodes, seed, env_kwargs={**dict(info.env_kwargs), **(env_kwargs or {})}, **options)


__all__ = ["TEACHERS", "TEACHER_KEYWORDS", "Recording", "TeacherInfo", "gather", "record", "teacher_modules"]
