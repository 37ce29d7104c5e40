"""The experiment programs say what they do: the grasp they use, the seed, the lots, a real hand.

Fast: the grasp choice (the experiment's own, else the object's first suitable one, said) and
the refusal of a grasp the catalog does not list, from the command line and from Python; the
real-hand options' usage errors; an outcome without ground truth. Slow (short physics runs):
the fallback said on stderr, the seed, lots landing at once, tightenings counted only while
the object is in the hand. The real-hand path runs against the emulator on ptys.
"""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from controller.law import GraspType
from controller.params import ControllerParams
from experiments import EXPERIMENTS, Outcome, RunConfig, run_experiment
from experiments.cli import ask_on_stderr
from experiments.cli import main as cli_main
from experiments.outcome import GRIPPED
from experiments.runner import Experiment, Run, choose_grasp
from experiments.sweep import cases
from fts3.geometry import sensor_from_pad
from handsim import VirtualHand, objects
from rh8d.calibration import Calibration
from rh8d.description import ACTUATORS
from synergy.kinematics import fingertip_frames

ROOT = Path(__file__).resolve().parent.parent
PICK_AND_PLACE = EXPERIMENTS["pick_and_place"]


# -- the grasp of a run ---------------------------------------------------------------------


@pytest.mark.parametrize("experiment", sorted(EXPERIMENTS))
def test_a_run_uses_its_own_grasp_where_the_object_suits_it_else_the_first_suitable(
        experiment: str) -> None:
    exp = EXPERIMENTS[experiment]
    for spec in objects.CATALOG.values():
        grasp, note = choose_grasp(exp, spec)
        if exp.grasp_type in spec.grasps:
            assert (grasp, note) == (exp.grasp_type, "")
        else:
            assert grasp == spec.grasps[0]
            assert note == (f"{experiment}: the {spec.name} does not suit a {exp.grasp_type}; "
                            f"using {grasp}, its first suitable grasp")
        for asked in GraspType:
            if asked.value in spec.grasps:
                assert choose_grasp(exp, spec, asked.value) == (asked.value, "")
            else:
                with pytest.raises(ValueError) as refused:
                    choose_grasp(exp, spec, asked.value)
                assert str(refused.value) == (
                    f"the {spec.name} does not suit a {asked.value} grasp; the catalog lists "
                    f"{', '.join(spec.grasps)} for it")


def test_every_sweep_case_is_a_pair_the_catalog_lists() -> None:
    for case in cases():
        assert choose_grasp(PICK_AND_PLACE, objects.get(case.object), case.grasp_type) == \
            (case.grasp_type, "")


@pytest.mark.parametrize("port", [None, "/nonexistent-rh8d"])
def test_run_experiment_refuses_an_unsuitable_pair_before_anything_runs(
        tmp_path: Path, port: str | None) -> None:
    config = RunConfig(object="marker", grasp_type="tripod", out_dir=tmp_path / "out",
                       port=port, sensor_port=port)
    with pytest.raises(ValueError, match="the marker does not suit a tripod grasp; the "
                                         "catalog lists pinch, lateral_tripod for it"):
        run_experiment(PICK_AND_PLACE, config)
    assert not (tmp_path / "out").exists()  # nothing written, no port opened
    with pytest.raises(ValueError, match="is not a valid GraspType"):
        run_experiment(PICK_AND_PLACE, replace(config, grasp_type="fist"))


def _usage_line(capsys: pytest.CaptureFixture[str], experiment: Experiment,
                argv: list[str]) -> str:
    """The one line a usage error prints; its exit status must be 2 and stdout empty."""
    try:
        status = cli_main(experiment, argv)
    except SystemExit as exit:  # argparse's own errors
        status = exit.code  # type: ignore[assignment]
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    (line,) = err.splitlines()
    return line


@pytest.mark.parametrize(("name", "argv", "message"), [
    ("pick_and_place", ["--object", "marker", "--grasp", "tripod"],
     "argument --grasp: the marker does not suit a tripod grasp; the catalog lists pinch, "
     "lateral_tripod for it"),
    ("pinch_handover", ["--object", "chips_can", "--grasp", "pinch"],
     "argument --grasp: the chips_can does not suit a pinch grasp; the catalog lists tripod "
     "for it"),
    ("add_weight", ["--grasp", "pinch"],
     "argument --grasp: the plastic_cup does not suit a pinch grasp; the catalog lists tripod "
     "for it"),
    ("pick_and_place", ["--step-s", "1"],
     "argument --step-s: it times the operator's steps on a real hand (give --port and "
     "--sensor-port)"),
    ("handover", ["--port", "/dev/null", "--sensor-port", "/dev/null"],
     "stdin is not a terminal: run it interactively or give --step-s S"),
    ("pick_and_place", ["--lot-g", "10"], "unrecognized arguments: --lot-g 10"),
    ("add_weight", ["--lots", "0"], "argument --lots: must be >= 1, got 0"),
    ("add_weight", ["--lot-g", "-5"], "argument --lot-g: must be > 0, got -5"),
    ("add_weight", ["--seed", "-1"], "argument --seed: must be >= 0, got -1"),
])
def test_the_programs_refuse_what_they_cannot_run_in_one_usage_line(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, name: str,
        argv: list[str], message: str) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))  # not a terminal
    line = _usage_line(capsys, EXPERIMENTS[name], argv)
    assert line.endswith(f": error: {message}"), line


