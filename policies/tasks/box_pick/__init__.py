"""BoxPick-v0's skill policy: seed 004's haptic exploration skills learned from two demonstrations.

* :mod:`~policies.tasks.box_pick.data`: recorded episodes -> seed 004's demo arrays;
* :mod:`~policies.tasks.box_pick.fit`: segmentation, skill identification, relation tree, exploration paths,
  GMM/GMR and DMPs, contact thresholds (seed 004 secs. III-IV);
* :mod:`~policies.tasks.box_pick.policy`: adaptive execution (seed 004 Alg. 3);
* :mod:`~policies.tasks.box_pick.experiments`: ``box_pick_generalisation`` (seed 004 sec. V, Figs. 3, 7, 9);
* :mod:`~policies.tasks.box_pick.card`: the card.
"""
