"""The push-bar Door-v0 in the policy layer (seed 001 sec. 3.4): :mod:`.card` (the PD-mixture policies with and
without the force profile, their settings) and :mod:`.experiments` (``door_push_bar``); the skill is
:mod:`policies.skills.pd_mixture_force_profile`."""
