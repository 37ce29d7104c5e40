"""The grasp-robustness targets on a subset of the sweep: one synergy run per catalog object
(eleven, the marker twice), each at a friction or a grasp the five experiments do not use.

The whole sweep (225 runs, docs/images/sweep.csv) takes minutes; these eleven hold the
same thresholds: at least 90 % held and placed, no crush, no servo trip, no release before
the support, a median peak normal force under 4 N.
"""

from __future__ import annotations

import statistics
from pathlib import Path

import pytest

from experiments import sweep
from experiments.sweep_report import is_trip

SUBSET = [("apple", "tripod", 0.4), ("bottle", "tripod", 0.4), ("chips_can", "tripod", 0.4),
          ("cotton_ball", "pinch", 0.4), ("foam_brick", "pinch", 1.0),
          ("marker", "pinch", 0.3), ("marker", "lateral_tripod", 0.8),
          ("paper_cup", "tripod", 0.8), ("plastic_cup", "tripod", 0.8),
          ("small_box", "lateral_tripod", 0.5), ("tennis_ball", "pinch", 0.8)]


@pytest.mark.slow
def test_the_synergy_controller_meets_the_sweep_targets_on_a_subset(tmp_path: Path) -> None:
    rows = [sweep.row(case, sweep.run_case(case, tmp_path))
            for case in (sweep.Case(o, g, mu, "synergy") for o, g, mu in SUBSET)]
    succeeded = [r for r in rows if r["success"]]
    assert len(succeeded) >= 0.9 * len(rows), [r["object"] for r in rows if not r["success"]]
    assert not [r for r in rows if r["crushed"]]
    assert not [r for r in rows if is_trip(r)]
    assert not [r for r in rows if r["early_release"]]
    assert statistics.median(float(str(r["peak_normal_n"])) for r in rows) <= 4.0
