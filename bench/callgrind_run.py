"""One warm experiment run inside a marker for callgrind: instructions, which load cannot skew.

Run::

    valgrind --tool=callgrind --collect-atstart=no --toggle-collect=functools_reduce \\
        --callgrind-out-file=cg.out .venv/bin/python bench/callgrind_run.py [--plot]
    callgrind_annotate --inclusive=yes cg.out | grep -E 'PROGRAM TOTALS|mj_step '

A first run (imports, the decoder's session, matplotlib when plotting) goes uncounted; the
second runs inside ``functools.reduce``, the C function the command line collects in, so
the totals are one warm run's instructions and ``mj_step``'s share of them.
"""

from __future__ import annotations

import argparse
import functools
import tempfile
from pathlib import Path

from experiments import EXPERIMENTS, RunConfig, run_experiment


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", default="pick_and_place", choices=sorted(EXPERIMENTS))
    parser.add_argument("--plot", action="store_true", help="draw the PNG too")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        def run(*_: str) -> str:
            config = RunConfig(out_dir=Path(tmp), plot=args.plot)
            return run_experiment(EXPERIMENTS[args.experiment], config).summary()
        run()
        print(functools.reduce(run, ["", ""]))


if __name__ == "__main__":
    main()