def test_lots_and_timed_steps_are_refused_from_python_where_they_do_not_apply(
        tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="pick_and_place drops no coins"):
        run_experiment(PICK_AND_PLACE, RunConfig(lots=2, out_dir=tmp_path))
    for bad in ({"lot_kg": 0.0}, {"lot_kg": math.nan}, {"lots": 0}):
        with pytest.raises(ValueError, match="lot"):
            run_experiment(EXPERIMENTS["add_weight"], RunConfig(out_dir=tmp_path, **bad))
    with pytest.raises(ValueError, match="step_s times the operator's steps on a real hand"):
        run_experiment(PICK_AND_PLACE, RunConfig(step_s=1.0, out_dir=tmp_path))


def test_a_closed_stdin_during_a_real_hand_run_says_how_to_go_on(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    with pytest.raises(EOFError, match=r"with Enter \(or give --step-s S\)"):
        ask_on_stderr("Hold the bottle. [Enter] ")
    assert capsys.readouterr() == ("", "Hold the bottle. [Enter] ")


# -- an outcome without ground truth --------------------------------------------------------


def _hand_outcome(**changes: object) -> Outcome:
    """A real hand's outcome: the simulator's figures not measured."""
    outcome = Outcome("pick_and_place", "bottle", "tripod", "synergy", lifted=None,
                      lift_mm=None, slip_mm=None, dropped=None, peak_normal_n=1.5,
                      mean_normal_n=1.1, released=True, release_delay_s=0.4,
                      early_release=False, crushed=None, wall_s=12.0, sim_s=math.nan,
                      friction=0.5, mass_kg=0.38,
                      details={GRIPPED: 1.0, "grasp_size_mm": 71.0, "mode_changes": 3.0})
    return replace(outcome, **changes)  # type: ignore[arg-type]


def test_a_real_hand_outcome_is_judged_on_what_the_hand_measured() -> None:
    held = _hand_outcome()
    assert not held.ground_truth and held.held and held.success
    data = json.loads(held.to_json())
    for name in ("lifted", "lift_mm", "slip_mm", "dropped", "crushed", "sim_s"):
        assert data[name] is None
    assert data["held"] is True and data["success"] is True
    assert held.summary().startswith(
        "pick_and_place [OK]: bottle (tripod, synergy) on the hand, as its sensors measured: "
        "held and released 0.40 s after the support step began; peak 1.50 N, mean 1.10 N, "
        "grasp size 71.0 mm, mode changes 3; lift, slip, drop and crush not measured")
    for failed, why in ((replace(held, early_release=True), "EARLY RELEASE"),
                        (replace(held, details={GRIPPED: 0.0}), "not held"),
                        (replace(held, released=False, release_delay_s=math.nan),
                         "not released"),
                        (replace(held, error="LoopStopped: overload"), "stopped")):
        assert not failed.held and not failed.success
        assert failed.summary().startswith("pick_and_place [FAILED]: ")
        assert why in failed.summary() and "nan" not in failed.summary()
    # A virtual run measures everything: the same figures are judged on the physics.
    virtual = replace(held, lifted=True, lift_mm=90.0, slip_mm=1.0, dropped=False,
                      crushed=False, sim_s=30.0, details={})
    assert virtual.ground_truth and virtual.success
    assert not replace(virtual, lifted=False).success


# -- short physics runs ---------------------------------------------------------------------

#: Approach and close on the object, then let the grasp settle: about 5 s of physics.
GRASP_ONLY = Experiment("grasp_only", "close on the object", "bottle", "tripod",
                        lambda run: run.approach_and_grasp())


def _figures(outcome: Outcome) -> dict[str, object]:
    """What an outcome measured (not when or where it ran)."""
    data = json.loads(outcome.to_json())
    return {k: v for k, v in data.items() if k not in ("wall_s", "log", "plot")}


@pytest.mark.slow
def test_the_fallback_grasp_is_said_and_the_seed_sets_the_noise(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = cli_main(GRASP_ONLY, ["--object", "marker", "--seed", "1", "--json",
                                   "--out", str(tmp_path / "cli")])
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert lines[0] == ("grasp_only: the marker does not suit a tripod; using pinch, its "
                        "first suitable grasp")
    printed = json.loads(out)
    assert printed["grasp_type"] == "pinch" and status in (0, 1)
    printed = {k: v for k, v in printed.items() if k not in ("wall_s", "log", "plot")}
    # The same seed from Python: the same run to the last digit; another seed: other noise.
    same = run_experiment(GRASP_ONLY, RunConfig(object="marker", seed=1, plot=False,
                                                out_dir=tmp_path / "same"))
    assert _figures(same) == printed
    other = run_experiment(GRASP_ONLY, RunConfig(object="marker", seed=2, plot=False,
                                                 out_dir=tmp_path / "other"))
    assert other.grasp_type == "pinch" and _figures(other) != printed


def _lots_only(run: Run) -> None:
    """The lots fall into the cup standing on the table; each frame's mass is recorded."""
    masses = [run.rig.world.object_mass()]
    run.rig.sim.on_frame(lambda _t: masses.append(run.rig.world.object_mass()))
    run.add_coins()
    steps = np.diff(masses)
    run.details["added_g"] = 1000 * (masses[-1] - masses[0])
    run.details["largest_jump_g"] = 1000 * float(steps.max())
    run.details["frames_with_mass_added"] = float(np.count_nonzero(steps))


@pytest.mark.slow
def test_lot_g_and_lots_set_the_coins_and_each_lot_lands_at_once(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    coins = Experiment("coins", "coins into the cup", "plastic_cup", "tripod", _lots_only,
                       coin_lots=True)
    cli_main(coins, ["--lot-g", "15", "--lots", "2", "--json", "--out", str(tmp_path)])
    details = json.loads(capsys.readouterr().out)["details"]
    assert details["mass_steps"] == 2 and details["frames_with_mass_added"] == 2
    assert details["added_g"] == pytest.approx(30.0) and \
        details["largest_jump_g"] == pytest.approx(15.0)
    assert "size_before_step3_mm" not in details


def _pulled_out(run: Run) -> None:
    """The cup is received and held; as the first lot lands, the person pulls it down out of
    the grip (20 N, far beyond what the pads hold) and keeps it 10 cm below."""
    run.receive()
    below = run.rig.sim.object_pose().pos - np.array([0.0, 0.0, 0.10])
    run.rig.person.offer(below, max_force_n=20.0)
    run.add_coins()


@pytest.mark.slow
def test_tightenings_count_only_while_the_object_is_in_the_hand(tmp_path: Path) -> None:
    """With the default law the emptied hand lets go; with the release on an emptied hand
    off (``support_floor_n`` None) it closes on nothing, and that must not count."""
    pulled = replace(EXPERIMENTS["add_weight"], name="pulled_out", script=_pulled_out)
    closes = ControllerParams(support_floor_n=None)
    outcome = run_experiment(pulled, RunConfig(out_dir=tmp_path, plot=False, params=closes))
    d = outcome.details
    assert d["mass_steps"] == 3
    closed_on_nothing = sum(d[f"size_after_step{i}_mm"] < d[f"size_before_step{i}_mm"]
                            for i in (1, 2, 3))
    assert closed_on_nothing >= 1  # the grasp did close: on an empty hand
    assert outcome.dropped and d["tightened_steps"] == 0
    lets_go = run_experiment(pulled, RunConfig(out_dir=tmp_path, plot=False)).details
    assert lets_go["tightened_steps"] == 0
    assert all(lets_go[f"size_after_step{i}_mm"] >= lets_go[f"size_before_step{i}_mm"]
               for i in (1, 2, 3))  # never closed on the empty hand


# -- a real hand's run, against the emulator on ptys ----------------------------------------


def _carried_load(hand: VirtualHand, load_n: tuple[float, float, float],
                  squeeze_n: float = 1.0) -> Callable[[float], np.ndarray]:
    """Fingertip forces of an object held by thumb, index and middle finger at the hand's
    present posture: each pad presses ``squeeze_n`` along its normal, and the tangential
    parts make the pads' summed load ``load_n`` (hand base frame = world: forearm up)."""
    joints = Calibration().joints
    active = [0, 1, 2]

    def forces(_t: float) -> np.ndarray:
        q = np.array([joints[name].to_rad(hand.plant.reading(i).position_ticks)
                      for i, name in enumerate(ACTUATORS)])
        pads = fingertip_frames(q, "right", "base")[1]
        wanted = np.asarray(load_n) + squeeze_n * sum(pads[i][:, 0] for i in active)
        tangents = np.hstack([pads[i][:, 1:] for i in active])
        shear = np.linalg.lstsq(tangents, wanted, rcond=None)[0].reshape(len(active), 2)
        on_pads = np.zeros((5, 3))
        on_pads[active, 0] = -squeeze_n  # compression pushes along -x
        on_pads[active, 1:] = shear
        return sensor_from_pad(on_pads)
    return forces


def _hardware_run(hand: VirtualHand, program: str, tmp_path: Path, step_s: float,
                  loads: dict[int, tuple[float, float, float]], *args: str,
                  ) -> tuple[int, str, dict[str, object]]:
    """Run ``program`` on ``hand``'s ports with timed steps; at the start of step ``i`` the
    fingertips feel ``loads[i]`` (an object carried by the hand's three active fingers)."""
    assert hand.sensor_port is not None and hand.board is not None
    process = subprocess.Popen(
        [sys.executable, f"examples/{program}.py", "--json", "--step-s", f"{step_s:g}",
         "--port", hand.control_port, "--sensor-port", hand.sensor_port,
         "--out", str(tmp_path), *args],
        cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    assert process.stderr is not None and process.stdout is not None
    lines, step = [], 0
    for line in process.stderr:
        lines.append(line)
        if line.endswith(f" [{step_s:g} s]\n"):
            if step in loads:
                hand.board.set_force_source(_carried_load(hand, loads[step]))
            step += 1
    outcome = json.loads(process.stdout.read())
    assert process.wait(timeout=60) in (0, 1)
    err = "".join(lines)
    assert "Traceback" not in err, err
    return process.returncode, err, outcome


DOWN, UP = (0.0, 0.0, -1.0), (0.0, 0.0, 1.0)
NOT_MEASURED = ("lifted", "lift_mm", "slip_mm", "dropped", "crushed")


def test_a_real_hand_that_holds_and_feels_the_support_is_ok_without_ground_truth(
        virtual_hand: VirtualHand, tmp_path: Path) -> None:
    """Zero force while the operator puts the object in; then its weight pulls down on the
    pads; in the support step the table pushes it up: the hand lets go."""
    status, err, outcome = _hardware_run(virtual_hand, "pick_and_place", tmp_path, 1.0,
                                         {1: DOWN, 2: UP})
    assert status == 0 and outcome["success"] is True and outcome["held"] is True
    assert all(outcome[name] is None for name in NOT_MEASURED)
    assert outcome["released"] is True and outcome["early_release"] is False
    assert 0.0 < outcome["release_delay_s"] < 1.0  # type: ignore[operator]
    assert outcome["peak_normal_n"] == pytest.approx(1.0, abs=0.05)
    details = outcome["details"]
    assert isinstance(details, dict) and details[GRIPPED] == 1.0
    assert details["mode_changes"] >= 2  # OPEN -> GRASP -> RELEASE
    summary = err.splitlines()[-1]
    assert summary.startswith("pick_and_place [OK]: bottle (tripod, synergy) on the hand, as "
                              "its sensors measured: held and released ")
    assert "lift, slip, drop and crush not measured" in summary and "nan" not in summary


def test_a_real_hand_that_closes_on_nothing_fails_on_what_it_measured(
        virtual_hand: VirtualHand, tmp_path: Path) -> None:
    """No force at all (the emulator's pads feel nothing): not held, said as such; the
    simulator's figures are null, never NaN or a failure for want of them; the lots of coins
    are steps of their own."""
    status, err, outcome = _hardware_run(virtual_hand, "add_weight", tmp_path, 0.3, {},
                                         "--lots", "2", "--lot-g", "15")
    assert status == 1 and outcome["success"] is False and outcome["released"] is False
    assert all(outcome[name] is None for name in NOT_MEASURED)
    assert "Drop lot 2 of 2 into the plastic cup: 15 g of coins at once. [0.3 s]" in err
    details = outcome["details"]
    assert isinstance(details, dict)
    assert details[GRIPPED] == 0.0 and details["mass_steps"] == 2
    assert details["tightened_steps"] == 0  # the grasp closes, but on nothing
    summary = err.splitlines()[-1]
    assert summary.startswith("add_weight [FAILED]: plastic_cup (tripod, synergy) on the "
                              "hand, as its sensors measured: not held: ")
    assert "nan" not in summary and "lifted" not in summary
