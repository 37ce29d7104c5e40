"""Runs the sweep's cases in worker processes; a run whose worker dies or hangs becomes a
failed row and the sweep goes on.

Each worker is a one-process :class:`concurrent.futures.ProcessPoolExecutor` forked from a
forkserver that has already imported the sweep, so a new worker costs a fork, not the
imports. A worker runs one case at a time: when it dies (a segfault, ``os._exit``) its
broken pool names the case it was running, and a run that outlasts the timeout has its
worker killed. Either way that case gets a failed row saying why, a fresh worker takes the
place, and the other runs are not disturbed. A worker is also replaced after
``runs_per_worker`` runs, so that nothing a run leaves allocated piles up over a long sweep
(done here rather than with the pool's ``max_tasks_per_child``, which can stop scheduling
on Python 3.11 to 3.13: CPython issue gh-115634).
"""

from __future__ import annotations

import faulthandler
import multiprocessing
import os
import signal
import time
from collections import deque
from collections.abc import Generator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing.context import BaseContext
from pathlib import Path

from experiments.sweep import Case, Finished, RunCase, lost, run_case, run_measured
from rh8d.cli_args import one_line

#: Wall-time limit of one run by default, s (a run takes seconds).
RUN_TIMEOUT_S = 300.0
#: Runs a worker process does before a fresh one takes its place.
RUNS_PER_WORKER = 25
#: What the forkserver imports once, before it forks any worker.
PRELOAD = ["experiments.sweep"]
#: How often to look again while only killed workers' runs are left, s.
_KILLED_POLL_S = 1.0


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity), the default worker count."""
    return len(os.sched_getaffinity(0))


def _context() -> BaseContext:
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(PRELOAD)
    return context


def _start_worker() -> None:
    """In each worker: Ctrl-C is the sweep's to handle (it stops the workers), and a crash
    prints the Python stack on stderr."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    faulthandler.enable()


class _Worker:
    """One worker process and how many runs it has done."""

    def __init__(self, context: BaseContext) -> None:
        self.executor = ProcessPoolExecutor(1, mp_context=context, initializer=_start_worker)
        self.runs = 0

    def kill(self) -> None:
        """Kill its process at once (a hung run; the pool then reports itself broken)."""
        # The pool has no public way to stop its workers before Python 3.14's kill_workers().
        for process in list((self.executor._processes or {}).values()):
            process.kill()

    def exit_codes(self) -> list[int]:
        """The exit codes of its dead processes (a broken pool keeps them)."""
        codes: list[int] = []
        for process in list((self.executor._processes or {}).values()):
            process.join(1.0)
            if process.exitcode is not None:
                codes.append(process.exitcode)
        return codes

    def close(self) -> None:
        self.executor.shutdown(wait=True, cancel_futures=True)


@dataclass
class _Run:
    case: Case
    worker: _Worker
    started: float
    killed: bool = False


def _died(worker: _Worker) -> str:
    codes = worker.exit_codes()
    if not codes:
        return "the worker process died"
    code = codes[0]
    if code >= 0:
        return f"the worker process exited with status {code}"
    try:
        name = f" ({signal.Signals(-code).name})"
    except ValueError:
        name = ""
    return f"the worker process died of signal {-code}{name}"


def _finished(future: Future[Finished], run: _Run, timeout_s: float) -> Finished:
    wall_s = time.perf_counter() - run.started
    try:
        return future.result()
    except BrokenProcessPool:
        if run.killed:
            return lost(run.case, f"timed out: no result after {timeout_s:g} s, worker killed",
                        wall_s)
        return lost(run.case, _died(run.worker), wall_s)
    except Exception as err:  # e.g. the run's result could not be sent back
        return lost(run.case, f"{type(err).__name__}: {one_line(err)}", wall_s)


def run_pool(selected: Sequence[Case], runs_dir: Path, workers: int | None = None,
             run_timeout_s: float = RUN_TIMEOUT_S, run: RunCase = run_case,
             runs_per_worker: int = RUNS_PER_WORKER) -> Generator[Finished, None, None]:
    """Run the cases on ``workers`` processes (default: the usable cores); each run as it
    ends. ``run`` must be importable by name (a worker unpickles it)."""
    capacity = max(1, min(workers or usable_cores(), len(selected)))
    context = _context()
    todo = deque(selected)
    idle: list[_Worker] = []
    running: dict[Future[Finished], _Run] = {}
    try:
        while todo or running:
            while todo and len(running) < capacity:
                worker = idle.pop() if idle else _Worker(context)
                case = todo.popleft()
                future = worker.executor.submit(run_measured, run, case, runs_dir)
                worker.runs += 1
                running[future] = _Run(case, worker, time.perf_counter())
            deadlines = [r.started + run_timeout_s for r in running.values() if not r.killed]
            # Killed workers' runs end as soon as their pools notice; nothing else to time.
            left = min(deadlines) - time.perf_counter() if deadlines else _KILLED_POLL_S
            done, _ = wait(list(running), timeout=max(0.0, left), return_when=FIRST_COMPLETED)
            for future in done:
                entry = running.pop(future)
                yield _finished(future, entry, run_timeout_s)
                worker = entry.worker
                if entry.killed or future.exception() is not None \
                        or worker.runs >= runs_per_worker:
                    worker.close()
                else:
                    idle.append(worker)
            now = time.perf_counter()
            for entry in running.values():
                if not entry.killed and now - entry.started >= run_timeout_s:
                    entry.killed = True
                    entry.worker.kill()
    finally:
        for entry in running.values():
            entry.worker.kill()
        for worker in [*idle, *(entry.worker for entry in running.values())]:
            worker.close()
