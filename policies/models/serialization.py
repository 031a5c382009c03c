"""Saving and loading fitted models as flat ``.npz`` archives, atomically.

Every fitted model in :mod:`policies` is a small class whose state is a handful of numpy arrays and scalars. A model
class opts in with the :func:`register` decorator and two methods:

* ``to_arrays(self) -> dict[str, np.ndarray]``: its fitted state (scalars as 0-d arrays, strings as 0-d ``<U``);
* ``from_arrays(cls, arrays) -> Self`` (a classmethod): the inverse.

:func:`save` writes ``{"__kind__": kind, **arrays}`` through a temporary file in the same folder and an
``os.replace``, so a crash never leaves a half-written model; :func:`load` reads it back and dispatches on the kind.
Nested models are stored by prefixing their keys (:func:`nest` / :func:`unnest`). ``allow_pickle`` is never used:
a model file cannot execute code.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

_REGISTRY: dict[str, type] = {}
_KIND_KEY = "__kind__"
T = TypeVar("T", bound=type)


def register(kind: str) -> Callable[[T], T]:
    """Class decorator: make ``cls`` saveable under the name ``kind`` (unique across the package)."""

    def deco(cls: T) -> T:
        if kind in _REGISTRY and _REGISTRY[kind] is not cls:
            raise ValueError(f"model kind {kind!r} is already registered by {_REGISTRY[kind].__name__}")
        for method in ("to_arrays", "from_arrays"):
            if not callable(getattr(cls, method, None)):
                raise TypeError(f"{cls.__name__} must define {method}() to be registered")
        cls._model_kind = kind  # type: ignore[attr-defined]
        _REGISTRY[kind] = cls
        return cls

    return deco


def save(model: Any, path: str | os.PathLike[str]) -> Path:
    """Write ``model`` (an instance of a registered class) to ``path`` atomically; return the path written.

    A ``.npz`` suffix is added when missing, as :func:`numpy.savez` would.
    """
    kind = getattr(type(model), "_model_kind", None)
    if kind is None:
        raise TypeError(f"{type(model).__name__} is not a registered model class")
    arrays = {k: np.asarray(v) for k, v in model.to_arrays().items()}
    if _KIND_KEY in arrays:
        raise ValueError(f"{_KIND_KEY!r} is a reserved key")
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **{_KIND_KEY: np.asarray(kind)}, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def load(path: str | os.PathLike[str]) -> Any:
    """Read a model written by :func:`save`; raise ``ValueError`` on a file that is not one."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no model file at {path}")
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {k: archive[k] for k in archive.files}
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path} is not a force_envs model file: {exc}") from exc
    if _KIND_KEY not in arrays:
        raise ValueError(f"{path} is not a force_envs model file (no {_KIND_KEY!r} entry)")
    kind = str(arrays.pop(_KIND_KEY))
    if kind not in _REGISTRY:  # importing ``policies`` (always done first) registered every model class
        raise ValueError(f"{path} holds a model of unknown kind {kind!r}")
    return _REGISTRY[kind].from_arrays(arrays)


def nest(prefix: str, arrays: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Prefix every key with ``prefix + "/"`` so several models' arrays can share one archive."""
    return {f"{prefix}/{k}": np.asarray(v) for k, v in arrays.items()}


def unnest(prefix: str, arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The inverse of :func:`nest`: the entries under ``prefix``, with the prefix stripped."""
    head = prefix + "/"
    return {k[len(head):]: v for k, v in arrays.items() if k.startswith(head)}
