"""Fingerprint the scenes every packaged family draws, with every knob on and each knob off.

    python benchmarks/scene_identity.py --out FILE.json [--n 12]
    python benchmarks/scene_identity.py --compare BEFORE.json AFTER.json

The first form builds scenes 0..n-1 (run seed 0, `seeds.scene_rng`, as a render job does) of every
packaged family, and of each family with each randomisation knob off, and writes the sha256 of each
Scene (pickled: every coordinate, material, light, texture and the camera) to FILE.json. The second
lists the scenes whose fingerprints differ.

It checks that a change to the builders or their configs leaves the drawn scenes as they were
(a refactor), without rendering: seconds per family instead of minutes. The labels and meta.json of
a sample follow from its Scene; `render_identity.py` checks the written files themselves.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pickle
import sys
from pathlib import Path

from synthglass import family_config, family_schema, resources, seeds
from synthglass.scene import build_scene


def scene_digest(scene) -> str:
    return hashlib.sha256(pickle.dumps(scene, protocol=5)).hexdigest()


def fingerprint(n: int) -> dict[str, str]:
    prints = {}
    for name in resources.names(resources.FAMILIES):
        family = family_config.load_family(resources.scene_file(name))
        variants = {"all_on": family} | {
            f"{knob}_off": family_schema.with_knob_off(family, knob) for knob in family_schema.KNOBS}
        for variant, config in variants.items():
            for index in range(n):
                prints[f"{name}/{variant}/{index}"] = scene_digest(build_scene(config, seeds.scene_rng(0, index)))
        print(f"{name}: {len(variants) * n} scenes", flush=True)
    return prints


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path)
    parser.add_argument("--n", type=int, default=12)
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = parser.parse_args(argv)
    if args.compare:
        before, after = (json.loads(path.read_text()) for path in args.compare)
        differ = sorted(key for key in before.keys() & after.keys() if before[key] != after[key])
        missing = sorted(before.keys() ^ after.keys())
        for key in differ:
            print(f"differs: {key}")
        for key in missing:
            print(f"in one only: {key}")
        print(f"{len(differ)} of {len(before.keys() & after.keys())} scenes differ")
        return 1 if differ or missing else 0
    if args.out is None:
        parser.error("--out or --compare is required")
    args.out.write_text(json.dumps(fingerprint(args.n), indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
