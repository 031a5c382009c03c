"""BoxPick-v0's skill policy: seed 004's haptic exploration skills learned from two demonstrations.

* :mod:`~policies.tasks.box_pick.data`: recorded episodes -> seed 004's demo arrays;
* :mod:`~policies.tasks.box_pick.fit`: segmentation, skill identification, relation tree, exploration paths,
  GMM/GMR and DMPs, contact thresholds (seed 004 secs. III-IV);
* :mod:`~policies.tasks.box_pick.policy`: adaptive execution (seed 004 Alg. 3);
* :mod:`~policies.tasks.box_pick.experiments`: ``box_pick_generalisation`` (seed 004 sec. V, Figs. 3, 7, 9).
"""

from policies.tasks.box_pick.fit import CONTROL_HZ, TASK, fit
from policies.tasks.registry import PolicySpec

POLICIES = (
    PolicySpec(
        task=TASK,
        name="skill_tree",
        fit=fit,
        control="impedance",
        control_hz=CONTROL_HZ,
        description="seed 004 secs. III-IV: segmented skills, relation tree, learned exploration, Alg. 3",
        quick_episodes=2,
    ),
)

from policies.tasks.box_pick.experiments import EXPERIMENTS  # noqa: E402  (the experiments use POLICIES)

__all__ = ["EXPERIMENTS", "POLICIES"]
