"""Polish-v0's card (seed 000 sec. 4.1): the LfD policy and the constant-force baseline, held-out evaluation paths,
``polish_fig12``, the metrics, RL and bench settings."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from demos.polish_teacher import record_polish_demos
from demos.teachers import Recording
from policies.tasks.card import BenchSettings, PolicySpec, RLSettings, TaskCard
from policies.tasks.polish.bench import stroke
from policies.tasks.polish.data import demos_from_episodes
from policies.tasks.polish.experiments import EXPERIMENT, METRICS, held_out_angles
from policies.tasks.polish.fit import fit_polish_policy
from policies.tasks.polish.policy import CONTROL_HZ, PolishPolicy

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
    return fit_polish_policy(demos_from_episodes(datasets["polish"].iterate_episodes()), random_state=seed, **options)[
        0
    ]


def fit_constant_force(datasets: Mapping[str, Any], seed: int = 0, **options: Any) -> PolishPolicy:
    """The constant-force baseline: the fitted controller with the demonstrated means and no map."""
    return fit_lfd(datasets, seed, **options).as_constant_force()


_COMMON = {
    "control": "impedance",
    "control_hz": CONTROL_HZ,
    "reset_options": _held_out,
    "teacher": _teacher,
    "quick_episodes": 2,
    "quick_teacher_options": (("paths", 4),),
}
CARD = TaskCard(
    key="polish",
    summary="seed 000 sec. 4.1 polishing: per-path GMM/GMR of DTW-aligned demos, GP force map, adaptive hybrid PI",
    policies=(
        PolicySpec(
            "polish", "lfd", fit_lfd, description="seed 000 sec. 4.1: GMM/GMR per path + GP map + eq. 9 PI", **_COMMON
        ),
        PolicySpec(
            "polish",
            "constant_force",
            fit_constant_force,
            description="seed 000 baseline: eq. 9 PI at the demonstrated mean force and speed",
            **_COMMON,
        ),
    ),
    experiments=(EXPERIMENT,),
    metrics={"force_in_band_fraction": METRICS["force_in_band_fraction"], **METRICS},  # the main one first
    rl=RLSettings("lfd"),
    bench=BenchSettings(workload=stroke, workload_rates=(20.0, 125.0)),
)
