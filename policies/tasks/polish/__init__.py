"""Polish-v0's skill policy: seed 000 sec. 4.1 (Gao et al.), per-path GMM/GMR of DTW-aligned demonstrations, a GP
map over the surface and the adaptive hybrid force/position PI of eq. 9.

Modules: :mod:`~policies.tasks.polish.data` (episodes -> in-contact strokes), :mod:`~.path_model` (per-path
GMM/GMR, Fig. 9), :mod:`~.surface_map` (GP map, Fig. 10b), :mod:`~.policy` (planner + eq. 9 controller),
:mod:`~.fit`, :mod:`~.experiments` (``polish_fig12``), :mod:`~.figures`.

Registered policies: ``lfd`` (the paper's) and ``constant_force`` (the same controller holding the demonstrated
mean force, speed and spread everywhere). Evaluation runs on held-out paths halfway between the 18 demonstrated ones
of the default recording (``reset_options``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from demos.polish_teacher import record_polish_demos
from demos.teachers import Recording
from policies.tasks.polish.data import demos_from_episodes
from policies.tasks.polish.experiments import EXPERIMENT, held_out_angles
from policies.tasks.polish.fit import fit_polish_policy
from policies.tasks.polish.policy import CONTROL_HZ, PolishPolicy
from policies.tasks.registry import PolicySpec

_DEFAULT_PATHS = 18  # the default recording's demonstrated paths (record --task polish)


def _held_out(i: int) -> dict[str, Any]:
    """Evaluation episode ``i``'s path: halfway between two of the default recording's demonstrated paths."""
    return {"path_angle": held_out_angles(_DEFAULT_PATHS, _DEFAULT_PATHS)[i % _DEFAULT_PATHS]}


def _teacher(robot: str, episodes: int, seed: int, env_kwargs: dict[str, Any]) -> Recording:
    """The teacher on the evaluation paths, one demonstration each (its env seeds are ``seed + 1000 i``)."""
    angles = [_held_out(i)["path_angle"] for i in range(episodes)]
    return record_polish_demos(robot, angles, 1, seed, env_kwargs=env_kwargs)


def fit_lfd(datasets: Mapping[str, Any], seed: int = 0, **options: Any) -> PolishPolicy:
    """The seed 000 policy from the ``polish`` dataset (``options``: :func:`fit_polish_policy` keywords)."""
    return fit_polish_policy(demos_from_episodes(datasets["polish"].iterate_episodes()), random_state=seed,
                             **options)[0]


def fit_constant_force(datasets: Mapping[str, Any], seed: int = 0, **options: Any) -> PolishPolicy:
    """The constant-force baseline: the fitted controller with the demonstrated means and no map."""
    return fit_lfd(datasets, seed, **options).as_constant_force()


_COMMON = {"control": "impedance", "control_hz": CONTROL_HZ, "reset_options": _held_out, "teacher": _teacher,
           "quick_episodes": 2,
           "quick_teacher_options": (("paths", 4),)}
POLICIES = (
    PolicySpec("polish", "lfd", fit_lfd, description="seed 000 sec. 4.1: GMM/GMR per path + GP map + eq. 9 PI",
               **_COMMON),
    PolicySpec("polish", "constant_force", fit_constant_force,
               description="seed 000 baseline: eq. 9 PI at the demonstrated mean force and speed", **_COMMON),
)
EXPERIMENTS = (EXPERIMENT,)
