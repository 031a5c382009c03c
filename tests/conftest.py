"""Test setup: headless rendering through EGL and headless figures (Agg) unless the caller chose otherwise.

The library never picks a matplotlib backend (tests/test_no_side_effects.py); entry points do, and so does this.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MPLBACKEND", "Agg")
