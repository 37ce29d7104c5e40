"""Experiment 5: a person hands over a plastic cup; coins fall in, in lots; it is handed back."""

from __future__ import annotations

from experiments.runner import Experiment, Run


def script(run: Run) -> None:
    """Receive the cup from the person, hold it while lots of coins fall in (the run's: three
    lots of four 5 g coins by default, each landing at once; the grip must tighten each time
    without crushing it), then hand it back."""
    run.receive()
    run.add_coins()
    run.handover()


EXPERIMENT = Experiment(
    name="add_weight",
    title="Receive a plastic cup, hold it while coins are added, hand it back (tripod)",
    object="plastic_cup",
    grasp_type="tripod",
    script=script,
    from_person=True,
    coin_lots=True,
)
