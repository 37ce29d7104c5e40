"""The Foxglove layout shipped with the SDK: the 3D hand and its forces, joints, grasp plots.

``viewer/layouts/rh8d.json`` is written from :func:`layout_json` with the foxglove-sdk's layout
classes (``python -m viewer.layout --write``; ``--check`` exits 1 when the shipped file
differs, ``--path`` prints where it is). Import it in Foxglove (Layouts, Import from file) for a
run log or the live view alike: both carry the channels of :mod:`controller.scene`.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from controller.scene import FINGERTIPS, FORCES, GRASP, JOINT_STATES, OBJECT, ROBOT_DESCRIPTION
from rh8d.description import ACTUATORS, FINGERS
from viewer.live import import_foxglove

LAYOUT_PATH = Path(__file__).resolve().parent / "layouts" / "rh8d.json"


def layout_json() -> str:
    """The layout as Foxglove imports it (needs the foxglove-sdk)."""
    import_foxglove()
    import foxglove.layouts as fl

    def plot(title: str, series: list[tuple[str, str]], y_label: str) -> fl.PlotPanel:
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=value, label=label) for value, label in series],
            y_axis_label=y_label, show_legend=True))

    hand = fl.ThreeDeePanel(title="hand", config=fl.ThreeDeeConfig(
        follow_tf="base", follow_mode="follow-pose",
        layers={
            "grid": fl.BaseRendererGridLayerSettings(frame_id="world", size=1, divisions=20),
            "urdf": fl.BaseRendererUrdfLayerSettings(
                label="RH8D", source_type="topic", topic=ROBOT_DESCRIPTION,
                control_mode="transforms"),
        },
        topics={FORCES: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                OBJECT: fl.BaseRendererSceneUpdateTopicSettings(visible=True)}))
    forces = plot("fingertip normal forces", [(f"{FINGERTIPS}.normal_n[{i}]", finger)
                                              for i, finger in enumerate(FINGERS)]
                  + [(f"{GRASP}.f_min_n", "band low"), (f"{GRASP}.f_max_n", "band high")], "N")
    joints = plot("joints", [(f'{JOINT_STATES}.joints[:]{{name=="{name}"}}.position', name)
                             for name in ACTUATORS], "rad")
    grasp = plot("grasp size", [(f"{GRASP}.grasp_size_mm", "grasp size")], "mm")
    mode = fl.StateTransitionsPanel(title="mode", config=fl.StateTransitionsConfig(
        paths=[fl.StateTransitionsSeries(value=f"{GRASP}.mode", label="mode"),
               fl.StateTransitionsSeries(value=f"{GRASP}.grasp_type", label="grasp type")]))
    layout = fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1.2, content=hand),
        fl.SplitItem(content=fl.SplitContainer(direction="column", items=[
            fl.SplitItem(content=forces), fl.SplitItem(content=joints),
            fl.SplitItem(content=grasp), fl.SplitItem(proportion=0.5, content=mode)]))]))
    return json.dumps(json.loads(layout.to_json()), indent=2, sort_keys=True) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m viewer.layout",
                                     description="Write, check or locate the Foxglove layout.")
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--write", action="store_true", help="write the shipped layout")
    action.add_argument("--check", action="store_true", help="exit 1 if it is not current")
    action.add_argument("--path", action="store_true", help="print the shipped layout's path")
    args = parser.parse_args(argv)
    if args.path:
        print(LAYOUT_PATH)
        return 0
    text = layout_json()
    if args.write:
        LAYOUT_PATH.write_text(text)
        print(LAYOUT_PATH)
        return 0
    current = LAYOUT_PATH.is_file() and LAYOUT_PATH.read_text() == text
    if not current:
        print(f"{LAYOUT_PATH} is not current: python -m viewer.layout --write", file=sys.stderr)
    return 0 if current else 1


if __name__ == "__main__":
    sys.exit(main())
