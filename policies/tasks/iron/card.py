"""Iron-v0's card: its skill policies (seed 001 secs. 2-3.3), the mixture of PD systems with stiffness from the
kinesthetic demonstrations (eqs. 1-4), the force profile from the haptic demonstrations (eqs. 5-7) and the
controller of eqs. 8-9, with (``position_force``) and without (``position_only``) the force profile. The skill itself
is shared with the push-bar door: :mod:`policies.skills.pd_mixture_force_profile`. Experiments
(:mod:`policies.tasks.iron.experiments`): ``iron_fig7``, ``iron_stiffness``, ``iron_task``.

Settings (seed 001 leaves them to the user; each is ours):

* ``n_states`` K = 40 PD systems over the ~11 s demonstrations (one per 0.28 s; sec. 3.1: "fixing the number of
  states empirically with respect to the length of the demonstrations"). K from 30 to 80 gives the same target path
  (mean distance from the S path 1.8 mm on the Jaco demos): the blur comes from averaging demonstrations at equal
  normalised time, not from K.
* ``k_range`` [k_min, k_max] = [600, 1000] N/m (eq. 4, "determined by the user and hardware's limitation"). k_min
  is set by the garment's friction: sliding at 20 N the soleplate drags 4 N, and at 300 N/m the horizontally soft
  TCP lagged 13 mm and cut the S's first turn by more than the task's 10 mm path tolerance (Jaco: progress stuck at
  0.28). k_max bounds the vertical stiffness, which eats the taught force: the compliant iron mount (4000 N/m)
  compresses under the push, the TCP sinks below the demonstrated height, and F^P pushes back by k_z x the
  compression (at 1000 N/m a quarter of the force; 20 N -> 16 N). 1000 N/m is also the push-bar door's k_max
  (:data:`demos.door_teacher.K_RANGE`, a WAM-like range).
* ``force_k_range`` [100, 1000] 1/s^2 for eq. 6 (the force state follows its attractors within ~0.1 s);
  envelope k^L = 1.52, k^C = 10, beta^F = 3 (seed 001 sec. 2.2).
"""

from __future__ import annotations

from policies.tasks.card import PolicySpec, RLSettings, TaskCard
from policies.tasks.iron.experiments import EXPERIMENTS, METRICS, TASK
from policies.tasks.pd_mixture_specs import policy_pair

CONTROL_HZ = 125.0  # the teachers' rate (demos.iron_teacher.RATE_HZ)
STIFFNESS_ROT = 60.0  # N m/rad: the teacher's replay (demos.iron_teacher.REPLAY_ROT_STIFFNESS)
FIT_OPTIONS = {"n_states": 40, "k_range": (600.0, 1000.0), "force_k_range": (100.0, 1000.0), "beta_f": 3.0}
POLICIES: tuple[PolicySpec, ...] = policy_pair(
    TASK,
    "iron_positional",
    "iron",
    CONTROL_HZ,
    STIFFNESS_ROT,
    FIT_OPTIONS,
    "seed 001 eqs. 1-4 and 9 without F^F: the positional profile alone (sec. 3.3)",
    quick_episodes=1,
)

CARD = TaskCard(
    key=TASK,
    summary="seed 001 secs. 3.2-3.3 ironing: PD-system mixture, stiffness from the demos, haptic force profile",
    policies=POLICIES,
    experiments=EXPERIMENTS,
    metrics=METRICS,
    rl=RLSettings("position_force"),
)
