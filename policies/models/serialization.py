"""Saving and loading fitted models as flat ``.npz`` archives, atomically.

Every fitted model in :mod:`policies` is a small class whose state is a handful of numpy arrays and scalars. A model
class opts in with the :func:`register` decorator and two methods:

* ``to_arrays(self) -> dict[str, np.ndarray]``: its fitted state (scalars as 0-d arrays, strings as 0-d ``<U``);
* ``from_arrays(cls, arrays) -> Self`` (a classmethod): the inverse.

:func:`save` writes ``{"__kind__": kind, **arrays}`` through :func:`force_envs.atomic_file.atomic_open` (a
temporary file in the same folder and an ``os.replace``, so a crash never leaves a half-written model; created with
the user's umask); :func:`load` reads it back and dispatches on the kind, and refuses, with one ``ValueError`` naming
the file and the fault, a file that is missing entries, truncated, empty, not an archive, or holds non-finite floats
(a fitted model never does). Nested models are stored by prefixing their keys (:func:`nest` / :func:`unnest`).
``allow_pickle`` is never used: a model file cannot execute code.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from force_envs.atomic_file import atomic_open

_REGISTRY: dict[str, type] = {}
_KIND_KEY = "__kind__"
_LABEL_KEY = "__label__"
T = TypeVar("T", bound=type)


class UnknownKindError(ValueError):
    """A model file whose kind no imported module has registered (see :func:`policies.load`)."""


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


def save(model: Any, path: str | os.PathLike[str], label: str | None = None) -> Path:
    """Write ``model`` (an instance of a registered class) to ``path`` atomically; return the path written.

    A ``.npz`` suffix is added when missing, as :func:`numpy.savez` would. ``label`` (optional) is stored beside the
    model (task policies store their registry key ``task/name``) and read back by :func:`label_of`.
    """
    kind = getattr(type(model), "_model_kind", None)
    if kind is None:
        raise TypeError(f"{type(model).__name__} is not a registered model class")
    arrays = {k: np.asarray(v) for k, v in model.to_arrays().items()}
    if _KIND_KEY in arrays or _LABEL_KEY in arrays:
        raise ValueError(f"{_KIND_KEY!r} and {_LABEL_KEY!r} are reserved keys")
    if label is not None:
        arrays[_LABEL_KEY] = np.asarray(str(label))
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    with atomic_open(path, "wb") as fh:
        np.savez(fh, **{_KIND_KEY: np.asarray(kind)}, **arrays)
    return path


def load(path: str | os.PathLike[str]) -> Any:
    """Read a model written by :func:`save`; one ``ValueError`` naming ``path`` and the fault on a file that is not
    a complete, finite model (``FileNotFoundError`` when there is no file)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no model file at {path}")
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {k: archive[k] for k in archive.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:  # empty: EOFError; truncated: BadZipFile
        raise ValueError(f"{path} is not a force_envs model file ({type(exc).__name__}: {exc})") from exc
    if _KIND_KEY not in arrays:
        raise ValueError(f"{path} is not a force_envs model file (no {_KIND_KEY!r} entry)")
    kind = str(arrays.pop(_KIND_KEY))
    arrays.pop(_LABEL_KEY, None)
    if kind not in _REGISTRY:  # importing ``policies`` (always done first) registered every model class
        raise UnknownKindError(f"{path} holds a model of unknown kind {kind!r}")
    nonfinite = sorted(k for k, v in arrays.items() if v.dtype.kind in "fc" and not np.isfinite(v).all())
    if nonfinite:
        raise ValueError(f"{path}: the {kind} model has non-finite values in {nonfinite}")
    try:
        return _REGISTRY[kind].from_arrays(arrays)
    except KeyError as exc:
        raise ValueError(f"{path}: the {kind} model is missing its entry {exc}") from exc
    except (ValueError, TypeError, IndexError) as exc:
        raise ValueError(f"{path}: the {kind} model's arrays are inconsistent ({type(exc).__name__}: {exc})") from exc


def label_of(path: str | os.PathLike[str]) -> str | None:
    """The ``label`` a model file was saved with (``None`` when it has none)."""
    with np.load(Path(path), allow_pickle=False) as archive:
        return str(archive[_LABEL_KEY]) if _LABEL_KEY in archive.files else None


def nest(prefix: str, arrays: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Prefix every key with ``prefix + "/"`` so several models' arrays can share one archive."""
    return {f"{prefix}/{k}": np.asarray(v) for k, v in arrays.items()}


def unnest(prefix: str, arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The inverse of :func:`nest`: the entries under ``prefix``, with the prefix stripped."""
    head = prefix + "/"
    return {k[len(head) :]: v for k, v in arrays.items() if k.startswith(head)}
