"""The paper's five experiments on the virtual (or a real) hand, and what each run achieved.

Run one and get its :class:`Outcome`::

    from experiments import EXPERIMENTS, RunConfig, run_experiment
    outcome = run_experiment(EXPERIMENTS["pick_and_place"], RunConfig())
    print(outcome.summary())

Each experiment writes ``runs/<name>/<name>.mcap`` (the controller's run log) and
``<name>.png`` (the paper-style signal figure). The names below are imported on first use,
so that the `rh8d` command's driver subcommands (scan, state, forces, export-model) start
without MuJoCo (the ``sim`` extra) installed.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from experiments.outcome import Outcome
    from experiments.runner import Experiment, RunConfig, run_experiment

    EXPERIMENTS: dict[str, Experiment]

#: The experiment modules, in the paper's order.
_MODULES = ("pick_and_place", "rotate_and_place", "handover", "pinch_handover", "add_weight")
#: Where each lazily imported name lives.
_HOMES = {"Outcome": "experiments.outcome", "Experiment": "experiments.runner",
          "RunConfig": "experiments.runner", "run_experiment": "experiments.runner"}


def __getattr__(name: str) -> Any:
    if name == "EXPERIMENTS":
        experiments = {}
        for module_name in _MODULES:
            experiment = importlib.import_module(f"experiments.{module_name}").EXPERIMENT
            experiments[experiment.name] = experiment
        globals()["EXPERIMENTS"] = experiments
        return experiments
    if name in _HOMES:
        value = getattr(importlib.import_module(_HOMES[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'experiments' has no attribute {name!r}")


__all__ = ["EXPERIMENTS", "Experiment", "Outcome", "RunConfig",
           "run_experiment"]
