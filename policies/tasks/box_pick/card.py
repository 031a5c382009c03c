"""BoxPick-v0's card (seed 004 sec. V): the skill-tree policy learned from two demonstrations and
``box_pick_generalisation``."""

from policies.tasks.box_pick.experiments import EXPERIMENTS, METRICS
from policies.tasks.box_pick.fit import CONTROL_HZ, TASK, fit
from policies.tasks.card import PolicySpec, RLSettings, TaskCard

CARD = TaskCard(
    key=TASK,
    summary="seed 004 sec. V box picking by touch: segmented skills, relation tree, learned haptic exploration",
    policies=(
        PolicySpec(
            task=TASK,
            name="skill_tree",
            fit=fit,
            control="impedance",
            control_hz=CONTROL_HZ,
            description="seed 004 secs. III-IV: segmented skills, relation tree, learned exploration, Alg. 3",
            quick_episodes=2,
        ),
    ),
    experiments=EXPERIMENTS,
    metrics=METRICS,
    rl=RLSettings("skill_tree"),
)
