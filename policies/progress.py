"""Progress bars for long runs (tqdm): episodes done, success so far, ETA; silent under ``--quiet`` or off a
terminal (tqdm's ``disable=None`` turns the bar off when stderr is not a TTY, e.g. in CI)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, TypeVar

from tqdm.auto import tqdm

T = TypeVar("T")


def progress(iterable: Iterable[T], desc: str, quiet: bool = False, total: int | None = None, **kwargs: Any) -> tqdm:
    """``tqdm(iterable)`` labelled ``desc``; disabled when ``quiet`` or when stderr is not a terminal."""
    return tqdm(iterable, desc=desc, total=total, disable=True if quiet else None, dynamic_ncols=True, **kwargs)
