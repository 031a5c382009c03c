"""Timing of the LfD models on demonstration-sized synthetic data (used by ``force-envs bench --section lfd``).

Per-step figures are the median over repeated single-tick calls (what a 125 Hz controller pays per tick); fit
figures are one fit on demo-sized data: 5 demos x 1000 samples (HSMM: 10 demos x 1500 samples of a 19-D
[x, xdot, q, qdot, f] vector, seed 003's sizes). Issue target: < 100 us per step, < 10 s per fit, one core.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from force_envs.control.cusum import Cusum
from force_envs.control.normal_estimator import SurfaceNormalEstimator
from policies.models.dmp import CartesianDMP
from policies.models.gmr import fit_gmm
from policies.models.hsmm import BeliefRegressor, HiddenSemiMarkovModel, HSMMForwardFilter, fit_hsmm
from policies.models.pd_mixture import PDMixture
from policies.models.quaternion import exp as quat_exp


def _per_call_us(fn: Callable[[], object], n: int = 2000) -> float:
    times = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def _timed(fn: Callable[[], object]) -> tuple[object, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _demos(rng: np.random.Generator, n_demos: int, length: int, dim: int) -> list[np.ndarray]:
    """Smooth random trajectories ``(length, dim)`` with per-demo time warping."""
    out = []
    for _ in range(n_demos):
        t = np.linspace(0, 1, length) ** rng.uniform(0.8, 1.25)
        phases = rng.uniform(0, np.pi, dim)
        out.append(np.sin(2 * np.pi * t[:, None] + phases) + 0.01 * rng.standard_normal((length, dim)))
    return out


def lfd_timings(seed: int = 0) -> dict[str, float]:
    """Per-step (us) and fit (s) timings of the online models; keys end in ``_step_us`` or ``_fit_s``."""
    rng = np.random.default_rng(seed)
    out: dict[str, float] = {}

    # HSMM (seed 003): 10 demos drawn from a 10-state left-to-right HSMM over 19 columns (the paper's
    # [x(3), xdot(3), q(4), qdot(4), f(3)] plus 2), segments of 150 +- 15 ticks: ~1500 ticks a demo.
    n_states, dim = 10, 19
    truth = HiddenSemiMarkovModel(
        np.eye(n_states)[0],
        np.eye(n_states, k=1),
        rng.standard_normal((n_states, dim)),
        np.tile(0.05 * np.eye(dim), (n_states, 1, 1)),
        np.full(n_states, 150.0),
        np.full(n_states, 225.0),
        300,
        tuple(range(7)),
    )
    demos = [truth.sample(rng)[0] for _ in range(10)]
    pose, twist, force = tuple(range(7)), tuple(range(7, 13)), tuple(range(16, 19))
    model, out["hsmm_fit_s"] = _timed(lambda: fit_hsmm(demos, n_states, pose, twist, force, max_iter=20))
    filt, reg = HSMMForwardFilter(model), BeliefRegressor(model)
    x = demos[0][100, list(pose)]
    out["hsmm_forward_gmr_step_us"] = _per_call_us(lambda: reg.regress(x, filt.step(x)))

    # Mixture of PD systems (seed 001): 5 demos x 1000 samples in 3-D with a force profile.
    pos = [d[:, :3] * 0.1 for d in _demos(rng, 5, 1000, 3)]
    frc = [d[:, :3] * 5.0 for d in _demos(rng, 5, 1000, 3)]
    pd, out["pd_mixture_fit_s"] = _timed(lambda: PDMixture.fit(pos, 0.008, forces=frc, n_states=10))
    pd.reset()
    out["pd_mixture_step_us"] = _per_call_us(lambda: pd.step(0.008))

    # Cartesian DMP (seed 002) from one 1000-sample demonstration, with 3 encoded signals (eq. 27).
    t = np.linspace(0, 1, 1000)[:, None]
    p = np.hstack([0.3 * t, 0.1 * np.sin(3 * t), 0.05 * t**2])
    q = quat_exp(np.hstack([0.3 * t, -0.2 * t, 0.1 * np.sin(2 * t)]))
    dmp, out["dmp_fit_s"] = _timed(lambda: CartesianDMP.fit(p, q, 0.002, signals=np.hstack([t, t, t])))
    dmp.reset()
    out["dmp_step_us"] = _per_call_us(lambda: (dmp.step(0.002), dmp.signal()))

    # Surface-normal estimator and CUSUM (seed 002), one tick each.
    est = SurfaceNormalEstimator(gamma=3000.0, beta=1.0)
    v, f = np.array([0.05, 0.0, -0.01]), np.array([0.0, 0.0, 5.0])
    est.step(v, f, 0.002)
    out["normal_estimator_step_us"] = _per_call_us(lambda: est.step(v, f, 0.002))
    cusum = Cusum(drift=0.1, threshold=1.0)
    out["cusum_step_us"] = _per_call_us(lambda: cusum.step(v, f))

    # GMM/GMR (seed 000): BIC over K = 1..8 on 5 x 1000 (alpha, F) points, then one single-point conditioning.
    alpha = np.tile(np.linspace(0, 1, 1000), 5)
    data = np.column_stack([alpha, 10 + 2 * np.sin(6 * alpha) + 0.3 * rng.standard_normal(alpha.size)])
    gmm, out["gmm_bic_fit_s"] = _timed(lambda: fit_gmm(data, range(1, 9)))
    out["gmr_step_us"] = _per_call_us(lambda: gmm.condition(np.array([0.3]), [0], [1]))
    return out
