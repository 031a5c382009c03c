"""Door-v0's two mechanisms, each with its paper's skill policy: ``push_bar`` (seed 001 sec. 3.4) and
``lever_handle`` (seed 003 sec. IV-A)."""
