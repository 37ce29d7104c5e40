"""The shared runner of the paper's experiments: the script steps, the run driver, its outputs.

An experiment is a short script over :class:`Run`'s steps (``pick``, ``transport``,
``turn``, ``place``, ``receive``, ``handover``, ``add_coins``); :func:`run_experiment` builds
the stack, runs the script, and writes the MCAP log, the paper-style PNG and the outcome.

On the virtual hand the arm and the person are scripted and the outcome is measured from
the physics. On a real hand (``RunConfig.port`` and ``sensor_port``) the operator is the arm
and the person: each step prints what to do and waits for Enter (or ``RunConfig.step_s``);
what only the simulator knows (lift, slip, drop, crush) is reported as not measured.

A run's grasp is the experiment's own when the object's catalog entry lists it, else the
object's first suitable grasp (:func:`choose_grasp` says so); a grasp the catalog does not
list for the object is refused.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from controller.law import ACTIVE_FINGERS, GraspType, Mode
from controller.loop import GraspLoop, LoopStopped
from controller.params import ControllerParams
from experiments.arm import ArmError
from experiments.measure import DROP_DISTANCE_M, Recorder
from experiments.outcome import Outcome
from experiments.placement import BELOW_TOP_M, GraspPlacement, place, posture
from experiments.rig import (
    ControllerFactory,
    GraspController,
    VirtualRig,
    params_for,
    synergy_factory,
)
from fts3 import FTS3Error
from handsim import objects
from handsim.objects import ObjectSpec
from handsim.simulation import Simulation, SimulationError
from rh8d.errors import RH8DError
from seriallink.endpoint import Transport

#: What stops a run early: the controller's safe stop, a driver's or the simulation's error.
STOPPED = (LoopStopped, SimulationError, RH8DError, FTS3Error, ArmError)
#: Simulated seconds allowed for the hand to close on the object.
CLOSE_MAX_S = 8.0
#: Simulated seconds allowed for a release once the support is felt.
RELEASE_MAX_S = 6.0
#: Simulated seconds the closed grasp settles before the arm moves (the pads' load builds up
#: while the law creeps towards its band).
SETTLE_S = 2.0
#: The lift, m, and how long it takes, s.
LIFT_M = 0.10
LIFT_S = 8.0
#: Simulated seconds the arm holds still after the lift (the object settles in the grasp).
AFTER_LIFT_S = 1.0
#: Lowering speed while feeling for the support, m/s.
LOWER_SPEED_M_S = 0.03
#: Height over the expected touch at which the lowering slows, m, and the speed then, m/s.
TOUCH_SLOWDOWN_M = 0.01
TOUCH_SPEED_M_S = 0.01
#: How far past the first touch the arm may lower an object whose support is not felt, m:
#: then it stops (further, the hand would be pressed into the table until a servo trips).
LOWER_PAST_M = 0.02
#: Height over its place on the table at which the person offers an object, m.
OFFER_HEIGHT_M = 0.15
#: How hard the person holds the offered object beyond carrying its weight, N (gently: it
#: centres itself in the grasp).
OFFER_FORCE_N = 1.0
#: The add-weight experiment's lots: four 5 g coins each, three of them, 2.5 s apart.
LOT_KG = 4 * objects.COIN_MASS_KG
LOTS = 3
LOT_INTERVAL_S = 2.5


@dataclass(frozen=True)
class RunConfig:
    """How to run an experiment (None = the experiment's own choice)."""

    object: str | None = None
    mass_kg: float | None = None
    friction: float | None = None
    grasp_type: str | None = None
    speed: float = math.inf
    out_dir: Path | None = None
    port: str | None = None
    sensor_port: str | None = None
    params: ControllerParams = field(default_factory=ControllerParams)  # tuned defaults
    controller: ControllerFactory = synergy_factory
    #: How a real-hand run shows the operator a step and waits for Enter.
    prompt: Callable[[str], str] = input
    #: On a real hand: each operator step lasts this long, s, instead of waiting for Enter.
    step_s: float | None = None
    #: The seed of the virtual sensors' noise.
    seed: int = 0
    plot: bool = True
    log: bool = True
    #: The virtual hand's serial lines: in process (fast, the default) or ptys.
    transport: Transport = "memory"
    #: Mass of one lot of coins, kg, and how many lots (an experiment that drops coins only;
    #: None: ``LOT_KG``, ``LOTS``).
    lot_kg: float | None = None
    lots: int | None = None
    #: Called with the grasp loop once it is built, before it runs (a live view adds its
    #: listener); on the virtual hand only a controller that has a grasp loop calls it.
    on_loop: Callable[[GraspLoop], None] | None = None


@dataclass(frozen=True)
class Experiment:
    """One of the paper's experiments: its defaults and its script."""

    name: str
    title: str
    object: str
    grasp_type: str
    script: Callable[[Run], None]
    #: The person hands the object to the robot (it starts in the air, in their hand).
    from_person: bool = False
    #: Grasp depth under the object's top per object, m (the grasp pose is given, as in
    #: the paper; default ``placement.BELOW_TOP_M``).
    below_top_m: dict[str, float] = field(default_factory=dict)
    #: The script drops lots of coins into the object (``RunConfig.lot_kg`` and ``lots``).
    coin_lots: bool = False


class Run:
    """The steps an experiment script calls, on the virtual rig."""

    def __init__(self, rig: VirtualRig, recorder: Recorder, controller: GraspController,
                 placement: GraspPlacement, grasp_type: str, *, lot_kg: float = LOT_KG,
                 lots: int = LOTS) -> None:
        self.rig, self.recorder, self.controller = rig, recorder, controller
        self.placement, self.grasp_type = placement, grasp_type
        #: The lots of coins :meth:`add_coins` drops unless told otherwise (the run's config).
        self.lot_kg, self.lots = lot_kg, lots
        self.details: dict[str, float] = {}
        self.lift_m = math.nan

    def _phase(self, name: str) -> None:
        """Label the frames from now on as phase ``name`` (the plot's shading)."""
        self.recorder.set_phase(name)

    def approach_and_grasp(self) -> None:
        """Down from the approach pose to the grasp pose, then close until holding."""
        arm, ctl = self.rig.arm, self.controller
        self._phase("approach")
        self.rig.wait_sim(0.3)
        arm.move(self.placement.flange_pos, self.placement.flange_quat, 1.5)
        self.rig.wait_arm()
        self._phase("grasp")
        ctl.grasp(self.grasp_type)
        self.rig.wait_for(ctl.holding, CLOSE_MAX_S)
        self.rig.wait_sim(SETTLE_S)

    def lift(self, height_m: float = LIFT_M) -> None:
        """Raise the arm by ``height_m`` in ``LIFT_S``, then hold still (the object settles)."""
        self._phase("lift")
        self.lift_m = height_m
        self.rig.arm.shift((0.0, 0.0, height_m), LIFT_S)
        self.rig.arm.hold(AFTER_LIFT_S)
        self.rig.wait_arm()

    def pick(self) -> None:
        """Approach, grasp and lift the object from the table."""
        self.approach_and_grasp()
        self.lift()

    def transport(self, offset_m: tuple[float, float, float], duration_s: float = 3.0) -> None:
        """Carry the held object by ``offset_m`` (world frame) in ``duration_s``, then pause."""
        self._phase("transport")
        self.rig.arm.shift(offset_m, duration_s)
        self.rig.arm.hold(0.5)
        self.rig.wait_arm()

    def turn(self, axis: tuple[float, float, float], angle_rad: float,
             duration_s: float = 3.0) -> None:
        """Rotate the hand (and the held object) about its centre: part of the transport."""
        self._phase("transport")
        centre = self.rig.sim.object_pose().pos
        self.rig.arm.turn_about(centre, axis, angle_rad, duration_s)
        self.rig.arm.hold(0.5)
        self.rig.wait_arm()

    def place(self) -> None:
        """Lower until the controller feels the support (a baseline: until it touches), let go."""
        ctl, rec = self.controller, self.recorder
        self._phase("lower")
        feels = ctl.detects_support()
        self._lower_until((lambda: ctl.mode is not Mode.GRASP) if feels
                          else rec.touching_support)
        if feels:
            self.details["support_felt"] = float(self.rig.arm.stopped_by_predicate)
        else:
            self.rig.wait_sim(0.2)
            ctl.release()
        self._let_go()

    def _lower_until(self, felt: Callable[[], bool]) -> None:
        """Down to ``TOUCH_SLOWDOWN_M`` over where the support should be at
        ``LOWER_SPEED_M_S``, then on at ``TOUCH_SPEED_M_S`` until ``felt()`` or
        ``LOWER_PAST_M`` past it: a guarded move, as an arm sets down where it knows the
        table to be, so that the push grows slowly while the controller feels for it."""
        arm, gap = self.rig.arm, self.rig.sim.support_gap()
        fast = gap - TOUCH_SLOWDOWN_M
        if fast > 0.0:
            arm.lower_until(felt, LOWER_SPEED_M_S, fast)
            self.rig.wait_arm()
            if arm.stopped_by_predicate:
                return
        arm.lower_until(felt, TOUCH_SPEED_M_S, min(gap, TOUCH_SLOWDOWN_M) + LOWER_PAST_M)
        self.rig.wait_arm()

    def handover(self, lift_m: float = 0.006) -> None:
        """The person takes the object from below, pushing it up; the hand must let go."""
        ctl = self.controller
        self._phase("handover")
        self.rig.person.take_from_below(lift_m)
        self.rig.wait_sim(0.02)
        self.recorder.mark_support(self.rig.person.started_s["take"])
        if not ctl.detects_support():
            self.rig.wait_sim(0.3)
            ctl.release()
        self._let_go()

    def _let_go(self) -> None:
        """Wait for the controller to open (at most ``RELEASE_MAX_S``), then back away."""
        self._phase("release")
        self.rig.wait_for(lambda: self.controller.mode is Mode.OPEN, RELEASE_MAX_S)
        self.rig.wait_sim(0.3)
        self._phase("retreat")
        world = self.rig.sim
        away = world.flange_pose().pos - world.object_pose().pos
        self.rig.arm.shift(0.08 * away / (np.linalg.norm(away) or 1.0), 1.5)
        self.rig.wait_arm()

    def receive(self) -> None:
        """The person holds the object up to the open hand; the hand closes; the person lets
        go and the arm lifts it a little."""
        self.approach_and_grasp()
        self.rig.person.let_go()
        self.lift(0.05)

    def add_coins(self, lots: int | None = None, lot_kg: float | None = None,
                  interval_s: float = LOT_INTERVAL_S) -> None:
        """``lots`` lots of ``lot_kg`` each (default: the run's) fall into the object while it
        is held, ``interval_s`` apart, each landing at once; records how the grasp size
        answered each (``details``: the sizes before and after each lot, and
        ``tightened_steps``: the lots answered by a tightening while the object was still
        in the hand, judged from the physics by :class:`HeldWatch`)."""
        self._phase("hold")
        lots = self.lots if lots is None else lots
        lot_kg = self.lot_kg if lot_kg is None else lot_kg
        person = self.rig.person
        person.add_mass(lot_kg, lots, interval_s)
        watch = HeldWatch(self.rig.sim, self.recorder)
        self.rig.wait_for(watch, lots * interval_s + 0.5)
        tightened = 0
        for i, t in enumerate(person.mass_times_s):
            before = self.recorder.size_at(t)
            end = t + interval_s - 0.1
            after = self.recorder.size_at(end)
            self.details[f"size_before_step{i + 1}_mm"] = 1000 * before
            self.details[f"size_after_step{i + 1}_mm"] = 1000 * after
            tightened += after < before and watch.held_until(end)
        self.details["mass_steps"] = len(person.mass_times_s)
        self.details["tightened_steps"] = tightened


class HeldWatch:
    """Whether the object is still in the hand, frame by frame, from the physics.

    Called after each frame (a :meth:`VirtualRig.wait_for` predicate that never ends the
    wait): the object has left the hand once the recorder calls it dropped, or it lies more
    than ``DROP_DISTANCE_M`` from where it was in the hand when the watch began.
    """

    def __init__(self, sim: Simulation, recorder: Recorder) -> None:
        self._sim, self._recorder = sim, recorder
        self._start = sim.object_in_hand()
        #: Simulated time of the first frame the object was out of the hand (inf: never).
        self.left_s = math.inf

    def __call__(self) -> bool:
        if math.isinf(self.left_s):
            moved = float(np.linalg.norm(self._sim.object_in_hand() - self._start))
            if self._recorder.stats.dropped or moved > DROP_DISTANCE_M:
                self.left_s = self._sim.time
        return False

    def held_until(self, t_s: float) -> bool:
        """The object was in the hand at every frame up to simulated time ``t_s``."""
        return self.left_s > t_s


def choose_grasp(experiment: Experiment, spec: ObjectSpec,
                 requested: str | None = None) -> tuple[str, str]:
    """The grasp of a run and, when it is not the one asked for, why (one line, else "").

    ``requested`` (a grasp the catalog must list for the object: ValueError otherwise, naming
    the ones it lists); None: the experiment's own grasp if the object suits it, else the
    object's first suitable grasp.
    """
    if requested is not None:
        GraspType(requested)  # an unknown name: ValueError
        if requested not in spec.grasps:
            raise ValueError(f"the {spec.name} does not suit a {requested} grasp; the catalog "
                             f"lists {', '.join(spec.grasps)} for it")
        return requested, ""
    if experiment.grasp_type in spec.grasps:
        return experiment.grasp_type, ""
    first = spec.grasps[0]
    return first, (f"{experiment.name}: the {spec.name} does not suit a "
                   f"{experiment.grasp_type}; using {first}, its first suitable grasp")


def resolve(experiment: Experiment, config: RunConfig) -> tuple[ObjectSpec, str]:
    """The object (with any mass or friction override) and grasp type of a run
    (:func:`choose_grasp`); ValueError for settings the run cannot take."""
    spec = objects.get(config.object or experiment.object)
    spec = spec.with_(mass_kg=config.mass_kg, friction=config.friction)
    grasp_type, _ = choose_grasp(experiment, spec, config.grasp_type)
    lots_of(experiment, config)
    return spec, grasp_type


def lots_of(experiment: Experiment, config: RunConfig) -> tuple[float, int]:
    """The mass of one lot of coins, kg, and the number of lots of a run; ValueError for an
    experiment that drops none, or a lot that is not a positive mass."""
    if not experiment.coin_lots:
        if config.lot_kg is not None or config.lots is not None:
            raise ValueError(f"{experiment.name} drops no coins: lot_kg and lots are for an "
                             "experiment that does (add_weight)")
        return LOT_KG, LOTS
    lot_kg = LOT_KG if config.lot_kg is None else config.lot_kg
    count = LOTS if config.lots is None else config.lots
    if not (math.isfinite(lot_kg) and lot_kg > 0):
        raise ValueError(f"a lot of coins must have a positive mass, got {lot_kg} kg")
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"lots must be a whole number >= 1, got {count!r}")
    return lot_kg, count


