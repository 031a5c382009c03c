"""Seed 001's two-phase fit: the positional profile from phase 1, the force profile from phase 2 on the same phase.

* Positional profile (seed 001 sec. 2.1, eqs. 1-4): :meth:`policies.models.pd_mixture.PDMixture.fit` on the
  phase-1 TCP positions: ``K`` Gaussians equally spaced in normalised time (eq. 2), attractors by least squares,
  residual covariances (eq. 3), stiffness ``K_i = V_i D_i V_i^T`` with the eigenvalues of ``Sigma_i^-1`` rescaled
  into ``[k_min, k_max]`` (eq. 4). Stiffness in N/m with the virtual mass ``m^P`` = 1 kg (so the 1/s^2 of eq. 1 and
  the N/m of the impedance command are the same numbers).
* Force profile (sec. 2.2, eq. 6): the same mixture form fitted to the phase-2 haptic forces ``f`` with the *same*
  time weights ``h_i`` (:func:`policies.models.pd_mixture.time_weights`), which is how the paper synchronises the
  two profiles ("the shared canonical variable s"). In the paper the force demonstrations are given while the robot
  replays the learned positional profile, so their time is the profile's time. Our teachers' phase-2 replay (a
  teacher-side stand-in for the profile, see :mod:`demos.iron_teacher` and :mod:`demos.door_teacher`) runs on
  the same clock from the reset, so a force sample at time ``t`` is put at normalised time ``u = t / T`` of the
  positional profile (duration ``T``); a force demonstration that ended before ``T`` (the task terminated) is held
  at its last value up to ``T``, one that ran past ``T`` is cut there. ``Sigma_i^F`` and ``K_i^PF`` come from eqs.
  3-4 on the force residuals with their own range ``force_k_range`` (1/s^2: how fast the force state follows its
  attractors).
* Envelope (eq. 7): ``k^F(u) = beta^F [1 - |artanh(k^L (u - 0.5))|^(k^C)]`` with the paper's ``k^L = 1.52``,
  ``k^C = 10`` and ``beta^F = 3`` (the robot exerts three times the haptic force); see
  :func:`policies.models.pd_mixture.force_envelope` for why it runs on normalised time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from policies.models.pd_mixture import PDMixture, PDSystems, force_envelope, time_weights
from policies.skills.pd_mixture_force_profile import data
from policies.skills.pd_mixture_force_profile.policy import ForceProfilePDPolicy


def fit_force_profile(
    forces: Sequence[np.ndarray],
    dt: float,
    duration: float,
    n_grid: int,
    n_states: int,
    force_k_range: tuple[float, float],
    reg_covar: float,
) -> tuple[PDSystems, np.ndarray]:
    """Eq. 6's K PD systems on the haptic forces ``(T_m, Df)`` (N) sampled every ``dt`` s from each phase-2 reset,
    placed on the positional profile's normalised time ``u = t / duration`` (module docstring) over ``n_grid``
    samples. Returns the systems and the mean initial force ``(Df,)`` (N)."""
    if len(forces) == 0:
        raise ValueError("need at least one force demonstration")
    u = np.linspace(0.0, 1.0, n_grid)
    f = np.stack(
        [
            np.column_stack([np.interp(u, np.arange(len(a)) * dt / duration, a[:, j]) for j in range(a.shape[1])])
            for a in forces
        ]
    )  # (M, n_grid, Df); np.interp holds the last value past a demo's end
    step = duration / (n_grid - 1)
    fd = np.gradient(f, step, axis=1)
    fdd = np.gradient(fd, step, axis=1)
    H = np.tile(time_weights(u, n_states), (len(forces), 1))
    flat = [a.reshape(-1, f.shape[2]) for a in (f, fd, fdd)]
    return PDSystems.fit(H, *flat, force_k_range, reg_covar), f[:, 0].mean(axis=0)


def fit_skill(
    positions: Sequence[np.ndarray],
    forces: Sequence[np.ndarray],
    dt: float,
    n_states: int,
    k_range: tuple[float, float],
    force_k_range: tuple[float, float],
    beta_f: float = 3.0,
    k_l: float = 1.52,
    k_c: float = 10.0,
    s_end: float = 0.01,
    reg_covar: float = 1e-3,
) -> PDMixture:
    """The combined positional and force profile (module docstring).

    Args:
        positions: phase-1 TCP positions ``(T_m, 3)`` (m, base frame), one per kinesthetic demonstration.
        forces: phase-2 haptic forces ``(T_m, 3)`` (N, base frame), one per force demonstration.
        dt: the sample period (s) of both.
        n_states: K, the number of PD systems of each profile.
        k_range: ``[k_min, k_max]`` of eq. 4 for the position (N/m, with ``m^P`` = 1 kg).
        force_k_range: the same for eq. 6 (1/s^2).
        beta_f, k_l, k_c: eq. 7's envelope.
        s_end: the canonical phase at the end of the mean demonstration (``alpha = -ln(s_end) / T``).
        reg_covar: the covariance floor of eq. 3 (fraction of the signal's mean variance).
    """
    envelope = (k_l, k_c, beta_f)
    force_envelope(0.5, *envelope)  # validates k^L
    position = PDMixture.fit(
        positions, dt, n_states=n_states, k_range=k_range, s_end=s_end, reg_covar=reg_covar, envelope=envelope
    )
    n_grid = int(round(position.duration / dt)) + 1
    force, f0 = fit_force_profile(forces, dt, position.duration, n_grid, n_states, force_k_range, reg_covar)
    return PDMixture(position.position, force, position.duration, s_end, 1.0, envelope, position.start_position, f0)


def fit_policy(
    datasets: Mapping[str, Any],
    positional: str,
    force: str,
    use_force: bool,
    control_hz: float,
    stiffness_rot: float,
    seed: int = 0,
    **options: Any,
) -> ForceProfilePDPolicy:
    """A registered :class:`~.policy.ForceProfilePDPolicy` from the phase-1 dataset
    ``datasets[positional]`` and the phase-2 dataset ``datasets[force]`` (``MinariDataset``s); ``options`` go to
    :func:`fit_skill` (``n_states``, ``k_range``, ``force_k_range`` are required; ``beta_f`` also scales the
    recorded forces back to the haptic input, :func:`policies.skills.pd_mixture_force_profile.data.haptic_forces`). The
    fit is deterministic: ``seed`` is unused."""
    del seed
    phase1 = list(datasets[positional].iterate_episodes())
    phase2 = list(datasets[force].iterate_episodes())
    dt = data.sample_period(phase1 + phase2)
    if abs(dt * control_hz - 1.0) > 1e-6:
        raise ValueError(f"demonstrations were recorded every {dt} s, the policy runs at {control_hz} Hz")
    beta_f = float(options.get("beta_f", 3.0))
    model = fit_skill(data.positions(phase1), data.haptic_forces(phase2, beta_f), dt, **options)
    return ForceProfilePDPolicy(model, data.mean_orientation(phase1), control_hz, use_force, stiffness_rot)
