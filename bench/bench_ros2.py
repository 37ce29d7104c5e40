"""The ROS 2 bridge's round trip: a joint command published until the joint state shows it.

Run: ``.venv/bin/python bench/bench_ros2.py [--trips N] [--rate HZ]``.

Starts ``rh8d ros2 --sim`` in a process of its own, on Cyclone DDS bound to the loopback
interface alone (multicast off, 127.0.0.1 the only peer) in a domain private to this run,
and publishes ``/rh8d/joint_commands`` from this process: ``ring_little_flexion`` to one of
two angles in turn, each stamped as it is written, the next a random 0-20 ms after the
last arrived (so the commands fall at every phase of the bridge's state ticks). For each it
times, from the write, the first ``/rh8d/joint_goals`` whose goal is the new angle (the
servo's goal register read back: the command is on the hand) and the first
``/rh8d/joint_states`` whose position has moved 0.02 rad towards it (the joint follows).
Prints each distribution (median, p10, p90, p99, max, in ms) and the bridge's tick period,
which bounds the wait for the next state read from above.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from cyclonedds.core import Policy, ReadCondition, SampleState, WaitSet
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros2bridge import msgs
from ros2bridge.dds import loopback_config

ROOT = Path(__file__).resolve().parent.parent
JOINT = "ring_little_flexion"
ANGLES = (0.5, 0.7)
MOVED_RAD = 0.02
QOS = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.Durability.Volatile,
          Policy.History.KeepLast(10))


def _summary(name: str, values: list[float]) -> str:
    ms = sorted(v * 1e3 for v in values)
    q = statistics.quantiles(ms, n=100, method="inclusive")
    return (f"{name:28s} n={len(ms):4d}  median {statistics.median(ms):6.2f}  p10 {q[9]:6.2f}"
            f"  p90 {q[89]:6.2f}  p99 {q[98]:6.2f}  max {ms[-1]:6.2f} ms")


def _wait(waitset: WaitSet, reader: DataReader[Any], index: int, done: Any,
          deadline: float) -> float | None:
    """Seconds since ``start`` when a sample of ``reader`` satisfies ``done``, or None."""
    while time.perf_counter() < deadline:
        waitset.wait(duration(milliseconds=50))
        for sample in reader.take(16):
            if done(sample.position[index]):
                return time.perf_counter()
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trips", type=int, default=100, help="commands (default 100)")
    parser.add_argument("--rate", type=float, default=50.0, help="the bridge's --rate")
    args = parser.parse_args()
    domain = 20 + os.getpid() % 80
    config = loopback_config()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), CYCLONEDDS_URI=config,
               PYTHONPATH=str(ROOT))
    bridge = subprocess.Popen([sys.executable, "-m", "experiments.command", "ros2", "--sim",
                               "--rate", str(args.rate)], stdout=subprocess.PIPE, text=True,
                              env=env, cwd=ROOT)
    try:
        assert bridge.stdout is not None
        print(bridge.stdout.readline().strip())
        _domain = Domain(domain, config)
        dp = DomainParticipant(domain)
        writer = DataWriter(dp, Topic(dp, "rt/rh8d/joint_commands", msgs.JointState), qos=QOS)
        goals = DataReader(dp, Topic(dp, "rt/rh8d/joint_goals", msgs.JointState), qos=QOS)
        states = DataReader(dp, Topic(dp, "rt/rh8d/joint_states", msgs.JointState), qos=QOS)
        goal_ws, state_ws = WaitSet(dp), WaitSet(dp)
        goal_ws.attach(ReadCondition(goals, SampleState.NotRead))
        state_ws.attach(ReadCondition(states, SampleState.NotRead))
        index = None
        while index is None:  # the bridge is up and matched
            goal_ws.wait(duration(seconds=1))
            for sample in goals.take(16):
                index = list(sample.name).index(JOINT)
        to_goal: list[float] = []
        to_motion: list[float] = []
        lost = 0
        for trip in range(args.trips):
            target = ANGLES[trip % 2]
            start_pos = ANGLES[(trip + 1) % 2]
            time.sleep(random.uniform(0.0, 0.02))
            goals.take(64)
            states.take(64)
            t0 = time.perf_counter()
            writer.write(msgs.JointState(msgs.Header(msgs.stamp(time.time())), [JOINT],
                                         [target]))
            sign = 1.0 if target > start_pos else -1.0
            t_goal = _wait(goal_ws, goals, index, lambda p, t=target: abs(p - t) < 0.01,
                           t0 + 2.0)
            t_move = _wait(state_ws, states, index,
                           lambda p, s=start_pos, g=sign: g * (p - s) >= MOVED_RAD, t0 + 2.0)
            if t_goal is None or t_move is None:
                lost += 1
                continue
            to_goal.append(t_goal - t0)
            to_motion.append(t_move - t0)
            # let the joint arrive before the next command sends it back
            _wait(state_ws, states, index, lambda p, t=target: abs(p - t) < 0.03,
                  time.perf_counter() + 2.0)
        print(f"{args.trips} commands, {lost} without an answer within 2 s; bridge tick "
              f"{1e3 / args.rate:.1f} ms")
        print(_summary("command -> goal in joint_goals", to_goal))
        print(_summary("command -> joint_states moves", to_motion))
    finally:
        bridge.send_signal(signal.SIGTERM)
        bridge.wait(timeout=10)


if __name__ == "__main__":
    main()
