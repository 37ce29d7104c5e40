# Enforces the package layering of DESIGN.md and docs/CONTRACTS.md: no layer imports a higher one.
"""Static check of every ``import`` in the four packages against the layering rules."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
OURS = ("rh8d", "fts3", "synergy", "controller")
RH8D_CORE_FORBIDDEN = {"fts3", "synergy", "controller"}


def _imported_packages(path: Path) -> set[str]:
    """Top-level package names and dotted modules this file imports (ours only)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return {name for name in found if name.split(".")[0] in OURS}


def _allowed(module: str, imported: str) -> bool:
    top, target = module.split(".")[0], imported.split(".")[0]
    if target == top:
        if top == "rh8d" and not module.startswith("rh8d.virtual"):
            return not imported.startswith("rh8d.virtual") or module == "rh8d.cli"
        return True
    if top == "fts3":
        return False
    if top == "rh8d":
        # The emulated product may use the fts3 codec; the CLI may start it.
        return module.startswith("rh8d.virtual") and target == "fts3"
    if top == "synergy":
        return imported == "rh8d.description" or imported.startswith("rh8d.description")
    return top == "controller"


def _modules() -> list[tuple[str, Path]]:
    out = []
    for package in OURS:
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            name = ".".join(p for p in rel.parts if p != "__init__")
            out.append((name, path))
    return out


@pytest.mark.parametrize(("module", "path"), _modules(), ids=lambda v: str(v))
def test_module_respects_layering(module: str, path: Path) -> None:
    bad = sorted(i for i in _imported_packages(path) if not _allowed(module, i))
    assert not bad, f"{module} imports {bad}, which a lower layer must not import"


def test_rules_catch_a_violation() -> None:
    assert not _allowed("fts3.codec", "rh8d.protocol")
    assert not _allowed("rh8d.bus", "fts3.codec")
    assert not _allowed("rh8d.hand", "rh8d.virtual.hand")
    assert not _allowed("synergy.decoder", "rh8d.bus")
    assert not _allowed("rh8d.virtual.world", "synergy.kinematics")
    assert _allowed("rh8d.virtual.fts3_board", "fts3.codec")
    assert _allowed("controller.loop", "synergy.decoder")
