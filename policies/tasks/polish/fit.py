"""Fit seed 000's polishing pipeline (secs. 3.2, 4.1.2-4.1.3): per-path GMM/GMR, the GP surface map, the policy."""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from policies.tasks.polish.data import PathDemo, group_by_path
from policies.tasks.polish.path_model import PathModel, fit_path_model
from policies.tasks.polish.policy import ControllerParams, PolishPolicy
from policies.tasks.polish.surface_map import SurfaceMap


@dataclass
class PolishFit:
    """What :func:`fit_polish_policy` learned besides the policy (for figures and reports)."""

    path_models: list[PathModel]
    surface_map: SurfaceMap
    fit_seconds: float
    path_seconds: float
    gp_seconds: float


def fit_polish_policy(
    demos: Sequence[PathDemo],
    k_range: Iterable[int] = range(1, 9),
    n_alpha: int = 50,
    max_gmm_points_per_path: int = 300,
    cutoff_hz: float = 2.0,
    max_gp_points: int = 400,
    constant_force: bool = False,
    random_state: int = 0,
    params: ControllerParams | None = None,
) -> tuple[PolishPolicy, PolishFit]:
    """Fit the seed 000 pipeline: per-path GMM/GMR (Fig. 9), the GP surface map (Fig. 10b), the policy.

    Args:
        demos: in-contact demonstrations (:func:`demos_from_episodes`); grouped by path.
        k_range, n_alpha, max_gmm_points_per_path, cutoff_hz: see :func:`fit_path_model`.
        max_gp_points: GP training points (subsampled from all paths' GMR profiles).
        constant_force: return the constant-force baseline instead of the LfD policy.
        random_state: seeds EM and the GP's subsample.
        params: the controller's parameters (defaults: :class:`ControllerParams`).

    Returns:
        The policy and a :class:`PolishFit` with the per-path models and the fit times.
    """
    t0 = time.perf_counter()
    groups = group_by_path(demos)
    if not groups:
        raise ValueError("no demonstrations to fit")
    k_range = list(k_range)
    # The problems are small: BLAS/OpenMP threads only add overhead (measured 5x slower on 2 busy cores).
    with threadpool_limits(limits=1):
        models = [fit_path_model(g, k_range, n_alpha, max_gmm_points_per_path, cutoff_hz, random_state) for g in groups]
        t1 = time.perf_counter()
        X = np.concatenate([m.xy for m in models])
        Y = np.concatenate([np.column_stack([m.speed, m.force, m.sigma]) for m in models])
        smap = SurfaceMap.fit(X, Y, max_points=max_gp_points, random_state=random_state)
        t2 = time.perf_counter()
    constant = Y.mean(axis=0)
    policy = PolishPolicy(smap, constant, not constant_force, [m.n_components for m in models], params)
    return policy, PolishFit(models, smap, t2 - t0, t1 - t0, t2 - t1)
