"""Scale-out of the render job: shards, worker processes, the Ray backend, failures, locks, disk full."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from synthglass.cli import main

TINY = ["--width", "48", "--height", "32", "--spp", "2", "--no-progress", "--seed", "3"]
LABEL_FILES = ["instances.png", "depth.exr", "centerness.exr", "planes.json", "camera.json", "meta.json"]


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "synthglass", *args], capture_output=True, text=True, timeout=600)


def sample_folders(run: Path) -> list[str]:
    return sorted(p.name for p in run.iterdir() if p.is_dir() and p.name.isdigit())


def label_bytes(run: Path) -> dict[str, bytes]:
    return {f"{folder}/{name}": (run / folder / name).read_bytes()
            for folder in sample_folders(run) for name in LABEL_FILES}


@pytest.fixture(scope="module")
def whole_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("scale") / "whole"
    assert main(["render", "--n", "4", "--out", str(out), *TINY]) == 0
    return out


def test_shards_together_equal_the_whole_run(whole_run, tmp_path):
    out = tmp_path / "sharded"
    for shard in ("1/3", "0/3", "2/3"):
        assert main(["render", "--n", "4", "--out", str(out), "--shard", shard, *TINY]) == 0
    assert label_bytes(out) == label_bytes(whole_run)
    assert sorted(p.name for p in out.glob("manifest-*.jsonl")) == [
        "manifest-0-of-3.jsonl", "manifest-1-of-3.jsonl", "manifest-2-of-3.jsonl"]
    # Shard 0 of 3 rendered exactly indices 0 and 3.
    lines = (out / "manifest-0-of-3.jsonl").read_text().splitlines()
    assert sorted(__import__("json").loads(line)["index"] for line in lines) == [0, 3]


def test_two_worker_processes_give_the_same_labels(whole_run, tmp_path):
    out = tmp_path / "workers"
    result = run_cli("render", "--n", "4", "--out", str(out), "--workers", "2", *TINY)
    assert result.returncode == 0, result.stderr
    assert label_bytes(out) == label_bytes(whole_run)


def test_ray_backend_gives_the_same_labels(whole_run, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    result = run_cli("render", "--n", "4", "--out", str(out), "--backend", "ray", *TINY)
    assert result.returncode == 0, result.stderr
    assert label_bytes(out) == label_bytes(whole_run)


def test_a_failing_sample_is_recorded_retried_and_reported(whole_run, tmp_path, capsys):
    out = tmp_path / "failing"
    shutil.copytree(whole_run, out)
    shutil.rmtree(out / "000002")
    # A file where this process wants its temporary folder for sample 2: writing it raises.
    blocker = out / f".tmp-000002-{socket.gethostname()}-{os.getpid()}"
    blocker.write_text("not a folder")
    status = main(["render", "--n", "4", "--out", str(out), *TINY])
    captured = capsys.readouterr()
    assert status == 1
    assert "1 failed" in captured.out
    failures = [__import__("json").loads(line) for line in (out / "failures-0-of-1.jsonl").read_text().splitlines()]
    assert [(f["index"], f["attempt"]) for f in failures] == [(2, 1), (2, 2)]
    assert all(f["error"] for f in failures)
    assert not (out / "000002").exists()
    # Once the cause is gone the same command finishes the run.
    blocker.unlink()
    assert main(["render", "--n", "4", "--out", str(out), *TINY]) == 0
    assert label_bytes(out) == label_bytes(whole_run)


def test_the_same_job_twice_is_refused_while_shards_run_side_by_side(tmp_path, capsys):
    import fcntl

    out = tmp_path / "locked"
    out.mkdir()
    # A running unsharded job holds the run lock; a second one is refused and leaves no trace.
    with open(out / ".lock", "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        result = run_cli("render", "--n", "2", "--out", str(out), *TINY)
        assert result.returncode == 2
        assert "another job" in result.stderr and len(result.stderr.strip().splitlines()) == 1
        assert sample_folders(out) == []
    # A running shard 0/2 blocks another 0/2 but not 1/2.
    with open(out / ".lock", "a") as run_lock, open(out / ".lock-0-of-2", "a") as shard_lock:
        fcntl.flock(run_lock, fcntl.LOCK_SH)
        fcntl.flock(shard_lock, fcntl.LOCK_EX)
        assert run_cli("render", "--n", "2", "--out", str(out), "--shard", "0/2", *TINY).returncode == 2
        assert run_cli("render", "--n", "2", "--out", str(out), "--shard", "1/2", *TINY).returncode == 0
    assert sample_folders(out) == ["000001"]


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("mount") is None, reason="needs root to mount a tmpfs")
def test_disk_full_is_a_clear_error_and_leaves_no_partial_sample(tmp_path):
    mount_point = tmp_path / "small"
    mount_point.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=96k", "tmpfs", str(mount_point)]).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        out = mount_point / "run"
        result = run_cli("render", "--n", "50", "--out", str(out), "--width", "128", "--height", "96",
                         "--spp", "1", "--no-progress")
        assert result.returncode == 2, result.stderr
        assert "no space left" in result.stderr and "Traceback" not in result.stderr
        assert not list(out.glob(".tmp-*"))
        for folder in sample_folders(out):  # what exists is complete
            assert all((out / folder / name).is_file() for name in LABEL_FILES)
    finally:
        subprocess.run(["umount", str(mount_point)])
