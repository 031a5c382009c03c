"""Test setup: headless rendering through EGL and headless figures (Agg) unless the caller chose otherwise.

The library never picks a matplotlib backend (tests/test_no_side_effects.py); entry points do, and so does this.
"""

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def shared_datasets(tmp_path_factory) -> Path:
    """One teacher-dataset cache for the whole run, shared by every pytest-xdist worker (the workers' base temp
    folders have one parent): ``policies.experiments.cached_dataset`` records each setting once, under a lock, and
    every test that asks for the same setting reads it. Read-only for tests: a test that damages datasets records
    its own."""
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared-datasets"
    root.mkdir(exist_ok=True)
    return root