def run_experiment(experiment: Experiment, config: RunConfig = RunConfig()) -> Outcome:
    """Run one experiment; on the virtual hand unless ``config.port`` is given."""
    if config.port is not None:
        from experiments.hardware import run_on_hardware

        return run_on_hardware(experiment, config, config.prompt)
    if config.step_s is not None:
        raise ValueError("step_s times the operator's steps on a real hand (give port and "
                         "sensor_port)")
    spec, grasp_type = resolve(experiment, config)
    out = config.out_dir or Path("runs") / experiment.name
    out.mkdir(parents=True, exist_ok=True)
    log = out / f"{experiment.name}.mcap" if config.log else None
    wall0 = time.perf_counter()
    with VirtualRig(spec, speed=config.speed, seed=config.seed,
                    transport=config.transport) as rig:
        placement = _stage(rig, experiment, grasp_type)
        recorder = Recorder(rig.sim, ACTIVE_FINGERS[GraspType(grasp_type)])
        params = params_for(config.params, rig.decoder, placement.pregrasp_size_m)
        controller = rig.start(config.controller, params, log, GraspType(grasp_type),
                               config.on_loop)
        recorder.mode = lambda: controller.mode
        recorder.grasp_size = _size_reader(controller)
        lot_kg, count = lots_of(experiment, config)
        run = Run(rig, recorder, controller, placement, grasp_type, lot_kg=lot_kg, lots=count)
        error = ""
        try:
            experiment.script(run)
        except STOPPED as err:  # the outcome says what stopped the run
            error = f"{type(err).__name__}: {err}"
        sim_s = rig.sim.time
        try:
            rig.stop_controller()
        except STOPPED as err:
            error = error or f"{type(err).__name__}: {err}"
        # Frames the simulation ran on without the controller's answer (lockstep timed out).
        run.details["unanswered_frames"] = float(rig.sim.stats.lockstep_timeouts)
    plot = ""
    if log is not None and config.plot and recorder.stats.grasp_seen:
        from controller.plot import plot_run

        loop = getattr(controller, "loop", None)  # the synergy loop keeps what it logged
        plot = str(plot_run(log, out / f"{experiment.name}.png",
                            run=loop.history() if loop is not None else None))
    outcome = _outcome(experiment, spec, grasp_type, controller.name, recorder, run,
                       time.perf_counter() - wall0, sim_s, str(log or ""), plot)
    return replace(outcome, error=error)


