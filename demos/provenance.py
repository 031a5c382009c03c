"""What determines a recording: the code that simulates and demonstrates, and the physics it runs on.

A cached dataset (:func:`policies.experiments.cached_dataset`) is reused only when it was recorded by the same
:func:`recording_key`: the SHA-256 of every source file of :mod:`force_envs` (scene, controller, tasks, sensor) and
:mod:`demos` (teachers, person model, recorder), and the installed versions of the packages whose numbers enter
the simulation (:data:`PHYSICS_PACKAGES`). A dataset recorded by an older teacher or on another
MuJoCo gets another key, so it is recorded afresh instead of being reused silently.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
from importlib.metadata import version
from pathlib import Path

#: The packages whose code determines a recording.
RECORDING_PACKAGES = ("force_envs", "demos")
#: Distributions whose versions determine the physics (MuJoCo's engine, dm-control's Jaco model, numpy's
#: arithmetic in the controller and the sensor model).
PHYSICS_PACKAGES = ("mujoco", "dm-control", "numpy")


def physics_versions() -> dict[str, str]:
    """The installed versions of :data:`PHYSICS_PACKAGES`."""
    return {name: version(name) for name in PHYSICS_PACKAGES}


def source_digest(packages: tuple[str, ...] = RECORDING_PACKAGES) -> str:
    """SHA-256 (hex) over the relative path and bytes of every ``.py`` file of ``packages``, in sorted order."""
    h = hashlib.sha256()
    for name in packages:
        root = Path(importlib.import_module(name).__file__).parent
        for path in sorted(root.rglob("*.py")):
            h.update(f"{name}/{path.relative_to(root).as_posix()}\0".encode())
            h.update(path.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def recording_key() -> dict[str, str]:
    """``{"source": source_digest(), <package>: <version>, ...}``: equal keys record equal datasets."""
    return {"source": source_digest(), **physics_versions()}
