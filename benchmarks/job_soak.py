"""A render job as a user runs it, past many worker lifetimes: does it finish, and is memory flat?

    python benchmarks/job_soak.py [--n 300 --width 160 --height 128 --spp 16 --scene mix]
                                  [--workers 1] [--markdown FILE]

Runs `synthglass render --n N` through the CLI in a child process with the default worker
setting (one worker, replaced every 50 samples) into a fresh run folder, and samples every
0.5 s the resident memory (VmRSS) of the job process and of each of its render workers (its
spawned children, not multiprocessing's resource tracker). Reports whether the job finished,
its wall time, the number of worker processes that rendered samples (from the manifest), the
job's peak RSS, and per worker lifetime its peak RSS, so growth across lifetimes shows.
The machine's load average is printed: other processes share the cores.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from synthglass.job.pool import worker_pids


def rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=300)
    parser.add_argument("--width", type=int, default=160)
    parser.add_argument("--height", type=int, default=128)
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--scene", default="mix")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--markdown", type=Path, default=None)
    args = parser.parse_args()

    out = Path(tempfile.mkdtemp(prefix="job-soak-")) / "run"
    command = [sys.executable, "-m", "synthglass", "render", "--n", str(args.n), "--scene", args.scene,
               "--width", str(args.width), "--height", str(args.height), "--spp", str(args.spp),
               "--workers", str(args.workers), "--no-progress", "--out", str(out)]
    start = time.time()
    job = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    job_peak, worker_peak = 0.0, {}
    while job.poll() is None:
        job_peak = max(job_peak, rss_mb(job.pid) or 0.0)
        for pid in worker_pids(job.pid):
            worker_peak[pid] = max(worker_peak.get(pid, 0.0), rss_mb(pid) or 0.0)
        time.sleep(0.5)
    stdout, stderr = job.communicate()
    wall = time.time() - start
    manifest = out / "manifest-0-of-1.jsonl"
    records = [json.loads(line) for line in manifest.read_text().splitlines()] if manifest.is_file() else []
    order = []
    for record in records:
        if record["pid"] not in order:
            order.append(record["pid"])
    counts = {pid: sum(1 for r in records if r["pid"] == pid) for pid in order}
    lines = [
        f"command: {' '.join(['synthglass', *command[3:-1]])} <tmp>",
        f"date: {datetime.date.today()}, machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"load average at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}",
        "",
        f"exit status {job.returncode}; {len(records)} of {args.n} samples in {wall:.0f} s wall "
        f"({wall / max(1, len(records)):.2f} s per sample); job process peak RSS {job_peak:.0f} MiB",
        f"last line: {stdout.strip().splitlines()[-1] if stdout.strip() else stderr.strip()[-300:]}",
        "",
        "| worker lifetime | samples | peak RSS MiB |",
        "| --- | --- | --- |",
    ]
    lines += [f"| {k + 1} | {counts[pid]} | {worker_peak.get(pid, float('nan')):.0f} |" for k, pid in enumerate(order)]
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        args.markdown.write_text(text + "\n")
    return 0 if job.returncode == 0 and len(records) == args.n else 1


if __name__ == "__main__":
    sys.exit(main())
