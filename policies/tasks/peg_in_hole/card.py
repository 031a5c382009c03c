"""PegInHole-v0's card (seed 000 sec. 4.2): controllers A-D of one fitted GMM as four policies, Tables 2-3."""

from __future__ import annotations

import functools

from policies.tasks.card import PolicySpec, RLSettings, TaskCard
from policies.tasks.peg_in_hole.experiments import EXPERIMENTS, METRICS
from policies.tasks.peg_in_hole.fit import TASK, fit_from_datasets
from policies.tasks.peg_in_hole.policy import CONTROL_HZ

_DESCRIPTIONS = {
    "A": "seed 000 sec. 4.2.3 controller A: omega^ ~ U(0, sigma), sigma from the GMM",
    "B": "seed 000 sec. 4.2.3 controller B: omega^ ~ N(0, Sigma_B), Sigma_B = diag(0.1, 0.1)",
    "C": "seed 000 sec. 4.2.3 controller C (LfD): omega^ ~ p(omega | M) of the GMM (eq. 5a)",
    "D": "seed 000 sec. 4.2.3 controller D: omega^ = E{p(omega | M)}, GMR (eq. 7)",
}

CARD = TaskCard(
    key=TASK,
    summary="seed 000 sec. 4.2 peg-in-hole: GMM over (torque, angular velocity), four phases, controllers A-D",
    policies=tuple(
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
    ),
    experiments=EXPERIMENTS,
    metrics=METRICS,
    rl=RLSettings("C"),
    main_policies=("A", "B", "C", "D"),
)
