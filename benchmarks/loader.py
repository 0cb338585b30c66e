"""Loader throughput (samples/s) at the training size beside the training step rate.

    python benchmarks/loader.py [--samples 24] [--workers 2] [--batch 4] [--width 630]
                                [--height 504] [--native RUN] [--train-steps 3] [--train-batch 4]
                                [--device cuda|cpu]
                                [--out benchmarks/results_loader.md]

Sources: a native run (--native, or hand-made samples of 6 panes written at the training size),
its GS3D export (text tables at the training size), and GS3D frames at the real dataset's
1280 x 1024 (resized by the loader). Each goes through a DataLoader with the training transform
(resize, flips, photometric jitter, normalisation), `--workers` processes and batches of
`--batch` (the real-size frames also with a filled `cache_dir`); throughput is timed from the first batch to the last (worker start-up excluded), over
two epochs. The training step (MonoGlass3D "full", random weights, forward + loss + backward +
AdamW, batches from the native loader) is timed on `--device` after one warm-up step. Prints a
markdown table with the machine, versions, date and command, and writes it to --out.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from synthglass.data.datasets import GS3DDataset, NativeDataset
from synthglass.data.transforms import training_transform
from synthglass.formats import gs3d, native
from synthglass.formats.export_gs3d import export_run

# The hand-made samples live with the tests, outside the package.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.examples import example_sample  # noqa: E402


def _smooth_image(rng: np.random.Generator, width: int, height: int) -> np.ndarray:
    """A photo-like image (gradients plus mild noise): PNG decoding costs what a render costs,
    which uniform noise would overstate."""
    v, u = np.mgrid[0:height, 0:width] / max(width, height)
    base = np.stack([np.sin(6 * u + c) * np.cos(4 * v - c) for c in (0.0, 1.0, 2.0)], axis=-1) * 90 + 128
    return np.clip(base + rng.normal(0, 4, base.shape), 0, 255).astype(np.uint8)


def make_native_run(run: Path, count: int, width: int, height: int) -> Path:
    run.mkdir(parents=True)
    for index in range(count):
        rng = np.random.default_rng(index)
        kwargs = example_sample(rng, width=width, height=height, n_panes=6, index=index)
        kwargs["rgb"] = _smooth_image(rng, width, height)
        folder = native.sample_folder(run, index)
        folder.mkdir()
        native.write_sample(folder, **kwargs)
    return run


def make_gs3d_frames(root: Path, count: int, width: int, height: int) -> Path:
    for index in range(count):
        rng = np.random.default_rng(index)
        kwargs = example_sample(rng, width=width, height=height, n_panes=6, index=index)
        planes = {}
        for pane in kwargs["planes"]:
            planes.setdefault(pane["plane_id"], (np.array(pane["normal"]), pane["d"]))
        lookup = np.zeros(len(kwargs["planes"]) + 1, dtype=np.int64)
        for pane in kwargs["planes"]:
            lookup[pane["id"]] = pane["plane_id"]
        folder = root / "train" / f"seq{index % 3}" / f"{index:06d}"
        folder.mkdir(parents=True)
        gs3d.write_frame(folder, image=_smooth_image(rng, width, height), plane_ids=lookup[kwargs["instances"]],
                         planes=planes, glass_depth=kwargs["glass_depth"], centerness=kwargs["centerness"],
                         K=kwargs["camera"]["K"])
    return root


def loader_rate(dataset, workers: int, batch: int, epochs: int = 2) -> float:
    """Samples per second from the first batch to the last."""
    count = 0
    start = None
    for epoch in range(epochs):
        dataset.set_epoch(epoch)
        for batch_data in DataLoader(dataset, batch_size=batch, num_workers=workers, shuffle=False):
            if start is None:
                start = time.perf_counter()  # worker start-up and the first batch excluded
                continue
            count += batch_data["image"].shape[0]
    return count / (time.perf_counter() - start)


def train_step_rate(dataset, batch: int, steps: int, device: str) -> float:
    """Samples per second of full training steps on batches from `dataset`."""
    from synthglass.engine.losses import monoglass3d_loss
    from synthglass.model import network

    model = network.MonoGlass3D(network.full_config(normalize_input=False)).to(device).train()
    optimiser = torch.optim.AdamW(model.parameters(), lr=1e-5)
    batches = iter(DataLoader(dataset, batch_size=batch, num_workers=0))
    times = []
    for step in range(steps + 1):
        batch_data = next(batches)
        tensors = {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in batch_data.items()}
        if device == "cuda":
            torch.cuda.synchronize()
        start = time.perf_counter()
        loss = monoglass3d_loss(model(tensors["image"]), tensors)["total"]
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        if device == "cuda":
            torch.cuda.synchronize()
        if step > 0:
            times.append(time.perf_counter() - start)
    return batch / statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--width", type=int, default=630)
    parser.add_argument("--height", type=int, default=504)
    parser.add_argument("--native", type=Path, default=None, help="a rendered run (default: hand-made samples)")
    parser.add_argument("--train-steps", type=int, default=3, help="timed training steps (0: skip)")
    parser.add_argument("--train-batch", type=int, default=4, help="batch of the training step")
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results_loader.md"))
    args = parser.parse_args(argv)

    scratch = Path(tempfile.mkdtemp(prefix="synthglass-loader-"))
    try:
        run = args.native or make_native_run(scratch / "run", args.samples, args.width, args.height)
        export_run(run, scratch / "gs3d", test_fraction=0.0)
        make_gs3d_frames(scratch / "gs3d-full", args.samples, 1280, 1024)
        transform = training_transform(args.width, args.height)
        sources = {
            f"native synthglass/1 ({'rendered' if args.native else 'hand-made'}, stored at training size)":
                NativeDataset(run, transform=transform),
            "GS3D export (stored at training size)": GS3DDataset(scratch / "gs3d", split="train", val_fraction=0.0,
                                                                 transform=transform),
            "GS3D at 1280 x 1024 (as the real data), resized": GS3DDataset(scratch / "gs3d-full", split="train",
                                                                           val_fraction=0.0, transform=transform),
            "GS3D at 1280 x 1024, resized, with cache_dir (after its first epoch)": GS3DDataset(
                scratch / "gs3d-full", split="train", val_fraction=0.0, transform=transform,
                cache_dir=scratch / "cache"),
        }
        rows = []
        for label, dataset in sources.items():
            if getattr(dataset, "cache", None) is not None:
                loader_rate(dataset, args.workers, args.batch, epochs=1)  # fills the cache
            rate = loader_rate(dataset, args.workers, args.batch)
            rows.append((f"loader: {label}", f"{args.workers} workers, batch {args.batch}", rate))
            print(f"{label}: {rate:.1f} samples/s", file=sys.stderr)
        if args.train_steps > 0:
            native_set = next(iter(sources.values()))
            rate = train_step_rate(native_set, args.train_batch, args.train_steps, args.device)
            rows.append(("training step: MonoGlass3D full, forward + loss + backward + AdamW",
                         f"{args.device}, batch {args.train_batch}", rate))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)

    # Other work on the machine slows every row alike: the load average says how busy it was.
    machine = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cpus, "
               f"load average {os.getloadavg()[0]:.1f} at the end")
    if args.device == "cuda":
        machine += f", {torch.cuda.get_device_name(0)}"
    lines = [
        f"Loader throughput at {args.width} x {args.height} vs the training step rate",
        "",
        f"- date: {datetime.date.today().isoformat()}; machine: {machine}; python {platform.python_version()}, "
        f"torch {torch.__version__}, numpy {np.__version__}",
        f"- command: python benchmarks/loader.py {' '.join(argv if argv is not None else sys.argv[1:])}".rstrip(),
        f"- {args.samples} samples per source, 2 epochs, first batch excluded",
        "",
        "| what | setting | samples/s |",
        "| --- | --- | ---: |",
        *[f"| {what} | {setting} | {rate:.3g} |" for what, setting, rate in rows],
    ]
    table = "\n".join(lines) + "\n"
    print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
