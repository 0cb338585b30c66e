"""The spread behind the suite's machine-sensitive thresholds: rendered pixels and a learning check.

    python benchmarks/test_margins.py render   [--seeds 1,2,3,4,5] [--variants llvm_ad_rgb,scalar_rgb]
    python benchmarks/test_margins.py denoise  [--seeds 1,2,3,4,5] [--variants llvm_ad_rgb,scalar_rgb]
    python benchmarks/test_margins.py learning [--seeds 1,2,3,4,5] [--variants llvm_ad_rgb,scalar_rgb]
                                               [--steps 150] [--render-args "--spp 2"]

Rendered RGB differs between CPUs (LLVM generates code for the instruction set it finds) and
between Mitsuba variants in the same way, so the suite's thresholds on pixel values and on
training results are set from this spread, over several render seeds and both variants:

- `render`: every quantity that tests/test_render.py compares with a threshold, computed by the
  test module's own functions on its hand-built scenes for each (variant, render seed);
- `denoise`: tests/test_denoise.py's checks on 2 tiny renders of the mix, plain and denoised
  (Open Image Denoise's output also differs between CPUs);
- `learning`: tests/test_engine_train.py's learning check: render 8 samples at 84x70, train the
  tiny model from scratch on the training split for a fixed number of steps, and take the
  segmentation IoU and the glass depth of its planes (δ1, Abs. Rel.) on those same images, and how
  far its plane loss fell (the model must fit what it was shown).

Each (variant, seed) runs in its own process (a Mitsuba variant is process-global). Prints one
markdown table: per quantity, the threshold the test uses, min and max per variant, the spread
(max - min over everything) and how many spreads the nearest measured value lies from the
threshold.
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
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# quantity -> (comparison, threshold) as the tests state them
RENDER_THRESHOLDS = {
    "room mean sRGB (4 spp)": (">", 40.0),
    "bright box direct radiance": (">", 0.4),
    "lamp through glass / direct": ("in", (0.888, 0.958)),  # 0.923 +- 0.035
    "behind black occluder / direct": ("<", 0.05),
    "texture max abs error": ("<", 0.15),
    "sky looking up": ("in", (1.95, 2.05)),
    "sky looking down": ("<", 0.05),
    "tinted slab green - red": (">", 0.04),
    "tinted slab green": (">", 0.3),
    "every material mean radiance": (">", 0.05),
    "clear contrast": (">", 0.3),
    "frosted / clear contrast": ("<", 0.65),
    "scalar test image mean (20x16, 4 spp)": (">", 0.1),
}
DENOISE_THRESHOLDS = {
    "denoise: share of pixels changed": (">", 0.2),
    "denoise: neighbour difference after / before": ("<", 1.0),
}
LEARNING_THRESHOLDS = {"IoU on the training renders": (">=", 0.5),
                       "glass-depth δ1 on the training renders": (">=", 0.2),
                       "glass-depth Abs. Rel. on the training renders": ("<=", 0.6),
                       "plane loss, last 10 steps / first 10": ("<=", 0.65)}


def render_quantities(variant: str, seed: int) -> dict[str, float]:
    """tests/test_render.py's own measurements for one render seed (in a process of its own)."""
    sys.path.insert(0, str(REPO))
    from synthglass.render.variant import select_variant

    select_variant(variant)
    from synthglass.render.mitsuba import render_scene
    from tests import test_render as t
    from tests.conftest import TINY_MAX_DEPTH, TINY_SPP, make_room_scene

    def render(scene, spp=TINY_SPP, seed=seed, width=t.W, height=t.H, **options):
        return render_scene(scene, width, height, spp, TINY_MAX_DEPTH, seed, **options)

    clear = t.clear_glass_quantities(render, seed)
    slab = t.tinted_slab_through(render, seed)
    frosted = t.frosted_contrasts(render, seed)
    return {
        "room mean sRGB (4 spp)": float(render(make_room_scene())["rgb"].mean()),
        "bright box direct radiance": clear["direct"],
        "lamp through glass / direct": clear["lamp through / direct"],
        "behind black occluder / direct": clear["behind black / direct"],
        "texture max abs error": t.texture_error(render, seed),
        "sky looking up": t.sky_means(render, seed)["up"],
        "sky looking down": t.sky_means(render, seed)["down"],
        "tinted slab green - red": float(slab[1] - slab[0]),
        "tinted slab green": float(slab[1]),
        "every material mean radiance": float(render(t.every_material_scene())["rgb_linear"].mean()),
        "clear contrast": frosted["clear"],
        "frosted / clear contrast": frosted["frosted / clear"],
        "scalar test image mean (20x16, 4 spp)": float(
            render_scene(make_room_scene(), 20, 16, 4, 6, seed)["rgb_linear"].mean()),
    }


