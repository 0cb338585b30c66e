"""Count the pixels where the labels and Mitsuba's own first hits disagree, per scene family.

    python benchmarks/label_agreement.py [--n 200] [--seed 0] [--scene mix] [--width 128] [--height 102]

Builds samples 0..n-1 of a family as a render job does (`scene_rng(seed, index)`), labels them and
casts one Mitsuba ray through every pixel centre (`pixel_hits`; no RGB is rendered), then compares
with `synthglass.labels.agreement`: pixels whose instance label is not the pane Mitsuba hits first
(all, and outside the tolerance band of centres within BAND_RADIUS_PX of an edge between two
surfaces), the band's size, and glass depths that break the rule. Prints one row per family (of a
mix: per member) and the machine it ran on.
"""

from __future__ import annotations

import argparse
import platform
import time
from collections import defaultdict
from pathlib import Path

from synthglass import resources
from synthglass.family_config import load_family
from synthglass.labels import agreement as label_agreement
from synthglass.labels.compute import compute_labels
from synthglass.render.mitsuba import pixel_hits
from synthglass.render.variant import select_variant
from synthglass.scene import build_scene, scene_rng

COLUMNS = ("samples", "pixels", "disagree", "disagree_in_band", "disagree_outside_band",
           "depth_wrong_outside_band", "samples_disagreeing_outside_band", "band")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=200, help="samples")
    parser.add_argument("--seed", type=int, default=0, help="run seed")
    parser.add_argument("--scene", default="mix", help="scene family: a YAML file or a packaged name")
    parser.add_argument("--width", type=int, default=128)
    parser.add_argument("--height", type=int, default=102)
    parser.add_argument("--variant", default="scalar_rgb",
                        help="Mitsuba variant (scalar: no kernel to compile for each new scene)")
    args = parser.parse_args()

    variant = select_variant(args.variant)
    config = load_family(resources.scene_file(args.scene))
    totals: dict[str, dict[str, int]] = defaultdict(lambda: dict.fromkeys(COLUMNS, 0))
    worst: dict[str, tuple[int, int]] = {}
    start = time.perf_counter()
    for index in range(args.n):
        scene = build_scene(config, scene_rng(args.seed, index))
        family = Path(scene.info.get("mix_member", scene.family)).stem
        labels = compute_labels(scene, args.width, args.height)
        hits = pixel_hits(scene, args.width, args.height)
        found = label_agreement.compare(scene, labels.instances, labels.glass_depth, hits)
        outside = int((found.disagree & ~found.band).sum())
        row = totals[family]
        row["samples"] += 1
        row["pixels"] += found.disagree.size
        row["disagree"] += int(found.disagree.sum())
        row["disagree_in_band"] += int((found.disagree & found.band).sum())
        row["disagree_outside_band"] += outside
        row["depth_wrong_outside_band"] += int((found.depth_wrong & ~found.band & ~found.depth_band).sum())
        row["samples_disagreeing_outside_band"] += outside > 0
        row["band"] += int(found.band.sum())
        if outside > worst.get(family, (-1, 0))[1]:
            worst[family] = (index, outside)
    elapsed = time.perf_counter() - start

    print(f"# {platform.machine()}, Python {platform.python_version()}, Mitsuba {variant}, {args.n} samples "
          f"of {args.scene} (seed {args.seed}) at {args.width}x{args.height}, {elapsed:.0f} s")
    print(f"# band: centres whose first hit differs {label_agreement.BAND_RADIUS_PX:g} px away "
          f"({label_agreement.BAND_DIRECTIONS} directions); depth band {label_agreement.DEPTH_BAND_M:g} m")
    print("| family | " + " | ".join(COLUMNS) + " | worst sample (pixels outside band) |")
    print("|---" * (len(COLUMNS) + 2) + "|")
    for family in sorted(totals) + ["all"]:
        row = totals[family] if family != "all" else {
            key: sum(r[key] for r in totals.values()) for key in COLUMNS}
        sample = worst.get(family)
        worst_text = f"{sample[0]} ({sample[1]})" if sample and sample[1] else "-"
        print(f"| {family} | " + " | ".join(str(row[key]) for key in COLUMNS) + f" | {worst_text} |")


if __name__ == "__main__":
    main()
