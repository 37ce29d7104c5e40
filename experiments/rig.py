"""The stack an experiment runs on: Simulation + RH8D + FTS3 on two ports + decoder + controller.

``VirtualRig`` builds the full stack on the virtual hand, byte for byte over two serial lines:

``Simulation`` (MuJoCo world, emulated servo bus, FTS3 board) -> ``RH8D`` and ``FTS3``
drivers on the ports -> the posture decoder -> a grasp controller (the synergy
``GraspLoop`` or a baseline). The frames run in the script's thread and each waits for the
controller's goal write, so the script's steps fall between the same frames at any speed.
The arm and the person are frame callbacks.

The lines are in-process by default (``transport="memory"``): the controller answers each
frame in the frames' thread (:meth:`Simulation.answer_with`), its FTS3 driver without a
reader thread. With ``transport="pty"`` they are ptys, and the controller runs in its own
thread as on a real hand, the simulation waiting for its write (lockstep). Both give the
same bytes in the same order, so the same outcome to the last digit.

On a real hand, :mod:`experiments.hardware` runs the same controller; the
operator is the arm and the person.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Protocol

from controller.law import Command, GraspType, Mode
from controller.loop import GraspLoop
from controller.params import ControllerParams
from controller.scene import GroundTruth, ObjectShape
from experiments.arm import Arm
from experiments.person import Person
from fts3 import FTS3
from handsim.model import STALL_CURRENT_MA, urdf_path
from handsim.objects import ObjectSpec
from handsim.physics import PhysicsWorld
from handsim.simulation import Simulation
from rh8d.description import ACTUATORS
from rh8d.hand import RH8D
from seriallink.endpoint import Transport
from synergy import PostureDecoder

#: Wall seconds the simulation waits for the controller's write before stepping anyway.
#: Over ptys an answer takes four thread hops (frame line, reader, loop, bus); on a
#: two-core machine loaded by other work, 0.5 s was once not enough (a handover counted one
#: unanswered frame mid-grasp, its cycles all under 0.13 s). A controller that really
#: stopped is found by ``check`` after the frame either way.
LOCKSTEP_TIMEOUT_S = 2.0
#: Wall seconds a stopped controller's thread is given to end after its last frame.
CLOSE_WAIT_S = 5.0
#: Wall seconds without a sensor frame before the drivers call the stream stale (generous:
#: the machine may be busy; the law's own staleness check runs on the board's clock).
STALE_AFTER_S = 2.0

#: Servo current limit the experiments run at, mA: the motors' stall current, so that the
#: thumb, which alone opposes two fingers, can squeeze as hard as they do together without
#: tripping the firmware's overload cut-off (the firmware default is 1000 mA).
CURRENT_LIMIT_MA = round(STALL_CURRENT_MA)

class GraspController(Protocol):
    """What an experiment needs of a grasp controller (the synergy loop or a baseline)."""

    name: str

    def grasp(self, grasp_type: GraspType | str) -> None: ...
    def release(self) -> None: ...
    @property
    def mode(self) -> Mode: ...
    def holding(self) -> bool: ...
    def detects_support(self) -> bool: ...
    def check(self) -> None:
        """Raise what stopped the controller, if it stopped."""
        ...
    def start(self) -> None:
        """Answer every frame from a thread of its own."""
        ...
    def cycle(self) -> object:
        """Answer the next frame in this thread (instead of :meth:`start`)."""
        ...
    def close(self) -> None: ...


class SynergyController:
    """The paper's controller: a :class:`GraspLoop` with the synergy decoder."""

    def __init__(self, loop: GraspLoop, name: str = "synergy") -> None:
        self.loop = loop
        self.name = name
        self._threaded = False

    def grasp(self, grasp_type: GraspType | str) -> None:
        self.loop.grasp(grasp_type)

    def release(self) -> None:
        self.loop.release()

    @property
    def mode(self) -> Mode:
        return self.loop.mode

    def holding(self) -> bool:
        """In GRASP with the normal force at or above the band's floor; with the law's
        extensions on, ready to lift (every active finger touching, steady in the band)."""
        if self.loop.params.extended:
            return self.loop.ready_to_lift
        cmd: Command | None = self.loop.last_command
        return (cmd is not None and cmd.mode is Mode.GRASP and cmd.hold is None
                and cmd.normal_hat_n >= cmd.f_min_n)

    def detects_support(self) -> bool:
        return True

    def check(self) -> None:
        if self._threaded and not self.loop.running:
            self.loop.stop()  # raises what stopped it
            raise RuntimeError("the grasp loop is not running")

    def start(self) -> None:
        self._threaded = True
        self.loop.start()

    def cycle(self) -> object:
        return self.loop.cycle()

    def close(self) -> None:
        self.loop.close()


