"""Importing the library changes no global state: no matplotlib backend, no environment variable.

Only entry points choose a backend (the ``force-envs`` verbs that draw, with ``setdefault`` so the user's choice
wins; tests/conftest.py for the tests). Each check runs in a fresh interpreter with ``MPLBACKEND`` unset.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Imports every module of the library packages (not force_envs.cli, the entry points), with ``matplotlib.use``
#: replaced by a recorder; prints what changed.
IMPORT_ALL = r"""
import importlib, json, os, pkgutil, sys

import matplotlib

ours = tuple(os.path.join(os.getcwd(), top) + os.sep for top in ("force_envs", "demos", "policies"))
calls, writes = [], []
matplotlib.use = lambda *args, **kwargs: calls.append(repr(args))
raw_backend = lambda: dict.__getitem__(matplotlib.rcParams, "backend")  # without resolving it


class Environ(type(os.environ)):
    # Logs each write whose nearest caller outside os / collections.abc / importlib is a library file: a write
    # by a third-party package the library imports (sklearn, mujoco, pygame set some) is that package's own.
    def _log(self, key):
        frame = sys._getframe(2)
        while frame.f_code.co_filename.endswith(("os.py", "_collections_abc.py", ">")):  # ">": <frozen ...>
            frame = frame.f_back
        if frame.f_code.co_filename.startswith(ours):
            writes.append(f"{key} ({frame.f_code.co_filename}:{frame.f_lineno})")

    def __setitem__(self, key, value):
        self._log(key)
        super().__setitem__(key, value)

    def __delitem__(self, key):
        self._log(key)
        super().__delitem__(key)


os.environ.__class__ = Environ
backend = raw_backend()


def walk(name):
    module = importlib.import_module(name)
    yield name
    for info in pkgutil.iter_modules(getattr(module, "__path__", [])):
        child = f"{name}.{info.name}"
        if child != "force_envs.cli":
            yield from walk(child)


modules = [m for top in ("force_envs", "demos", "policies") for m in walk(top)]
print(json.dumps({"modules": modules, "use_calls": calls, "env_writes": writes,
                  "MPLBACKEND": os.environ.get("MPLBACKEND"), "backend_before": str(backend),
                  "backend_after": str(raw_backend())}))
"""

#: The verbs that draw: importing them imports no matplotlib (so the backend their ``main`` sets is the one
#: matplotlib reads on import), and ``main`` sets ``MPLBACKEND`` only when the user has not.
ENTRY_POINTS = r"""
import json, os, sys

from force_envs.cli import evaluate, reproduce, rl_compare, video

imported = "matplotlib" in sys.modules
preset, backend = os.environ.get("MPLBACKEND"), {}
for verb, argv in ((reproduce, ["--list"]), (evaluate, []), (rl_compare, [])):  # argparse stops the last two
    if preset is None:
        os.environ.pop("MPLBACKEND", None)
    try:
        verb.main(argv)
    except SystemExit:
        pass
    backend[verb.__name__.rpartition(".")[2]] = os.environ.get("MPLBACKEND")
print(json.dumps({"matplotlib_imported": imported, "backend": backend}))
"""


def _run(code: str, **env: str) -> dict:
    clean = {k: v for k, v in os.environ.items() if k not in ("MPLBACKEND", "DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env={**clean, **env}, capture_output=True, text=True, timeout=150
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_importing_the_library_chooses_no_backend_and_sets_no_environment_variable():
    out = _run(IMPORT_ALL)
    assert {"policies.tasks.polish.figures", "policies.rl.compare", "demos.teachers", "force_envs.env"} <= set(
        out["modules"]
    ), "the walk missed modules"
    assert not [m for m in out["modules"] if m.startswith("force_envs.cli")]
    assert out["use_calls"] == [], "a library module called matplotlib.use"
    assert out["MPLBACKEND"] is None
    assert out["env_writes"] == [], "library modules set environment variables on import"
    assert out["backend_after"] == out["backend_before"], "importing the library set rcParams['backend']"


@pytest.mark.parametrize("preset", [None, "svg"], ids=["unset", "user-choice"])
def test_drawing_verbs_choose_agg_unless_the_user_chose(preset):
    out = _run(ENTRY_POINTS, **({} if preset is None else {"MPLBACKEND": preset}))
    assert not out["matplotlib_imported"], "a verb imports matplotlib before its main() can choose the backend"
    assert out["backend"] == dict.fromkeys(("reproduce", "evaluate", "rl_compare"), preset or "Agg")
