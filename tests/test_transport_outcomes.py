"""The five experiments over ptys give the outcomes of the in-process line, to the last digit.

The default transport is in process (``RunConfig.transport="memory"``), whose outcomes
``test_outcomes_unchanged`` pins; here every experiment runs again over two ptys, with the
drivers' reader and controller threads and the lockstep wait, and must match the same pins.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
from test_outcomes_unchanged import PINNED

from experiments import EXPERIMENTS, RunConfig, run_experiment


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PINNED))
def test_the_outcome_over_ptys_is_the_in_process_one(name: str) -> None:
    with tempfile.TemporaryDirectory() as out:
        outcome = run_experiment(EXPERIMENTS[name], RunConfig(out_dir=Path(out), plot=False,
                                                              transport="pty"))
    measured = json.loads(outcome.to_json())
    for key in ("wall_s", "log", "plot"):
        measured.pop(key)
    changed = {key: (PINNED[name].get(key), measured.get(key))
               for key in PINNED[name].keys() | measured.keys()
               if PINNED[name].get(key) != measured.get(key)}
    assert not changed, f"{name} over ptys: (pinned, measured) differ: {changed}"


def test_an_unknown_transport_is_refused() -> None:
    with pytest.raises(ValueError, match="transport"):
        run_experiment(EXPERIMENTS["pick_and_place"], RunConfig(transport="usb"))  # type: ignore[arg-type]
