"""The `rh8d` command on a machine without the ``sim`` extra: a hardware user's install.

MuJoCo is made unimportable in a fresh interpreter; the driver subcommands (and every
subcommand's help) must still start, and the one that needs the simulation says so.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: ``rh8d`` with ``import mujoco`` failing as it does where the package is not installed.
WITHOUT_MUJOCO = (
    "import sys\n"
    "sys.modules['mujoco'] = None\n"
    "from experiments.command import main\n"
    "sys.argv[0] = 'rh8d'\n"
    "sys.exit(main())\n")


def _rh8d(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", WITHOUT_MUJOCO, *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=60, check=False)


def test_mujoco_is_really_unimportable_in_the_probe() -> None:
    probe = subprocess.run(
        [sys.executable, "-c", "import sys\nsys.modules['mujoco'] = None\nimport mujoco"],
        capture_output=True, text=True, timeout=60, check=False)
    assert probe.returncode == 1 and "ModuleNotFoundError" in probe.stderr


def test_every_subcommand_s_help_starts_without_mujoco() -> None:
    """Each subcommand's help in one interpreter (the parser is built once): it exits 0."""
    listing = _rh8d("--help")
    assert listing.returncode == 0, listing.stderr
    commands = re.findall(r"^    ([a-z][\w-]*)", listing.stdout, re.MULTILINE)
    assert {"scan", "state", "forces", "export-model", "calibrate", "ros2"} <= set(commands)
    script = WITHOUT_MUJOCO.replace(
        "sys.exit(main())\n",
        "for command in sys.argv[1:]:\n"
        "    try:\n"
        "        main([command, '--help'])\n"
        "    except SystemExit as end:\n"
        "        print(f'{command}={end.code}', file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-c", script, *commands], cwd=ROOT,
                          capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    codes = dict(line.split("=") for line in done.stderr.splitlines() if "=" in line)
    assert codes == {command: "0" for command in commands}, done.stderr


@pytest.mark.parametrize("fmt", ["urdf", "mjcf"])
def test_export_model_runs_without_mujoco(fmt: str) -> None:
    done = _rh8d("export-model", "--format", fmt)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("<")


def test_a_driver_command_fails_on_its_port_not_on_a_missing_simulator(tmp_path: Path) -> None:
    done = _rh8d("state", "--port", str(tmp_path / "no-such-port"))
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    assert "mujoco" not in done.stderr.lower()
    assert len(done.stderr.strip().splitlines()) == 1
