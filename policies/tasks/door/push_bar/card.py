"""The push-bar Door-v0's card: its skill policies (seed 001 sec. 3.4), seed 001's mixture of PD systems with
stiffness from the kinesthetic demonstrations and force profile from the haptic ones
(:mod:`policies.skills.pd_mixture_force_profile`, shared with Iron-v0), with (``position_force``) and without
(``position_only``) the force profile. Experiment (:mod:`policies.tasks.door.push_bar.experiments`):
``door_push_bar``.

Settings (seed 001 leaves them to the user; each is ours): K = 20 PD systems over the ~3.6 s demonstrations (one per
0.18 s: the bar press takes about half a second); ``k_range`` [150, 1000] N/m, the range the door teacher's replay
uses (:data:`demos.door_teacher.K_RANGE`, a WAM-like range, for which Door-v0's bar was sized so that the positional
profile alone does not unlatch it); ``force_k_range`` [100, 1000] 1/s^2; envelope k^L = 1.52, k^C = 10, beta^F = 3
(sec. 2.2); rotational stiffness 30 N m/rad (the teacher's replay).
"""

from __future__ import annotations

from demos.door_teacher import K_RANGE, PUSH_BAR_HZ, REPLAY_ROT_STIFFNESS
from policies.tasks.card import PolicySpec, RLSettings, TaskCard
from policies.tasks.door.push_bar.experiments import DOOR_PUSH_BAR, METRICS, TASK
from policies.tasks.pd_mixture_specs import policy_pair

FIT_OPTIONS = {"n_states": 20, "k_range": K_RANGE, "force_k_range": (100.0, 1000.0), "beta_f": 3.0}
POLICIES: tuple[PolicySpec, ...] = policy_pair(
    TASK,
    "door_push_bar_positional",
    "door_push_bar",
    PUSH_BAR_HZ,
    REPLAY_ROT_STIFFNESS,
    FIT_OPTIONS,
    "seed 001 eqs. 1-4 and 9 without F^F: stalls at the latched bar (sec. 3.4)",
)

CARD = TaskCard(
    key=TASK,
    summary="seed 001 sec. 3.4 push-bar door: PD-system mixture, stiffness from the demos, haptic force profile",
    policies=POLICIES,
    experiments=(DOOR_PUSH_BAR,),
    metrics=METRICS,
    rl=RLSettings("position_force"),
)
