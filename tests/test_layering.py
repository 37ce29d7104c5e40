# Enforces the package layering of docs/CONTRACTS.md: no layer imports a higher one.
"""Static check of every ``import`` in our packages against one table of layers.

A module belongs to the layer with the longest name that is it or a package above it
(``handsim.hand`` is in ``handsim``, ``rh8d.bus`` in ``rh8d``); it may import its
own layer and the layers the table lists for it, nothing else of ours.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Each layer and the layers it may import besides itself, lowest first.
LAYERS: dict[str, frozenset[str]] = {
    "seriallink": frozenset(),  # ports and bytes, under both drivers and both emulators
    "rh8d.description": frozenset(),  # the hand's joints and ids, shared with synergy
    "rh8d": frozenset({"rh8d.description", "seriallink"}),  # the servo bus driver
    "rh8d.emulator": frozenset({"rh8d", "rh8d.description", "seriallink"}),  # its firmware
    "fts3": frozenset({"seriallink"}),  # the fingertip sensor driver
    "fts3.emulator": frozenset({"fts3", "seriallink"}),  # its board's firmware
    "synergy": frozenset({"rh8d.description"}),
    # The virtual hand: both emulated devices bound to a physics world.
    "handsim": frozenset({"rh8d", "rh8d.emulator", "rh8d.description", "fts3",
                          "fts3.emulator", "seriallink"}),
    "controller": frozenset({"rh8d", "rh8d.description", "fts3", "synergy", "seriallink"}),
    # The Foxglove live view: the controller's and the hand's channels on a WebSocket server.
    "viewer": frozenset({"controller", "handsim", "rh8d", "rh8d.description", "fts3",
                         "synergy", "seriallink"}),
    # The ROS 2 bridge: the hand, its fingertips and the controller on DDS topics.
    "ros2bridge": frozenset({"controller", "handsim", "rh8d", "rh8d.description", "fts3",
                             "synergy", "seriallink"}),
    # Scenarios, the sweep and its baselines, the bring-up check, the `rh8d` command.
    "experiments": frozenset({"viewer", "ros2bridge", "controller", "handsim", "rh8d",
                              "rh8d.emulator", "rh8d.description", "fts3", "fts3.emulator",
                              "synergy", "seriallink"}),
}
PACKAGES = sorted({layer.split(".")[0] for layer in LAYERS})


def _layer(module: str) -> str | None:
    """The layer ``module`` belongs to, None if it is not ours."""
    owners = [layer for layer in LAYERS if module == layer or module.startswith(layer + ".")]
    return max(owners, key=len, default=None)


def _allowed(module: str, imported: str) -> bool:
    own, target = _layer(module), _layer(imported)
    assert own is not None, f"{module} is in no layer"
    return target is None or target == own or target in LAYERS[own]


def _imported_modules(path: Path) -> set[str]:
    """Every module this file imports by absolute name."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def _modules() -> list[tuple[str, Path]]:
    out = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            name = ".".join(p for p in rel.parts if p != "__init__")
            out.append((name, path))
    return out


@pytest.mark.parametrize(("module", "path"), _modules(), ids=lambda v: str(v))
def test_module_respects_layering(module: str, path: Path) -> None:
    bad = sorted(i for i in _imported_modules(path) if not _allowed(module, i))
    assert not bad, f"{module} imports {bad}, which a lower layer must not import"


def test_the_layers_have_no_cycle() -> None:
    def below(layer: str, seen: frozenset[str]) -> None:
        for lower in LAYERS[layer]:
            assert lower not in seen, f"{lower} and {layer} may import each other"
            below(lower, seen | {lower})

    for layer in LAYERS:
        below(layer, frozenset({layer}))


def test_rules_catch_a_violation() -> None:
    assert not _allowed("fts3.codec", "rh8d.protocol")
    assert not _allowed("rh8d.bus", "fts3.codec")
    assert not _allowed("rh8d.hand", "handsim.hand")
    assert not _allowed("rh8d.description", "rh8d.protocol")
    assert not _allowed("synergy.decoder", "rh8d.bus")
    assert not _allowed("handsim.world", "synergy.kinematics")
    assert not _allowed("rh8d.cli", "handsim.hand")  # `rh8d sim` is registered by handsim
    assert not _allowed("rh8d.emulator.firmware", "handsim.world")
    assert not _allowed("fts3.emulator", "rh8d.protocol")
    assert not _allowed("controller.loop", "handsim.simulation")
    assert not _allowed("controller.loop", "experiments.baselines")
    assert not _allowed("seriallink.port", "rh8d.errors")
    assert not _allowed("seriallink.link", "fts3.driver")
    assert not _allowed("controller.runlog", "viewer.server")
    assert not _allowed("viewer.server", "experiments.rig")
    assert not _allowed("ros2bridge.node", "experiments.rig")
    assert not _allowed("handsim.world", "ros2bridge.node")
    assert not _allowed("fts3.driver", "rh8d.errors")
    assert _allowed("fts3.emulator", "fts3.codec")
    assert _allowed("handsim.cli", "handsim.hand")
    assert _allowed("rh8d.emulator.servo_bus", "seriallink.pty")
    assert _allowed("experiments.rig", "handsim.simulation")
    assert _allowed("experiments.command", "controller.runlog")
    assert _allowed("rh8d.cli_args", "rh8d.errors")  # a sibling of rh8d.cli, in rh8d
    assert _allowed("rh8d.bus", "seriallink.link")
    assert _allowed("fts3.driver", "seriallink")
    assert _allowed("controller.loop", "synergy.decoder")
    assert _allowed("controller.loop", "numpy")
