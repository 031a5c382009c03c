"""The lever-handle Door-v0's card (seed 003 sec. IV-A): the HSMM-GMR skill with contact-probability stiffness (D = 10
demonstrations, N = 15 states) and Table I's reproduction (``door_handle_table1``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from policies.skills.hsmm_contact_stiffness.fit import fit_skill
from policies.skills.hsmm_contact_stiffness.policy import CONTROL_HZ, HSMMSkillPolicy
from policies.skills.hsmm_contact_stiffness.reproduction import TABLE_METRICS, demo_reference
from policies.tasks.card import PolicySpec, RLSettings, TaskCard
from policies.tasks.door.lever_handle.experiments import N_STATES, POS_STD, TABLE_1, TASK


def fit(datasets: Mapping[str, Any], seed: int = 0, n_states: int = N_STATES) -> HSMMSkillPolicy:
    """Seed 003 secs. III and IV-A on the lever-handle demonstrations (``n_states`` = N, the paper's 15)."""
    return fit_skill(datasets[TASK], n_states, POS_STD, with_force=True, select_stiffness=True, seed=seed)


CARD = TaskCard(
    key=TASK,
    summary="seed 003 sec. IV-A lever-handle door: HSMM-GMR pose and force with contact-probability stiffness",
    policies=(
        PolicySpec(
            task=TASK,
            name="hsmm",
            fit=fit,
            control="impedance",
            control_hz=CONTROL_HZ,
            description="seed 003 sec. IV-A: HSMM-GMR pose + force feed-forward, belief-selected stiffness (N = 15)",
        ),
    ),
    experiments=(TABLE_1,),
    metrics=TABLE_METRICS,
    rl=RLSettings("hsmm", demo_reference),
)
