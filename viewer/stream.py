"""A hand seen without a controller: its joints and fingertip forces read through the drivers.

:func:`stream_hand` reads the RH8D's positions and the FTS3's readings (real or virtual,
through the SDK's drivers) and publishes the standard channels of :mod:`controller.scene`
at most ``rate_hz`` a second; :func:`hand_services` are the services ``rh8d view`` offers.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Protocol

import numpy as np

from controller.scene import SCENE_RATE_HZ, Decimator, SceneEncoder, SceneListener, SceneSample
from controller.sensing import Sensors, fingertip_sensors
from fts3.errors import StaleStreamError
from rh8d.description import ACTUATORS, Side


class _State(Protocol):
    @property
    def positions_rad(self) -> dict[str, float]: ...


class ViewedHand(Protocol):
    """What the view needs of :class:`rh8d.hand.RH8D`."""

    def read_state(self) -> _State: ...
    def clear_errors(self) -> None: ...


class Tareable(Protocol):
    def tare(self, n_frames: int = 25) -> object: ...


def stream_hand(hand: ViewedHand, sensors: Sensors, publish: SceneListener, *,
                side: Side = "right", rate_hz: float = SCENE_RATE_HZ,
                stop: threading.Event | None = None, frame_timeout_s: float = 0.5,
                max_frames: int | None = None) -> int:
    """Publish the hand's standard channels until ``stop`` is set (or ``max_frames`` are
    published); the number published. Each one: the latest sensor reading, and the joint
    positions read then. A pause in the sensor stream is waited out (a view is no
    controller: nothing depends on the next reading); a lost link or a bus error is raised
    to the caller."""
    tips = fingertip_sensors(sensors)
    encoder = SceneEncoder(side)
    due = Decimator(rate_hz)
    published = 0
    while (stop is None or not stop.is_set()) and (max_frames is None or published < max_frames):
        try:
            reading = tips.wait_reading(frame_timeout_s)
        except (StaleStreamError, TimeoutError):
            continue
        time_s = reading.host_time_s if reading.sensor_time_s is None else reading.sensor_time_s
        if not due(time_s):
            continue
        state = hand.read_state()
        q = np.array([state.positions_rad[name] for name in ACTUATORS], dtype=np.float64)
        normal, tangential = reading.usable()
        publish(time_s, encoder.messages(SceneSample(time_s, q, normal, tangential)))
        published += 1
    return published


#: The services' names: tare the fingertip sensors, clear the servos' errors.
TARE = "/fts3/tare"
CLEAR_ERRORS = "/rh8d/clear_errors"


def hand_services(hand: ViewedHand | None, sensors: Tareable | None
                  ) -> dict[str, Callable[[], str]]:
    """The services offered for a hand and its sensors (each absent one's left out)."""
    services: dict[str, Callable[[], str]] = {}
    if sensors is not None:
        def tare() -> str:
            offsets = np.asarray(sensors.tare(), dtype=np.float64)
            return f"tared: offsets up to {float(np.max(np.abs(offsets))):.3f} N"
        services[TARE] = tare
    if hand is not None:
        def clear() -> str:
            hand.clear_errors()
            return "errors cleared"
        services[CLEAR_ERRORS] = clear
    return services
