"""Glue-v0's skill policy (seed 002, "Quick Setup of Force-Controlled Industrial Gluing Tasks Using Learning From
Demonstration"): one demonstration segmented at the CUSUM contact
into an approach and a process Cartesian DMP, the estimated normals encoded on the process phase, proactive goal
modulation and parallel force/position PI control (:mod:`~policies.tasks.glue.policy`), fitted by
:mod:`~policies.tasks.glue.fit` from the arrays of :mod:`~policies.tasks.glue.data`; the paper's execution
experiment in :mod:`~policies.tasks.glue.experiments`; the card in :mod:`~policies.tasks.glue.card`."""
