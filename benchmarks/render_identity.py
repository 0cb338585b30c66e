"""Fingerprint the files a render job writes for every scene family, and compare two fingerprints.

    python benchmarks/render_identity.py --out FOLDER [--n 2] [--width 64] [--height 48] [--spp 4]
    python benchmarks/render_identity.py --compare BEFORE.json AFTER.json

The first form renders samples 0..n-1 of every packaged family (the CLI's `synthglass render`, one
worker, run seed 0) under FOLDER/<family> and writes FOLDER/identity.json: the sha256 of every file
of every sample. meta.json is fingerprinted without its `config_sha256`, whose computation may
change while the samples stay the same. The second form lists the files whose bytes differ.

A change that must not change what is rendered (a refactor) is checked by a fingerprint made before
it and one made after, on the same machine: rendered RGB differs between CPUs, labels do not.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from pathlib import Path

from synthglass import resources

IGNORED_META_KEYS = ("config_sha256",)


def _meta_bytes(path: Path) -> bytes:
    meta = json.loads(path.read_text())
    for key in IGNORED_META_KEYS:
        meta.pop(key, None)
    return json.dumps(meta, sort_keys=True).encode()


def fingerprint(run: Path) -> dict[str, str]:
    prints = {}
    for sample in sorted(p for p in run.iterdir() if p.is_dir() and p.name.isdigit()):
        for path in sorted(sample.iterdir()):
            data = _meta_bytes(path) if path.name == "meta.json" else path.read_bytes()
            prints[f"{sample.name}/{path.name}"] = hashlib.sha256(data).hexdigest()
    return prints


def render_all(out: Path, n: int, width: int, height: int, spp: int) -> dict:
    result = {}
    for family in resources.names(resources.FAMILIES):
        run = out / family
        command = [sys.executable, "-m", "synthglass", "render", "--scene", family, "--n", str(n),
                   "--width", str(width), "--height", str(height), "--spp", str(spp), "--out", str(run.resolve()),
                   "--no-progress"]
        # Run from the output folder: `python -m` puts the working directory first on sys.path, ahead
        # of PYTHONPATH, and a checkout named on PYTHONPATH must be the one that renders.
        out.mkdir(parents=True, exist_ok=True)
        subprocess.run(command, check=True, cwd=out)
        result[family] = fingerprint(run)
        print(f"{family}: {len(result[family])} files", flush=True)
    return result


def compare(before: dict, after: dict) -> int:
    differing = []
    for family in sorted(set(before) | set(after)):
        old, new = before.get(family, {}), after.get(family, {})
        for name in sorted(set(old) | set(new)):
            if old.get(name) != new.get(name):
                differing.append(f"{family}/{name}")
    for name in differing:
        print(f"differs: {name}")
    files = sum(len(v) for v in before.values())
    print(f"{len(differing)} of {files} files differ across {len(before)} families")
    return 1 if differing else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="folder for the runs and identity.json")
    parser.add_argument("--n", type=int, default=2)
    parser.add_argument("--width", type=int, default=64)
    parser.add_argument("--height", type=int, default=48)
    parser.add_argument("--spp", type=int, default=4)
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = parser.parse_args()
    if args.compare:
        before, after = (json.loads(p.read_text()) for p in args.compare)
        return compare(before, after)
    if args.out is None:
        parser.error("give --out FOLDER or --compare BEFORE AFTER")
    args.out.mkdir(parents=True, exist_ok=True)
    prints = render_all(args.out, args.n, args.width, args.height, args.spp)
    (args.out / "identity.json").write_text(json.dumps(prints, indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
