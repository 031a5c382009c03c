"""Iron-v0 in the policy layer (seed 001 secs. 2-3.3): :mod:`.card` (the PD-mixture policies with and without the
force profile, their settings) and :mod:`.experiments` (``iron_fig7``, ``iron_stiffness``, ``iron_task``); the skill
is :mod:`policies.skills.pd_mixture_force_profile`."""
