"""The experiments on a real RH8D with FTS3 sensors: the operator is the arm and the person.

The same controller and the same steps as on the virtual hand, on real ports.

Nothing here moves an arm: each step prints what the operator must do (hold the object
between the fingers, lift it, carry it, set it down, push it up from below, drop coins in)
and waits for Enter, or with ``RunConfig.step_s`` lasts that long (a scripted operator). The
hand's orientation is fixed (forearm up). The outcome reports what the hand measures: the
fingertip forces as the controller saw them, the commanded grasp size, the controller's mode
changes, and the release delay counted from the start of the support (or push) step; what
only a simulator can know (lift, slip, drop, crush) is None, not measured.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from controller.law import ACTIVE_FINGERS, GraspType, Mode
from controller.loop import FixedArmPose, GraspLoop
from controller.runlog import Run
from experiments.outcome import GRASP_SIZE_MM, GRIPPED, MODE_CHANGES, Outcome
from experiments.rig import STALE_AFTER_S, params_for
from fts3 import FTS3
from handsim.model import urdf_path
from synergy import PostureDecoder

#: The fingers each grasp type holds the object with, as the operator is told.
FINGERS: dict[str, str] = {
    "tripod": "thumb, index and middle finger",
    "pinch": "thumb and index finger",
    "lateral_tripod": "the thumb and the sides of index and middle finger",
}
#: The operator's three steps per experiment: put the object in the hand, carry it, set it
#: down or have it taken; ``{object}`` and ``{fingers}`` are the run's.
INSTRUCTIONS: dict[str, tuple[str, str, str]] = {
    "pick_and_place": ("Hold the {object} between {fingers}.",
                       "Let go of it: the hand holds it. Lift and carry the hand if it is on "
                       "an arm.", "Set the {object} down on the table until the hand lets go."),
    "rotate_and_place": ("Hold the {object} between {fingers}.",
                         "Let go; turn the hand 90 degrees with the arm.",
                         "Lower the {object} onto the box until the hand lets go."),
    "handover": ("Hold the {object} between {fingers}.", "Let go; turn the hand.",
                 "Take the {object} from below and push it up slightly: the hand lets go."),
    "pinch_handover": ("Hold the {object} between {fingers}.",
                       "Let go; turn the hand 180 degrees.",
                       "Take the {object} from below and push it up slightly."),
    "add_weight": ("Hold the empty {object} between {fingers}.",
                   "Let go of it: the hand holds it.",
                   "Take the {object} from below and push it up slightly: the hand lets go."),
}
#: The steps of an experiment not listed above.
OTHER_EXPERIMENT = ("Hold the {object} between {fingers}.",
                    "Let go of it: the hand holds it; carry it.",
                    "Set the {object} down, or take it from below and push it up slightly, "
                    "until the hand lets go.")
#: One lot of coins, a step of its own between carrying and the support.
LOT_STEP = "Drop lot {i} of {n} into the {object}: {grams:g} g of coins at once."
#: How long the hand has to let go once the support step has ended, s.
RELEASE_WAIT_S = 6.0


def instructions(experiment: str, object_name: str, grasp_type: str, lots: int = 0,
                 lot_kg: float = 0.0) -> list[str]:
    """What the operator is told, step by step: the object in the hand, carrying it, each
    lot of coins (``lots`` of ``lot_kg``), then the support or the push."""
    hold, carry, support = INSTRUCTIONS.get(experiment, OTHER_EXPERIMENT)
    words = {"object": object_name.replace("_", " "), "fingers": FINGERS[grasp_type]}
    lot_steps = [LOT_STEP.format(i=i, n=lots, grams=1000 * lot_kg, **words)
                 for i in range(1, lots + 1)]
    return [hold.format(**words), carry.format(**words), *lot_steps, support.format(**words)]


class Operator:
    """Shows the operator a step and waits: for Enter (``prompt``), or ``step_s`` seconds."""

    def __init__(self, prompt: Callable[[str], str], step_s: float | None = None) -> None:
        if step_s is not None and not (math.isfinite(step_s) and step_s > 0):
            raise ValueError(f"step_s must be a positive number of seconds, got {step_s}")
        self._prompt, self.step_s = prompt, step_s

    def __call__(self, text: str) -> None:
        if self.step_s is None:
            self._prompt(f"{text} [Enter] ")
            return
        print(f"{text} [{self.step_s:g} s]", file=sys.stderr, flush=True)
        time.sleep(self.step_s)


def run_on_hardware(experiment: object, config: object,
                    prompt: Callable[[str], str] = input) -> Outcome:
    """Run ``experiment`` (a runner.Experiment) on the hand at ``config.port``."""
    from experiments.runner import Experiment, RunConfig, lots_of, resolve
    from rh8d.hand import RH8D

    assert isinstance(experiment, Experiment) and isinstance(config, RunConfig)
    spec, grasp_type = resolve(experiment, config)
    lot_kg, lots = lots_of(experiment, config)
    operator = Operator(prompt, config.step_s)
    steps = instructions(experiment.name, spec.name, grasp_type,
                         lots if experiment.coin_lots else 0, lot_kg)
    out = config.out_dir or Path("runs") / experiment.name
    out.mkdir(parents=True, exist_ok=True)
    log = out / f"{experiment.name}.mcap"
    decoder = PostureDecoder.load()
    params = params_for(config.params, decoder, decoder.size_range[1])
    wall0 = time.perf_counter()
    with RH8D.open(str(config.port)) as hand, \
            FTS3(str(config.sensor_port), stale_after_s=STALE_AFTER_S) as sensors:
        sensors.calibrate()
        loop = GraspLoop(hand, sensors, decoder, FixedArmPose(), params=params, log=log,
                         frame_timeout_s=STALE_AFTER_S, keep_history=True)
        loop.describe_scene(urdf=urdf_path("right").read_text())  # Foxglove draws the hand
        if config.on_loop is not None:
            config.on_loop(loop)
        with loop:
            loop.start()
            operator(steps[0])
            marks = [loop.stats().cycles]  # the grasp's first cycle, then each lot's, support's
            loop.grasp(grasp_type)
            operator(steps[1])
            for text in steps[2:]:
                marks.append(loop.stats().cycles)
                operator(text)
            deadline = time.monotonic() + RELEASE_WAIT_S
            while loop.mode is Mode.GRASP and time.monotonic() < deadline:
                time.sleep(0.02)
        run = loop.history()
    plot = ""
    if config.plot and run.commands:  # a run the operator ended before the first frame has none
        from controller.plot import plot_run

        plot = str(plot_run(log, out / f"{experiment.name}.png", run=run))
    figures = measured(run, ACTIVE_FINGERS[GraspType(grasp_type)], marks)
    return Outcome(
        experiment=experiment.name, object=spec.name, grasp_type=grasp_type,
        controller="synergy", lifted=None, lift_mm=None, slip_mm=None, dropped=None,
        peak_normal_n=figures.peak_normal_n, mean_normal_n=figures.mean_normal_n,
        released=figures.released, release_delay_s=figures.release_delay_s,
        early_release=figures.early_release, crushed=None,
        wall_s=time.perf_counter() - wall0, sim_s=math.nan, friction=spec.friction,
        mass_kg=spec.mass_kg, log=str(log), plot=plot, details=figures.details)


class Measured:
    """What a real hand's run log says about the run (see :func:`measured`)."""

    def __init__(self) -> None:
        self.peak_normal_n = math.nan
        self.mean_normal_n = math.nan
        self.released = False
        self.release_delay_s = math.nan
        self.early_release = False
        self.details: dict[str, float] = {}


