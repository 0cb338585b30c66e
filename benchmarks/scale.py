"""Throughput of the render job per worker count, a GPU row where CUDA works, and a memory soak.

    python benchmarks/scale.py [--n 8 --width 320 --height 256 --spp 16] [--workers 1,2]
                               [--soak 300 [--soak-width 160 --soak-height 128 --soak-spp 4]]
                               [--flush-kernel-cache] [--no-throughput] [--markdown FILE]

Throughput: `synthglass render` in a child process per worker count (default 1 and 2, and as many
workers as cores when there are more than 2), each into a new run folder and with an empty Dr.Jit
kernel cache (every sample of a real run is a new scene whose kernels compile; a cache filled by
an earlier row would flatter later rows). Reports the job's own samples/s (it excludes process
start-up), the whole command's wall time and CPU utilisation (user + system seconds of the command
and its worker processes over wall seconds times cores). A `cuda_ad_rgb` row is added when a CUDA
driver is present and the variant works; otherwise the table says that no GPU was available.

Soak (`--soak N`): N samples in one fresh process through the job's own
`RenderWorker.render_sample` (one worker renders in-process, as `synthglass render --workers 1`
does), reporting resident memory (VmRSS) at start, after a warm-up and at the end, its growth per
100 samples after the warm-up, and the Dr.Jit kernels launched per sample that were not in the
in-memory cache (loaded from the disk cache or compiled) and compiled from scratch, with the
compile seconds. `--flush-kernel-cache` empties Dr.Jit's in-memory kernel cache after every
sample (to measure what that changes).
The machine's load average is printed: other processes share the cores.
"""

from __future__ import annotations

