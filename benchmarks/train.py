"""Training throughput (images/s) of MonoGlass3D, data loading included.

    python benchmarks/train.py [--devices cpu,cuda] [--variant full] [--cpu-batch 2] [--gpu-batch 4]
                               [--width 630] [--height 504] [--steps 4] [--warmup 2] [--workers 2]
                               [--out benchmarks/results_train.md]

Runs `synthglass train` (the engine, in-process) with configs/pretrain_synthetic.yaml on a native
run of hand-made samples (630 x 504 unless --width/--height) (tests/examples.py: exact labels, written in the synthglass/1
format, so reading PNG/EXR, resizing, flips and jitter all happen as in real training), with the
backbone randomly initialised (the speed does not depend on the weights). A step's time is the
wall time from the end of the previous step, so it includes waiting for the DataLoader; the first
`--warmup` steps are excluded. CUDA runs use the config's mixed precision (bf16 where supported).
Prints a markdown table with the machine, versions, date and command, and writes it to --out.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shlex
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch

from synthglass.engine.train_config import load_config
from synthglass.engine.logging import read_csv
from synthglass.engine.train import train
from synthglass.formats import native

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the hand-made samples live with the tests, outside the package
from tests import examples  # noqa: E402
CONFIG = ROOT / "synthglass" / "configs" / "pretrain_synthetic.yaml"


def make_run(folder: Path, count: int, width: int, height: int) -> Path:
    """`count` hand-made native samples of width x height with 3 panes each."""
    rng = np.random.default_rng(0)
    for index in range(count):
        sample_folder = native.sample_folder(folder, index)
        sample_folder.mkdir(parents=True)
        native.write_sample(sample_folder, **examples.example_sample(rng, width=width, height=height, index=index))
    return folder


def measure(device: str, run: Path, out: Path, variant: str, batch: int, steps: int, warmup: int,
            workers: int, width: int, height: int) -> float:
    """Images per second over the steps after the warm-up."""
    config = load_config(CONFIG, [
        f"data.sources.0.root={run}", f"model.variant={variant}", "model.backbone_weights=null",
        f"data.width={width}", f"data.height={height}",
        f"data.batch_size={batch}", f"data.num_workers={workers}", "data.max_val_samples=1",
        f"train.max_steps={warmup + steps}", "train.progress=false",
    ])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        train(config, out, device=device, origin=str(CONFIG))
    rows = read_csv(out / "train.csv")[warmup:]
    seconds = sum(batch / float(row["images_per_s"]) for row in rows)
    return len(rows) * batch / seconds


def machine() -> str:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    text = f"{platform.processor() or platform.machine()}, {cores} cpus"
    if torch.cuda.is_available():
        text += f", {torch.cuda.get_device_name(0)}"
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--devices", default="cpu,cuda", help="comma-separated: cpu, cuda (skipped without a GPU)")
    parser.add_argument("--variant", default="full", help="model variant (default full: the paper's model)")
    parser.add_argument("--cpu-batch", type=int, default=2)
    parser.add_argument("--gpu-batch", type=int, default=4, help="default 4: the configs' per-GPU batch")
    parser.add_argument("--width", type=int, default=630, help="image width (default 630)")
    parser.add_argument("--height", type=int, default=504, help="image height (default 504)")
    parser.add_argument("--steps", type=int, default=4, help="measured steps (default 4)")
    parser.add_argument("--warmup", type=int, default=2, help="steps excluded first (default 2)")
    parser.add_argument("--workers", type=int, default=2, help="DataLoader workers (default 2)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results_train.md")
    args = parser.parse_args(argv)

    load_before = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        largest = max(args.cpu_batch, args.gpu_batch)
        # Enough training samples (about 80 % of a run) for every step in one epoch.
        run = make_run(scratch / "data", int((args.warmup + args.steps) * largest / 0.75) + 4, args.width,
                       args.height)
        for device in [d.strip() for d in args.devices.split(",") if d.strip()]:
            if device == "cuda" and not torch.cuda.is_available():
                rows.append((device, "-", "no CUDA GPU on this machine: not measured"))
                continue
            batch = args.gpu_batch if device == "cuda" else args.cpu_batch
            rate = measure(device, run, scratch / f"run_{device}", args.variant, batch, args.steps, args.warmup,
                           args.workers, args.width, args.height)
            precision = "bf16/fp16 autocast (train.amp auto)" if device == "cuda" else "fp32"
            rows.append((device, str(batch), f"{rate:.3f}", precision))
            print(f"{device}: {rate:.3f} images/s", file=sys.stderr)

    command = "python benchmarks/train.py " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    lines = [
        f"Training throughput, MonoGlass3D `{args.variant}` at {args.width} x {args.height}, data loading included",
        "",
        f"- date: {datetime.date.today().isoformat()}; machine: {machine()}; python {platform.python_version()}, "
        f"torch {torch.__version__}, torch threads {torch.get_num_threads()}",
        f"- command: {command.strip()}",
        f"- 1-minute load average when it started: {load_before:.1f} (other processes share the cores)",
        f"- {args.steps} measured steps after {args.warmup} warm-up steps; {args.workers} DataLoader workers; "
        "forward + loss + backward + AdamW, configs/pretrain_synthetic.yaml settings",
        "",
        "| device | batch | images/s | precision |",
        "| --- | ---: | ---: | --- |",
    ]
    for row in rows:
        lines.append("| " + " | ".join(row) + (" |" if len(row) == 4 else " | |"))
    table = "\n".join(lines) + "\n"
    print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(table, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
