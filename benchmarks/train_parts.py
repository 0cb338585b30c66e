"""Where a CPU training step's time goes: data loading, forward, loss, backward, optimiser.

    python benchmarks/train_parts.py [--variants small,small-cnn] [--strides 1,4] [--batch 8]
                                     [--width 224] [--height 182] [--steps 6] [--warmup 2]
                                     [--out benchmarks/results_train_parts.md]

Each part is timed on its own, in one process, with every core as torch threads, for each model
variant and each `loss.stage_label_stride`: loading is the training dataset's reading and
augmentation of one batch (configs/small_cpu.yaml's pipeline on hand-made samples,
tests/examples.py); the network parts run on that batch. "step" is their sum, and images/s is
batch / step: what training reaches with `data.num_workers: 0` (with workers, loading overlaps
the network, on the same cores). Writes a markdown table with the machine, command and date.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import os
import platform
import shlex
import sys
import tempfile
import time
from pathlib import Path

import torch

from synthglass.engine import loaders
from synthglass.engine.losses import monoglass3d_loss
from synthglass.engine.train_config import load_config
from synthglass.model import network

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "synthglass" / "configs" / "small_cpu.yaml"


def _train_benchmark():
    """benchmarks/train.py as a module (its hand-made run and machine line)."""
    spec = importlib.util.spec_from_file_location("train_benchmark", ROOT / "benchmarks" / "train.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def measure(run: Path, variant: str, stride: int, batch: int, steps: int, warmup: int, width: int,
            height: int, fused_adamw: bool = False) -> dict[str, float]:
    """Mean seconds per batch of each part over `steps` steps after `warmup`."""
    config = load_config(CONFIG, [f"data.sources.0.root={run}", f"model.variant={variant}",
                                  f"data.width={width}", f"data.height={height}", f"data.batch_size={batch}",
                                  f"loss.stage_label_stride={stride}"])
    splits = loaders.build_splits(config.data, str(CONFIG))
    mixture = loaders.training_mixture(config.data, splits, 0, str(CONFIG))
    torch.manual_seed(0)
    model = network.MonoGlass3D(config.model.resolved())
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4, **({"fused": True} if fused_adamw else {}))
    model.train()
    totals = {"load": 0.0, "forward": 0.0, "loss": 0.0, "backward": 0.0, "optimiser": 0.0}
    for step in range(warmup + steps):
        start = time.perf_counter()
        items = [mixture[(step * batch + i) % len(mixture)] for i in range(batch)]
        data = loaders.collate(items)
        loaded = time.perf_counter()
        output = model(data["image"])
        forward = time.perf_counter()
        losses = monoglass3d_loss(output, data, config.loss)
        lossed = time.perf_counter()
        losses["total"].backward()
        backward = time.perf_counter()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        done = time.perf_counter()
        if step >= warmup:
            for key, seconds in (("load", loaded - start), ("forward", forward - loaded), ("loss", lossed - forward),
                                 ("backward", backward - lossed), ("optimiser", done - backward)):
                totals[key] += seconds
    parts = {key: value / steps for key, value in totals.items()}
    parts["step"] = sum(parts.values())
    parts["params"] = sum(p.numel() for p in model.parameters())
    return parts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", default="small,small-cnn")
    parser.add_argument("--strides", default="1,4", help="loss.stage_label_stride values (default 1,4)")
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--width", type=int, default=224)
    parser.add_argument("--height", type=int, default=182)
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--fused-adamw", action="store_true", help="AdamW(fused=True), as `synthglass train` now uses")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results_train_parts.md")
    args = parser.parse_args(argv)
    bench = _train_benchmark()
    load_before = os.getloadavg()[0]
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        run = bench.make_run(Path(scratch) / "data", args.batch * 4, args.width, args.height)
        for variant in args.variants.split(","):
            for stride in [int(s) for s in args.strides.split(",")]:
                parts = measure(run, variant, stride, args.batch, args.steps, args.warmup, args.width, args.height,
                                args.fused_adamw)
                rows.append((variant, stride, parts))
                print(f"{variant} stride {stride}: {args.batch / parts['step']:.2f} images/s", file=sys.stderr)
    command = "python benchmarks/train_parts.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    lines = [
        f"Training step parts at {args.width} x {args.height}, batch {args.batch}, CPU, fp32",
        "",
        f"- date: {datetime.date.today().isoformat()}; machine: {bench.machine()}; python "
        f"{platform.python_version()}, torch {torch.__version__}, torch threads {torch.get_num_threads()}",
        f"- command: {command.strip()}",
        f"- 1-minute load average when it started: {load_before:.1f}, at the end: {os.getloadavg()[0]:.1f}",
        f"- synthglass from {Path(network.__file__).parents[2]}; AdamW {'fused' if args.fused_adamw else 'per parameter'}",
        f"- milliseconds per batch, mean of {args.steps} steps after {args.warmup}; images/s = batch / step",
        "",
        "| variant | parameters | stage label stride | load | forward | loss | backward | optimiser | step | images/s |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for variant, stride, parts in rows:
        cells = [f"{1000 * parts[k]:.0f}" for k in ("load", "forward", "loss", "backward", "optimiser", "step")]
        lines.append(f"| {variant} | {parts['params'] / 1e6:.2f}M | {stride} | " + " | ".join(cells)
                     + f" | {args.batch / parts['step']:.2f} |")
    table = "\n".join(lines) + "\n"
    print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(table, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
