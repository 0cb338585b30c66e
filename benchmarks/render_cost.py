"""Core-seconds per sample of a whole render job, against a plain Mitsuba room on the same cores.

    python benchmarks/render_cost.py [--n 8] [--width 630 --height 504] [--spp 16] [--scene mix]
                                     [--workers 1] [--samples-per-worker M] [--before DIR]
                                     [--plain-renders 3] [--no-plain]

The job: `synthglass render --n N` into an empty folder, in a child process; its core-seconds are
the user and system CPU time of the job and every worker it started (start-up, template, worker
restarts, guides, denoising, labels and writing all count), divided by N. `--before DIR` also runs
the job of another checkout of the project (its folder goes first on PYTHONPATH), in the same run,
so that before and after see the same machine.

The plain room (the reference of "what Mitsuba itself needs"): six textured walls, three
`thindielectric` panes, one area light, `volpath` with max_depth 8, the job's size and spp, in a
child process: core-seconds per render after a first one that compiles, and Msamples/s.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PLAIN_ROOM = r'''
import sys, time, resource
import numpy as np
import mitsuba as mi
mi.set_variant("llvm_ad_rgb")
width, height, spp, renders = (int(v) for v in sys.argv[1:5])
texture = np.random.default_rng(0).random((128, 128, 3)).astype(np.float32) * 0.6 + 0.2
def wall(to_world):
    return {"type": "rectangle", "to_world": to_world,
            "bsdf": {"type": "twosided", "material": {"type": "diffuse", "reflectance": {
                "type": "bitmap", "bitmap": mi.Bitmap(texture), "raw": True, "wrap_mode": "repeat"}}}}
T = mi.ScalarTransform4f
scene = {"type": "scene",
    "integrator": {"type": "volpath", "max_depth": 8},
    "sensor": {"type": "perspective", "fov": 80, "to_world": T().look_at(origin=[0, 0, 2.5], target=[0, 0, 0], up=[0, 1, 0]),
               "film": {"type": "hdrfilm", "width": width, "height": height, "rfilter": {"type": "box"}},
               "sampler": {"type": "independent", "sample_count": spp}},
    "floor": wall(T().translate([0, -1.5, 0]).rotate([1, 0, 0], -90).scale(3)),
    "ceiling": wall(T().translate([0, 1.5, 0]).rotate([1, 0, 0], 90).scale(3)),
    "back": wall(T().translate([0, 0, -3]).scale(3)),
    "front": wall(T().translate([0, 0, 3]).rotate([0, 1, 0], 180).scale(3)),
    "left": wall(T().translate([-3, 0, 0]).rotate([0, 1, 0], 90).scale(3)),
    "right": wall(T().translate([3, 0, 0]).rotate([0, 1, 0], -90).scale(3)),
    "light": {"type": "rectangle", "to_world": T().translate([0, 1.49, 0]).rotate([1, 0, 0], 90).scale(0.5),
              "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 15.0}}},
}
for k, x in enumerate((-1.5, 0.0, 1.5)):
    scene[f"pane_{k}"] = {"type": "rectangle", "to_world": T().translate([x, 0, -1]).scale([0.6, 1.0, 1.0]),
                          "bsdf": {"type": "thindielectric", "int_ior": 1.5}}
scene = mi.load_dict(scene)
np.array(mi.render(scene, seed=0))  # compiles
start, cpu = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
for seed in range(1, renders + 1):
    np.array(mi.render(scene, seed=seed))
end, cpu_end = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
core = (cpu_end.ru_utime + cpu_end.ru_stime) - (cpu.ru_utime + cpu.ru_stime)
print(f"{core / renders:.3f} {(end - start) / renders:.3f} {width * height * spp * renders / (end - start) / 1e6:.3f}")
'''


def _children_core_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_job(label: str, pythonpath: str | None, args) -> dict:
    """One `synthglass render` job into an empty folder: wall and core-seconds, and its last line."""
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    with tempfile.TemporaryDirectory(prefix="render-cost-") as folder:
        command = [sys.executable, "-m", "synthglass", "render", "--n", str(args.n), "--scene", args.scene,
                   "--width", str(args.width), "--height", str(args.height), "--spp", str(args.spp),
                   "--workers", str(args.workers), "--no-progress", "--out", str(Path(folder) / "run")]
        if args.samples_per_worker is not None:
            command += ["--samples-per-worker", str(args.samples_per_worker)]
        before, start = _children_core_s(), time.perf_counter()
        # cwd: `python -m` puts the working directory first on sys.path, ahead of PYTHONPATH.
        done = subprocess.run(command, env=env, capture_output=True, text=True, cwd=folder)
        wall, core = time.perf_counter() - start, _children_core_s() - before
        stages = _stage_seconds(Path(folder) / "run")
    if done.returncode != 0:
        raise SystemExit(f"{label}: the job failed ({done.returncode}): {done.stderr.strip()[-2000:]}")
    last = (done.stdout.strip() or done.stderr.strip()).splitlines()[-1]
    return {"label": label, "wall_s": wall, "core_s": core, "last": last, "stages": stages}


def _stage_seconds(run: Path) -> dict:
    """{stage: (sum, median) of its wall seconds over the run's samples} from the manifests."""
    times: dict = {}
    for manifest in run.glob("manifest*.jsonl"):
        for line in manifest.read_text().splitlines():
            for stage, seconds in json.loads(line).get("timings", {}).items():
                times.setdefault(stage, []).append(float(seconds))
    return {stage: (sum(values), statistics.median(values)) for stage, values in times.items()}


def run_plain_room(args) -> dict:
    done = subprocess.run([sys.executable, "-c", PLAIN_ROOM, str(args.width), str(args.height), str(args.spp),
                           str(args.plain_renders)], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"plain room failed: {done.stderr.strip()[-2000:]}")
    core, wall, rate = (float(v) for v in done.stdout.split())
    return {"core_s": core, "wall_s": wall, "msamples": rate}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=8)
    parser.add_argument("--scene", default="mix")
    parser.add_argument("--width", type=int, default=630)
    parser.add_argument("--height", type=int, default=504)
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--samples-per-worker", type=int, default=None,
                        help="passed on to the jobs (default: each checkout's own default)")
    parser.add_argument("--before", default=None, help="another checkout of the project, run in the same session")
    parser.add_argument("--plain-renders", type=int, default=3)
    parser.add_argument("--no-plain", action="store_true")
    args = parser.parse_args()
    load_start = os.getloadavg()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}; "
          f"{datetime.datetime.now():%Y-%m-%d %H:%M}")
    print(f"command: python benchmarks/render_cost.py {' '.join(sys.argv[1:])}\n")
    rows = []
    plain = None if args.no_plain else run_plain_room(args)
    if args.before:
        rows.append(run_job(f"before ({args.before})", str(Path(args.before).resolve()), args))
    rows.append(run_job("this checkout", str(Path(__file__).resolve().parents[1]), args))
    if plain is None and not args.no_plain:
        plain = run_plain_room(args)
    per_worker = args.samples_per_worker if args.samples_per_worker is not None else "each checkout's default"
    print(f"{args.scene}, {args.n} samples, {args.width}x{args.height}, {args.spp} spp, --workers {args.workers}, "
          f"--samples-per-worker {per_worker}\n")
    print("| job | wall s | core-s | core-s per sample | vs plain room |")
    print("|---|---|---|---|---|")
    for row in rows:
        per = row["core_s"] / args.n
        ratio = f"{per / plain['core_s']:.2f}x" if plain else ""
        print(f"| {row['label']} | {row['wall_s']:.1f} | {row['core_s']:.1f} | {per:.2f} | {ratio} |")
    if plain:
        print(f"| plain room (per render after the first; {plain['msamples']:.2f} Msamples/s) | "
              f"{plain['wall_s']:.2f} | | {plain['core_s']:.2f} | 1.00x |")
    stages = sorted({stage for row in rows for stage in row["stages"]})
    print("\nStage wall seconds from the manifests, summed over the samples (median per sample):\n")
    print("| job | " + " | ".join(stages) + " | summed |")
    print("|---|" + "---|" * (len(stages) + 1))
    for row in rows:
        cells = [row["stages"].get(stage) for stage in stages]
        print(f"| {row['label']} | " + " | ".join(f"{c[0]:.1f} ({c[1]:.2f})" if c else "" for c in cells)
              + f" | {sum(c[0] for c in cells if c):.1f} |")
    for row in rows:
        print(f"\n{row['label']}: {row['last']}")
    load_end = os.getloadavg()
    print("\nload average (1/5/15 min) at start " + " / ".join(f"{v:.2f}" for v in load_start)
          + ", at end " + " / ".join(f"{v:.2f}" for v in load_end))
    return 0


if __name__ == "__main__":
    sys.exit(main())
