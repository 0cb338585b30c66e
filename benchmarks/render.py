"""Time per sample of the render job, split into its stages.

    python benchmarks/render.py [--scene default] [--n 3] [--width 630 --height 504] [--spp 16]
                                [--no-denoise]

Without quality flags it renders at `synthglass render`'s defaults (RenderSettings). Prints one
markdown table: per sample, sizing the render template (first sample of a process only), scene
build, Mitsuba load, render (path tracing and reading the image back), guide pass,
denoising, labels, writing, total wall seconds, core-seconds (the process's CPU time: what a
user pays per sample on a busy machine or a cluster), and total / render. Targets: labels <= 5% of
the render; everything but making the image (path tracing, guide pass, denoising) <= 10%
("other/render"). The first sample includes the template and Dr.Jit
kernel compilation and is reported separately from the mean.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from synthglass import resources
from synthglass.job.worker import RenderSettings, RenderWorker


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", action="append", default=None, help="family (repeat for several)")
    parser.add_argument("--n", type=int, default=3, help="samples per family after the warm-up one")
    parser.add_argument("--width", type=int, default=630)
    parser.add_argument("--height", type=int, default=504)
    parser.add_argument("--spp", type=int, default=RenderSettings.spp)
    parser.add_argument("--no-denoise", action="store_true", help="the path tracer's image, not denoised")
    parser.add_argument("--variant", default=None)
    args = parser.parse_args()
    settings = RenderSettings(width=args.width, height=args.height, spp=args.spp,
                              denoise=not args.no_denoise)
    load_at_start = os.getloadavg()
    rows = []
    for name in args.scene or ["default"]:
        scene_file = resources.scene_file(name)
        worker = RenderWorker(str(scene_file), args.variant, None)
        out = Path(tempfile.mkdtemp(prefix="synthglass-bench-"))
        try:
            records = []
            for index in range(args.n + 1):
                start, cpu_start = time.perf_counter(), time.process_time()
                record = worker.render_sample(str(out), index, 0, settings, "benchmark")
                record["timings"]["total_s"] = time.perf_counter() - start
                record["timings"]["core_s"] = time.process_time() - cpu_start
                records.append(record)
        finally:
            worker.close()
            shutil.rmtree(out, ignore_errors=True)
        for label, chosen in (("first (compiles)", records[:1]), (f"mean of next {args.n}", records[1:])):
            t = {k: float(np.mean([r["timings"].get(k, 0.0) for r in chosen])) for k in
                 ("template_s", "build_s", "load_s", "render_s", "guides_s", "denoise_s", "labels_s",
                  "write_s", "total_s", "core_s")}
            rows.append((scene_file.stem, label, t))
        variant = worker.variant
    print(f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}; variant {variant}; date {datetime.date.today()}")
    print(f"command: python benchmarks/render.py {' '.join(sys.argv[1:])}")
    load_at_end = os.getloadavg()
    print("load average (1/5/15 min) at start " + " / ".join(f"{v:.2f}" for v in load_at_start)
          + ", at end " + " / ".join(f"{v:.2f}" for v in load_at_end))
    quality = "no denoising" if args.no_denoise else "denoised"
    print(f"{args.width}x{args.height}, {args.spp} spp, {quality}\n")
    print("| family | samples | template s | build s | load s | render s | guides s | denoise s | labels s "
          "| write s | total s | core-s | labels/render | other/render | total/render |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for family, label, t in rows:
        other = t["total_s"] - t["render_s"] - t["guides_s"] - t["denoise_s"]
        print(f"| {family} | {label} | {t['template_s']:.2f} | {t['build_s']:.3f} | {t['load_s']:.3f} | {t['render_s']:.2f} | "
              f"{t['guides_s']:.2f} | {t['denoise_s']:.2f} | {t['labels_s']:.3f} | {t['write_s']:.3f} | "
              f"{t['total_s']:.2f} | {t['core_s']:.1f} | "
              f"{100 * t['labels_s'] / t['render_s']:.1f}% | {100 * other / t['render_s']:.1f}% | "
              f"{t['total_s'] / t['render_s']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
