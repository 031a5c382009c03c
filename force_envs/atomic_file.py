"""All-or-nothing file output for every layer (model files, ``--json`` results): no half-written file, ever."""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np


@contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO]:
    """Write ``path`` all or nothing: yield a new file next to it, then fsync it and rename it onto ``path``; on an
    error remove it. The file gets the mode a plain ``open`` would (0666 less the umask, not ``mkstemp``'s 0600).

    Args:
        path: the file to (re)place; its parent folder is created.
        mode: ``"wb"`` or ``"w"``.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the kernel applies the umask
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _plain(value: Any) -> Any:
    """``value`` with numpy arrays and scalars as plain Python, non-finite floats as ``None``."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None  # strict JSON has no NaN / inf
    return value


def write_json(path: str | None, figures: dict[str, Any]) -> None:
    """Write ``figures`` to ``path`` atomically, with the user's umask (no-op when ``path`` is None); numpy values
    become plain JSON and NaN / inf ``null`` (strict JSON has neither)."""
    if not path:
        return
    with atomic_open(path, "w") as fh:
        json.dump(_plain(figures), fh, indent=2)


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically, with the user's umask."""
    with atomic_open(path, "w") as fh:
        fh.write(text)
