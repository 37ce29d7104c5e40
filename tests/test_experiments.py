"""The paper's experiments on the full virtual stack: physics, ptys, drivers, loop."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from controller.params import ControllerParams
from controller.runlog import read_run
from experiments import EXPERIMENTS, Outcome, RunConfig, run_experiment
from experiments.arm import Arm, ArmError, min_jerk
from experiments.cli import main as cli_main
from experiments.person import Person
from experiments.placement import (
    APPROACH_M,
    RING_CLEARANCE_M,
    SIDE_GRASP,
    THUMB_GAP_M,
    TOP_GRASP,
    place,
    posture,
)
from experiments.runner import Experiment, Run
from handsim import objects
from handsim.physics import WorldError
from handsim.rotations import quat_from_matrix, rotate_about_world, slerp
from handsim.simulation import Simulation
from handsim.world import World
from synergy import PostureDecoder

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _run(name: str, tmp_path: Path, experiment: Experiment | None = None) -> Outcome:
    return run_experiment(experiment or EXPERIMENTS[name], RunConfig(out_dir=tmp_path))


def _held_and_let_go_at_the_support(outcome: Outcome, lift_mm: float = 100.0) -> None:
    """Lifted by most of the arm's ``lift_mm``, carried, let go only at the support."""
    assert outcome.error == ""
    assert outcome.lifted and outcome.lift_mm > 0.8 * lift_mm
    assert not outcome.dropped
    assert not outcome.early_release, "let go before the support or the push"
    assert outcome.released and 0.0 <= outcome.release_delay_s < 2.0
    assert not outcome.crushed


#: Acceptance: the object moves less than this in the hand during transport, mm.
SLIP_LIMIT_MM = 5.0


@pytest.mark.slow
def test_pick_and_place_holds_the_bottle_and_lets_go_on_the_table(tmp_path: Path) -> None:
    outcome = _run("pick_and_place", tmp_path)
    _held_and_let_go_at_the_support(outcome)
    assert outcome.mass_kg == pytest.approx(0.380)
    # Slip during transport is measured from the physics, not the sensors.
    assert math.isfinite(outcome.slip_mm) and outcome.slip_mm < SLIP_LIMIT_MM
    assert 0.5 < outcome.mean_normal_n <= outcome.peak_normal_n
    # The run log replays and the plot is a PNG; the log's cycles cover the whole run.
    run = read_run(outcome.log)
    assert len(run.commands) > 0.9 * outcome.sim_s / 0.02
    assert Path(outcome.plot).read_bytes()[:8] == PNG_MAGIC
    assert outcome.details["unanswered_frames"] == 0  # lockstep held to the end, close included
    data = json.loads(outcome.to_json())
    for key in ("lifted", "lift_mm", "slip_mm", "dropped", "peak_normal_n", "mean_normal_n",
                "released", "release_delay_s", "crushed", "wall_s"):
        assert key in data


@pytest.mark.slow
def test_rotate_and_place_lays_the_can_on_the_box_and_lets_go_there(tmp_path: Path) -> None:
    outcome = _run("rotate_and_place", tmp_path)
    _held_and_let_go_at_the_support(outcome)
    assert math.isfinite(outcome.slip_mm) and outcome.slip_mm < SLIP_LIMIT_MM
    assert outcome.details["support_felt"] == 1.0  # the controller felt the box, not a timer
    assert outcome.success


@pytest.mark.slow
def test_handover_of_the_turned_can_lets_go_when_the_person_pushes(tmp_path: Path) -> None:
    outcome = _run("handover", tmp_path)
    _held_and_let_go_at_the_support(outcome)
    assert math.isfinite(outcome.slip_mm) and outcome.slip_mm < SLIP_LIMIT_MM
    assert outcome.success


@pytest.mark.slow
def test_pinch_handover_lets_go_only_when_the_person_pushes(tmp_path: Path) -> None:
    outcome = _run("pinch_handover", tmp_path)
    _held_and_let_go_at_the_support(outcome)
    assert outcome.grasp_type == "pinch"
    assert math.isfinite(outcome.slip_mm) and outcome.slip_mm < SLIP_LIMIT_MM
    assert outcome.success


@pytest.mark.slow
def test_add_weight_tightens_after_each_step_of_coins_without_crushing_the_cup(
        tmp_path: Path) -> None:
    outcome = _run("add_weight", tmp_path)
    _held_and_let_go_at_the_support(outcome, lift_mm=50.0)
    steps = int(outcome.details["mass_steps"])
    assert steps == 3 and outcome.details["tightened_steps"] == steps
    for i in range(1, steps + 1):  # each lot closes the grasp by a tenth of a mm at least
        assert outcome.details[f"size_after_step{i}_mm"] < outcome.details[
            f"size_before_step{i}_mm"] - 0.1
    assert outcome.peak_normal_n < objects.get("plastic_cup").crush_limit_n  # per fingertip
    assert outcome.mass_kg == pytest.approx(0.010)


