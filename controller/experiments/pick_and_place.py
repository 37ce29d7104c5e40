# Experiment 1: pick up the bottle (380 g, tripod), carry it 25 cm, place it on the table.
from __future__ import annotations

from controller.experiments.runner import Experiment, Run


def script(run: Run) -> None:
    """Pick, transport sideways, lower until the support is felt, let go, retreat."""
    run.pick()
    run.transport((0.0, -0.25, 0.0), duration_s=5.0)
    run.place()


EXPERIMENT = Experiment(
    name="pick_and_place",
    title="Pick and place a bottle (tripod)",
    object="bottle",
    grasp_type="tripod",
    script=script,
)