def _stage(rig: VirtualRig, experiment: Experiment, grasp_type: str) -> GraspPlacement:
    """Before the first frame: the object on the table (or held up by the person) and the
    open hand above its grasp pose."""
    world = rig.world
    position = None
    if experiment.from_person:
        position = world.object_pose().pos + np.array([0.0, 0.0, OFFER_HEIGHT_M])
        world.reset(position=position)
    below = experiment.below_top_m.get(world.spec.name, BELOW_TOP_M)
    placement = place(world, rig.decoder, grasp_type, below_top_m=below)
    pre = posture(rig.decoder, grasp_type, placement.pregrasp_size_m)
    world.reset(position=position, flange_pos=placement.approach_pos,
                flange_quat=placement.flange_quat, q8=pre)
    if position is not None:
        rig.person.offer(position, max_force_n=OFFER_FORCE_N + world.object_weight_n())
    return placement


def _size_reader(controller: GraspController) -> Callable[[], float]:
    """The controller's latest commanded grasp size, m (NaN for one without a loop)."""
    loop = getattr(controller, "loop", None)
    if loop is None:
        return lambda: math.nan

    def size() -> float:
        cmd = loop.last_command
        return math.nan if cmd is None else float(cmd.grasp_size_m)
    return size


def _outcome(experiment: Experiment, spec: ObjectSpec, grasp_type: str, controller: str,
             recorder: Recorder, run: Run, wall_s: float, sim_s: float, log: str,
             plot: str) -> Outcome:
    """The run's figures from the recorder's ground truth (lifted: above half the lift)."""
    s = recorder.stats
    lift_mm = 1000 * (s.lift_end_z - s.z0) if math.isfinite(s.lift_end_z) else math.nan
    released = math.isfinite(s.release_t) and math.isfinite(s.support_t) \
        and s.release_t >= s.support_t
    early = math.isfinite(s.release_t) and not released
    mean = s.hold_normal_sum / s.hold_frames if s.hold_frames else math.nan
    return Outcome(
        experiment=experiment.name, object=spec.name, grasp_type=grasp_type,
        controller=controller,
        lifted=math.isfinite(lift_mm) and lift_mm > 500 * run.lift_m and not s.dropped,
        lift_mm=lift_mm, slip_mm=1000 * s.slip_m, dropped=s.dropped,
        peak_normal_n=s.peak_normal_n, mean_normal_n=mean, released=released,
        release_delay_s=s.release_t - s.support_t if released else math.nan,
        early_release=early, crushed=s.peak_normal_n > spec.crush_limit_n,
        wall_s=wall_s, sim_s=sim_s, friction=spec.friction, mass_kg=spec.mass_kg,
        log=log, plot=plot, details=dict(run.details),
    )

