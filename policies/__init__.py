"""Learning-from-demonstration policies (layer 5): generic models, per-task skill policies, RL warm starts.

* :mod:`policies.models`: the papers' LfD models as math on arrays (GMM/GMR, DTW, DMP, HSMM, PD mixtures, contact
  stiffness, segmentation, skill trees).
* :mod:`policies.tasks`: one package per task turning its demonstrations into the paper's skill policy, and the
  registry (:mod:`policies.tasks.registry`) that maps each teacher task to its policies and paper experiments.
* :mod:`policies.rl`: warm starts for RL from demonstrations and LfD policies.

Every task policy follows :class:`policies.protocol.TaskPolicy`; :func:`save` / :func:`load` round-trip any
registered model or policy through ``.npz`` (no pickle).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from policies import models  # noqa: F401  (registers the model classes)
from policies.models import serialization
from policies.models.serialization import label_of, register, save
from policies.protocol import TaskPolicy, rollout


def resolve_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as given, or with ``.npz`` appended when only that file exists (as :func:`save` names files)."""
    path = Path(path)
    if not path.is_file() and path.suffix != ".npz" and path.with_name(path.name + ".npz").is_file():
        return path.with_name(path.name + ".npz")
    return path


def load(path: str | os.PathLike[str]) -> Any:
    """Read a model or task policy written by :func:`save` (``path`` with or without its ``.npz`` suffix).

    A task policy's class is registered when its task package is imported: on an unknown kind, every registered task
    package is imported and the file read again.
    """
    path = resolve_path(path)
    try:
        return serialization.load(path)
    except serialization.UnknownKindError:
        from policies.tasks import registry

        registry.cards()  # imports every task's card, and with it its policy classes
        return serialization.load(path)


__all__ = ["TaskPolicy", "label_of", "load", "register", "resolve_path", "rollout", "save"]
