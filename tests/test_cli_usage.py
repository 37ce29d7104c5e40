# Bad command-line input: one line on stderr, exit 2, no traceback; found by walking the parsers.
"""Every subcommand of ``rh8d`` and ``synergy`` and every experiment program is walked: an
unknown option, its missing required arguments, a wrong choice for each option with choices,
and values no typed option may take ("x", "nan", "inf"). Each must be refused while parsing,
in one line that names the option. A few cases run as processes to show what a user sees; the
argparse types are property-tested.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import experiments.cli as experiments_cli
import experiments.command
import synergy.cli
from experiments import EXPERIMENTS
from rh8d import cli_args

RH8D = [sys.executable, "-m", "experiments.command"]
SYNERGY = [sys.executable, "-m", "synergy.cli"]
#: What no typed option may accept: not a number, not finite.
BAD_VALUES = ("x", "nan", "inf")
#: Types that take any text (paths, names): nothing to refuse while parsing.
FREE_TEXT = (None, str, Path)


def _subcommands(parser: argparse.ArgumentParser) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def _required(parser: argparse.ArgumentParser) -> list[str]:
    """Arguments that satisfy every required argument of ``parser`` (all are free text)."""
    argv = []
    for action in parser._actions:
        if action.required or (not action.option_strings and action.nargs not in ("?", "*")):
            assert action.type in FREE_TEXT, f"{parser.prog}: a typed required argument"
            argv += [*action.option_strings[-1:], "x"]
    return argv


def _cases() -> Iterator[tuple[str, list[str], str]]:
    """(command, argv, what the error line must name) for every subcommand of both commands."""
    for command, parser in (("rh8d", experiments.command.build_parser()),
                            ("synergy", synergy.cli.build_parser())):
        for name, sub in _subcommands(parser):
            unknown = [name, *_required(sub), "--no-such-option"]
            yield command, unknown, "unrecognized arguments: --no-such-option"
            if any(action.required for action in sub._actions):
                yield command, [name], "the following arguments are required"
            for action in sub._actions:
                if not action.option_strings or action.nargs == 0:
                    assert action.type in FREE_TEXT, f"{command} {name}: extend the walk to "
                    "typed positionals"
                    continue
                option = action.option_strings[-1]
                count = action.nargs if isinstance(action.nargs, int) else 1
                if action.choices is not None:
                    yield command, [name, option, *["no-such-choice"] * count], f"argument {option}"
                if action.type not in FREE_TEXT:
                    for bad in BAD_VALUES:
                        yield command, [name, option, *[bad] * count], f"argument {option}"


CASES = list(_cases())
#: Values an experiment program's option takes on purpose ('inf': as fast as the host runs).
ACCEPTED = {"--speed": {"inf"}}


def _program_cases() -> Iterator[tuple[str, list[str], str]]:
    """(experiment, argv, what the error line must name) for every experiment program."""
    for name, experiment in sorted(EXPERIMENTS.items()):
        parser = experiments_cli.build_parser(experiment)
        yield name, ["--no-such-option"], "unrecognized arguments: --no-such-option"
        for action in parser._actions:
            if not action.option_strings or action.nargs == 0:
                continue
            option = action.option_strings[-1]
            if action.choices is not None:
                yield name, [option, "no-such-choice"], f"argument {option}"
            if action.type not in FREE_TEXT:
                for bad in BAD_VALUES:
                    if bad not in ACCEPTED.get(option, set()):
                        yield name, [option, bad], f"argument {option}"


PROGRAM_CASES = list(_program_cases())


def test_the_walk_covers_every_program_and_its_options() -> None:
    walked = {(name, argv[0]) for name, argv, _ in PROGRAM_CASES}
    for name in EXPERIMENTS:
        assert {(name, option) for option in ("--object", "--grasp", "--mass", "--friction",
                                              "--seed", "--speed", "--transport", "--step-s")
                } <= walked
    assert {("add_weight", "--lot-g"), ("add_weight", "--lots")} <= walked
    assert ("pick_and_place", "--lot-g") not in walked  # only the program that drops coins


@pytest.mark.parametrize(("name", "argv", "names"), PROGRAM_CASES,
                         ids=[f"{n} {' '.join(a)}" for n, a, _ in PROGRAM_CASES])
def test_bad_program_arguments_are_one_usage_line(
    name: str, argv: list[str], names: str, capsys: pytest.CaptureFixture[str]
) -> None:
    parser = experiments_cli.build_parser(EXPERIMENTS[name])
    with pytest.raises(SystemExit) as exit:
        parser.parse_args(argv)
    out, err = capsys.readouterr()
    assert exit.value.code == 2 and out == ""
    (line,) = err.splitlines()
    assert ": error: " in line and names in line


def test_the_walk_covers_every_subcommand() -> None:
    walked = {(command, argv[0]) for command, argv, _ in CASES}
    assert {("rh8d", name) for name in ("sim", "scan", "state", "forces", "doctor", "plot",
                                        "sweep")} <= walked
    assert {("synergy", name) for name in ("generate-data", "train", "evaluate")} <= walked
    assert len(CASES) > 100


@pytest.mark.parametrize(("command", "argv", "names"), CASES,
                         ids=[f"{c} {' '.join(a)}" for c, a, _ in CASES])
def test_bad_arguments_are_one_usage_line(
    command: str, argv: list[str], names: str, capsys: pytest.CaptureFixture[str]
) -> None:
    parser = (experiments.command if command == "rh8d" else synergy.cli).build_parser()
    with pytest.raises(SystemExit) as exit:
        parser.parse_args(argv)  # parsing only: a handler never runs with a bad argument
    out, err = capsys.readouterr()
    assert exit.value.code == 2 and out == ""
    (line,) = err.splitlines()
    assert line.startswith(f"{command}") and ": error: " in line and names in line


def run(command: list[str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*command, *args], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize(("argv", "message"), [
    (["state", "--port", "/dev/null", "--baudrate", "0"],
     "rh8d state: error: argument --baudrate: 0 is not a Dynamixel baud rate (9600, 57600, "
     "115200, 1000000, 2000000, 3000000, 4000000, 4500000)"),
    (["state", "--port", "/dev/null", "--baudrate", "-5"],
     "rh8d state: error: argument --baudrate: -5 is not a Dynamixel baud rate"),
    (["scan", "--port", "/dev/null", "--ids", "300"],
     "rh8d scan: error: argument --ids: ids must satisfy 0 <= FIRST <= LAST <= 252, got '300'"),
    (["scan", "--port", "/dev/null", "--ids", "40-3"],
     "rh8d scan: error: argument --ids: ids must satisfy 0 <= FIRST <= LAST <= 252, got '40-3'"),
    (["doctor", "--port", "/dev/null", "--pings", "0"],
     "rh8d doctor: error: argument --pings: must be >= 1, got 0"),
    (["sweep", "--controllers", "nope"],
     "rh8d sweep: error: argument --controllers: unknown nope (choose from synergy, "),
    (["bogus"], "rh8d: error: argument COMMAND: invalid choice: 'bogus'"),
    (["plot"], "rh8d plot: error: the following arguments are required: RUN.mcap"),
])
def test_usage_errors_as_a_user_sees_them(argv: list[str], message: str) -> None:
    result = run(RH8D, *argv)
    assert result.returncode == 2 and result.stdout == ""
    (line,) = result.stderr.splitlines()
    assert line.startswith(message)


# handsim/hand.py checks these ids against the chosen side's only; this covers that check.
@pytest.mark.parametrize("argv", [["--silent", "999"], ["--silent", "45"],
                                  ["--alert", "999:32"], ["--alert", "34:0"]])
def test_sim_refuses_ids_and_faults_it_cannot_have(argv: list[str]) -> None:
    result = run(RH8D, "sim", "--no-sensors", *argv)  # refused before it serves anything
    assert result.returncode == 2 and "control:" not in result.stdout
    (line,) = result.stderr.splitlines()
    assert line.startswith("rh8d sim: error: ") and "Traceback" not in line


@pytest.mark.parametrize(("argv", "words"), [
    (["state", "--port", "/nonexistent"], "/nonexistent"),
    (["scan", "--port", "/dev/null"], "/dev/null"),
    (["forces", "--port", "/nonexistent", "--duration", "0.1"], "/nonexistent"),
    (["plot", "/nonexistent.mcap"], "/nonexistent.mcap"),
])
def test_failures_are_one_line_with_exit_1(argv: list[str], words: str) -> None:
    result = run(RH8D, *argv)
    assert result.returncode == 1, result.stderr
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"rh8d {argv[0]}: ") and words in line and "Traceback" not in line


@pytest.mark.parametrize(("argv", "message"), [
    (["--mass", "-1"], "argument --mass: must be > 0, got -1"),
    (["--friction", "nan"], "argument --friction: must be a finite number, got nan"),
    (["--speed", "x"], "argument --speed: expected a number, got 'x' (or 'max')"),
    (["--speed", "0"], "argument --speed: must be > 0, got 0 (or 'max')"),
    (["--object", "anvil"], "argument --object: invalid choice: 'anvil'"),
    (["--grasp", "fist"], "argument --grasp: invalid choice: 'fist'"),
    (["--seed", "1.5"], "argument --seed: expected a whole number, got '1.5'"),
    (["--step-s", "0"], "argument --step-s: must be > 0, got 0"),
])
def test_example_programs_refuse_bad_settings(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    parser = experiments_cli.build_parser(EXPERIMENTS["pick_and_place"])
    with pytest.raises(SystemExit) as exit:
        parser.parse_args(argv)
    assert exit.value.code == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.endswith(f": error: {message}") or f": error: {message} (choose" in line


def test_synergy_usage_and_file_errors_as_a_user_sees_them(tmp_path: Path) -> None:
    usage = run(SYNERGY, "generate-data", str(tmp_path / "g.npz"), "--seed", "-1")
    assert usage.returncode == 2
    assert usage.stderr == "synergy generate-data: error: argument --seed: must be >= 0, got -1\n"
    missing = run(SYNERGY, "train", str(tmp_path / "none.npz"))
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    (line,) = missing.stderr.splitlines()
    assert line.startswith("synergy train: error: ") and "none.npz" in line


def test_an_unexpected_bug_still_shows_its_traceback() -> None:
    code = ("import sys, experiments.command as c, rh8d.cli as r\n"
            "def bug(args): raise ZeroDivisionError('a bug')\n"
            "r._scan = bug\n"
            "sys.exit(c.main(['scan', '--port', '/dev/null']))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 1 and "Traceback" in result.stderr
    assert "ZeroDivisionError: a bug" in result.stderr


# The argparse types themselves, against the e-manual's values and their stated ranges.


def test_baud_rates_are_the_x_series_register_values() -> None:
    # e-manual, XM430-W350, Baud Rate (8): values 0-7 are 9,600, 57,600, 115,200, 1M, 2M, 3M,
    # 4M and 4.5M bps (https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/#baud-rate8).
    assert cli_args.DYNAMIXEL_BAUD_RATES == (9600, 57600, 115200, 1000000, 2000000, 3000000,
                                             4000000, 4500000)


def _accepts(parse: object, text: str) -> bool:
    assert callable(parse)
    try:
        parse(text)
    except argparse.ArgumentTypeError as error:
        assert "\n" not in str(error) and str(error)
        return False
    return True


@given(st.integers(-10**7, 10**7))
def test_baud_rate_accepts_exactly_the_register_values(value: int) -> None:
    accepted = _accepts(cli_args.baud_rate, str(value))
    assert accepted == (value in {9600, 57600, 115200, 10**6, 2 * 10**6, 3 * 10**6, 4 * 10**6,
                                  4_500_000})
    if accepted:
        assert cli_args.baud_rate(str(value)) == value


@given(st.integers(-1000, 1000))
@example(-1)
@example(0)
@example(252)
@example(253)
def test_servo_id_accepts_0_to_252(value: int) -> None:
    assert _accepts(cli_args.servo_id, str(value)) == (0 <= value <= 252)


@given(st.integers(-5, 260), st.integers(-5, 260))
@example(0, 252)
@example(252, 253)
@example(3, 2)
def test_id_range_accepts_ordered_ids_up_to_252(first: int, last: int) -> None:
    text = f"{first}-{last}"
    assert _accepts(cli_args.id_range, text) == (0 <= first <= last <= 252)
    if 0 <= first <= last <= 252:
        assert cli_args.id_range(text) == range(first, last + 1)


@given(st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, 1.0, -0.0]))
def test_probability_and_seconds_accept_only_finite_values_in_range(value: float) -> None:
    text = repr(value)
    assert _accepts(cli_args.probability, text) == (0.0 <= value <= 1.0)
    assert _accepts(cli_args.seconds, text) == (0.0 <= value < float("inf"))
    assert _accepts(cli_args.positive_seconds, text) == (0.0 < value < float("inf"))


@given(st.integers(-100, 100), st.integers(-100, 100), st.integers(-200, 200))
def test_integer_accepts_its_closed_range(low: int, high: int, value: int) -> None:
    assert _accepts(cli_args.integer(low, high), str(value)) == (low <= value <= high)
    assert _accepts(cli_args.integer(low), str(value)) == (low <= value)
    assert _accepts(cli_args.integer(high=high), str(value)) == (value <= high)


@pytest.mark.parametrize("text", ["", "x", "1.5", "0x10", "1e3"])
def test_whole_numbers_refuse_other_text(text: str) -> None:
    assert not _accepts(cli_args.integer(), text)
    assert not _accepts(cli_args.servo_id, text)
    assert not _accepts(cli_args.baud_rate, text)


def test_one_line_flattens_a_message_and_names_a_bare_error() -> None:
    assert cli_args.one_line(ValueError("no such\n  port")) == "no such port"
    assert cli_args.one_line(ValueError()) == "ValueError"
