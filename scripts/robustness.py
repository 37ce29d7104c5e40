"""The five experiments with the controller's gains moved from their defaults.

Runs every experiment at K (``k_grasp_m_per_n``) half and double the default and at the
margin G (``gain``) 2.5 and 3 (the paper's is 2), on the virtual hand, and prints one JSON
line per run: whether it passed, its peak normal force and slip. Usage:
``.venv/bin/python scripts/robustness.py``.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from controller.params import ControllerParams
from experiments import EXPERIMENTS, RunConfig, run_experiment


def main() -> int:
    base = ControllerParams()
    cases = {"K x0.5": {"k_grasp_m_per_n": base.k_grasp_m_per_n * 0.5},
             "K x2": {"k_grasp_m_per_n": base.k_grasp_m_per_n * 2},
             "G 2.5": {"gain": 2.5}, "G 3": {"gain": 3.0}}
    failed = 0
    with tempfile.TemporaryDirectory(prefix="rh8d-robustness-") as tmp:
        for label, change in cases.items():
            params = base.model_copy(update=change)
            for name, experiment in EXPERIMENTS.items():
                out = Path(tmp) / label.replace(" ", "_") / name
                outcome = run_experiment(experiment, RunConfig(params=params, out_dir=out,
                                                               plot=False))
                failed += not outcome.success
                print(json.dumps({"case": label, "experiment": name,
                                  "success": outcome.success,
                                  "peak_normal_n": outcome.peak_normal_n,
                                  "slip_mm": outcome.slip_mm, "error": outcome.error}),
                      flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
