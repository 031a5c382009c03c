"""Button-v0's card (seed 003 sec. IV-B): the four reproduction conditions of Table II as registered policies (D = 4
demonstrations, N = 10 states) and the experiment ``button_table2``.

* ``condition_1``: forceless, the HSMM without the force columns, pose only, constant 2000 N/m / 200 N m/rad;
* ``condition_2``: the HSMM with force, feed-forward ``f*``, the same constant stiffness;
* ``condition_3``: feed-forward ``f*`` and the belief-selected stiffness (eqs. 15-20);
* ``condition_4a`` / ``condition_4b``: Condition 3 with the button 2 cm lower / higher than demonstrated
  (``button_offset`` +0.02 / -0.02 m, not observed: the policy still reads only the TCP pose).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

from policies.skills.hsmm_contact_stiffness.fit import fit_skill
from policies.skills.hsmm_contact_stiffness.policy import CONTROL_HZ, HSMMSkillPolicy
from policies.skills.hsmm_contact_stiffness.reproduction import TABLE_METRICS, demo_reference
from policies.tasks.button.experiments import CONDITIONS, N_STATES, POS_STD, TABLE_2, TASK
from policies.tasks.card import PolicySpec, RLSettings, TaskCard


def fit(
    datasets: Mapping[str, Any], seed: int = 0, *, with_force: bool, select_stiffness: bool, n_states: int = N_STATES
) -> HSMMSkillPolicy:
    """Seed 003 secs. III and IV-B on the button demonstrations, for one condition's model and stiffness."""
    return fit_skill(datasets[TASK], n_states, POS_STD, with_force, select_stiffness, seed)


CARD = TaskCard(
    key=TASK,
    summary="seed 003 sec. IV-B push button: HSMM-GMR pose and force with contact-probability stiffness",
    policies=tuple(
        PolicySpec(
            task=TASK,
            name=c.name,
            fit=functools.partial(fit, with_force=c.with_force, select_stiffness=c.select_stiffness),
            control="impedance",
            control_hz=CONTROL_HZ,
            description=f"seed 003 sec. IV-B {c.description}",
            env_kwargs=c.env_kwargs,
        )
        for c in CONDITIONS
    ),
    experiments=(TABLE_2,),
    metrics=TABLE_METRICS,
    rl=RLSettings("condition_3", demo_reference),
    main_policies=("condition_3", "condition_4a", "condition_4b"),
)
