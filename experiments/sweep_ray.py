"""Runs the sweep's cases as Ray tasks, on a cluster or on a Ray started here, each run
handed back as it finishes.

Ray is the optional extra ``cluster`` (``pip install rh8d-sdk[cluster]``), imported only
here. Each case is one task, never retried (a run is deterministic: what killed its worker
would kill it again). At most as many tasks are in flight as the cluster has CPUs (fewer
with ``workers``), so a task's time since it was submitted is its run's time, and a run that
outlasts the timeout is cancelled and its worker killed. A task whose worker dies, that is
cancelled or that cannot run gets a failed row saying why, as in the process pool.

``address="local"`` starts a one-machine Ray here on the loopback interface only: node
address 127.0.0.1, no dashboard, no usage statistics, the workers' output not forwarded.
Left to itself Ray replaces 127.0.0.1 with the machine's network address (in
``_node_ip_address`` and in a cluster address alike) and its servers then listen on every
interface; Ray's single-machine mode (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, its default
on macOS and Windows), set before Ray is imported, keeps 127.0.0.1 as it is. It is set for
``"local"`` and for a loopback cluster address, not for any other.
"""

from __future__ import annotations

import ipaddress
import os
import socket
import time
from collections.abc import Generator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from experiments.sweep import Case, Finished, RunCase, lost, run_case, run_measured
from experiments.sweep_pool import RUN_TIMEOUT_S, usable_cores
from rh8d.cli_args import one_line

#: What ``--ray`` takes to start a Ray on this machine instead of joining a cluster.
LOCAL = "local"
#: The environment that keeps a Ray started here on loopback and quiet; set before import.
LOCAL_ENVIRONMENT = {"RAY_USAGE_STATS_ENABLED": "0", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}
LOOPBACK = "127.0.0.1"
INSTALL_HINT = "pip install rh8d-sdk[cluster]"
#: How long to wait for a cluster's address to answer, s.
_CONNECT_TIMEOUT_S = 10.0
#: How often to look again while only cancelled tasks are left, s.
_CANCELLED_POLL_S = 1.0


class RayUnavailable(Exception):
    """Ray is not installed (the ``cluster`` extra), its cluster cannot be reached, or it
    could not start (on loopback only)."""


def on_this_machine(address: str) -> bool:
    """Whether ``address`` is ``"local"`` or a loopback ``HOST:PORT`` (a Ray on this
    machine, which must stay on loopback)."""
    if address == LOCAL:
        return True
    host = _host_port(address)[0]
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _host_port(address: str) -> tuple[str, int | None]:
    host, colon, port = address.rpartition(":")
    if not colon or not port.isdigit():
        return address.strip("[]"), None
    return host.strip("[]"), int(port)


def import_ray(address: str) -> ModuleType:
    """Ray, imported now; for a Ray on this machine with :data:`LOCAL_ENVIRONMENT` set first
    (Ray otherwise turns 127.0.0.1 into the machine's network address, even in an address
    given to it)."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if on_this_machine(address):
        os.environ.update(LOCAL_ENVIRONMENT)
    try:
        import ray
    except ImportError as err:
        raise RayUnavailable(f"Ray is not installed ({err}): {INSTALL_HINT}") from None
    return ray


def start(address: str, workers: int | None = None) -> tuple[ModuleType, bool]:
    """Connect to the cluster at ``address``, or start a Ray here on loopback
    (``address="local"``, with ``workers`` CPUs, default the usable cores); Ray, and whether
    this call started it (a Ray this process already runs is used as it is)."""
    ray = import_ray(address)
    if ray.is_initialized():
        return ray, False
    try:
        if address != LOCAL:
            _reachable(address)
            ray.init(address=address, log_to_driver=False, logging_level="WARNING")
            return ray, True
        # address="local": a new Ray, never one found running on this machine.
        ray.init(address=LOCAL, _node_ip_address=LOOPBACK, include_dashboard=False,
                 num_cpus=workers or usable_cores(), log_to_driver=False,
                 logging_level="WARNING")
    except (OSError, RuntimeError, ValueError) as err:  # what ray.init raises
        raise RayUnavailable(f"Ray at {address}: {type(err).__name__}: {one_line(err)}") \
            from None
    node = ray.util.get_node_ip_address()
    if node != LOOPBACK:
        ray.shutdown()
        raise RayUnavailable(f"Ray started on {node}, not on {LOOPBACK} only (it was "
                             "imported before its loopback setting could be made)")
    return ray, True


def _reachable(address: str) -> None:
    """Refuse a ``HOST:PORT`` nothing listens on at once (Ray would retry for minutes)."""
    host, port = _host_port(address)
    if port is None:
        return  # "auto", "ray://...": Ray finds and reports it
    try:
        socket.create_connection((host, port), timeout=_CONNECT_TIMEOUT_S).close()
    except OSError as err:
        raise RayUnavailable(f"no Ray cluster reachable at {address}: {err}") from None


@dataclass
class _Task:
    case: Case
    started: float
    cancelled: bool = False


def _finished(ray: ModuleType, ref: Any, task: _Task, timeout_s: float) -> Finished:
    wall_s = time.perf_counter() - task.started
    try:
        finished: Finished = ray.get(ref)
        return finished
    except ray.exceptions.RayError as err:
        if task.cancelled:
            return lost(task.case, f"timed out: no result after {timeout_s:g} s, task "
                        "cancelled", wall_s)
        return lost(task.case, f"{type(err).__name__}: {one_line(err)}", wall_s)


def run_ray(selected: Sequence[Case], runs_dir: Path, address: str = LOCAL,
            workers: int | None = None, run_timeout_s: float = RUN_TIMEOUT_S,
            run: RunCase = run_case) -> Generator[Finished, None, None]:
    """Run the cases as Ray tasks (on the cluster at ``address``, or ``"local"``); each run
    as it ends. Connects (or starts Ray) at once, so an unreachable cluster raises here; the
    connection it opens, or the Ray it starts, is closed when the runs are done."""
    ray, started_here = start(address, workers)
    return _stream(ray, started_here, selected, runs_dir, workers, run_timeout_s, run)


def _stream(ray: ModuleType, started_here: bool, selected: Sequence[Case], runs_dir: Path,
            workers: int | None, run_timeout_s: float,
            run: RunCase) -> Generator[Finished, None, None]:
    running: dict[Any, _Task] = {}
    try:
        remote = ray.remote(max_retries=0, num_cpus=1)(run_measured)
        # No more in flight than CPUs: a task queued behind others would seem to hang.
        cpus = int(ray.cluster_resources().get("CPU", 1))
        capacity = max(1, min(workers or cpus, cpus))
        todo = list(reversed(selected))
        while todo or running:
            while todo and len(running) < capacity:
                case = todo.pop()
                running[remote.remote(run, case, runs_dir)] = _Task(case, time.perf_counter())
            deadlines = [t.started + run_timeout_s for t in running.values() if not t.cancelled]
            left = min(deadlines) - time.perf_counter() if deadlines else _CANCELLED_POLL_S
            done, _ = ray.wait(list(running), num_returns=1, timeout=max(0.0, left))
            for ref in done:
                yield _finished(ray, ref, running.pop(ref), run_timeout_s)
            now = time.perf_counter()
            for ref, task in running.items():
                if not task.cancelled and now - task.started >= run_timeout_s:
                    task.cancelled = True
                    ray.cancel(ref, force=True)
    finally:
        for ref in running:
            ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()
