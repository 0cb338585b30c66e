"""The render job across worker lifetimes, through the real CLI: recycling, resume, lost workers.

`--samples-per-worker 2` makes a worker's lifetime two samples, so a 7-sample run crosses the
recycling boundary three times; every run must give the bytes of the in-process reference run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from synthglass.job.pool import worker_pids

TINY = ["--scene", "default", "--seed", "3", "--width", "32", "--height", "24", "--spp", "1", "--no-progress"]
FILES = ["rgb.png", "instances.png", "depth.exr", "centerness.exr", "planes.json", "camera.json", "meta.json"]
N = 7


def command(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "synthglass", "render", "--n", str(N), "--out", str(out), *TINY, *extra]


def run(out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(command(out, *extra), capture_output=True, text=True, timeout=600)


def sample_bytes(out: Path) -> dict[str, bytes]:
    return {f"{i:06d}/{name}": (out / f"{i:06d}" / name).read_bytes() for i in range(N) for name in FILES}


def manifest_pids(out: Path) -> list[int]:
    return [json.loads(line)["pid"] for line in (out / "manifest-0-of-1.jsonl").read_text().splitlines()]


def alive(pid: int) -> bool:
    """A process that runs (a zombie waiting for its parent to reap it does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, bytes]:
    out = tmp_path_factory.mktemp("job") / "in-process"
    result = run(out)  # 7 samples, one worker: rendered in the job's own process
    assert result.returncode == 0, result.stderr
    assert set(manifest_pids(out)) == {int(json.loads((out / "manifest-0-of-1.jsonl").read_text()
                                                      .splitlines()[0])["pid"])}
    return sample_bytes(out)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_runs_of_several_worker_lifetimes_finish_with_the_same_bytes(reference, tmp_path, workers):
    out = tmp_path / f"workers-{workers}"
    result = run(out, "--workers", workers, "--samples-per-worker", "2")
    assert result.returncode == 0, result.stderr
    assert f"rendered {N} samples" in result.stdout
    pids = manifest_pids(out)
    assert len(set(pids)) >= 4 and max(pids.count(p) for p in pids) <= 2  # recycled at the quota
    assert sample_bytes(out) == reference
    assert not list(out.glob(".tmp-*"))


def test_a_job_killed_in_the_second_worker_lifetime_resumes(reference, tmp_path):
    out = tmp_path / "killed"
    job = subprocess.Popen(command(out, "--samples-per-worker", "2"), start_new_session=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and job.poll() is None and len(list(out.glob("0*"))) < 3:
        time.sleep(0.05)
    assert job.poll() is None, "the job ended before it could be killed"
    workers = worker_pids(job.pid)
    job.send_signal(signal.SIGKILL)  # the job alone: its workers must not render on
    job.wait()
    deadline = time.time() + 30
    while time.time() < deadline and any(alive(pid) for pid in workers):
        time.sleep(0.05)
    assert workers and not any(alive(pid) for pid in workers)
    done = len(list(out.glob("0*")))
    assert 3 <= done < N
    result = run(out, "--samples-per-worker", "2")
    assert result.returncode == 0, result.stderr
    assert "resuming" in result.stderr and f"rendered {N - done} samples" in result.stdout
    assert sample_bytes(out) == reference


def test_a_worker_killed_mid_run_costs_one_attempt_not_the_run(reference, tmp_path):
    out = tmp_path / "worker-killed"
    job = subprocess.Popen(command(out, "--samples-per-worker", "4"), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    failures = out / "failures-0-of-1.jsonl"
    killed, finished_when_killed = [], 0
    deadline = time.time() + 300
    # A worker killed while it renders costs one failed attempt, retried. Killed in the moment
    # between two samples, it holds nothing to retry: then kill the next worker once it is busy,
    # until a sample was retried.
    while not failures.is_file() and time.time() < deadline and job.poll() is None:
        finished = len(list(out.glob("0*")))
        if finished > finished_when_killed:  # a worker is past its start-up and busy with a sample
            busy = worker_pids(job.pid)
            for pid in busy:
                os.kill(pid, signal.SIGKILL)
            killed += busy
            if busy:
                finished_when_killed = finished
        time.sleep(0.02)
    stdout, stderr = job.communicate(timeout=600)
    assert killed
    assert job.returncode == 0, stderr
    records = [json.loads(line) for line in failures.read_text().splitlines()]
    assert records and all("killed by SIGKILL" in r["error"] and r["attempt"] == 1 for r in records)
    assert "killed by SIGKILL" in stdout + stderr and "attempt 1" in stdout + stderr
    assert sample_bytes(out) == reference


def test_workers_that_stop_making_progress_end_the_job_with_one_line(reference, tmp_path):
    out = tmp_path / "stalled"
    job = subprocess.Popen(command(out, "--samples-per-worker", "2", "--stall-timeout", "3"),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stopped = set()
    deadline = time.time() + 300
    while time.time() < deadline and job.poll() is None:
        for pid in worker_pids(job.pid):  # every worker freezes: no result ever comes
            if pid not in stopped:
                os.kill(pid, signal.SIGSTOP)
                stopped.add(pid)
        time.sleep(0.02)
    stdout, stderr = job.communicate(timeout=60)
    assert job.returncode == 1
    lines = [line for line in stderr.splitlines() if "stopped" in line]
    assert len(lines) == 1 and "render workers in a row were lost" in lines[0]
    assert "stalled" in lines[0] and "rerun the same command to resume" in lines[0]
    assert len(stopped) == 3
    assert not any(alive(pid) for pid in stopped)  # nothing is left behind
    result = run(out, "--samples-per-worker", "2")
    assert result.returncode == 0, result.stderr
    assert sample_bytes(out) == reference
