"""The ``synergy`` command: ``generate-data | train | evaluate``.

Usage errors and errors in the user's files or settings are one line on stderr and exit
with 2."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from synergy.dataset import GraspSet
from synergy.decoder import PostureDecoder
from synergy.evaluate import evaluate, format_table, save_plots
from synergy.grasps import generate


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line (``synergy train: error: ...``), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())}\n")


def number(text: str) -> float:
    """An argparse type: a finite number (each setting's range is checked where it is used)."""
    value = float(text)  # argparse reports a ValueError as "invalid number value"
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    return value


def _at_least(low: int) -> Callable[[str], int]:
    """An argparse type: a whole number >= ``low``."""

    def integer(text: str) -> int:
        value = int(text)  # argparse reports a ValueError as "invalid integer value"
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        return value

    return integer


def _generate(args: argparse.Namespace) -> int:
    q, types, sizes = generate(args.per_type, seed=args.seed, side=args.side)
    source = (f"synergy generate-data --per-type {args.per_type} --seed {args.seed} "
              f"--side {args.side}")
    data = GraspSet(q, types, sizes, side=args.side, source=source)
    data.save(args.out)
    print(f"wrote {len(data)} grasps ({args.per_type} per type) to {args.out}; "
          f"sha256 {data.sha256()}")
    return 0


def _train(args: argparse.Namespace) -> int:
    try:
        from synergy.export import export
        from synergy.train import TrainConfig, choose_progress, train
    except ImportError as exc:
        print(f"synergy train: error: it needs the train extra (pip install 'rh8d-sdk[train]'): "
              f"{exc}", file=sys.stderr)
        return 2
    data = GraspSet.load(args.data)
    config = TrainConfig(
        epochs=args.epochs, batch_size=args.batch_size, learning_rate=args.lr,
        kl_weight=args.kl_weight, holdout=args.holdout, seed=args.seed,
        size_range_m=tuple(args.size_range) if args.size_range else None,
    )
    stream, style = choose_progress("none" if args.quiet else args.progress, sys.stderr)
    model = train(data, config, progress=stream, style=style)
    export(model, args.out)
    lo, hi = model.size_range_m
    print(model.report.text())
    print(f"valid sizes {lo * 1000:.0f}..{hi * 1000:.0f} mm; wrote {args.out}")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    decoder = PostureDecoder.load(args.model)
    results = evaluate(decoder, points=args.points, prior_draws=args.prior_draws,
                       seed=args.seed)
    lo, hi = decoder.size_range
    print(f"{decoder.source}: sizes {lo * 1000:.0f}..{hi * 1000:.0f} mm, {args.points} points")
    print(format_table(results))
    for path in save_plots(results, args.out_dir):
        print(f"wrote {path}")
    return 0 if all(r.meets_targets for r in results) or not args.check else 1


def build_parser() -> argparse.ArgumentParser:
    """The ``synergy`` argument parser with its three subcommands."""
    parser = _Parser(prog="synergy", description="RH8D grasp synergies: "
                                     "grasp data, cVAE training and decoder evaluation.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    gen = commands.add_parser("generate-data", help="write a synthetic labelled grasp set")
    gen.add_argument("out", help="output .npz file")
    gen.add_argument("--per-type", type=_at_least(1), default=3000, help="grasps per type (3000)")
    gen.add_argument("--seed", type=_at_least(0), default=0)
    gen.add_argument("--side", choices=("right", "left"), default="right")
    gen.set_defaults(handler=_generate)

    tr = commands.add_parser("train", help="train the cVAE and export its decoder to ONNX")
    tr.add_argument("data", help="grasp set .npz (see synergy.dataset for the schema)")
    tr.add_argument("--out", default="synergy_decoder.onnx", help="output ONNX file")
    tr.add_argument("--epochs", type=_at_least(1), default=200)
    tr.add_argument("--batch-size", type=_at_least(1), default=128)
    tr.add_argument("--lr", type=number, default=3e-3, help="Adam learning rate")
    tr.add_argument("--kl-weight", type=number, default=1e-3, help="weight of the KL term")
    tr.add_argument("--holdout", type=number, default=0.1, help="held-out fraction")
    tr.add_argument("--seed", type=_at_least(0), default=0)
    tr.add_argument("--size-range", type=number, nargs=2, metavar=("LO", "HI"),
                    help="valid grasp sizes in metres (default: what every type covers)")
    tr.add_argument("--progress", choices=("auto", "tqdm", "plain", "none"), default="auto",
                    help="the epochs' progress bar on stderr: auto (default) draws one only "
                    "when stderr is a terminal, tqdm's if it is installed (the progress "
                    "extra), else a text bar; tqdm or plain draw that bar even into a file or "
                    "a pipe; none draws nothing")
    tr.add_argument("--quiet", action="store_true", help="no progress bar (--progress none)")
    tr.set_defaults(handler=_train)

    ev = commands.add_parser("evaluate", help="size error and smoothness table, plots")
    ev.add_argument("model", nargs="?", default=None, help="ONNX file (default: shipped)")
    ev.add_argument("--out-dir", default=".", help="where to write the PNG plots")
    ev.add_argument("--points", type=int, default=221, help="sizes in the sweep")
    ev.add_argument("--prior-draws", type=int, default=8, help="latent draws from the prior")
    ev.add_argument("--seed", type=_at_least(0), default=0)
    ev.add_argument("--check", action="store_true", help="exit 1 if a target is missed")
    ev.set_defaults(handler=_evaluate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one subcommand; errors in the user's files or settings exit with 2."""
    args = build_parser().parse_args(argv)
    try:
        result: int = args.handler(args)
    except (ValueError, OSError) as exc:  # DatasetError, ModelError, bad settings, file errors
        print(f"synergy {args.command}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    return result


if __name__ == "__main__":
    sys.exit(main())
