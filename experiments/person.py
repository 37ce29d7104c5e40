"""A scripted person beside the virtual hand: hands objects over, takes them, drops coins in.

The person of the handover experiments, acting on the object in simulated time.

A :class:`Person` is a frame callback of a :class:`~handsim.simulation.Simulation`.
Its actions are force-limited, like a real hand's (see :meth:`World.person_hold`):

* :meth:`Person.offer` holds the object at a point in the air (a person handing it to the
  robot) until :meth:`Person.let_go`, which eases the hold off over half a second;
* :meth:`Person.take_from_below` grips the object where it is and pushes it up by a few
  millimetres (how a person signals "I have it" in a robot-to-human handover), and keeps
  holding it there;
* :meth:`Person.add_mass` drops ``steps`` lots of coins into the object at an interval
  (the cup experiment); :attr:`Person.mass_times_s` records when each lot landed.

Each action starts at the next frame and records its simulated start time in
:attr:`Person.started_s`.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from handsim.rotations import Vec
from handsim.simulation import Simulation

#: How long the person's hand takes to let go of an object, s.
LET_GO_S = 0.5


class Person:
    """Scripted human actions on the simulation's object."""

    def __init__(self, sim: Simulation) -> None:
        self._sim = sim
        self._lock = threading.Lock()
        self._pending: list[tuple[str, tuple[float, ...]]] = []
        self._coins: list[float] = []  # kg per lot still to drop
        self._interval_s = 0.0
        self._next_coin_s = math.inf
        self.started_s: dict[str, float] = {}
        self._held: tuple[np.ndarray, float] | None = None  # the hold's target and strength
        self._easing: tuple[float, float] | None = None  # a let-go's start and length, s
        self.mass_times_s: list[float] = []
        sim.on_frame(self._on_frame)

    def offer(self, at: Vec, max_force_n: float = 8.0) -> None:
        """Hold the object at ``at`` (world, m), carrying its weight."""
        self._queue("offer", (*map(float, at), max_force_n))

    def take_from_below(self, lift_m: float = 0.006, max_force_n: float = 4.0) -> None:
        """Grip the object where it is and push it up by ``lift_m``."""
        if not (lift_m > 0 and max_force_n > 0):
            raise ValueError("lift_m and max_force_n must be positive")
        self._queue("take", (lift_m, max_force_n))

    def let_go(self, over_s: float = LET_GO_S) -> None:
        """Stop touching the object, the hold easing off to nothing over ``over_s`` (a hand
        that opens, handing the weight over, rather than vanishing)."""
        if not over_s >= 0:
            raise ValueError("over_s must not be negative")
        self._queue("let_go", (over_s,))

    def add_mass(self, kg_per_step: float, steps: int, interval_s: float) -> None:
        """Drop ``kg_per_step`` into the object ``steps`` times, ``interval_s`` apart."""
        if not (kg_per_step > 0 and steps >= 1 and interval_s > 0):
            raise ValueError("kg_per_step > 0, steps >= 1 and interval_s > 0 required")
        with self._lock:
            self._coins = [kg_per_step] * steps
            self._interval_s = interval_s
            self._next_coin_s = -math.inf  # the first lot at the next frame

    @property
    def coins_left(self) -> int:
        with self._lock:
            return len(self._coins)

    def _queue(self, action: str, args: tuple[float, ...]) -> None:
        with self._lock:
            self._pending.append((action, args))

    def _on_frame(self, t_s: float) -> None:
        world = self._sim.world
        with self._lock:
            pending, self._pending = self._pending, []
            coin = None
            if self._coins and t_s >= self._next_coin_s:
                coin = self._coins.pop(0)
                self._next_coin_s = t_s + self._interval_s
        for action, args in pending:
            self.started_s[action] = t_s
            self._easing = None
            if action == "offer":
                self._held = (np.array(args[:3]), args[3])
                world.person_hold(args[:3], max_force_n=args[3])
            elif action == "take":
                target = world.object_pose().pos + np.array([0.0, 0.0, args[0]])
                self._held = (target, args[1])
                world.person_hold(target, max_force_n=args[1])
            elif self._held is not None and args[0] > 0.0:
                self._easing = (t_s, args[0])
            else:
                self._held = None
                world.person_let_go()
        if self._easing is not None and self._held is not None:
            left = 1.0 - (t_s - self._easing[0]) / self._easing[1]
            if left > 0.0:
                world.person_hold(self._held[0], max_force_n=self._held[1] * left)
            else:
                self._easing, self._held = None, None
                world.person_let_go()
        if coin is not None:
            world.add_mass(world.spec.name, coin)
            self.mass_times_s.append(t_s)
