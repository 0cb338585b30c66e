"""Russian roulette's first depth against kernel time and image quality, on scenes of one family.

    python benchmarks/roulette.py [--family mix] [--scenes 6] [--width 224 --height 182]
                                  [--spp 16] [--rr-depths 5,3,2] [--reference-spp 256]
                                  [--cache DIR]

`volpath` starts Russian roulette at depth `rr_depth` (Mitsuba's default 5; `synthglass render
--rr-depth`'s default is `render.ROULETTE_DEPTH`). Most of the families' paths end at depth 5-8 and a packet of the vectorised kernel
runs to its longest path (BENCHMARKS.md, "Inside the path tracer"), so an earlier start could
shorten the kernel; it also adds noise, which the denoiser may or may not take out. For the first
`--scenes` samples of the family (the render job's scenes and render seeds)
(sensor effects come after the path tracer and are not applied) this renders a reference with volpath's own roulette (`--reference-spp` as 128-spp passes with
other seeds, cached under `--cache`), then, for each `rr_depth`, the job's image (`--spp`,
guides, Open Image Denoise) through a template warmed on those scenes, and prints per scene and
on average the path tracer's seconds, the process's CPU seconds of the render and the PSNR of
the denoised 8-bit image against the reference over the whole image and inside glass.

Each `rr_depth` runs in its own process (a template is built for one integrator).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PASS_SPP = 128


def child(args) -> dict:
    """Measure one rr_depth (None: the reference passes) in this process."""
    sys.path.insert(0, str(HERE))
    from quality import psnr

    from synthglass import family_config
    from synthglass.job.worker import RenderWorker
    from synthglass.labels.compute import compute_labels
    from synthglass.render import VOLPATH_RR_DEPTH, mitsuba as render_mitsuba
    from synthglass.render.denoise import denoise_hdr
    from synthglass.render.tonemap import tonemap_srgb8
    from synthglass.resources import scene_file
    from synthglass.scene import build_scene
    from synthglass.seeds import render_seed, scene_rng

    rr_depth = VOLPATH_RR_DEPTH if args.one is None else args.one  # references: volpath's own depth
    worker = RenderWorker(str(scene_file(args.family)), None, None)
    template = worker.template
    loaded = family_config.load_family(scene_file(args.family))
    cases = [(index, build_scene(loaded, scene_rng(0, index)), render_seed(0, index)) for index in range(args.scenes)]
    w, h = args.width, args.height
    if args.one is None:  # the reference passes
        for index, scene, seed in cases:
            for k in range(max(1, args.reference_spp // PASS_SPP)):
                path = args.cache / f"{args.family}-{index}-{w}x{h}-pass{k}.npy"
                if not path.is_file():
                    linear = render_mitsuba.render_scene(scene, w, h, PASS_SPP, args.max_depth,
                                                         seed=(seed + 7919 * (k + 1)) % 2**32,
                                                         template=template, rr_depth=rr_depth)["rgb_linear"]
                    np.save(path.with_suffix(".tmp.npy"), linear)
                    os.replace(path.with_suffix(".tmp.npy"), path)
        return {}
    render_mitsuba.reserve_scenes(template, [c[1] for c in cases], w, h, args.spp, args.max_depth, rr_depth)
    for seed in (1, 2):  # untimed: compile, record the guide pass's frozen kernels, load OIDN
        warm = render_mitsuba.render_scene(cases[0][1], w, h, args.spp, args.max_depth, seed=seed, guides=True,
                                           template=template, rr_depth=rr_depth)
        denoise_hdr(warm["rgb_linear"], warm["albedo"], warm["normal"])
    rows = []
    for index, scene, seed in cases:
        passes = [np.load(args.cache / f"{args.family}-{index}-{w}x{h}-pass{k}.npy")
                  for k in range(max(1, args.reference_spp // PASS_SPP))]
        reference = tonemap_srgb8(np.mean(passes, axis=0), 0.0)
        glass = compute_labels(scene, w, h).instances > 0
        cpu = time.process_time()
        rendered = render_mitsuba.render_scene(scene, w, h, args.spp, args.max_depth, seed=seed, guides=True,
                                               template=template, rr_depth=rr_depth)
        cpu = time.process_time() - cpu
        image = tonemap_srgb8(denoise_hdr(rendered["rgb_linear"], rendered["albedo"], rendered["normal"]), 0.0)
        rows.append({"index": index, "render_s": rendered["timings"]["render_s"], "core_s": cpu,
                     "psnr": psnr(image, reference), "psnr_glass": psnr(image, reference, glass),
                     "load": os.getloadavg()[0]})
    return {"rows": rows}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--family", default="mix")
    parser.add_argument("--scenes", type=int, default=6)
    parser.add_argument("--width", type=int, default=224)
    parser.add_argument("--height", type=int, default=182)
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--max-depth", type=int, default=12)
    parser.add_argument("--rr-depths", default="5,3,2")
    parser.add_argument("--reference-spp", type=int, default=256)
    parser.add_argument("--cache", type=Path, default=Path.home() / ".cache" / "synthglass" / "roulette")
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)  # child: an rr_depth, or "reference"
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    if args.one is not None:
        args.one = None if args.one == "reference" else int(args.one)
        print(json.dumps(child(args)))
        return 0
    base = [sys.executable, __file__, "--family", args.family, "--scenes", str(args.scenes), "--width",
            str(args.width), "--height", str(args.height), "--spp", str(args.spp), "--max-depth",
            str(args.max_depth), "--reference-spp", str(args.reference_spp), "--cache", str(args.cache)]
    load_start = os.getloadavg()[0]
    subprocess.run(base + ["--one", "reference"], check=True, stdout=subprocess.DEVNULL)
    results = {}
    for depth in [int(d) for d in args.rr_depths.split(",")]:
        out = subprocess.run(base + ["--one", str(depth)], check=True, capture_output=True, text=True).stdout
        results[depth] = json.loads(out.strip().splitlines()[-1])["rows"]
        print(f"rr_depth {depth} done", file=sys.stderr, flush=True)
    print(f"command: python benchmarks/roulette.py {' '.join(sys.argv[1:])}")
    print(f"date: {datetime.date.today()}, machine: {platform.machine()}, {os.cpu_count()} cores, "
          f"load average {load_start:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")
    print(f"{args.scenes} scenes of {args.family} (seed 0), {args.width}x{args.height}, {args.spp} spp denoised, "
          f"max_depth {args.max_depth}, against {args.reference_spp} spp with rr_depth 5\n")
    print("| rr_depth | path tracer s (mean) | render core-s (mean) | PSNR dB whole (mean) | PSNR dB glass (mean) | "
          "per scene: s / whole dB |")
    print("| --- | --- | --- | --- | --- | --- |")
    for depth, rows in results.items():
        glass = [r["psnr_glass"] for r in rows if np.isfinite(r["psnr_glass"])]
        scenes = ", ".join(f"{r['render_s']:.2f} / {r['psnr']:.1f}" for r in rows)
        print(f"| {depth} | {np.mean([r['render_s'] for r in rows]):.2f} | {np.mean([r['core_s'] for r in rows]):.2f} | "
              f"{np.mean([r['psnr'] for r in rows]):.2f} | {np.mean(glass):.2f} | {scenes} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
