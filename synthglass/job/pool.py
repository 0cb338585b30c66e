"""Render worker processes that are recycled, watched, and never hang the job.

Each worker is a spawned process (Mitsuba is not fork-safe) that sets itself up once (its
`make_worker` object), then renders one task at a time handed to it over its own pipe, and exits
after `tasks_per_worker` tasks so that a long job's memory stays flat; the pool starts its
replacement. The pool hands out tasks itself instead of using
`concurrent.futures.ProcessPoolExecutor(max_tasks_per_child=...)`, which deadlocks when a worker
retires while tasks are queued (CPython issue 115634, 3.11 and 3.12) and does not exist on 3.10.

What the job sees of a worker that is lost is a failure record for the task it held:
- it died (killed, crashed, out of memory): its exit status is known from its process sentinel;
- it stalled: no result for longer than the stall limit (see `StallRule`); the pool kills it.
A task is never lost and never waited for forever. When `max_losses` workers in a row are lost
with no task finished in between, the pool raises `WorkersLost` instead of starting another.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing
import os
import signal
import sys
import time
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Callable, Iterable, Iterator


class WorkersLost(RuntimeError):
    """Every worker the pool started lately died or stalled before finishing a task."""


@dataclass(frozen=True)
class StallRule:
    """A worker is stalled when it has held one task (or its start-up) for longer than
    max(floor_s, factor x the slowest task finished so far); `fixed_s` replaces the rule."""

    floor_s: float = 600.0  # the first task also sizes the render template and compiles kernels
    factor: float = 10.0
    fixed_s: float | None = None

    def limit(self, slowest_s: float) -> float:
        if self.fixed_s is not None:
            return self.fixed_s
        return max(self.floor_s, self.factor * slowest_s)

    def describe(self, slowest_s: float) -> str:
        if self.fixed_s is not None:
            return f"{self.fixed_s:g} s (--stall-timeout)"
        return f"{self.limit(slowest_s):.0f} s (max of {self.floor_s:g} s and {self.factor:g}x the slowest sample)"


def _worker_main(connection, make_worker, worker_args, function, tasks_per_worker: int) -> None:
    """A worker: set up, say ready, then run tasks until told to stop or the quota is reached."""
    # The job decides when workers stop; Ctrl-C in the terminal reaches the job alone.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_the_job()
    state = () if make_worker is None else (make_worker(*worker_args),)
    connection.send(("ready", None))
    for _ in range(tasks_per_worker):
        try:
            task = connection.recv()
        except EOFError:  # the job is gone
            return
        if task is None:
            return
        connection.send(("result", function(*state, *task)))


def _die_with_the_job() -> None:
    """On Linux, have the kernel kill this worker when the job process dies (kill -9 included),
    so a killed job leaves no worker rendering on; elsewhere a worker ends at its next task."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() == 1:  # the job died before the request took effect
        os._exit(1)


class _Worker:
    def __init__(self, context, target_args):
        self.connection, child_end = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child_end, *target_args), daemon=True)
        self.process.start()
        child_end.close()
        self.task = None  # the task it holds
        self.ready = False
        self.done = 0
        self.since = time.monotonic()  # start of its start-up or of its current task

    def hand(self, task) -> None:
        self.connection.send(task)  # OSError when the worker has just died: it keeps no task
        self.task, self.since = task, time.monotonic()

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.connection.close()


