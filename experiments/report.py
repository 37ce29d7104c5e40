"""`rh8d report`: the README's status table, its figures taken from the five experiments' outcomes.

``rh8d report [--from DIR] [--write README.md]`` runs the five experiments on the virtual hand,
one after the other (or reads each one's ``--json`` outcome from ``DIR/<name>.json``), and
prints the markdown table of the README's status section on stdout, every figure at the
precision the README prints; ``--write`` replaces the table between :data:`BEGIN` and
:data:`END` in the file and leaves the rest of it byte for byte. The README quotes this
command's output so that its figures cannot drift from what the programs measure.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from experiments.outcome import Outcome
from handsim import objects

#: The markers around the status table in the README (HTML comments: markdown hides them).
BEGIN = "<!-- status:begin -->"
END = "<!-- status:end -->"
HEADER = "| program | what happens | acceptance |\n|---|---|---|"
_COUNTS = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five"}


class ReportError(Exception):
    """An outcome file or a README the report cannot use; the message names it and the fix."""


def _name(outcome: Outcome) -> str:
    """The object as the README names it, with its mass: ``chips can 205 g``."""
    return f"{outcome.object.replace('_', ' ')} {1000 * outcome.mass_kg:.0f} g"


def _motion(outcome: Outcome) -> str:
    """The figures every row shares: ``slip 0.1 mm, peak 6.1 N``."""
    return f"slip {outcome.slip_mm:.1f} mm, peak {outcome.peak_normal_n:.1f} N"


def _pick_and_place(o: Outcome) -> str:
    from experiments.pick_and_place import DIRECTION  # loads the simulation (MuJoCo)

    carried_cm = 100 * math.hypot(*DIRECTION)
    return (f"{_name(o)}, tripod from above: lifted {o.lift_mm:.0f} mm, carried "
            f"{carried_cm:.0f} cm, {_motion(o)}, let go {o.release_delay_s:.2f} s after the "
            f"fingertips felt the table")


def _rotate_and_place(o: Outcome) -> str:
    return (f"{_name(o)}, tripod from the side at its middle: lifted {o.lift_mm:.0f} mm, "
            f"turned palm down so it lies, carried over the box, {_motion(o)}, let go "
            f"{o.release_delay_s:.2f} s after it met the box")


def _handover(o: Outcome) -> str:
    return (f"{_name(o)}, tripod from the side: lifted {o.lift_mm:.0f} mm, turned 90° about "
            f"the vertical, carried to the person, {_motion(o)}, let go "
            f"{o.release_delay_s:.2f} s after their push from below")


def _pinch_handover(o: Outcome) -> str:
    return (f"{_name(o)}, pinch: lifted {o.lift_mm:.0f} mm, turned 180°, {_motion(o)}, let go "
            f"{o.release_delay_s:.2f} s after the push")


def _add_weight(o: Outcome) -> str:
    steps = int(o.details.get("mass_steps", 0))
    tightened = int(o.details.get("tightened_steps", 0))
    sizes = [o.details.get("size_before_step1_mm", math.nan)] + [
        o.details.get(f"size_after_step{i}_mm", math.nan) for i in range(1, steps + 1)]
    answered = ("one tightening per lot" if tightened == steps
                else f"{tightened} of the {steps} lots tightened it")
    crush = objects.get(o.object).crush_limit_n
    return (f"{_name(o)}, tripod: received from the person, lifted {o.lift_mm:.0f} mm, "
            f"{_COUNTS.get(steps, str(steps))} lots of four "
            f"{1000 * objects.COIN_MASS_KG:.0f} g coins; the grasp size goes "
            f"{' → '.join(f'{size:.1f}' for size in sizes)} mm, {answered}; peak "
            f"{o.peak_normal_n:.1f} N (crush limit {crush:.1f} N), handed back "
            f"{o.release_delay_s:.2f} s after the push")


#: What happens in each experiment, in the README's words, from its outcome; in table order.
ROWS: dict[str, Callable[[Outcome], str]] = {
    "pick_and_place": _pick_and_place,
    "rotate_and_place": _rotate_and_place,
    "handover": _handover,
    "pinch_handover": _pinch_handover,
    "add_weight": _add_weight,
}


def status_table(outcomes: Mapping[str, Outcome]) -> str:
    """The markdown table (header and one row per experiment, no trailing newline).

    ``outcomes`` maps each of the five experiments' names to its outcome; a row's acceptance
    is **met** exactly when :attr:`Outcome.success` holds.
    """
    rows = [HEADER]
    for name, what in ROWS.items():
        outcome = outcomes[name]
        verdict = "**met**" if outcome.success else "**not met**"
        rows.append(f"| `examples/{name}.py` | {what(outcome)} | {verdict} |")
    return "\n".join(rows)


def _span(text: str, where: str) -> tuple[int, int]:
    """Where the table starts and ends in ``text`` (just inside the two markers)."""
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise ReportError(f"{where}: needs exactly one {BEGIN} and one {END} line around "
                          f"the status table")
    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    if end < start:
        raise ReportError(f"{where}: {END} comes before {BEGIN}")
    return start, end


def table_in(text: str, where: str = "README") -> str:
    """The table between the markers of ``text``, without the surrounding blank lines."""
    start, end = _span(text, where)
    return text[start:end].strip("\n")


def with_table(text: str, table: str, where: str = "README") -> str:
    """``text`` with the part between its markers replaced by ``table`` (nothing else moves)."""
    start, end = _span(text, where)
    return f"{text[:start]}\n{table}\n{text[end:]}"


def outcome_from_json(text: str, where: str) -> Outcome:
    """The :class:`Outcome` a program printed with ``--json`` (null read back as NaN)."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ReportError(f"{where}: not one JSON document ({err})") from None
    if not isinstance(data, dict):
        raise ReportError(f"{where}: not an outcome (expected a JSON object)")
    fields: dict[str, Any] = {}
    for spec in dataclasses.fields(Outcome):
        if spec.name in data:
            value = data[spec.name]
            fields[spec.name] = math.nan if value is None else value
        elif spec.default is dataclasses.MISSING and spec.default_factory is dataclasses.MISSING:
            raise ReportError(f"{where}: not an outcome (no {spec.name!r})")
    details = fields.get("details", {})
    if not isinstance(details, dict):
        raise ReportError(f"{where}: not an outcome ('details' is not an object)")
    fields["details"] = {k: math.nan if v is None else v for k, v in details.items()}
    return Outcome(**fields)