def measured(run: Run, active: Sequence[int], marks: Sequence[int]) -> Measured:
    """The hand's own figures of a run, from its cycles and the steps' first cycles.

    ``marks``: the cycle at which the grasp was asked for, then the first cycle of each later
    step (the lots of coins, if any), the last of them the support (or push) step's. Peak:
    the largest normal force of an active fingertip over the run; mean: over the active
    fingertips and the GRASP cycles between the grasp and the support step. Gripped: in
    GRASP at the support step's start, the filtered normal force at least the law's least
    force and the grasp size above its lower limit (a hand that closed on nothing closes
    to it). Released: the first cycle out of GRASP at or after the support step; before it
    (after the grasp began) is an early release. A lot is answered by a tightening when the
    grasp size at the next step's start is smaller than at its own, and still gripped.
    """
    result = Measured()
    commands, modes, t = run.commands, run.modes, run.time_s
    n = len(commands)
    grasp_at, support_at = marks[0], marks[-1]
    low = run.params.size_range_m[0]
    normals = run.array("normal_n")[:, list(active)] if n else np.zeros((0, len(active)))
    if np.isfinite(normals).any():
        result.peak_normal_n = float(np.nanmax(normals))
    held = [i for i in range(grasp_at, min(support_at, n)) if modes[i] is Mode.GRASP]
    means = normals[held].mean(axis=1) if held else np.zeros(0)
    if np.isfinite(means).any():
        result.mean_normal_n = float(np.nanmean(means))

    def gripped(cycle: int) -> bool:
        if not 0 <= cycle < n:
            return False
        cmd = commands[cycle]
        return (cmd.mode is Mode.GRASP and cmd.normal_hat_n >= run.params.force_offset_n
                and cmd.grasp_size_m > low)

    first_grasp = next((i for i in range(grasp_at, n) if modes[i] is Mode.GRASP), None)
    if first_grasp is not None:
        result.early_release = any(modes[i] is not Mode.GRASP
                                   for i in range(first_grasp, min(support_at, n)))
        let_go = next((i for i in range(max(support_at, first_grasp), n)
                       if modes[i] is not Mode.GRASP), None)
        if let_go is not None and not result.early_release and support_at < n:
            result.released = True
            result.release_delay_s = float(t[let_go] - t[support_at])
    before_support = support_at - 1
    details = result.details
    details[GRIPPED] = float(gripped(before_support))
    details[GRASP_SIZE_MM] = (1000 * commands[before_support].grasp_size_m
                              if 0 <= before_support < n else math.nan)
    details[MODE_CHANGES] = float(sum(
        a is not b for a, b in zip((run.initial_state.mode, *modes), modes, strict=False)))
    details["cycles"] = float(n)
    lots = list(marks[1:-1])
    if lots:
        tightened = 0
        for i, (start, end) in enumerate(zip(lots, [*lots[1:], support_at], strict=True)):
            before = 1000 * commands[start - 1].grasp_size_m if 0 < start <= n else math.nan
            after = 1000 * commands[end - 1].grasp_size_m if 0 < end <= n else math.nan
            details[f"size_before_step{i + 1}_mm"] = before
            details[f"size_after_step{i + 1}_mm"] = after
            tightened += after < before and gripped(end - 1)
        details["mass_steps"] = float(len(lots))
        details["tightened_steps"] = float(tightened)
    return result
