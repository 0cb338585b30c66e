"""The recycling worker pool on its own, with trivial tasks: quotas, deaths, stalls, no hangs."""

from __future__ import annotations

import os
import time

import pytest

from synthglass.job.pool import StallRule, WorkerPool, WorkersLost


def whoami(value: int) -> tuple[int, int]:
    return value, os.getpid()


def die_on_three(value: int) -> tuple[int, int]:
    if value == 3:
        os._exit(7)
    return value, os.getpid()


def hang_on_two(value: int) -> tuple[int, int]:
    if value == 2:
        time.sleep(3600)
    return value, os.getpid()


def always_die(value: int) -> None:
    os._exit(1)


def lost(task: tuple, reason: str) -> tuple[int, str]:
    return task[0], reason


class Tally:
    """A worker's own object: made once per worker process, kept from task to task."""

    def __init__(self, start: int):
        self.count = start

    def add(self, value: int) -> tuple[int, int, int]:
        self.count += 1
        return value, self.count, os.getpid()


@pytest.mark.parametrize("workers", [1, 2])
def test_every_task_runs_once_across_several_worker_lifetimes(workers):
    with WorkerPool(workers, whoami, lost, tasks_per_worker=3) as pool:
        results = list(pool.run([(i,) for i in range(10)]))
        assert sorted(value for value, _ in results) == list(range(10))
        by_pid = {}
        for _, pid in results:
            by_pid[pid] = by_pid.get(pid, 0) + 1
        assert max(by_pid.values()) <= 3  # no worker outlives its quota
        assert len(by_pid) >= 4 and pool.started == len(by_pid)
        # The pool goes on after a batch: a second batch (the job's retry pass) runs too.
        assert sorted(value for value, _ in pool.run([(20,), (21,)])) == [20, 21]


def test_each_worker_makes_its_object_once_and_keeps_it_across_its_tasks():
    with WorkerPool(1, Tally.add, lost, make_worker=Tally, worker_args=(10,), tasks_per_worker=3) as pool:
        results = list(pool.run([(i,) for i in range(5)]))
    assert sorted(value for value, _, _ in results) == list(range(5))
    by_pid: dict[int, list[int]] = {}
    for _, count, pid in results:
        by_pid.setdefault(pid, []).append(count)
    # A new worker process (after the quota of 3) starts from a new object.
    assert sorted(sorted(counts) for counts in by_pid.values()) == [[11, 12], [11, 12, 13]]


def test_a_worker_that_dies_costs_its_task_one_failure_record():
    with WorkerPool(2, die_on_three, lost, tasks_per_worker=4) as pool:
        results = list(pool.run([(i,) for i in range(8)]))
    failures = [r for r in results if isinstance(r[1], str)]
    assert failures == [(3, "a render worker exited with status 7")]
    assert sorted(value for value, _ in results) == list(range(8))


def test_a_stalled_worker_is_stopped_and_its_task_reported():
    start = time.monotonic()
    with WorkerPool(1, hang_on_two, lost, tasks_per_worker=10, stall=StallRule(fixed_s=8.0)) as pool:
        results = list(pool.run([(i,) for i in range(5)]))
    assert time.monotonic() - start < 60
    failures = [r for r in results if isinstance(r[1], str)]
    assert len(failures) == 1 and failures[0][0] == 2 and "stalled" in failures[0][1]
    assert sorted(value for value, _ in results) == list(range(5))


def test_workers_that_all_die_end_the_run_instead_of_hanging():
    start = time.monotonic()
    with pytest.raises(WorkersLost, match="3 render workers in a row"):
        with WorkerPool(2, always_die, lost, tasks_per_worker=5, max_losses=3) as pool:
            list(pool.run([(i,) for i in range(20)]))
    assert time.monotonic() - start < 60


def test_the_stall_rule_grows_with_the_slowest_sample():
    rule = StallRule(floor_s=600, factor=10)
    assert rule.limit(0) == 600 and rule.limit(100) == 1000
    assert StallRule(fixed_s=5).limit(1000) == 5