#: The paper's least grip (``force_offset_n`` 50 mN per finger), with the other defaults.
PAPER_GRIP = ControllerParams(force_offset_n=0.05)


@pytest.mark.slow
@pytest.mark.parametrize(("lot_g", "params"), [
    (10, ControllerParams()), (40, ControllerParams()), (60, ControllerParams()),
    # 20 g: the default run above. With the paper's 50 mN the empty cup's grip (0.62 N over
    # three pads) carries 0.25 N at friction 0.4: a 60 g lot (0.69 N with the cup) landing
    # at once pulls it out in three frames, before the fingers can close the 2 mm they
    # would need; hence the default's 0.3 N. Strict: reports a fix.
    pytest.param(60, PAPER_GRIP,
                 marks=pytest.mark.xfail(strict=True, reason="60 g at once drops the cup")),
])
def test_the_cup_is_held_and_answered_for_lighter_and_heavier_lots(
        tmp_path: Path, lot_g: int, params: ControllerParams) -> None:
    """Three lots: each answered by a tightening while the cup is held, never dropped, the
    fingertips under the cup's crush limit; 60 g needs a grip that is ready for it (the
    default f_offset, not the paper's)."""
    outcome = run_experiment(EXPERIMENTS["add_weight"],
                             RunConfig(out_dir=tmp_path, lot_kg=lot_g / 1000, lots=3,
                                       params=params, plot=False, log=False))
    _held_and_let_go_at_the_support(outcome, lift_mm=50.0)
    assert outcome.details["mass_steps"] == 3 and outcome.details["tightened_steps"] == 3
    assert outcome.peak_normal_n < objects.get("plastic_cup").crush_limit_n


def _shaken(run: Run) -> None:
    """Pick the brick, then carry it back and forth fast, never set down: each 15 cm move in
    0.8 s peaks at 5.77 d / T^2 = 1.35 m/s^2 (min-jerk), ten times the experiments'."""
    run.pick()
    for offset in ((0.0, -0.15, 0.0), (0.0, 0.15, 0.0), (0.0, -0.15, 0.05)):
        run.transport(offset, duration_s=0.8)


@pytest.mark.slow
def test_transport_accelerations_never_trigger_a_release(tmp_path: Path) -> None:
    shaken = Experiment("shaken", "carry the brick fast", "foam_brick", "pinch", _shaken)
    outcome = _run("shaken", tmp_path, shaken)
    assert outcome.error == ""
    assert outcome.lifted and not outcome.dropped
    assert not outcome.early_release and not outcome.released


@pytest.mark.slow
def test_example_program_prints_the_outcome_as_json(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    status = cli_main(EXPERIMENTS["pinch_handover"], ["--headless", "--json",
                                                      "--out", str(tmp_path)])
    printed = capsys.readouterr()
    data = json.loads(printed.out)  # the whole of stdout: one document
    assert status == (0 if data["success"] else 1)
    assert data["experiment"] == "pinch_handover" and data["object"] == "foam_brick"
    assert printed.err.strip().splitlines()[-1].startswith("pinch_handover [")
    assert (tmp_path / "pinch_handover.mcap").exists()
    assert (tmp_path / "pinch_handover.png").read_bytes()[:8] == PNG_MAGIC


def test_example_program_refuses_half_a_hardware_setup(capsys: pytest.CaptureFixture[str],
                                                       ) -> None:
    assert cli_main(EXPERIMENTS["pick_and_place"], ["--port", "/dev/null"]) == 2
    assert "--sensor-port" in capsys.readouterr().err


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 1.0))
def test_min_jerk_is_monotone_and_point_symmetric(s: float) -> None:
    assert 0.0 <= min_jerk(s) <= 1.0
    assert min_jerk(s) + min_jerk(1.0 - s) == pytest.approx(1.0, abs=1e-12)
    assert min_jerk(min(s + 1e-3, 1.0)) >= min_jerk(s)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), st.floats(0.05, 3.0),
       st.floats(0.0, 1.0))
def test_slerp_turns_by_the_fraction_of_the_angle(axis: list[float], angle: float,
                                                  s: float) -> None:
    a = np.array(axis)
    assume(np.linalg.norm(a) > 0.1)
    start = np.array([1.0, 0.0, 0.0, 0.0])
    end = rotate_about_world(start, a, angle)
    mid = slerp(start, end, s)
    assert np.linalg.norm(mid) == pytest.approx(1.0, abs=1e-9)
    turned = 2 * math.acos(min(1.0, abs(float(mid[0]))))
    assert turned == pytest.approx(s * angle, abs=1e-6)


