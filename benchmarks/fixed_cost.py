"""The per-sample cost that does not scale with spp: tracing the integrator and the guide pass.

    python benchmarks/fixed_cost.py [--scene mix] [--n 8] [--width 160 --height 128] [--spp 4]

Sizes one render template for `--n` scenes of the family (as a render job does), then per scene:
the `mi.render` call (tracing the path tracer; Dr.Jit launches its kernel lazily), the kernel's
execution and read-back, and the denoiser's guide pass three ways: the `aov` integrator's
first-hit guides (before), the specular-chain guides traced every time, and the same replayed
through `dr.freeze` (what `render_scene` runs). Means over the scenes after the first two
(recording and compiling). The load average is printed: other processes share the cores.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", default="mix")
    parser.add_argument("--n", type=int, default=8)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--width", type=int, default=160)
    parser.add_argument("--height", type=int, default=128)
    parser.add_argument("--spp", type=int, default=4)
    parser.add_argument("--max-depth", type=int, default=12)
    args = parser.parse_args()
    from synthglass.job.worker import RenderWorker
    from synthglass.resources import scene_file

    worker = RenderWorker(str(scene_file(args.scene)), None, None)
    import mitsuba as mi

    from synthglass.render.mitsuba import GUIDE_AOVS, GUIDE_SPP, _pixel_means, reserve_scenes, specular_guides
    from synthglass.render.scene_spec import scene_spec
    from synthglass.scene import build_scene
    from synthglass.seeds import scene_rng

    width, height, spp = args.width, args.height, args.spp
    scenes = [build_scene(worker.family, scene_rng(args.seed, i)) for i in range(args.n)]
    template = worker.template
    reserve_scenes(template, scenes, width, height, spp, args.max_depth)
    aov = mi.load_dict({"type": "aov", "aovs": GUIDE_AOVS})
    frozen = template.frozen("guides", specular_guides)
    load_start = os.getloadavg()
    rows = []
    for index, scene in enumerate(scenes):
        mi_scene = template.load(scene_spec(scene, width, height, spp, args.max_depth, index))
        times = [time.perf_counter()]
        image = mi.render(mi_scene, spp=spp, seed=index)
        times.append(time.perf_counter())
        np.array(image)
        times.append(time.perf_counter())
        np.array(mi.render(mi_scene, integrator=aov, spp=GUIDE_SPP, seed=index))
        times.append(time.perf_counter())
        for guides in (specular_guides, frozen):
            [_pixel_means(values, width, height) for values in guides(mi_scene, mi.UInt32(index), width, height)]
            times.append(time.perf_counter())
        rows.append(np.diff(times))
        print(f"scene {index} ({scene.family}): " + " ".join(f"{t:.3f}" for t in rows[-1]), file=sys.stderr)
    mean = np.mean(rows[2:], axis=0)
    load_end = os.getloadavg()
    print(f"command: python benchmarks/fixed_cost.py {' '.join(sys.argv[1:])}")
    print(f"load average (1/5/15 min) at start {' / '.join(f'{v:.2f}' for v in load_start)}, at end "
          f"{' / '.join(f'{v:.2f}' for v in load_end)}")
    print(f"\n{args.n - 2} scenes of `{args.scene}` after 2 warm-up scenes, {width}x{height}, {spp} spp, "
          f"variant {worker.variant}\n")
    print("| mi.render call (tracing) s | its kernel + read-back s | guides: aov (first hit) s | "
          "guides: specular chain, traced s | guides: specular chain, frozen s |")
    print("|---|---|---|---|---|")
    print("| " + " | ".join(f"{t:.3f}" for t in mean) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
