"""Ground truth of a virtual run, frame by frame: the object in the hand, pad forces, events.

``Recorder``: a frame callback that measures what the outcome reports, from the physics.

It reads the world (never the controller's sensors), so the figures judge the controller
rather than repeat it: object height and its position in the hand frame, each active pad's
normal force, contact of the object with a support (table or box), and the controller's
mode. The script labels phases ("approach", "grasp", "lift", "transport", "lower",
"handover", "hold", "release", "retreat"); statistics are kept per phase.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from controller.law import Mode
from handsim.simulation import Simulation

#: An object this far (m) from where the hand held it after the lift has left the grasp
#: (so has one that touches the table or the box while carried).
DROP_DISTANCE_M = 0.05
#: Phases in which the object is carried (slip and drop are judged there).
CARRY_PHASES = ("lift", "transport", "hold")


def _norm(v: np.ndarray) -> float:
    """``np.linalg.norm`` of a vector as numpy computes it (its dot, then the root)."""
    return math.sqrt(v.dot(v))


@dataclass
class _Stats:
    peak_normal_n: float = 0.0
    hold_normal_sum: float = 0.0
    hold_frames: int = 0
    z0: float = math.nan
    lift_end_z: float = math.nan
    carry_ref: np.ndarray | None = None
    transport_ref: np.ndarray | None = None
    slip_m: float = 0.0
    dropped: bool = False
    support_t: float = math.nan
    release_t: float = math.nan
    grasp_seen: bool = False
    sizes: list[tuple[float, float]] = field(default_factory=list)


class Recorder:
    """Measures one virtual run; ``mode`` and ``grasp_size`` are read from the controller."""

    def __init__(self, sim: Simulation, active_fingers: Sequence[int]) -> None:
        self._sim = sim
        self._active = np.array(active_fingers, dtype=np.intp)
        self._lock = threading.Lock()
        self.phase = "approach"
        self.mode: Callable[[], Mode] = lambda: Mode.OPEN
        self.grasp_size: Callable[[], float] = lambda: math.nan
        self.stats = _Stats()
        sim.on_frame(self._on_frame)

    def set_phase(self, phase: str) -> None:
        with self._lock:
            self.phase = phase

    def touching_support(self) -> bool:
        """The object touches the table or the box (read under the simulation's lock)."""
        with self._sim.lock:
            return self._touching()

    def _touching(self) -> bool:
        return self._sim.world.object_touches_support()

    def _on_frame(self, t_s: float) -> None:
        world = self._sim.world
        normals = -world.pad_forces()[self._active, 0]
        # ndarray.max and .mean are these reductions (mean: the sum over the count).
        peak = float(np.maximum.reduce(normals))
        mode = self.mode()
        with self._lock:
            s, phase = self.stats, self.phase
            z = float(world.object_pose().pos[2])
            if math.isnan(s.z0):
                s.z0 = z
            s.peak_normal_n = max(s.peak_normal_n, peak)
            if phase == "lift":
                s.lift_end_z = z
            if phase in CARRY_PHASES:
                s.hold_normal_sum += float(np.add.reduce(normals) / normals.size)
                s.hold_frames += 1
                here = self._sim.world.object_in_hand()
                if phase != "lift" and s.carry_ref is None:
                    s.carry_ref = here  # where the lift left it in the hand
                if s.carry_ref is not None and (
                        _norm(here - s.carry_ref) > DROP_DISTANCE_M
                        or self._touching()):
                    s.dropped = True
                if phase == "transport":
                    if s.transport_ref is None:
                        s.transport_ref = here
                    s.slip_m = max(s.slip_m, _norm(here - s.transport_ref))
            if phase == "lower" and math.isnan(s.support_t) and self._touching():
                s.support_t = t_s
            if mode is Mode.GRASP:
                s.grasp_seen = True
            elif s.grasp_seen and math.isnan(s.release_t):
                s.release_t = t_s
            size = self.grasp_size()
            if math.isfinite(size):
                s.sizes.append((t_s, size))

    def mark_support(self, t_s: float) -> None:
        """The support event is the person's push, at ``t_s`` (handover)."""
        with self._lock:
            if math.isnan(self.stats.support_t):
                self.stats.support_t = t_s

    def size_at(self, t_s: float) -> float:
        """The controller's grasp size at the last frame before ``t_s``."""
        with self._lock:
            before = [size for t, size in self.stats.sizes if t <= t_s]
        return before[-1] if before else math.nan