def test_min_jerk_profile_and_slerp_end_points() -> None:
    s = np.linspace(0.0, 1.0, 101)
    profile = np.array([min_jerk(x) for x in s])
    assert profile[0] == 0.0 and profile[-1] == 1.0
    assert np.all(np.diff(profile) >= 0)
    # Zero speed at both ends (finite differences), steepest in the middle.
    assert profile[1] - profile[0] < 1e-4 and profile[-1] - profile[-2] < 1e-4
    assert np.argmax(np.diff(profile)) in (49, 50)
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    q1 = np.array([math.cos(0.5), 0.0, 0.0, math.sin(0.5)])
    np.testing.assert_allclose(slerp(q0, q1, 0.0), q0, atol=1e-12)
    np.testing.assert_allclose(slerp(q0, q1, 1.0), q1, atol=1e-12)
    half = slerp(q0, q1, 0.5)
    np.testing.assert_allclose(half, [math.cos(0.25), 0, 0, math.sin(0.25)], atol=1e-12)


def test_bad_arm_and_person_requests_are_typed_errors_and_queue_nothing() -> None:
    with Simulation("cotton_ball", speed=math.inf) as sim:
        arm, person = Arm(sim), Person(sim)
        start = sim.world.flange_target()
        bad_requests: tuple[Callable[[], None], ...] = (
                    lambda: arm.move((0, 0, 0.3), (1, 0, 0, 0), 0.0),
                    lambda: arm.move((0, 0, math.nan), (1, 0, 0, 0), 1.0),
                    lambda: arm.turn_about((0, 0, 0), (0, 0, 0), 1.0, 1.0),
                    lambda: arm.lower_until(lambda: True, speed_m_s=-0.01))
        for bad in bad_requests:
            with pytest.raises(ArmError):
                bad()
        with pytest.raises(ValueError, match="kg_per_step"):
            person.add_mass(0.0, 3, 1.0)
        with pytest.raises(ValueError, match="positive"):
            person.take_from_below(lift_m=0.0)
        assert arm.idle() and person.coins_left == 0
        sim.run(0.1)
        np.testing.assert_array_equal(sim.world.flange_target().pos, start.pos)


def test_arm_moves_the_flange_along_a_min_jerk_path_in_simulated_time() -> None:
    with Simulation("cotton_ball", speed=math.inf) as sim:
        arm = Arm(sim)
        start = sim.world.flange_target()
        up = np.array([0.0, 0.0, 0.1])
        arm.shift(up, 1.0)
        sim.run_until(arm.idle, 3.0)
        np.testing.assert_allclose(sim.world.flange_target().pos, start.pos + up)
        arm.turn_about(start.pos + up, (0, 0, 1), math.pi / 2, 0.5)
        sim.run(0.26)  # 13 frames, at 0 .. 0.24 s: each ramps to where the turn is at its end
        turned = sim.world.flange_target().quat
        assert 2 * math.acos(min(1.0, abs(float(np.dot(turned, start.quat))))) == \
            pytest.approx(min_jerk(0.26 / 0.5) * math.pi / 2, abs=1e-6)


@pytest.mark.parametrize("name", ["bottle", "chips_can", "plastic_cup"])
def test_tripod_placement_leaves_the_open_thumb_just_clear_of_the_object(name: str) -> None:
    world = World(objects.get(name))
    decoder = PostureDecoder.load()
    placement = place(world, decoder, "tripod")
    open_hand = posture(decoder, "tripod", placement.pregrasp_size_m)
    clearance = world.finger_clearance(open_hand, placement.flange_pos, placement.flange_quat,
                                       "thumb")
    assert clearance == pytest.approx(THUMB_GAP_M, abs=3e-4)
    # Closed to 4 mm under the object's width, the fingers reach into it and the thumb
    # stays where it was (it hardly moves while the tripod closes): together they reach at
    # least 4 mm into it, so they grip it once the fingers have pushed it onto the thumb.
    width = posture(decoder, "tripod", 2 * objects.get(name).size[0] - 0.004)
    reach = {finger: world.finger_clearance(width, placement.flange_pos,
                                            placement.flange_quat, finger)
             for finger in ("thumb", "index", "middle")}
    assert reach["index"] < 0.0 and reach["middle"] < 0.0
    assert reach["thumb"] < THUMB_GAP_M + 1e-3
    assert reach["thumb"] + reach["index"] < -0.004
    for finger in ("ring", "little"):  # they carry no sensor: they must not touch it
        assert world.finger_clearance(width, placement.flange_pos, placement.flange_quat,
                                      finger) >= RING_CLEARANCE_M
    with pytest.raises(WorldError, match="finger"):
        world.finger_clearance(open_hand, placement.flange_pos, placement.flange_quat, "toe")


