"""Skill policies shared by several tasks, named for their method (each cites its seed paper in full).

* :mod:`~policies.skills.hsmm_contact_stiffness`: HSMM-GMR with contact-probability stiffness (seed 003), used by
  the lever-handle Door and the Button;
* :mod:`~policies.skills.pd_mixture_force_profile`: a mixture of PD systems with a haptic force profile (seed 001),
  used by Iron and the push-bar Door.

A task package (``policies/tasks/<task>/``) fits and registers them for its own task; these packages know no task.
"""
