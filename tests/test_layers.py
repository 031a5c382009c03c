"""The layer order of docs/design.md ("Layers") holds: no module imports from a layer above its own.

Every ``import`` in every module counts, those inside functions and under ``TYPE_CHECKING`` too: a deferred import
of a higher layer is still a dependency on it.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Module prefix -> layer (docs/design.md), most specific first. Layer 0 is the plumbing every layer may use.
LAYERS = (
    ("force_envs.atomic_file", 0),
    ("force_envs.checks", 0),
    ("force_envs.sim", 1),
    ("force_envs.control", 2),
    ("force_envs.cli", 6),
    ("force_envs", 3),
    ("demos", 4),
    ("policies", 5),
    ("scripts", 6),
)


def layer(module: str) -> int | None:
    """The layer of a project module (``None`` for a third-party one)."""
    for prefix, number in LAYERS:
        if module == prefix or module.startswith(prefix + "."):
            return number
    return None


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, module: str) -> list[tuple[int, str]]:
    """(line, imported module) of every import statement in ``path`` (relative imports resolved)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            out.append((node.lineno, base))
            out += [(node.lineno, f"{base}.{alias.name}") for alias in node.names if layer(f"{base}.{alias.name}")]
    return out


def _sources() -> list[Path]:
    return sorted(p for top in ("force_envs", "demos", "policies", "scripts") for p in (ROOT / top).rglob("*.py"))


def violations() -> list[str]:
    found = []
    for path in _sources():
        module = _module_name(path)
        own = layer(module)
        for line, imported in _imports(path, module):
            theirs = layer(imported)
            if theirs is not None and own is not None and theirs > own:
                found.append(f"{path.relative_to(ROOT)}:{line} (layer {own}) imports {imported} (layer {theirs})")
    return found


def test_no_module_imports_a_higher_layer():
    assert violations() == []


@pytest.mark.parametrize(
    ("module", "expected"),
    [
        ("force_envs.sim.tool", 1),
        ("force_envs.control.command", 2),
        ("force_envs.env", 3),
        ("force_envs", 3),
        ("force_envs.cli.bench", 6),
        ("demos.recorder", 4),
        ("policies.rl.residual", 5),
        ("numpy", None),
    ],
)
def test_modules_map_to_their_layers(module, expected):
    assert layer(module) == expected


def test_the_check_sees_deferred_imports(tmp_path, monkeypatch):
    bad = tmp_path / "force_envs" / "sim" / "bad.py"
    bad.parent.mkdir(parents=True)
    bad.write_text("def f():\n    from policies.models import gmr\n    from ..control import command\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert violations() == [
        "force_envs/sim/bad.py:2 (layer 1) imports policies.models (layer 5)",
        "force_envs/sim/bad.py:2 (layer 1) imports policies.models.gmr (layer 5)",
        "force_envs/sim/bad.py:3 (layer 1) imports force_envs.control (layer 2)",
        "force_envs/sim/bad.py:3 (layer 1) imports force_envs.control.command (layer 2)",
    ]