@pytest.mark.parametrize(("name", "rotation"), [("chips_can", SIDE_GRASP),
                                                ("bottle", TOP_GRASP),  # 9.5 cm deep
                                                ("plastic_cup", TOP_GRASP)])  # 9 cm tall
def test_tripods_grasp_from_the_side_unless_ring_and_little_would_meet_object_or_table(
        name: str, rotation: np.ndarray) -> None:
    world = World(objects.get(name))
    placement = place(world, PostureDecoder.load(), "tripod")
    np.testing.assert_allclose(placement.flange_quat, quat_from_matrix(rotation), atol=1e-12)
    # The approach comes from away from the palm: from the side, or from above.
    back = placement.approach_pos - placement.flange_pos
    np.testing.assert_allclose(back, APPROACH_M * rotation[:, 1], atol=1e-12)
    held_up = World(objects.get("plastic_cup"))  # the cup a person holds up: from the side
    held_up.reset(position=(0.0, 0.0, 0.045 + 0.1))
    side = place(held_up, PostureDecoder.load(), "tripod")
    np.testing.assert_allclose(side.flange_quat, quat_from_matrix(SIDE_GRASP), atol=1e-12)
    with pytest.raises(WorldError, match="to must be"):
        world.finger_clearance(np.zeros(8), placement.flange_pos, placement.flange_quat,
                               "little", to="floor")


def test_held_is_the_acceptance_but_slip_and_success_adds_the_slip_limit() -> None:
    good = Outcome("x", "bottle", "tripod", "synergy", lifted=True, lift_mm=100.0, slip_mm=1.0,
                   dropped=False, peak_normal_n=3.0, mean_normal_n=1.0, released=True,
                   release_delay_s=0.1, early_release=False, crushed=False, wall_s=1.0,
                   sim_s=30.0, friction=0.5, mass_kg=0.38)
    assert good.held and good.success
    slipped = replace(good, slip_mm=SLIP_LIMIT_MM)
    assert slipped.held and not slipped.success
    assert slipped.to_dict()["held"] is True and slipped.to_dict()["success"] is False
    for failed in (replace(good, dropped=True), replace(good, crushed=True),
                   replace(good, early_release=True), replace(good, released=False),
                   replace(good, lifted=False), replace(good, error="LoopStopped: overload")):
        assert not failed.held and not failed.success


@pytest.mark.slow
@pytest.mark.parametrize(("name", "grasp", "friction", "seed"), [
    ("cotton_ball", "pinch", 0.6, 3),  # 1 g: its weight is twice the pads' summed noise
    ("marker", "pinch", 0.45, 4),  # 15 g: slides up the pinch before it pushes 0.3 N
])
def test_a_light_object_is_set_down_by_feel_and_let_go(
        tmp_path: Path, name: str, grasp: str, friction: float, seed: int) -> None:
    """Support detection scaled to what the hand carries: the arm stops lowering when the
    table takes the object, the hand opens, and the fingers leave it uncrushed."""
    outcome = run_experiment(EXPERIMENTS["pick_and_place"], RunConfig(
        out_dir=tmp_path, object=name, grasp_type=grasp, friction=friction, seed=seed,
        plot=False, log=False))
    _held_and_let_go_at_the_support(outcome)
    assert outcome.details["support_felt"] == 1.0
    assert outcome.release_delay_s < 0.5
    assert outcome.peak_normal_n < objects.get(name).crush_limit_n


@pytest.mark.slow
@pytest.mark.parametrize(("friction", "seed"), [(0.8, 0), (1.0, 5)])
def test_a_heavy_load_taken_on_sliding_pads_is_let_go(
        tmp_path: Path, friction: float, seed: int) -> None:
    """The bottle with 180 g of coins taken from below by the person: their hand takes the
    weight while the pads slide on the bottle, so the load falls but keeps pointing down;
    the hand lets go where it used to hold on and pull the bottle back as it backed away."""
    outcome = run_experiment(EXPERIMENTS["add_weight"], RunConfig(
        out_dir=tmp_path, object="bottle", friction=friction, seed=seed, plot=False,
        log=False))
    _held_and_let_go_at_the_support(outcome, lift_mm=50.0)
    assert outcome.release_delay_s < 0.5


@pytest.mark.slow
def test_an_object_handed_over_is_held_as_the_persons_hand_eases_off(tmp_path: Path) -> None:
    """The chips can (205 g) handed to the hand: the person, who held its weight and 1 N
    more, eases off over half a second, the grip takes the weight as it comes, and the lots
    are answered; a hand that let go at once dropped it on a grip set for no load."""
    outcome = run_experiment(EXPERIMENTS["add_weight"], RunConfig(
        out_dir=tmp_path, object="chips_can", plot=False, log=False))
    _held_and_let_go_at_the_support(outcome, lift_mm=50.0)
    assert outcome.details["tightened_steps"] == 3
