"""The bridge node: the hand, its fingertips and the grasp controller on ROS 2 topics over DDS.

Two threads. The *state* thread owns the topics in and out: every ``1/rate_hz`` it reads
the hand (one SYNC_READ) and publishes ``joint_states`` (and ``joint_goals``, the goal
registers read back), and the grasp state while a controller exists; between ticks it
waits on the command readers and handles a command as it arrives; once a second, and at
once when a link is lost or back, it publishes ``diagnostics``. The *sensor* thread
publishes one ``WrenchStamped`` per fingertip for every FTS3 frame. The grasp controller
(:class:`controller.GraspLoop`), started by the first grasp request, runs in its own
thread on the same drivers (the bus has its lock; the FTS3 driver serves its frames to the
loop and to the bridge's queue alike).

Safety. A joint command is checked (:mod:`ros2bridge.commands`) and refused, counted and
never sent when malformed, unknown, non-finite or stale, or while the controller drives the
hand. A lost hand or sensor link is shown in the diagnostics and stops the controller,
which leaves the hand in its safe state (every servo at its last goal); the bridge tries to
reopen a lost port once a second. Closing the bridge stops the controller and closes the
drivers as :meth:`rh8d.hand.RH8D.close` does: nothing is written, goals and torque stay.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from cyclonedds.core import DDSException, ReadCondition, SampleState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from controller.loop import GraspLoop
from fts3 import FTS3
from fts3.errors import FTS3Error, StaleStreamError
from fts3.errors import LinkLostError as SensorLinkLost
from fts3.frames import SENSOR_NAMES, ForceFrame
from fts3.geometry import pad_from_sensor
from rh8d.control_table import ACTUATOR
from rh8d.errors import LinkLostError as HandLinkLost
from rh8d.errors import RH8DError
from rh8d.hand import RH8D, HandState
from ros2bridge import msgs
from ros2bridge.commands import (
    GraspVerb,
    JointCommand,
    Refusal,
    check_joint_command,
    parse_grasp_command,
)
from ros2bridge.dds import dds_topic, qos_profiles
from ros2bridge.errors import BridgeError
from seriallink import LinkError

_log = logging.getLogger(__name__)

#: Seconds between attempts to reopen a lost port.
REOPEN_EVERY_S = 1.0
#: Seconds between diagnostics.
DIAGNOSTICS_EVERY_S = 1.0
_VOLTAGE = (ACTUATOR["present_voltage"],)

#: Makes the grasp controller on the bridge's drivers (called on the first grasp request).
ControllerFactory = Callable[[RH8D, FTS3], GraspLoop]


@dataclass(frozen=True)
class Topics:
    """The ROS 2 names the bridge uses, under ``namespace``."""

    namespace: str = "/rh8d"

    @property
    def joint_states(self) -> str:
        return f"{self.namespace}/joint_states"

    @property
    def joint_goals(self) -> str:
        return f"{self.namespace}/joint_goals"

    @property
    def joint_commands(self) -> str:
        return f"{self.namespace}/joint_commands"

    def wrench(self, finger: str) -> str:
        return f"{self.namespace}/fingertips/{finger}/wrench"

    @property
    def diagnostics(self) -> str:
        return f"{self.namespace}/diagnostics"

    @property
    def grasp_state(self) -> str:
        return f"{self.namespace}/grasp/state"

    @property
    def grasp_command(self) -> str:
        return f"{self.namespace}/grasp/command"

    @property
    def robot_description(self) -> str:
        return f"{self.namespace}/robot_description"


class Bridge:
    """The hand on ROS 2 topics until :meth:`close` (a context manager).

    ``hand`` and ``sensors`` are open drivers, closed by :meth:`close`; ``urdf`` the
    robot description published latched; ``controller``: makes the grasp controller
    (None: grasp requests are refused). The DDS participant joins ``domain``.
    """

    def __init__(self, hand: RH8D, sensors: FTS3, *, domain: int, urdf: str,
                 controller: ControllerFactory | None = None, rate_hz: float = 50.0,
                 max_age_s: float = 0.5, namespace: str = "/rh8d",
                 hand_port: str = "", sensor_port: str = "") -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive rate, got {rate_hz}")
        if not (math.isfinite(max_age_s) and max_age_s > 0):
            raise ValueError(f"max_age_s must be a positive time, got {max_age_s}")
        self.hand, self.sensors = hand, sensors
        self.topics = Topics(namespace)
        self.rate_hz, self.max_age_s = rate_hz, max_age_s
        self._factory = controller
        self._ports = (hand_port, sensor_port)
        self._lock = threading.Lock()
        #: Commands by outcome: "sent", "received", and every Refusal's value.
        self.counts: Counter[str] = Counter()
        self.loop: GraspLoop | None = None
        self._controller_error = ""
        self._controller_ran = False
        self._hand_error = ""
        self._sensor_error = ""
        self._last_state: HandState | None = None
        self._last_state_s = math.nan  # monotonic
        self._last_frame: ForceFrame | None = None
        self._voltages: dict[str, float] = {}
        self._link_changed = threading.Event()
        self._stop = threading.Event()
        self._closed = False
        self._open_dds(domain, urdf)
        #: What stopped a thread of the bridge (a bug): the bridge then stops (:meth:`wait`).
        self.error: BaseException | None = None
        self._threads = [threading.Thread(target=self._guarded, args=(f,), name=n, daemon=True)
                         for f, n in ((self._serve, "ros2-state"), (self._sense, "ros2-sensors"))]

    # -- DDS ------------------------------------------------------------------------------

    def _open_dds(self, domain: int, urdf: str) -> None:
        qos = qos_profiles()
        try:
            self.participant = DomainParticipant(domain)
        except DDSException as err:
            raise BridgeError(f"Cyclone DDS could not join domain {domain} (check "
                              f"CYCLONEDDS_URI and ROS_DOMAIN_ID): {err}") from None
        dp, t = self.participant, self.topics

        def writer(name: str, kind: type[Any], profile: str) -> DataWriter[Any]:
            return DataWriter(dp, Topic(dp, dds_topic(name), kind), qos=qos[profile])

        def reader(name: str, kind: type[Any]) -> DataReader[Any]:
            return DataReader(dp, Topic(dp, dds_topic(name), kind), qos=qos["default"])

        self._joint_states = writer(t.joint_states, msgs.JointState, "default")
        self._joint_goals = writer(t.joint_goals, msgs.JointState, "default")
        self._wrenches = {f: writer(t.wrench(f), msgs.WrenchStamped, "sensor_data")
                          for f in SENSOR_NAMES}
        self._diagnostics = writer(t.diagnostics, msgs.DiagnosticArray, "default")
        self._grasp_state = writer(t.grasp_state, msgs.DiagnosticStatus, "default")
        self._description = writer(t.robot_description, msgs.String, "latched")
        self._commands = reader(t.joint_commands, msgs.JointState)
        self._grasp_commands = reader(t.grasp_command, msgs.String)
        self._waitset = WaitSet(dp)
        for r in (self._commands, self._grasp_commands):
            self._waitset.attach(ReadCondition(r, SampleState.NotRead))
        self._description.write(msgs.String(urdf))

    # -- running --------------------------------------------------------------------------

    def start(self) -> Bridge:
        for thread in self._threads:
            thread.start()
        return self

    def close(self) -> None:
        """Stop the threads and the controller, close the drivers (nothing written)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        for thread in self._threads:
            if thread.is_alive():
                thread.join(timeout=2.0)
        try:
            self._stop_controller("the bridge stopped")
        finally:
            try:
                self.sensors.close()
            finally:
                self.hand.close()

    def __enter__(self) -> Bridge:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until the bridge stops (closed, or a thread failed: see ``error``) or
        ``timeout_s`` passes; whether it stopped."""
        return self._stop.wait(timeout_s)

    def _guarded(self, run: Callable[[], None]) -> None:
        try:
            run()
        except BaseException as err:
            _log.exception("the ROS 2 bridge stopped")
            self.error = err
            self._stop.set()

    def _serve(self) -> None:
        period = 1.0 / self.rate_hz
        next_tick = next_diag = time.monotonic()
        next_reopen = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            timeout = max(0.0, min(next_tick, next_diag) - now)
            self._waitset.wait(duration(seconds=timeout))
            self._handle_commands()
            now = time.monotonic()
            if now >= next_tick:
                next_tick = next_tick + period if now - next_tick < period else now + period
                if self._hand_error and now >= next_reopen:
                    next_reopen = now + REOPEN_EVERY_S
                    self._reopen_hand()
                if not self._hand_error:
                    self._publish_state()
                self._check_controller()
            if now >= next_diag or self._link_changed.is_set():
                self._link_changed.clear()
                if now >= next_diag:
                    next_diag = now + DIAGNOSTICS_EVERY_S
                    self._read_voltages()
                self._publish_diagnostics()

    # -- the hand -------------------------------------------------------------------------

    def _hand_failed(self, err: Exception) -> None:
        message = f"{type(err).__name__}: {err}"
        if isinstance(err, HandLinkLost | LinkError | OSError):
            if not self._hand_error:
                _log.warning("hand link lost: %s", message)
                self._hand_error = message
                self._link_changed.set()
            self._stop_controller(f"hand link lost: {message}")
        else:
            self.counts["bus_errors"] += 1

    def _reopen_hand(self) -> None:
        try:
            self.hand.reconnect()
            self.hand.read_state()
        except (RH8DError, LinkError, OSError):
            return
        _log.warning("hand link back")
        self._hand_error = ""
        self._link_changed.set()

    def _publish_state(self) -> None:
        try:
            state = self.hand.read_state()
        except (RH8DError, LinkError, OSError) as err:
            self._hand_failed(err)
            return
        self._last_state, self._last_state_s = state, time.monotonic()
        header = msgs.Header(msgs.stamp(time.time()), "")
        names = list(self.hand.joint_names)
        self._joint_states.write(msgs.JointState(
            header, names, [state.positions_rad[n] for n in names],
            [state.speeds_rad_s[n] for n in names],
            [float(state.currents_ma[n]) for n in names]))
        self._joint_goals.write(msgs.JointState(
            header, names, [state.goals_rad[n] for n in names], [], []))
        loop = self.loop
        if loop is not None:
            self._grasp_state.write(self._grasp_status(loop))

    def _read_voltages(self) -> None:
        if self._hand_error:
            return
        try:
            raw = self.hand.bus.sync_read(list(self.hand.ids.values()), _VOLTAGE, alerts=False)
        except (RH8DError, LinkError, OSError) as err:
            self._hand_failed(err)
            return
        self._voltages = {n: raw[i]["present_voltage"] * 0.1 for n, i in self.hand.ids.items()}

    # -- commands -------------------------------------------------------------------------

    def _handle_commands(self) -> None:
        for sample in self._commands.take(16):
            if isinstance(sample, msgs.JointState):
                self._joint_command(sample)
        for sample in self._grasp_commands.take(16):
            if isinstance(sample, msgs.String):
                self._grasp_command(sample.data)

    def _refuse(self, why: Refusal) -> None:
        self.counts[why.value] += 1
        self.counts["refused"] += 1

    def _joint_command(self, msg: msgs.JointState) -> None:
        self.counts["received"] += 1
        stamp = msg.header.stamp
        checked = check_joint_command(
            list(msg.name), list(msg.position), list(msg.velocity),
            stamp.sec + stamp.nanosec * 1e-9, time.time(), self.hand.joint_names,
            self.max_age_s)
        if isinstance(checked, Refusal):
            self._refuse(checked)
            return
        if self.loop is not None:
            self._refuse(Refusal.CONTROLLER_ACTIVE)
            return
        if self._hand_error:
            self._refuse(Refusal.HAND_UNAVAILABLE)
            return
        self._send(checked)

    def _send(self, command: JointCommand) -> None:
        try:
            self.hand.command(command.targets, command.speed)
        except ValueError:  # what RH8D.command refuses (checked above already)
            self._refuse(Refusal.MALFORMED)
            return
        except (RH8DError, LinkError, OSError) as err:
            self._refuse(Refusal.HAND_UNAVAILABLE)
            self._hand_failed(err)
            return
        self.counts["sent"] += 1

    def _grasp_command(self, text: str) -> None:
        self.counts["grasp_received"] += 1
        request = parse_grasp_command(text)
        if request is None or self._factory is None:
            self.counts["grasp_refused"] += 1
            return
        if request.verb is GraspVerb.STOP:
            self._stop_controller("stopped on request")
            self.counts["grasp_sent"] += 1
            return
        loop = self.loop
        if loop is None:
            if request.verb is not GraspVerb.GRASP or self._hand_error or self._sensor_error:
                self.counts["grasp_refused"] += 1
                return
            try:
                loop = self._factory(self.hand, self.sensors)
            except (ValueError, RH8DError, FTS3Error, LinkError, OSError) as err:
                self._controller_error = f"could not start: {err}"
                self.counts["grasp_refused"] += 1
                return
            loop.start()
            self.loop, self._controller_error, self._controller_ran = loop, "", True
        if request.verb is GraspVerb.GRASP:
            loop.grasp(request.grasp_type)
        elif request.verb is GraspVerb.RELEASE:
            loop.release()
        else:
            loop.open()
        self.counts["grasp_sent"] += 1

    # -- the controller -------------------------------------------------------------------

    def _check_controller(self) -> None:
        loop = self.loop
        if loop is not None and not loop.running:
            self._stop_controller("")

    def _stop_controller(self, reason: str) -> None:
        with self._lock:
            loop, self.loop = self.loop, None
        if loop is None:
            return
        try:
            loop.close()
            self._controller_error = reason
        except Exception as err:  # what stopped it: LoopStopped, with its cause
            self._controller_error = str(err)
        self._grasp_state.write(self._grasp_status(None))
        self._link_changed.set()

    def _grasp_status(self, loop: GraspLoop | None) -> msgs.DiagnosticStatus:
        """The grasp state: message the mode's name (OPEN, GRASP, RELEASE; STOPPED when the
        controller has stopped, IDLE before it first ran), values the band, the size and the
        force estimate."""
        kv = msgs.KeyValue
        if loop is None:
            return msgs.DiagnosticStatus(msgs.ERROR if self._controller_error else msgs.OK,
                                         "rh8d: grasp controller",
                                         "STOPPED" if self._controller_ran else "IDLE", "",
                                         [kv("error", self._controller_error)])
        cmd = loop.last_command
        mode = loop.mode
        values = [kv("mode", mode.name), kv("ready_to_lift", str(loop.ready_to_lift).lower())]
        if cmd is not None:
            values += [kv("grasp_type", cmd.grasp_type.value),
                       kv("grasp_size_m", f"{cmd.grasp_size_m:.5f}"),
                       kv("f_min_n", f"{cmd.f_min_n:.4f}"), kv("f_max_n", f"{cmd.f_max_n:.4f}"),
                       kv("normal_n", f"{cmd.normal_hat_n:.4f}"),
                       kv("tangential_n", f"{cmd.tangential_hat_n:.4f}"),
                       kv("hold", "" if cmd.hold is None else str(cmd.hold))]
        level = msgs.WARN if cmd is not None and cmd.hold is not None else msgs.OK
        return msgs.DiagnosticStatus(level, "rh8d: grasp controller", mode.name, "", values)

    # -- the fingertips -------------------------------------------------------------------

    def _sense(self) -> None:
        next_reopen = 0.0
        while not self._stop.is_set():
            try:
                for frame in self.sensors.frames():
                    self._publish_wrenches(frame)
                    if self._sensor_error:
                        self._sensor_error = ""
                        self._link_changed.set()
                    if self._stop.is_set():
                        return
                return  # the driver closed
            except StaleStreamError as err:
                self._sensor_failed(f"stale: {err}")
                self._stop.wait(0.05)
            except (SensorLinkLost, FTS3Error, LinkError, OSError) as err:
                self._sensor_failed(f"{type(err).__name__}: {err}")
                now = time.monotonic()
                if now >= next_reopen and self.sensors.lost:
                    next_reopen = now + REOPEN_EVERY_S
                    with contextlib.suppress(FTS3Error, LinkError, OSError):
                        self.sensors.reopen()
                self._stop.wait(0.05)

    def _sensor_failed(self, message: str) -> None:
        if self._sensor_error != message:
            if not self._sensor_error:
                _log.warning("fingertip sensors: %s", message)
                self._link_changed.set()
            self._sensor_error = message

    def _publish_wrenches(self, frame: ForceFrame) -> None:
        self._last_frame = frame
        stamp = msgs.stamp(time.time() - frame.age_s())
        forces = pad_from_sensor(frame, self.sensors.settings)
        for i, finger in enumerate(SENSOR_NAMES):
            fx, fy, fz = (float(v) for v in forces[i])
            self._wrenches[finger].write(msgs.WrenchStamped(
                msgs.Header(stamp, f"{finger}_pad"),
                msgs.Wrench(msgs.Vector3(fx, fy, fz), msgs.Vector3())))

    # -- diagnostics ----------------------------------------------------------------------

    def diagnostics(self) -> list[msgs.DiagnosticStatus]:
        """The statuses the next DiagnosticArray carries."""
        kv = msgs.KeyValue
        now = time.monotonic()
        hand_port, sensor_port = self._ports
        state = self._last_state
        age = now - self._last_state_s if state is not None else math.inf
        values = [kv("state_age_s", f"{age:.3f}")]
        errors: dict[str, int] = {}
        if state is not None:
            for n in self.hand.joint_names:
                values.append(kv(f"{n}.temperature_c", str(state.temperatures_c[n])))
                values.append(kv(f"{n}.hardware_error", str(state.hardware_errors[n])))
                if n in self._voltages:
                    values.append(kv(f"{n}.voltage_v", f"{self._voltages[n]:.1f}"))
            errors = {n: b for n, b in state.hardware_errors.items() if b}
        if self._hand_error:
            hand = msgs.DiagnosticStatus(msgs.ERROR, "rh8d: hand",
                                         f"link lost: {self._hand_error}", hand_port, values)
        elif age > 2.0 / self.rate_hz + 0.5:
            hand = msgs.DiagnosticStatus(msgs.STALE, "rh8d: hand", "no recent state",
                                         hand_port, values)
        elif errors:
            hand = msgs.DiagnosticStatus(msgs.ERROR, "rh8d: hand",
                                         f"hardware errors {errors}", hand_port, values)
        else:
            hand = msgs.DiagnosticStatus(msgs.OK, "rh8d: hand", "ok", hand_port, values)
        bus = self.hand.bus.stats
        joint_of = {i: n for n, i in self.hand.ids.items()}
        bus_values = [kv(f.name, str(getattr(bus, f.name))) for f in dataclasses.fields(bus)
                      if f.name != "per_id"]
        for i, per in sorted(bus.per_id.items()):
            who = joint_of.get(i, f"id{i}")
            bus_values += [kv(f"{who}.{f.name}", str(getattr(per, f.name)))
                           for f in dataclasses.fields(per)]
        bus_status = msgs.DiagnosticStatus(
            msgs.WARN if bus.failed else msgs.OK, "rh8d: bus",
            f"{bus.sent} sent, {bus.failed} failed", hand_port, bus_values)
        stats = self.sensors.stats
        frame_age = stats.last_frame_age_s
        sensor_values = [kv("frames", str(stats.frames)), kv("rate_hz", f"{stats.rate_hz:.1f}"),
                         kv("rejects", str(stats.rejects)), kv("dropped", str(stats.dropped)),
                         kv("missed_frames", str(stats.missed_frames)),
                         kv("timestamp_gaps", str(stats.timestamp_gaps)),
                         kv("last_frame_age_s",
                            "none" if frame_age is None else f"{frame_age:.3f}")]
        if self._sensor_error:
            level = msgs.STALE if self._sensor_error.startswith("stale") else msgs.ERROR
            sensors = msgs.DiagnosticStatus(level, "rh8d: fingertips", self._sensor_error,
                                            sensor_port, sensor_values)
        else:
            sensors = msgs.DiagnosticStatus(msgs.OK, "rh8d: fingertips", "ok", sensor_port,
                                            sensor_values)
        counts = dict(self.counts)
        refused = counts.get("refused", 0)
        commands = msgs.DiagnosticStatus(
            msgs.WARN if refused else msgs.OK, "rh8d: commands",
            f"{counts.get('sent', 0)} sent, {refused} refused", "",
            [kv(k, str(counts.get(k, 0))) for k in
             ("received", "sent", "refused", *(r.value for r in Refusal), "bus_errors",
              "grasp_received", "grasp_sent", "grasp_refused")])
        loop = self.loop
        return [hand, bus_status, sensors, commands, self._grasp_status(loop)]

    def _publish_diagnostics(self) -> None:
        self._diagnostics.write(msgs.DiagnosticArray(
            msgs.Header(msgs.stamp(time.time()), ""), self.diagnostics()))
