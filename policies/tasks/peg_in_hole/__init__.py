"""Seed 000 sec. 4.2's peg-in-hole skill: GMM over (torque, angular velocity), four-phase execution, controllers A-D.

* :mod:`.data`: the recorded insertions as (M, omega) arrays (sec. 4.2.1);
* :mod:`.fit`: the GMM with K by BIC (sec. 4.2.2);
* :mod:`.policy`: the execution and the torque controllers (sec. 4.2.3, eq. 12, gamma(alpha));
* :mod:`.experiments`: Tables 2 and 3 and Fig. 15.

Registered policies ``peg_in_hole/A`` ... ``peg_in_hole/D`` (one fitted GMM, the controller differs) and the
experiments ``peg_table2`` and ``peg_table3``.
"""

from __future__ import annotations

import functools

from policies.tasks.peg_in_hole.fit import TASK, fit_from_datasets
from policies.tasks.peg_in_hole.policy import CONTROL_HZ
from policies.tasks.registry import PolicySpec

_DESCRIPTIONS = {
    "A": "seed 000 sec. 4.2.3 controller A: omega^ ~ U(0, sigma), sigma from the GMM",
    "B": "seed 000 sec. 4.2.3 controller B: omega^ ~ N(0, Sigma_B), Sigma_B = diag(0.1, 0.1)",
    "C": "seed 000 sec. 4.2.3 controller C (LfD): omega^ ~ p(omega | M) of the GMM (eq. 5a)",
    "D": "seed 000 sec. 4.2.3 controller D: omega^ = E{p(omega | M)}, GMR (eq. 7)",
}

POLICIES: tuple[PolicySpec, ...] = tuple(
    PolicySpec(
        task=TASK,
        name=name,
        fit=functools.partial(fit_from_datasets, controller=name),
        control="impedance",
        control_hz=CONTROL_HZ,
        description=description,
        quick_episodes=2,
    )
    for name, description in _DESCRIPTIONS.items()
)

from policies.tasks.peg_in_hole.experiments import EXPERIMENTS  # noqa: E402  (experiments read POLICIES)

__all__ = ["EXPERIMENTS", "POLICIES"]
