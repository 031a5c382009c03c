"""Button-v0 in the policy layer (seed 003 sec. IV-B): :mod:`.card` (the conditions of Table II as policies, the
metrics, RL settings), :mod:`.experiments` (``button_table2``). The skill itself is shared with the lever-handle
Door: :mod:`policies.skills.hsmm_contact_stiffness`."""
