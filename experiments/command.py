"""The `rh8d` command: one dispatcher over the subcommands each package contributes.

``rh8d <command>``: sim (handsim); scan, state, calibrate (rh8d); forces (fts3); doctor, plot,
sweep, report (experiments); ros2 (ros2bridge). The dispatcher sits in the top package so that
each lower package only registers its own commands and never imports a higher layer. Exit
status: 0 success, 1 a failure the command reports as one line (every typed error of our
packages, and OS errors such as a missing file), 2 a usage error (one line); anything else
is a bug and shows its traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import experiments.doctor
import experiments.report
import fts3.cli
import handsim.cli
import rh8d.cli
import ros2bridge.cli
import viewer.cli
from controller.params import ParamsError
from controller.runlog import RunLogError
from fts3.errors import FTS3Error
from handsim import objects
from rh8d.cli_args import (
    CommandParser,
    UsageError,
    one_line,
    positive_int,
    positive_seconds,
    real,
    run_command,
)
from rh8d.errors import RH8DError
from seriallink.errors import LinkError
from viewer.errors import ViewerError

#: The failures a command reports as one line with exit status 1.
EXPECTED_ERRORS: tuple[type[BaseException], ...] = (
    RH8DError, FTS3Error, LinkError, RunLogError, ParamsError, OSError, ViewerError)


def _place(*args: Any, **kwargs: Any) -> Any:
    """:func:`experiments.placement.place`, imported when `rh8d ros2 --sim` stages a grasp, so
    that the driver subcommands start without MuJoCo (the ``sim`` extra)."""
    from experiments.placement import place

    return place(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    """The `rh8d` parser with every package's subcommands."""
    parser = CommandParser(
        prog="rh8d",
        description="Seed Robotics RH8D hand with FTS3 fingertip sensors: driver, virtual hand "
        "and force-feedback grasp controller.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    handsim.cli.register(commands)
    viewer.cli.add_sim_options(commands.choices["sim"])  # --foxglove (handsim has no viewer)
    rh8d.cli.register(commands)
    fts3.cli.register(commands)
    experiments.doctor.register(commands)
    experiments.report.register(commands)
    viewer.cli.register(commands)
    ros2bridge.cli.register(commands, place=_place)
    plot = commands.add_parser("plot", help="draw a run log's signal figure as PNG")
    plot.add_argument("log", metavar="RUN.mcap", help="a run log written by GraspLoop")
    plot.add_argument("-o", "--output", metavar="OUT.png", help="default: RUN.png beside it")
    plot.add_argument("--per-finger", action="store_true",
                      help="also draw each finger's normal force, not just the mean")
    plot.set_defaults(handler=_plot)
    sweep = commands.add_parser(
        "sweep", help="pick and place every catalog object with the controller, the paper's "
        "law and three baselines on the virtual hand; CSV, chart, table and failures")
    sweep.add_argument("--objects", nargs="+", metavar="NAME", choices=sorted(objects.CATALOG),
                       help="catalog objects (default: all)")
    sweep.add_argument("--frictions", nargs="+", type=real(above=0.0), metavar="MU",
                       help="friction values besides each object's own (default: 0.4 0.8)")
    sweep.add_argument("--controllers", nargs="+", metavar="NAME",
                       help="synergy, paper, open_loop_tight, open_loop_loose, per_finger "
                       "(default: all)")
    sweep.add_argument("--out", default="runs/sweep", metavar="DIR",
                       help="where sweep.csv and sweep.png go (default: runs/sweep)")
    sweep.add_argument("--workers", type=positive_int, metavar="N",
                       help="runs at a time, each in its own process (default: the usable "
                       "cores; with --ray ADDRESS: the cluster's CPUs)")
    sweep.add_argument("--run-timeout", type=positive_seconds, default=300.0, metavar="S",
                       help="wall time after which a run is stopped and recorded as failed "
                       "(default: 300)")
    sweep.add_argument("--resume", action="store_true",
                       help="keep the runs already in DIR/sweep.csv and run only the others")
    sweep.add_argument("--ray", metavar="ADDRESS",
                       help="run each run as a task on the Ray cluster at ADDRESS, or on a Ray "
                       "started here on 127.0.0.1 with 'local' (needs rh8d-sdk[cluster])")
    sweep.add_argument("--report-only", metavar="DIR",
                       help="run nothing: rebuild the success table, heatmap and failures "
                       "(sweep_table.md, sweep_heatmap.png, sweep_failures.md) from "
                       "DIR/sweep.csv, beside it")
    sweep.add_argument("--progress", choices=("auto", "tqdm", "plain", "none"), default="auto",
                       help="the runs' progress bar on stderr: auto (default) draws one only "
                       "when stderr is a terminal, tqdm's if it is installed (the progress "
                       "extra), else a text bar; tqdm or plain draw that bar even into a file "
                       "or a pipe; none draws nothing")
    sweep.set_defaults(handler=_sweep)
    return parser


def _plot(args: argparse.Namespace) -> int:
    """``rh8d plot``: draw the log's figure; prints the PNG's path."""
    from controller.plot import plot_run  # matplotlib loads only for this command

    print(plot_run(args.log, args.output, per_finger=args.per_finger))
    return 0


def _sweep(args: argparse.Namespace) -> int:
    """``rh8d sweep``: run the selected cases (in worker processes, or as Ray tasks); prints
    each controller's figures and the paths of the CSV and the chart."""
    from functools import partial
    from pathlib import Path

    # Physics and plotting load only for this command, Ray only for --ray.
    from experiments import sweep, sweep_pool, sweep_table

    if args.report_only is not None:
        return _sweep_report(args)
    bad = sorted(set(args.controllers or ()) - set(sweep.CONTROLLERS))
    if bad:
        raise UsageError(f"argument --controllers: unknown {', '.join(bad)} "
                         f"(choose from {', '.join(sweep.CONTROLLERS)})")
    runner: sweep.Runner = partial(sweep_pool.run_pool, workers=args.workers,
                                   run_timeout_s=args.run_timeout)
    ray_failures: tuple[type[Exception], ...] = ()  # Ray could not start or reach its cluster
    if args.ray is not None:
        from experiments import sweep_ray

        try:
            sweep_ray.import_ray(args.ray)
        except sweep_ray.RayUnavailable as err:
            raise UsageError(f"argument --ray: {err}") from None
        runner = partial(sweep_ray.run_ray, address=args.ray, workers=args.workers,
                         run_timeout_s=args.run_timeout)
        ray_failures = (sweep_ray.RayUnavailable,)
    try:
        stream, style = sweep.choose_progress(args.progress, sys.stderr)
    except ValueError as err:
        raise UsageError(str(err)) from None
    selected = sweep.cases(args.objects, args.frictions or sweep.FRICTIONS,
                           args.controllers or sweep.CONTROLLERS)
    out = Path(args.out)
    try:
        rows = sweep.run_sweep(selected, out, stream, runner=runner, resume=args.resume,
                               style=style)
    except sweep_table.TableError as err:
        raise UsageError(f"argument --resume: {err}") from None
    except ray_failures as err:
        print(f"rh8d sweep: {one_line(err)}", file=sys.stderr)
        return 1
    _print_sweep(rows, out)
    print(out / "sweep.csv")
    print(out / "sweep.png")
    return 0


#: The options that choose or run cases: nothing for --report-only to use.
_RUN_OPTIONS = ("objects", "frictions", "controllers", "workers", "resume", "ray")


def _sweep_report(args: argparse.Namespace) -> int:
    """``rh8d sweep --report-only DIR``: the report of DIR/sweep.csv (or of the table DIR
    names), written beside it and printed; nothing is run."""
    from experiments import sweep_report, sweep_table

    given = [f"--{name}" for name in _RUN_OPTIONS if getattr(args, name) not in (None, False)]
    if given:
        raise UsageError(f"argument --report-only: runs nothing, so {', '.join(given)} "
                         "cannot apply")
    where = Path(args.report_only)
    path = where if where.is_file() else where / "sweep.csv"
    if not path.is_file():
        raise UsageError(f"argument --report-only: no sweep table at {path}")
    try:
        rows = sweep_table.read_csv(path)
    except sweep_table.TableError as err:
        raise UsageError(f"argument --report-only: {err}") from None
    except UnicodeDecodeError:
        raise UsageError(f"argument --report-only: {path} is not a sweep table (not "
                         "UTF-8 text)") from None
    if not rows:
        raise UsageError(f"argument --report-only: {path} holds no complete row")
    sweep_report.write_report(rows, path.parent)
    _print_sweep(rows, path.parent)
    return 0


def _print_sweep(rows: list[dict[str, object]], out: Path) -> None:
    """Each controller's figures, the success table, the count per cause of failure and the
    paths of the report's files in ``out``."""
    from experiments import sweep, sweep_report

    for name, figures in sweep.summarize(rows).items():
        print(f"{name:16s} held {figures['held_rate']:.0%}, success "
              f"{figures['success_rate']:.0%} of {figures['cases']:.0f}, "
              f"median slip {figures['slip_mm']:.1f} mm, "
              f"median peak force {figures['peak_normal_n']:.2f} N")
    print()
    print(sweep_report.printed(rows))
    for name in (sweep_report.TABLE, sweep_report.HEATMAP, sweep_report.FAILURES):
        print(out / name)


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; its exit status (see the module's docstring)."""
    parser = build_parser()
    return run_command(parser, argv, EXPECTED_ERRORS)


if __name__ == "__main__":
    sys.exit(main())