class WorkerPool:
    """`run(tasks)` yields `function(*task)` for every task (in completion order), or
    `on_lost(task, reason)` for a task whose worker was lost.

    With `make_worker`, each worker process first makes its own object `make_worker(*worker_args)`
    (what it holds from task to task, e.g. a loaded scene family) and runs `function(that object,
    *task)`. Everything passed here must pickle: workers are spawned.
    """

    def __init__(
        self,
        workers: int,
        function: Callable,
        on_lost: Callable[[tuple, str], object],
        make_worker: Callable | None = None,
        worker_args: tuple = (),
        tasks_per_worker: int = 50,
        stall: StallRule = StallRule(),
        max_losses: int = 3,
    ):
        if workers < 1 or tasks_per_worker < 1:
            raise ValueError("need at least one worker and one task per worker")
        self.size, self.function, self.on_lost = workers, function, on_lost
        self.make_worker, self.worker_args = make_worker, worker_args
        self.tasks_per_worker, self.stall, self.max_losses = tasks_per_worker, stall, max_losses
        self.context = multiprocessing.get_context("spawn")
        self.workers: list[_Worker] = []
        self.slowest_s = 0.0
        self.losses_in_a_row = 0
        self.started = 0  # workers started over the pool's life (tests check recycling with it)

    def __enter__(self) -> "WorkerPool":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def close(self) -> None:
        """Stop idle workers politely and kill busy ones (their partial output is the job's to clean)."""
        for worker in self.workers:
            if worker.task is None and worker.process.is_alive():
                try:
                    worker.connection.send(None)
                except OSError:
                    pass
                worker.process.join(timeout=10)
            worker.kill()
        self.workers = []

    def _start(self) -> None:
        args = (self.make_worker, self.worker_args, self.function, self.tasks_per_worker)
        self.workers.append(_Worker(self.context, args))
        self.started += 1

    def _retire(self, worker: _Worker) -> None:
        worker.process.join(timeout=10)
        worker.kill()
        self.workers.remove(worker)

    def _lose(self, worker: _Worker, reason: str):
        """Forget a dead or stalled worker; returns the failure record of its task, if it held one."""
        task = worker.task
        worker.kill()
        self.workers.remove(worker)
        self.losses_in_a_row += 1
        if self.losses_in_a_row >= self.max_losses:
            self.close()
            doing = "starting up" if task is None else "on a task"
            raise WorkersLost(f"{self.losses_in_a_row} render workers in a row were lost without finishing a "
                              f"sample (last: {reason} {doing})")
        return None if task is None else self.on_lost(task, reason)

    def run(self, tasks: Iterable[tuple]) -> Iterator:
        pending = deque(tasks)
        while pending or any(w.task is not None for w in self.workers):
            busy = sum(1 for w in self.workers if w.task is not None)
            while len(self.workers) < min(self.size, len(pending) + busy):
                self._start()
            for worker in self.workers:
                if worker.ready and worker.task is None and pending:
                    try:
                        worker.hand(pending[0])
                    except OSError:
                        continue  # the next wait sees it exit
                    pending.popleft()
            yield from self._wait_for_news()

    def _wait_for_news(self) -> Iterator:
        limit = self.stall.limit(self.slowest_s)
        # Only a worker that holds a task or is still starting up can stall; an idle one waits for us.
        watched = [w for w in self.workers if w.task is not None or not w.ready]
        timeout = max(0.0, min(w.since for w in watched) + limit - time.monotonic()) if watched else None
        by_handle = {}
        for worker in self.workers:
            by_handle[worker.connection] = worker
            by_handle[worker.process.sentinel] = worker
        handled = []
        for handle in wait(list(by_handle), timeout=timeout):
            worker = by_handle[handle]
            if worker in handled:
                continue
            handled.append(worker)
            try:
                # Read what it sent before looking at whether it exited (it may have done both).
                message = worker.connection.recv() if worker.connection.poll() else None
            except (EOFError, OSError):
                message = None
            if message is None:
                worker.process.join(timeout=1)
                record = self._lose(worker, f"a render worker {_exit_reason(worker.process.exitcode)}")
                if record is not None:
                    yield record
                continue
            kind, value = message
            if kind == "ready":
                worker.ready, worker.since = True, time.monotonic()
                continue
            self.slowest_s = max(self.slowest_s, time.monotonic() - worker.since)
            self.losses_in_a_row = 0
            worker.task, worker.done = None, worker.done + 1
            if worker.done >= self.tasks_per_worker:
                self._retire(worker)  # it exits by itself at its quota
            yield value
        now = time.monotonic()
        for worker in watched:
            if worker not in handled and worker in self.workers and now - worker.since > limit:
                record = self._lose(worker, f"a render worker stalled: no result for {now - worker.since:.0f} s, "
                                            f"over the stall limit of {self.stall.describe(self.slowest_s)}")
                if record is not None:
                    yield record


def worker_pids(job_pid: int) -> list[int]:
    """The pids of a running job's render workers (Linux /proc; its spawned children, not
    multiprocessing's resource tracker): for tests and benchmarks that watch or kill them."""
    try:
        with open(f"/proc/{job_pid}/task/{job_pid}/children") as handle:
            children = handle.read().split()
    except OSError:
        return []
    pids = []
    for child in children:
        try:
            with open(f"/proc/{child}/cmdline", "rb") as handle:
                cmdline = handle.read()
        except OSError:
            continue
        if b"multiprocessing-fork" in cmdline and b"resource_tracker" not in cmdline:
            pids.append(int(child))
    return pids


def _exit_reason(code: int | None) -> str:
    if code is None:
        return "stopped answering"
    if code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with status {code}"
