"""The CPU study's recipe against its encoder alone: images/s of `synthglass train --config
small_cpu` (validation included) and of the encoder's forward + backward + AdamW.

    python benchmarks/train_recipe.py --renders RUN [--steps 60] [--repeats 3]
                                      [--baseline-src DIR] [--set KEY=VALUE ...]
                                      [--out benchmarks/results_train_recipe.md]

Each measurement runs in its own process (python -m, so `--baseline-src`, another checkout of
synthglass, runs the same measurement with its own code): the recipe trains `--steps` steps of
configs/small_cpu.yaml on the native run `--renders` (resized to 112 x 84 on loading, batch 8,
2 torch threads on this machine) and ends with its validation pass, as `synthglass train
--max-steps` does; its images/s is steps x batch / the run's wall time (setup included: reading
the splits, building the model and any data cache). The encoder alone is the timm resnet18d at
channels (32, 64, 128, 256) of the small-cnn variant (the same features the model uses),
forward + backward of the sum of its outputs' means + AdamW, on random batches of the same size,
timed in the same process. Baseline and current processes alternate, `--repeats` times each;
the table gives medians and each run's values. `--set` overrides the recipe's config (both
codes), e.g. `--set train.threads=1`.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measure_encoder(batch: int, width: int, height: int, steps: int, warmup: int = 3) -> float:
    import timm
    import torch

    torch.manual_seed(0)
    encoder = timm.create_model("resnet18d", pretrained=False, features_only=True, out_indices=(2, 3, 4),
                                channels=(32, 64, 128, 256)).train()
    optimizer = torch.optim.AdamW(encoder.parameters(), lr=1e-3)
    images = torch.randn(batch, 3, height, width)
    for step in range(warmup + steps):
        if step == warmup:
            start = time.perf_counter()
        loss = sum(level.mean() for level in encoder(images))
        loss.backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
    return batch * steps / (time.perf_counter() - start)


def measure_recipe(renders: Path, steps: int, overrides: list[str]) -> dict:
    import torch

    from synthglass.engine.train import train
    from synthglass.engine.train_config import load_config

    import synthglass

    config_path = Path(synthglass.__file__).parent / "configs" / "small_cpu.yaml"
    config = load_config(config_path, [f"data.sources.0.root={renders}", f"train.max_steps={steps}",
                                       "train.progress=false", *overrides])
    with tempfile.TemporaryDirectory() as scratch, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = time.perf_counter()
        train(config, Path(scratch) / "run", device="cpu", origin=str(config_path))
        seconds = time.perf_counter() - start
    batch = config.data.batch_size
    encoder = measure_encoder(batch, config.data.width, config.data.height, steps=20)
    return {"recipe": steps * batch / seconds, "encoder": encoder, "seconds": seconds,
            "threads": torch.get_num_threads(), "torch": torch.__version__, "code": str(Path(synthglass.__file__).parents[1])}


def _machine() -> str:
    spec = importlib.util.spec_from_file_location("train_benchmark", ROOT / "benchmarks" / "train.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.machine()


def _run_child(source: Path, args) -> dict:
    env = {**os.environ, "PYTHONPATH": str(source)}
    command = [sys.executable, str(Path(__file__).resolve()), "--child", "--renders", str(args.renders),
               "--steps", str(args.steps)] + [f"--set={item}" for item in args.set]
    result = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise SystemExit(f"measurement with {source} failed:\n{result.stderr[-3000:]}")
    return json.loads(result.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--renders", type=Path, required=True, help="a native run (synthglass render) to train on")
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline-src", type=Path, default=None,
                        help="another synthglass checkout to measure in alternation with this one")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results_train_recipe.md")
    args = parser.parse_args(argv)
    if not args.renders.is_dir():
        print(f"error: --renders {args.renders} is not a folder (make one with synthglass render)", file=sys.stderr)
        return 2
    if args.child:
        print(json.dumps(measure_recipe(args.renders.resolve(), args.steps, args.set)))
        return 0
    codes = [("current", ROOT)] + ([("baseline", args.baseline_src.resolve())] if args.baseline_src else [])
    loads = [os.getloadavg()[0]]
    results: dict[str, list[dict]] = {name: [] for name, _ in codes}
    for _ in range(args.repeats):
        for name, source in reversed(codes):  # baseline first in each pair
            results[name].append(_run_child(source, args))
            loads.append(os.getloadavg()[0])
            print(f"{name}: {results[name][-1]}", file=sys.stderr)
    command = "python benchmarks/train_recipe.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    lines = [
        "The small_cpu recipe (small-cnn, 112 x 84, batch 8, validation included) against its encoder alone",
        "",
        f"- date: {datetime.datetime.now().isoformat(timespec='minutes')}; machine: {_machine()}; python "
        f"{platform.python_version()}, torch {results['current'][0]['torch']}, torch threads "
        f"{results['current'][0]['threads']}",
        f"- command: {command.strip()}",
        f"- 1-minute load average before and after each run: {', '.join(f'{x:.1f}' for x in loads)}",
        f"- {args.steps} steps per run, {args.repeats} runs per code, alternating; medians (each run's values)",
        "",
        "| code | recipe images/s | encoder alone images/s | recipe / encoder | run seconds |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name, runs in results.items():
        ratio = [r["recipe"] / r["encoder"] for r in runs]
        cell = lambda values, f: f"{statistics.median(values):{f}} ({', '.join(format(v, f) for v in values)})"  # noqa: E731
        lines.append(f"| {name} | {cell([r['recipe'] for r in runs], '.1f')} | {cell([r['encoder'] for r in runs], '.1f')}"
                     f" | {cell(ratio, '.2f')} | {cell([r['seconds'] for r in runs], '.1f')} |")
    report = "\n".join(lines) + "\n"
    print(report)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(report, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
