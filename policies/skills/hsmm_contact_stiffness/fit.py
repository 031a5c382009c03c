"""Fitting seed 003's model: the HSMM (eqs. 1-5), the contact mixture and the state stiffness (eqs. 15-20), and the
number of states by BIC (sec. IV-A).

Stiffness limits are the paper's (sec. IV-A): ``k_max`` 2000 N/m and ``k_min`` 0 N/m along the base axes. The
angular limits 200 / 0 N m/rad apply to the orientation servo; seed 003 models only forces (eq. 17 runs over the
three force axes, ``j = 1..3``), so there is no contact probability for a rotation and the angular stiffness stays
at ``k_max`` = 200 N m/rad (eq. 20 with ``eta = 0``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from policies.models.contact_stiffness import ContactMixture, ContactStiffness
from policies.models.hsmm import HiddenSemiMarkovModel, fit_hsmm
from policies.skills.hsmm_contact_stiffness.data import FORCE, POS, POSE_IDX, QUAT, TWIST_IDX, demonstration_sequences
from policies.skills.hsmm_contact_stiffness.policy import HSMMSkillPolicy

#: Seed 003 sec. IV-A: translational stiffness range (N/m) and the angular k_max (N m/rad).
K_MAX_POS = 2000.0
K_MIN_POS = 0.0
K_MAX_ROT = 200.0
#: Pose covariance floor of the quaternion components (:func:`regularise_pose`; ~1.1 deg).
QUAT_STD = 0.01
#: EM stopping tolerance (nats per observation and iteration).
EM_TOL = 1e-3


def fit_model(sequences: Sequence[np.ndarray], n_states: int, seed: int = 0) -> HiddenSemiMarkovModel:
    """Left-to-right N-state HSMM over ``z`` (17 columns with force, 14 without; :mod:`.data`) by EM (eqs. 1-5).

    The paper's Baum-Welch is not told the topology; its tasks are single strokes (approach, contact, release), so
    we fix the chain ``0 -> 1 -> ... -> N-1`` (the ordering its Fig. 6 shows: contact states 8-11 of 15) and start
    EM from equal time segments; ``t_max = 2 ceil(T_max / N)`` (eq. 3, ``gamma = 2``). EM stops when an iteration
    gains less than :data:`EM_TOL` nats per observation (measured on the 4 Button demonstrations: 46 iterations to
    the default 1e-4, the last 26 of them adding 0.04 nats per observation together).
    """
    with_force = sequences[0].shape[1] == len(POSE_IDX) + len(TWIST_IDX) + len(FORCE)
    return fit_hsmm(
        sequences,
        n_states,
        POSE_IDX,
        TWIST_IDX,
        FORCE if with_force else (),
        gamma=2.0,
        tol=EM_TOL,
        random_state=seed,
    )


def regularise_pose(model: HiddenSemiMarkovModel, pos_std: float, quat_std: float = QUAT_STD) -> HiddenSemiMarkovModel:
    """The model with ``pos_std^2`` (m^2) and ``quat_std^2`` added to the diagonal of every state's pose covariance.

    A choice of ours, not the paper's: within a state our demonstrations' pose spreads by well under a millimetre and
    a tenth of a degree (a scripted person holds the pen straight), while a reproduction is off by a few millimetres
    and a degree. Eq. 7's likelihood then sits tens of standard deviations out for every state and the belief jumps
    to whichever state is broadest (measured on the Button: from the approach straight to the retraction, skipping
    the press); and eqs. 9-11's gains ``Sigma^op (Sigma^pp)^-1`` extrapolate the twist and force far outside the
    demonstrations. The floor (a ridge on both) is the pose accuracy the reproduction is asked for, a per-task choice:
    3 mm on the lever handle (whose phases are told apart by where the hand is along the lever's arc) and 2 cm on the
    Button (Conditions 4a/4b move it by 2 cm). Measured on the Button's Condition 3 (4 reproductions): 3 mm keeps the
    belief in the pushing state for seconds after the click, because the pushing force itself holds the pen where
    the release state does not expect it (force RMSE 12.3 N); 1 cm gives 8.2 N, 2 cm 5.4 N. On the lever 1 cm lets
    the belief run ahead of a lagging lever (position RMSE 0.058 m against 0.022 m at 3 mm).
    """
    floor = np.zeros(model.n_features)
    floor[list(POS)] = pos_std**2
    floor[list(QUAT)] = quat_std**2
    return HiddenSemiMarkovModel(
        model.initial,
        model.transition,
        model.means,
        model.covariances + np.diag(floor),
        model.duration_means,
        model.duration_vars,
        model.t_max,
        model.pose_idx,
        model.twist_idx,
        model.force_idx,
    )


def contact_stiffness(
    model: HiddenSemiMarkovModel, sequences: Iterable[np.ndarray], k_min: float = K_MIN_POS, k_max: float = K_MAX_POS
) -> ContactStiffness:
    """Seed 003 eqs. 15-19: the Exp + Gaussian mixture of the demonstrations' absolute forces per base axis, each
    state's contact probability ``eta_i = P(C | |mu_i^f|)``, and eq. 20's map from belief to stiffness (in-contact
    states toward ``k_min``, as the text and Fig. 6 say; see :mod:`policies.models.contact_stiffness`).

    Our F/T sensor is ideal (the env's default), so free-motion readings are ~0 N where seed 003's were noisy (its
    Fig. 3a): eq. 15's exponential is very narrow (rate ~600-1300 1/N on the Button, 60-250 on the lever) and every
    state whose mean force exceeds ~0.1 N along an axis gets ``eta ~ 1`` there, i.e. ``k_min`` in contact on all
    three axes.
    """
    if not model.force_idx:
        raise ValueError("stiffness selection needs a model with force columns")
    mixture = ContactMixture.fit([np.asarray(z)[:, list(FORCE)] for z in sequences])
    return ContactStiffness.from_state_forces(mixture, model.means[:, list(model.force_idx)], k_min, k_max)


def constant_stiffness(n_states: int, k: float = K_MAX_POS) -> ContactStiffness:
    """Seed 003 Conditions 1-2: the constant ``k_c`` (N/m per base axis), as eq. 20 with every ``eta_i = 0``."""
    return ContactStiffness(np.zeros((n_states, len(FORCE))), k_min=0.0, k_max=k)


def n_parameters(model: HiddenSemiMarkovModel) -> int:
    """Free parameters of a left-to-right HSMM: per state a mean, a full covariance and a duration mean and
    variance (the chain's transitions and start are fixed)."""
    d = model.n_features
    return model.n_states * (d + d * (d + 1) // 2 + 2)


def bic(model: HiddenSemiMarkovModel, sequences: Sequence[np.ndarray]) -> float:
    """Bayesian information criterion ``-2 log L + p log n`` (n: observations in all sequences; seed 003 sec. IV-A
    cites BIC [20] as the way to choose N)."""
    n = sum(len(z) for z in sequences)
    return float(-2.0 * model.score(sequences) + n_parameters(model) * np.log(n))


def bic_by_n_states(sequences: Sequence[np.ndarray], candidates: Iterable[int], seed: int = 0) -> dict[int, float]:
    """BIC of :func:`fit_model` for each candidate N (the smallest is the choice)."""
    return {int(n): bic(fit_model(sequences, int(n), seed), sequences) for n in candidates}


def skill_policy(
    model: HiddenSemiMarkovModel,
    sequences: Sequence[np.ndarray],
    reference_quat: np.ndarray,
    select_stiffness: bool,
    pos_std: float,
    k_min: float = K_MIN_POS,
) -> HSMMSkillPolicy:
    """The reproduction policy of a fitted model: stiffness selection (eqs. 15-20, Condition 3) or the constant
    ``k_max`` (Conditions 1-2), the pose floor ``pos_std`` (m) of :func:`regularise_pose`, the paper's angular
    ``k_max``."""
    stiffness = contact_stiffness(model, sequences, k_min) if select_stiffness else constant_stiffness(model.n_states)
    return HSMMSkillPolicy(regularise_pose(model, pos_std), stiffness, reference_quat, K_MAX_ROT)


def fit_skill(
    dataset: Any, n_states: int, pos_std: float, with_force: bool = True, select_stiffness: bool = True, seed: int = 0
) -> HSMMSkillPolicy:
    """Seed 003 end to end on a Minari dataset of simultaneous pose-and-force demonstrations (sec. III)."""
    sequences, reference_quat = demonstration_sequences(dataset.iterate_episodes(), with_force)
    return skill_policy(fit_model(sequences, n_states, seed), sequences, reference_quat, select_stiffness, pos_std)
