"""Fit seed 000's peg-in-hole adjustment policy (sec. 4.2.2): GMM over (M, omega) with K by BIC, then the policy."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from policies.models.gmr import GaussianMixtureModel, fit_gmm
from policies.tasks.peg_in_hole.data import InsertionData, insertion_data
from policies.tasks.peg_in_hole.policy import InsertionParams, PegInHolePolicy

TASK = "peg_in_hole"


def fit_adjustment_gmm(
    data: InsertionData, k_range: Iterable[int] = range(1, 9), max_points: int = 4000, random_state: int = 0
) -> GaussianMixtureModel:
    """GMM over ``xi = [Mx, My, wx, wy]`` by EM, K by BIC (seed 000 sec. 4.2.2, eqs. 3 and 5a).

    At most ``max_points`` samples (a uniform random subset, seeded by ``random_state``) enter EM: 20 insertions
    at 125 Hz give ~10^4 strongly autocorrelated samples, and the subset keeps every K's fit to about a second.
    """
    X = data.joint
    if len(X) > max_points:
        X = X[np.random.default_rng(random_state).choice(len(X), max_points, replace=False)]
    with threadpool_limits(limits=1):  # small problems: BLAS threads only add overhead on busy cores
        return fit_gmm(X, k_range=k_range, random_state=random_state)


def fit_policy(
    data: InsertionData,
    controller: str = "C",
    seed: int = 0,
    k_range: Iterable[int] = range(1, 9),
    max_points: int = 4000,
    params: InsertionParams | None = None,
) -> PegInHolePolicy:
    """The peg-in-hole policy with ``controller`` on the GMM of ``data``; ``F_z^0`` is the demonstrations' mean
    axial push during the insertions (the paper does not print its value)."""
    gmm = fit_adjustment_gmm(data, k_range, max_points, seed)
    return PegInHolePolicy(gmm, controller, float(np.mean(data.push)), params=params)


def fit_from_datasets(datasets: Mapping[str, Any], controller: str, seed: int = 0, **options: Any) -> PegInHolePolicy:
    """:class:`policies.tasks.registry.PolicySpec` ``fit``: the policy from the ``peg_in_hole`` teacher dataset."""
    data = insertion_data(datasets[TASK].iterate_episodes())
    return fit_policy(data, controller, seed, **options)