#: Builds a controller from the drivers: (hand, sensors, decoder, arm pose, params, log path,
#: grasp type: the open hand already takes that family's posture, so the approach matches).
ControllerFactory = Callable[..., GraspController]


def synergy_factory(hand: object, sensors: FTS3, decoder: PostureDecoder, arm: object,
                    params: ControllerParams, log: Path | None,
                    grasp_type: GraspType) -> GraspController:
    loop = GraspLoop(hand, sensors, decoder, arm, params=params, log=log,  # type: ignore[arg-type]
                     frame_timeout_s=STALE_AFTER_S, initial_grasp_type=grasp_type,
                     keep_history=log is not None)  # the plot draws it without reading the log
    return SynergyController(loop)


#: With the law's extensions on, the normal force a finger may press a catalog object with,
#: as a fraction of the object's crush limit (the law's ``max_normal_n``).
CRUSH_MARGIN = 0.7


def paper_factory(hand: object, sensors: FTS3, decoder: PostureDecoder, arm: object,
                  params: ControllerParams, log: Path | None,
                  grasp_type: GraspType) -> GraspController:
    """The paper's law exactly (:meth:`ControllerParams.paper`) on the same loop and decoder,
    within the run's grasp-size limits: the sweep's ``paper`` baseline."""
    paper = ControllerParams.paper().model_copy(update={"size_limits_m": params.size_limits_m})
    loop = GraspLoop(hand, sensors, decoder, arm, params=paper, log=log,  # type: ignore[arg-type]
                     frame_timeout_s=STALE_AFTER_S, initial_grasp_type=grasp_type,
                     keep_history=log is not None)
    return SynergyController(loop, name="paper")


def params_for(base: ControllerParams, decoder: PostureDecoder,
               pregrasp_size_m: float) -> ControllerParams:
    """``base`` with the largest grasp size at the pre-grasp opening (where a grasp starts
    and a release ends)."""
    low = decoder.size_range[0]
    return ControllerParams.model_validate(
        {**base.model_dump(), "size_limits_m": (low, max(pregrasp_size_m, low + 1e-3))})


def object_limits(params: ControllerParams, spec: ObjectSpec) -> ControllerParams:
    """``params`` told how hard the object may be pressed: with the law's extensions on and
    no ``max_normal_n`` set, ``CRUSH_MARGIN`` of its crush limit (what a user sets for a
    fragile object); otherwise unchanged."""
    if not params.extended or params.max_normal_n is not None:
        return params
    return ControllerParams.model_validate(
        {**params.model_dump(), "max_normal_n": CRUSH_MARGIN * spec.crush_limit_n})


