"""Time a MonoGlass3D training step (forward + backward) against its backbone alone.

    python benchmarks/model.py [--variant full] [--width 630] [--height 504] [--batch 1]
                               [--repeats 3] [--devices cpu,cuda]

Random weights and images (the cost does not depend on the values), training mode, float32.
Backward starts from the sum of the means of every output, so the loss itself is not timed.
Prints a markdown table of seconds per image (median over repeats, after one warm-up step; the
backbone and model steps alternate) for the backbone alone and the whole model, the decoder's
share (model - backbone) and the ratios, with the machine, its 1-minute load average (other jobs
on a shared machine inflate both numbers), torch version, date and command. The target is a decoder
that costs no more than the backbone (ratio <= 1).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import time

import timm
import torch

from synthglass.model import VARIANTS, MonoGlass3D


def _step(forward, images: torch.Tensor) -> float:
    """Seconds of one forward + backward."""
    if images.is_cuda:
        torch.cuda.synchronize()
    start = time.perf_counter()
    output = forward(images)
    tensors = output if isinstance(output, list) else [
        x for value in output.values() for x in (value if isinstance(value, list) else [value])
    ]
    sum(x.float().mean() for x in tensors).backward()
    if images.is_cuda:
        torch.cuda.synchronize()
    return time.perf_counter() - start


def _interleaved_medians(model: MonoGlass3D, images: torch.Tensor, repeats: int) -> tuple[float, float]:
    """Median step seconds of (backbone, model), alternating the two after one warm-up each, so
    that a change of machine load affects both alike."""
    _step(model.backbone, images), _step(model, images)
    backbone, whole = [], []
    for _ in range(repeats):
        backbone.append(_step(model.backbone, images))
        whole.append(_step(model, images))
    return statistics.median(backbone), statistics.median(whole)


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _machine(device: str) -> str:
    if device == "cuda":
        return torch.cuda.get_device_name(0)
    return f"{_cpu_name()}, {os.cpu_count()} cpus, {torch.get_num_threads()} torch threads"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", default="full", choices=sorted(VARIANTS))
    parser.add_argument("--width", type=int, default=630)
    parser.add_argument("--height", type=int, default=504)
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    default_devices = "cpu,cuda" if torch.cuda.is_available() else "cpu"
    parser.add_argument(
        "--devices", default=default_devices, help=f"comma-separated (default {default_devices})"
    )
    args = parser.parse_args(argv)

    torch.manual_seed(0)
    rows = []
    for device in args.devices.split(","):
        model = MonoGlass3D(VARIANTS[args.variant]()).to(device).train()
        images = torch.rand(args.batch, 3, args.height, args.width, device=device)
        load_before = os.getloadavg()[0]
        backbone, whole = _interleaved_medians(model, images, args.repeats)
        load = max(load_before, os.getloadavg()[0])
        rows.append((device, _machine(device), backbone / args.batch, whole / args.batch, load))

    print(f"MonoGlass3D `{args.variant}` training step (forward + backward, float32), "
          f"{args.width} x {args.height}, batch {args.batch}, median of {args.repeats}")
    print()
    print("| device | machine | load avg | backbone s/img | model s/img | decoder s/img "
          "| model / backbone | decoder / backbone |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for device, machine, backbone, whole, load in rows:
        decoder = whole - backbone
        print(f"| {device} | {machine} | {load:.1f} | {backbone:.3f} | {whole:.3f} | {decoder:.3f} "
              f"| {whole / backbone:.2f} | {decoder / backbone:.2f} |")
    print()
    print(f"platform {platform.platform()}, python {platform.python_version()}, torch {torch.__version__}, "
          f"timm {timm.__version__}, {datetime.date.today().isoformat()}")
    print(f"command: python benchmarks/model.py {' '.join(sys.argv[1:] if argv is None else argv)}".rstrip())
    return 0


if __name__ == "__main__":
    sys.exit(main())