import argparse
import ctypes.util
import datetime
import glob
import json
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def resident_mb() -> float:
    """This process's resident set size in MiB (VmRSS; the peak where /proc is missing)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0


def load_average() -> str:
    one, five, fifteen = os.getloadavg()
    return f"{one:.2f} / {five:.2f} / {fifteen:.2f}"


def fresh_kernel_cache_env(root: Path) -> dict:
    """Environment of a child whose Dr.Jit kernel cache (DRJIT_CACHE_DIR) is a new, empty folder."""
    env = dict(os.environ)
    cache = root / "drjit-cache"
    cache.mkdir(parents=True, exist_ok=True)
    env["DRJIT_CACHE_DIR"] = str(cache)
    return env


def children_cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


# ----------------------------------------------------------------------------- throughput


def render_row(args, workers: int, variant: str | None, root: Path) -> dict:
    """One `synthglass render` in a child process; its rate, wall time and CPU utilisation."""
    out = root / f"run-{variant or 'auto'}-{workers}"
    command = [
        sys.executable, "-m", "synthglass", "render", "--n", str(args.n), "--out", str(out),
        "--scene", args.scene, "--width", str(args.width), "--height", str(args.height),
        "--spp", str(args.spp), "--workers", str(workers), "--seed", str(args.seed), "--no-progress",
    ] + (["--variant", variant] if variant else []) + (["--denoise"] if args.denoise else [])
    load = load_average()
    cpu_before = children_cpu_seconds()
    start = time.perf_counter()
    completed = subprocess.run(command, capture_output=True, text=True, cwd=REPO,
                               env=fresh_kernel_cache_env(root / f"cache-{variant or 'auto'}-{workers}"))
    wall = time.perf_counter() - start
    cpu = children_cpu_seconds() - cpu_before
    if completed.returncode != 0:
        raise SystemExit(f"render failed ({completed.returncode}): {completed.stderr.strip()[-400:]}")
    pattern = r"rendered (\d+) samples in ([\d.]+) s \(([\d.]+) samples/s[^)]*\).*\[(\w+),"
    match = re.search(pattern, completed.stdout)
    if match is None:
        raise SystemExit(f"unexpected output of synthglass render: {completed.stdout!r}")
    cores = os.cpu_count() or 1
    shutil.rmtree(out, ignore_errors=True)
    return {
        "workers": workers, "variant": match.group(4), "samples": int(match.group(1)),
        # The job prints its rate to 2 decimals; recompute it from the sample count and seconds.
        "job_s": float(match.group(2)), "rate": int(match.group(1)) / float(match.group(2)), "wall_s": wall,
        "cpu_s": cpu, "utilisation": 100.0 * cpu / (wall * cores), "load": load,
    }


def cuda_status() -> tuple[bool, str]:
    """(whether cuda_ad_rgb renders here, why not)."""
    from synthglass.render.variant import probe_variant

    patterns = ("/usr/lib/*-linux-gnu/libcuda.so*", "/usr/lib64/libcuda.so*", "/usr/lib/wsl/lib/libcuda.so*")
    driver = ctypes.util.find_library("cuda") or any(glob.glob(pattern) for pattern in patterns)
    if not driver:
        return False, "no CUDA driver (libcuda) on this machine"
    probe = probe_variant("cuda_ad_rgb")
    if probe.ok:
        return True, ""
    return False, f"a CUDA driver is present but cuda_ad_rgb failed: {probe.reason}"


def throughput(args, lines: list[str]) -> None:
    cores = os.cpu_count() or 1
    counts = [int(c) for c in args.workers.split(",")] if args.workers else sorted({1, 2, cores})
    root = Path(tempfile.mkdtemp(prefix="synthglass-scale-"))
    try:
        rows = [render_row(args, workers, None, root) for workers in counts]
        gpu, why_not = cuda_status()
        if gpu:
            rows.append(render_row(args, 1, "cuda_ad_rgb", root))
    finally:
        shutil.rmtree(root, ignore_errors=True)
    base = rows[0]["rate"]
    lines += [
        f"### Throughput: {args.n} samples of `{args.scene}`, {args.width}x{args.height}, {args.spp} spp"
        + (", --denoise" if args.denoise else ""),
        "",
        "| variant | workers | samples/s (job) | speed-up | job s | command wall s | CPU s | CPU utilisation"
        " | load avg at start (1/5/15 min) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['variant']} | {row['workers']} | {row['rate']:.3f} | {row['rate'] / base:.2f}x | "
            f"{row['job_s']:.1f} | {row['wall_s']:.1f} | {row['cpu_s']:.1f} | {row['utilisation']:.0f}% "
            f"of {cores} cores | {row['load']} |")
    gpu_line = "the cuda_ad_rgb row above." if gpu else f"none available ({why_not}); no GPU row."
    lines += ["", f"GPU: {gpu_line}", ""]


# ----------------------------------------------------------------------------- soak


def soak_child(args) -> dict:
    """The soak itself, run in a fresh process (see main): returns its measurements."""
    import drjit as dr

    from synthglass import resources
    from synthglass.job.worker import RenderSettings, RenderWorker

    scene_file = resources.scene_file(args.scene)
    worker = RenderWorker(str(scene_file), args.variant, None)
    settings = RenderSettings(width=args.soak_width, height=args.soak_height, spp=args.soak_spp,
                              denoise=args.denoise)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history_clear()
    out = Path(tempfile.mkdtemp(prefix="synthglass-soak-"))
    records, start_mb = [], resident_mb()
    start = time.perf_counter()
    try:
        for index in range(args.soak):
            began = time.perf_counter()
            worker.render_sample(str(out), index, args.seed, settings, "soak")
            seconds = time.perf_counter() - began
            kernels = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
            if args.flush_kernel_cache:
                dr.flush_kernel_cache()
            shutil.rmtree(out / f"{index:06d}")
            records.append({
                "seconds": seconds,
                "rss_mb": resident_mb(),
                "launched": len(kernels),
                "not_in_memory": sum(not k["cache_hit"] for k in kernels),
                "compiled": sum(not k["cache_hit"] and not k["cache_disk"] for k in kernels),
                "compile_s": sum(k.get("backend_time", 0.0) for k in kernels if not k["cache_hit"]) / 1000.0,
            })
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return {"variant": worker.variant, "start_mb": start_mb, "records": records,
            "elapsed_s": time.perf_counter() - start}


def soak(args, lines: list[str]) -> None:
    root = Path(tempfile.mkdtemp(prefix="synthglass-soak-cache-"))
    command = [sys.executable, str(Path(__file__).resolve()), "--soak-child", *sys.argv[1:]]
    load = load_average()
    try:
        completed = subprocess.run(command, capture_output=True, text=True, cwd=REPO,
                                   env=fresh_kernel_cache_env(root))
    finally:
        shutil.rmtree(root, ignore_errors=True)
    if completed.returncode != 0:
        raise SystemExit(f"soak failed ({completed.returncode}): {completed.stderr.strip()[-600:]}")
    result = json.loads(completed.stdout.strip().splitlines()[-1])
    records = result["records"]
    warm = min(args.warmup, len(records) - 1)
    steady = records[warm:]
    rss = np.array([r["rss_mb"] for r in steady])
    per_100 = 100.0 * np.polyfit(np.arange(len(rss)), rss, 1)[0] if len(rss) > 1 else 0.0

    def mean(key, chosen):
        return float(np.mean([r[key] for r in chosen]))

    lines += [
        f"### Soak: {len(records)} samples of `{args.scene}` in one process, "
        f"{args.soak_width}x{args.soak_height}, {args.soak_spp} spp, {result['variant']}"
        + (", --denoise" if args.denoise else "")
        + (", Dr.Jit in-memory kernel cache flushed after every sample" if args.flush_kernel_cache else ""),
        "",
        f"Load average at start (1/5/15 min): {load}; warm-up: the first {warm} samples; "
        f"{len(records) / result['elapsed_s']:.2f} samples/s overall.",
        "",
        "| resident MiB at start | after warm-up | at end | growth after warm-up per 100 samples |",
        "|---|---|---|---|",
        f"| {result['start_mb']:.0f} | {records[warm - 1]['rss_mb'] if warm else result['start_mb']:.0f} | "
        f"{records[-1]['rss_mb']:.0f} | {per_100:+.1f} MiB |",
        "",
        "| samples | s/sample | kernels launched | not in memory cache | compiled from scratch | compile s |",
        "|---|---|---|---|---|---|",
        f"| first 1 | {records[0]['seconds']:.2f} | {records[0]['launched']} | "
        f"{records[0]['not_in_memory']} | {records[0]['compiled']} | {records[0]['compile_s']:.2f} |",
        f"| after warm-up, mean of {len(steady)} | {mean('seconds', steady):.2f} | "
        f"{mean('launched', steady):.1f} | {mean('not_in_memory', steady):.2f} | "
        f"{mean('compiled', steady):.2f} | {mean('compile_s', steady):.2f} |",
        "",
    ]


# ----------------------------------------------------------------------------- main


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", default="default", help="scene family (default: default)")
    parser.add_argument("--n", type=int, default=8, help="samples per throughput row (default 8)")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=256)
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", default=None,
                        help="comma-separated worker counts (default: 1, 2 and the number of cores)")
    parser.add_argument("--denoise", action="store_true", help="render with --denoise")
    parser.add_argument("--no-throughput", action="store_true", help="only the soak")
    parser.add_argument("--soak", type=int, default=0, help="samples in the soak (default 0: none; e.g. 300)")
    parser.add_argument("--soak-width", type=int, default=160)
    parser.add_argument("--soak-height", type=int, default=128)
    parser.add_argument("--soak-spp", type=int, default=4)
    parser.add_argument("--warmup", type=int, default=10, help="soak samples counted as warm-up (default 10)")
    parser.add_argument("--variant", default=None, help="Mitsuba variant of the soak (default auto)")
    parser.add_argument("--flush-kernel-cache", action="store_true",
                        help="soak: empty Dr.Jit's in-memory kernel cache after every sample")
    parser.add_argument("--markdown", type=Path, default=None, help="also write the report to this file")
    parser.add_argument("--soak-child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.soak_child:
        print(json.dumps(soak_child(args)))
        return 0
    lines = [
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
        f"python {platform.python_version()}, {platform.system()} {platform.release()}; "
        f"date {datetime.datetime.now().isoformat(timespec='minutes')}",
        f"command: python benchmarks/scale.py {' '.join(sys.argv[1:])}",
        f"load average at start (1/5/15 min): {load_average()} (other processes share these cores)",
        "",
    ]
    if not args.no_throughput:
        throughput(args, lines)
    if args.soak > 0:
        soak(args, lines)
    text = "\n".join(lines)
    print(text)
    if args.markdown is not None:
        args.markdown.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
