"""The shipped Foxglove layout: current, packaged, and naming only channels the SDK writes."""

from __future__ import annotations

import json
import re

import pytest

from controller.scene import SCHEMAS
from viewer.layout import LAYOUT_PATH, layout_json, main

pytest.importorskip("foxglove.layouts")


def test_the_shipped_layout_is_current() -> None:
    assert LAYOUT_PATH.read_text() == layout_json()
    assert main(["--check"]) == 0


def test_the_layout_shows_the_hand_forces_joints_and_grasp() -> None:
    text = LAYOUT_PATH.read_text()
    layout = json.loads(text)
    panels = re.findall(r'"panelType": "(\w+)"', text)
    assert sorted(panels) == ["Plot", "Plot", "Plot", "StateTransitions", "ThreeDee"]
    topics = set(re.findall(r'"(/[a-z_/]+)[.":]', text))
    assert topics and topics <= set(SCHEMAS), topics - set(SCHEMAS)
    assert layout["content"]["items"][0]["content"]["config"]["layers"]["urdf"]["topic"] \
        == "/robot_description"