class VirtualRig:
    """The full virtual stack for one run; a context manager that tears it all down."""

    def __init__(self, spec: ObjectSpec, *, speed: float = math.inf, seed: int = 0,
                 transport: Transport = "memory") -> None:
        self.hand: RH8D | None = None
        self.spec = spec
        self.transport: Transport = transport
        self.sim = Simulation(spec, speed=speed, lockstep=True,
                              lockstep_timeout_s=LOCKSTEP_TIMEOUT_S, seed=seed,
                              transport=transport)
        self.world: PhysicsWorld = self.sim.world
        self.arm = Arm(self.sim)
        self.person = Person(self.sim)
        self.decoder = PostureDecoder.load()
        self.sensors: FTS3 | None = None
        self.controller: GraspController | None = None
        self._wall0 = time.perf_counter()

    def start(self, factory: ControllerFactory, params: ControllerParams,
              log: Path | None, grasp_type: GraspType,
              on_loop: Callable[[GraspLoop], None] | None = None) -> GraspController:
        """Open the drivers on the ptys, start physics and the controller; ``on_loop`` is
        called with the controller's grasp loop, if it has one, before it runs."""
        self.hand = RH8D.open(self.sim.control_port)
        self.hand.set_current_limits({name: CURRENT_LIMIT_MA for name in ACTUATORS})
        # The decoder drives the other seven joints; without a goal the wrist rotation's
        # servo has torque off and the hand swings about the forearm (the chips can: 90 deg).
        writes = self.sim.hand.goal_writes
        self.hand.command({"wrist_rotation": 0.0})
        # Applied before the first frame: on ptys the bus thread applies it a little later,
        # and counted then it would pass for the controller's answer to a frame (lockstep).
        self.sim.hand.wait_goal_write(writes, LOCKSTEP_TIMEOUT_S)
        inline = self.transport == "memory"
        self.sensors = FTS3(self.sim.sensor_port, stale_after_s=STALE_AFTER_S,
                            reader_thread=not inline)
        self.sensors.enable_time()
        self.controller = factory(self.hand, self.sensors, self.decoder, self.arm,
                                  object_limits(params, self.spec), log, grasp_type)
        loop = getattr(self.controller, "loop", None)
        if isinstance(loop, GraspLoop):  # what Foxglove draws: the URDF, object, ground truth
            loop.describe_scene(urdf=urdf_path("right").read_text(), truth=self.ground_truth,
                                object_shape=ObjectShape(self.spec.shape, self.spec.size,
                                                         self.spec.name))
            if on_loop is not None:
                on_loop(loop)
        if inline:
            self.sim.answer_with(self.controller.cycle)
        else:
            self.controller.start()
        return self.controller

    def ground_truth(self) -> GroundTruth:
        """Where the hand's base and the object are in the world."""
        base, obj = self.world.flange_pose(), self.world.object_pose()
        return GroundTruth(base.pos.tolist(), base.quat.tolist(), obj.pos.tolist(),
                           obj.quat.tolist())

    def check(self) -> None:
        """Raise if the simulation or the controller stopped on an error."""
        self.sim.check()
        if self.controller is not None:
            self.controller.check()

    def wait_sim(self, seconds: float) -> None:
        """Run ``seconds`` of simulated time."""
        self.wait_for(lambda: False, seconds)

    def wait_for(self, done: Callable[[], bool], max_s: float) -> bool:
        """Run frames until ``done()`` (checked after each) or ``max_s`` simulated seconds.

        The frames run in this thread, so the script's steps fall between the same frames
        at any speed; the controller answers each frame from its own thread (lockstep).
        """
        if done():
            return True

        def finished() -> bool:
            self.check()
            return done()
        return self.sim.run_until(finished, max_s)

    def stop_controller(self) -> None:
        """Stop the controller, frames still running (its thread waits for the next one).

        One frame suffices: the controller answers it and sees the stop. Its thread is then
        given ``CLOSE_WAIT_S`` to end (a busy machine may take long to close the log), and
        only one that is still running, waiting for a frame, gets more, each
        ``LOCKSTEP_TIMEOUT_S`` apart since a frame nobody answers costs that much wall time.
        """
        controller, self.controller = self.controller, None
        if controller is None:
            return
        if self.transport == "memory":  # the same last frame as on ptys, answered here
            try:
                self.sim.step_frame()
            finally:
                self.sim.answer_with(None)
                controller.close()
            return
        error: list[BaseException] = []

        def close() -> None:
            try:
                controller.close()
            except BaseException as err:  # re-raised below, in the caller's thread
                error.append(err)
        closer = threading.Thread(target=close, name="controller-close")
        # A controller told to stop answers this frame if its thread is waiting for one, and
        # ends without answering if it was still finishing the last: a race that a busy
        # machine decides, so the frames of the stop do not wait for an answer (nor count
        # one missing). No frame follows them in which an answer could act.
        lockstep, self.sim.lockstep = self.sim.lockstep, False
        try:
            closer.start()
            self.sim.step_frame()
            closer.join(CLOSE_WAIT_S)
            while closer.is_alive():
                self.sim.step_frame()
                closer.join(LOCKSTEP_TIMEOUT_S)
        finally:
            self.sim.lockstep = lockstep
        if error:
            raise error[0]

    def wait_arm(self) -> None:
        """Until the queued arm motions are done (the controller and physics checked)."""
        self.wait_for(self.arm.idle, math.inf)

    @property
    def wall_s(self) -> float:
        return time.perf_counter() - self._wall0

    def close(self) -> None:
        try:
            self.stop_controller()
        finally:
            try:
                if self.sensors is not None:
                    self.sensors.close()
                if self.hand is not None:
                    self.hand.close()
            finally:
                self.sim.close()

    def __enter__(self) -> VirtualRig:
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
