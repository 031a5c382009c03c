"""The two policies of a task solved by seed 001's skill (:mod:`policies.skills.pd_mixture_force_profile`): the PD
mixture with the force profile (``position_force``) and without it (``position_only``), fitted from a positional
(kinesthetic) and a force (haptic) dataset. Iron-v0 and the push-bar Door-v0 declare theirs with :func:`policy_pair`.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

from policies.skills.pd_mixture_force_profile.fit import fit_policy
from policies.tasks.card import PolicySpec

#: What ``position_force`` implements (seed 001), the start of both policies' descriptions.
WITH_FORCE = "seed 001 eqs. 1-9: PD mixture with stiffness from the demos (eq. 4) + force DMP and envelope (eqs. 6-7)"


def policy_pair(
    task: str,
    positional: str,
    force: str,
    control_hz: float,
    stiffness_rot: float,
    fit_options: Mapping[str, Any],
    without_force: str,
    **spec_options: Any,
) -> tuple[PolicySpec, PolicySpec]:
    """``(position_force, position_only)`` of ``task``: both fitted by :func:`fit_policy` from the ``positional``
    and ``force`` datasets (keys) with ``fit_options`` (``n_states``, ``k_range``, ...), run in impedance mode at
    ``control_hz`` (Hz) with rotational stiffness ``stiffness_rot`` (N m/rad). ``without_force`` describes
    ``position_only`` (what it does without F^F); ``spec_options`` are further :class:`PolicySpec` fields
    (``quick_episodes``)."""

    def spec(name: str, use_force: bool, description: str) -> PolicySpec:
        fit = functools.partial(
            fit_policy,
            positional=positional,
            force=force,
            use_force=use_force,
            control_hz=control_hz,
            stiffness_rot=stiffness_rot,
            **fit_options,
        )
        return PolicySpec(
            task=task,
            name=name,
            fit=fit,
            control="impedance",
            control_hz=control_hz,
            description=description,
            datasets=(positional, force),
            **spec_options,
        )

    return spec("position_force", True, WITH_FORCE), spec("position_only", False, without_force)
