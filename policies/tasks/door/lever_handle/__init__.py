"""The lever-handle Door-v0 in the policy layer (seed 003 sec. IV-A): :mod:`.card` and :mod:`.experiments`
(``door_handle_table1``); the skill is :mod:`policies.skills.hsmm_contact_stiffness`."""
