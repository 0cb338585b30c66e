"""Loading time per training batch with the run's sample cache (data.sample_cache), against
reading and resizing every sample.

    python benchmarks/loader_cache.py [--cases 224x182:112x84:8,1280x1024:630x504:1] [--samples 8]
                                      [--epochs 3] [--out benchmarks/results_loader_cache.md]

Each case (stored size : training size : batch) writes `--samples` hand-made native samples at
the stored size (benchmarks/loader.py's photo-like images, 6 panes) and reads the training
mixture of configs/small_cpu.yaml's pipeline (resize, flips, jitter, normalisation) batch by
batch in the training process (data.num_workers 0, as the recipe), for `--epochs` epochs: once
without the cache, once with it (its first epoch fills it). Milliseconds per batch, medians
over the batches of each epoch. Writes a markdown table with the machine, command and date.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import os
import platform
import shlex
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch

from synthglass.engine import loaders
from synthglass.engine.train_config import load_config

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "synthglass" / "configs" / "small_cpu.yaml"


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def epoch_times(run: Path, width: int, height: int, batch: int, epochs: int, cache: Path | None) -> list[float]:
    config = load_config(CONFIG, [f"data.sources.0.root={run}", f"data.width={width}", f"data.height={height}",
                                  f"data.batch_size={batch}", "data.val_fraction=0.0", "data.native_test_fraction=0.0",
                                  "data.samples_per_epoch=null"])
    splits = loaders.build_splits(config.data, str(CONFIG))
    mixture = loaders.training_mixture(config.data, splits, 0, str(CONFIG), cache)
    medians = []
    for epoch in range(epochs):
        mixture.set_epoch(epoch)
        times = []
        for first in range(0, len(mixture) - batch + 1, batch):
            start = time.perf_counter()
            loaders.collate([mixture[i] for i in range(first, first + batch)])
            times.append(time.perf_counter() - start)
        medians.append(statistics.median(times))
    return medians


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="224x182:112x84:8,1280x1024:630x504:1")
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results_loader_cache.md")
    args = parser.parse_args(argv)
    loader, bench = _module("loader"), _module("train")
    load_before = os.getloadavg()[0]
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for number, case in enumerate(args.cases.split(",")):
            stored, size, batch = case.split(":")
            stored_w, stored_h = (int(v) for v in stored.split("x"))
            width, height = (int(v) for v in size.split("x"))
            samples = max(args.samples, 2 * int(batch))
            run = loader.make_native_run(Path(scratch) / f"run{number}", samples, stored_w, stored_h)
            plain = epoch_times(run, width, height, int(batch), args.epochs, None)
            cached = epoch_times(run, width, height, int(batch), args.epochs, Path(scratch) / f"cache{number}")
            rows.append((case, samples, plain, cached))
            print(case, plain, cached, file=sys.stderr)
    command = "python benchmarks/loader_cache.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    lines = [
        "Loading per training batch, in the training process, with and without the run's sample cache",
        "",
        f"- date: {datetime.datetime.now().isoformat(timespec='minutes')}; machine: {bench.machine()}; python "
        f"{platform.python_version()}, torch {torch.__version__}, torch threads {torch.get_num_threads()}",
        f"- command: {command.strip()}",
        f"- 1-minute load average before and after: {load_before:.1f}, {os.getloadavg()[0]:.1f}",
        "- ms per batch, median over the batches of each epoch (epoch 1, 2, ...)",
        "",
        "| stored size : training size : batch | samples | no cache | sample cache (epoch 1 fills it) |",
        "| --- | ---: | --- | --- |",
    ]
    for case, samples, plain, cached in rows:
        lines.append(f"| {case} | {samples} | {', '.join(f'{1000 * t:.1f}' for t in plain)} | "
                     f"{', '.join(f'{1000 * t:.1f}' for t in cached)} |")
    report = "\n".join(lines) + "\n"
    print(report)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(report, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