def read_outcomes(directory: Path) -> dict[str, Outcome]:
    """Each experiment's outcome from ``directory/<name>.json``; a missing one is an error
    that says how to write it."""
    outcomes = {}
    for name in ROWS:
        path = directory / f"{name}.json"
        if not path.is_file():
            raise ReportError(f"{path}: missing (write it with "
                              f"python examples/{name}.py --json > {path})")
        outcomes[name] = outcome_from_json(path.read_text(), str(path))
    return outcomes


def run_outcomes() -> dict[str, Outcome]:
    """Run the five experiments on the virtual hand, one at a time, with their defaults
    (logs in a temporary directory, no plots); each summary line goes to stderr."""
    from experiments import EXPERIMENTS, RunConfig, run_experiment  # the simulation (MuJoCo)

    outcomes = {}
    with tempfile.TemporaryDirectory(prefix="rh8d-report-") as tmp:
        for name in ROWS:
            config = RunConfig(out_dir=Path(tmp) / name, plot=False)
            outcome = run_experiment(EXPERIMENTS[name], config)
            print(f"rh8d report: {outcome.summary()}", file=sys.stderr, flush=True)
            outcomes[name] = outcome
    return outcomes


def register(commands: argparse._SubParsersAction[Any]) -> None:
    """Add ``rh8d report`` to the `rh8d` parser."""
    report = commands.add_parser(
        "report", help="the README's status table from the five experiments' outcomes",
        description="Run the five experiments on the virtual hand, one after the other, or read "
        "their --json outcomes, and print the README's status table with the measured figures.")
    report.add_argument("--from", dest="source", type=Path, metavar="DIR",
                        help="read DIR/<experiment>.json (each program's --json output) "
                        "instead of running the experiments")
    report.add_argument("--write", type=Path, metavar="README.md",
                        help=f"replace the table between {BEGIN} and {END} in this file")
    report.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Print the table on stdout (and write it into ``--write``); 1 with one line on a bad
    outcome file or a file without the markers."""
    try:
        outcomes = read_outcomes(args.source) if args.source else run_outcomes()
        table = status_table(outcomes)
        if args.write is not None:
            text = args.write.read_text()
            updated = with_table(text, table, str(args.write))
            if updated != text:
                args.write.write_text(updated)
            state = "updated" if updated != text else "already up to date"
            print(f"rh8d report: {args.write}: status table {state}", file=sys.stderr)
    except ReportError as err:
        print(f"rh8d report: {err}", file=sys.stderr)
        return 1
    print(table)
    return 0