def denoise_quantities(variant: str, seed: int) -> dict[str, float]:
    """tests/test_denoise.py's two checks (OIDN's output differs between CPUs too), worst of 2 samples."""
    import numpy as np
    from PIL import Image

    work = Path(tempfile.mkdtemp(prefix="margins-denoise-"))
    tiny = ["--n", "2", "--width", "48", "--height", "32", "--spp", "2", "--no-progress", "--seed", str(seed),
            "--variant", variant]
    for name, flag in (("plain", "--no-denoise"), ("denoised", "--denoise")):
        subprocess.run([sys.executable, "-m", "synthglass", "render", *tiny, flag, "--out", str(work / name)],
                       check=True, capture_output=True, cwd=REPO)
    changed, ratio = 1.0, 0.0
    for sample in ("000000", "000001"):
        noisy, clean = (np.asarray(Image.open(work / name / sample / "rgb.png")).astype(np.int32)
                        for name in ("plain", "denoised"))
        changed = min(changed, float(np.mean(np.any(noisy != clean, axis=-1))))
        roughness = [np.abs(np.diff(image, axis=1)).mean() for image in (noisy, clean)]
        ratio = max(ratio, float(roughness[1] / roughness[0]))
    return {"denoise: share of pixels changed": changed, "denoise: neighbour difference after / before": ratio}


def learning_quantities(variant: str, seed: int, steps: int, render_args: list[str]) -> dict[str, float]:
    """Render 8 samples with this variant and seed, fit the tiny model; its scores on its training split."""
    work = Path(tempfile.mkdtemp(prefix="margins-"))
    data = work / "data"
    render = [sys.executable, "-m", "synthglass", "render", "--n", "8", "--width", "84", "--height", "70",
              "--seed", str(seed), "--variant", variant, "--no-progress", "--out", str(data), *render_args]
    subprocess.run(render, check=True, capture_output=True, cwd=REPO)
    sys.path.insert(0, str(REPO))
    from tests.test_engine_train import fit_few_renders

    fit = fit_few_renders(data, work / "run", steps)
    return {"IoU on the training renders": fit["iou"], "glass-depth δ1 on the training renders": fit["delta1"],
            "glass-depth Abs. Rel. on the training renders": fit["abs_rel"],
            "plane loss, last 10 steps / first 10": fit["plane_loss_ratio"]}


def summarise(name: str, thresholds: dict, rows: list[tuple[str, int, dict]]) -> str:
    lines = [f"| {name} | test threshold | " + " | ".join(sorted({v for v, _, _ in rows})) +
             " | spread | distance / spread |", "| --- | --- |" + " --- |" * (len({v for v, _, _ in rows}) + 2)]
    for quantity, (comparison, threshold) in thresholds.items():
        cells, everything = [], []
        for variant in sorted({v for v, _, _ in rows}):
            values = [r[quantity] for v, _, r in rows if v == variant]
            everything += values
            cells.append(f"{min(values):.4g} - {max(values):.4g}")
        spread = max(everything) - min(everything)
        bounds = threshold if comparison == "in" else (threshold,)
        distance = min(abs(value - bound) for value in everything for bound in bounds)
        shown = f"in [{threshold[0]}, {threshold[1]}]" if comparison == "in" else f"{comparison} {threshold}"
        ratio = f"{distance / spread:.1f}" if spread > 0 else "inf (no spread)"
        lines.append(f"| {quantity} | {shown} | " + " | ".join(cells) + f" | {spread:.3g} | {ratio} |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("part", choices=["render", "denoise", "learning"])
    parser.add_argument("--seeds", default="1,2,3,4,5")
    parser.add_argument("--variants", default="llvm_ad_rgb,scalar_rgb")
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--render-args", default="")
    parser.add_argument("--one", nargs=2, help=argparse.SUPPRESS)  # variant seed: the child process
    args = parser.parse_args()
    if args.one:
        variant, seed = args.one[0], int(args.one[1])
        if args.part == "render":
            values = render_quantities(variant, seed)
        elif args.part == "denoise":
            values = denoise_quantities(variant, seed)
        else:
            values = learning_quantities(variant, seed, args.steps, args.render_args.split())
        print("RESULT " + json.dumps(values))
        return 0
    rows = []
    for variant in args.variants.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            child = subprocess.run([sys.executable, __file__, args.part, "--one", variant, str(seed),
                                    "--steps", str(args.steps), "--render-args", args.render_args],
                                   capture_output=True, text=True, cwd=REPO)
            found = [line for line in child.stdout.splitlines() if line.startswith("RESULT ")]
            if child.returncode != 0 or not found:
                print(child.stdout[-2000:], child.stderr[-4000:], file=sys.stderr)
                return 1
            rows.append((variant, seed, json.loads(found[-1][7:])))
            print(f"{variant} seed {seed}: {rows[-1][2]}", file=sys.stderr, flush=True)
    thresholds = {"render": RENDER_THRESHOLDS, "denoise": DENOISE_THRESHOLDS, "learning": LEARNING_THRESHOLDS}[args.part]
    print(f"command: python benchmarks/test_margins.py {' '.join(sys.argv[1:])}")
    print(f"date: {datetime.date.today()}, machine: {platform.machine()}, {os.cpu_count()} cores, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}\n")
    print(summarise(args.part, thresholds, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
