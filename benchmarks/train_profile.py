"""Profile of one CPU training step, by operator and by module (forward and backward).

    python benchmarks/train_profile.py [--cases small-cnn:112x84:8,full:630x504:1] [--steps 2]
                                       [--warmup 1] [--top 20] [--out benchmarks/results_train_profile.md]

For each case (variant:WIDTHxHEIGHT:batch) a model of that variant (random weights) takes
`--warmup` steps, then `--steps` steps under torch.profiler on one fixed batch of hand-made
samples (tests/examples.py, configs/small_cpu.yaml's loss settings for small-cnn, the defaults
otherwise): forward, loss, backward, gradient clipping and AdamW, as `synthglass train` runs them.

- By module: every forward operator is attributed to the innermost part it ran in (encoder,
  each fusion stage, each attention stack, each head, the loss), and every backward operator to
  the part whose forward operator created it (autograd's sequence numbers), so a part's
  backward time is that of its own gradients.
- By operator: torch.profiler's self CPU time per aten operator, forward and backward together.
Times are means per step, in milliseconds. Writes a markdown report with the machine, command,
date and load average.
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
from collections import defaultdict
from pathlib import Path

import torch
from torch.autograd.profiler import record_function
from torch.profiler import ProfilerActivity, profile

from synthglass.engine import loaders
from synthglass.engine.losses import LossConfig, monoglass3d_loss
from synthglass.engine.train_config import load_config
from synthglass.model import network

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "synthglass" / "configs" / "small_cpu.yaml"
PREFIX = "part::"


def _train_benchmark():
    """benchmarks/train.py as a module (its hand-made run and machine line)."""
    spec = importlib.util.spec_from_file_location("train_benchmark", ROOT / "benchmarks" / "train.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def parts_of(model: network.MonoGlass3D) -> dict[str, torch.nn.Module]:
    """The model's parts as reported: encoder, fusion stages, attention stacks, heads."""
    parts = {"encoder": model.backbone}
    for index, stage in enumerate(model.fusion):
        parts[f"fusion {index + 1}"] = stage
    attention = model.attention
    for name in ("seg_self_attention", "seg_projection", "plane_encoder", "plane_decoder"):
        if getattr(attention, name) is not None:
            parts[f"attention: {name}"] = getattr(attention, name)
    for name, head in model.heads.items():
        parts[f"head: {name}"] = head
    return parts


def label_parts(model: network.MonoGlass3D) -> list:
    """Forward hooks that open a profiler range per part (closed by its forward's end)."""
    handles = []
    for name, module in parts_of(model).items():
        ranges: list = []

        def enter(_module, _inputs, ranges=ranges, name=name):
            ranges.append(record_function(PREFIX + name))
            ranges[-1].__enter__()

        def leave(_module, _inputs, _output, ranges=ranges):
            ranges.pop().__exit__(None, None, None)

        handles.append(module.register_forward_pre_hook(enter))
        handles.append(module.register_forward_hook(leave))
    return handles


def _batch(run: Path, variant: str, width: int, height: int, batch: int) -> tuple[dict, LossConfig]:
    overrides = [f"data.sources.0.root={run}", f"model.variant={variant}", f"data.width={width}",
                 f"data.height={height}", f"data.batch_size={batch}"]
    config = load_config(CONFIG, overrides)
    loss = config.loss if variant == "small-cnn" else LossConfig()
    splits = loaders.build_splits(config.data, str(CONFIG))
    mixture = loaders.training_mixture(config.data, splits, 0, str(CONFIG))
    mixture.set_epoch(0)
    model_config = config.model.resolved() if variant == "small-cnn" else network.VARIANTS[variant]()
    return loaders.collate([mixture[i] for i in range(batch)]), loss, model_config


def profile_case(run: Path, variant: str, width: int, height: int, batch: int, steps: int,
                 warmup: int) -> dict:
    data, loss_config, model_config = _batch(run, variant, width, height, batch)
    torch.manual_seed(0)
    model = network.MonoGlass3D(model_config).train()
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4)

    def step():
        output = model(data["image"])
        with record_function(PREFIX + "loss"):
            losses = monoglass3d_loss(output, data, loss_config)
        losses["total"].backward()
        with record_function(PREFIX + "optimiser"):
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            optimizer.step()
            optimizer.zero_grad(set_to_none=True)

    for _ in range(warmup):
        step()
    handles = label_parts(model)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(steps):
            with record_function("step"):
                step()
    for handle in handles:
        handle.remove()
    return summarise(prof.events(), steps)


def _in_backward(event) -> bool:
    parent = event.cpu_parent
    while parent is not None:
        if parent.name.startswith("autograd::engine::evaluate_function:"):
            return True
        parent = parent.cpu_parent
    return False


def summarise(events, steps: int) -> dict:
    """Per part: forward and backward ms per step; per operator: self ms per step; step ms."""
    ranges = sorted(((e.time_range.start, e.time_range.end, e.name[len(PREFIX):]) for e in events
                     if e.name.startswith(PREFIX)), key=lambda r: (r[0], -r[1]))
    step_ms = sum(e.cpu_time_total for e in events if e.name == "step") / 1000 / steps

    def innermost(start: float) -> str | None:
        found = None
        for first, last, name in ranges:  # sorted by start: a later match is nested deeper
            if first > start:
                break
            if first <= start <= last:
                found = name
        return found

    forward = defaultdict(float)
    part_of_sequence: dict[int, str] = {}
    backward = defaultdict(float)
    operators = defaultdict(float)
    for event in events:
        if event.name.startswith("aten::"):
            operators[event.name] += event.self_cpu_time_total
    for event in events:
        if not event.name.startswith("aten::") or event.cpu_parent is None:
            continue
        part = innermost(event.time_range.start) or "other"
        # Autograd numbers the op that records a node, often a nested one (linear -> addmm).
        if event.sequence_nr >= 0 and not _in_backward(event):
            part_of_sequence.setdefault(event.sequence_nr, part)
        parent = event.cpu_parent
        if parent.name.startswith(PREFIX) or parent.name == "step":
            forward[part] += event.cpu_time_total  # top-level ops only: children are inside their time
    for event in events:
        if event.name.startswith("autograd::engine::evaluate_function:"):
            part = part_of_sequence.get(event.sequence_nr, "other")
            backward[part] += event.cpu_time_total
    scale = 1 / 1000 / steps
    parts = sorted(set(forward) | set(backward), key=lambda p: -(forward[p] + backward[p]))
    return {"step_ms": step_ms,
            "parts": [(p, forward[p] * scale, backward[p] * scale) for p in parts],
            "operators": sorted(((name, value * scale) for name, value in operators.items()),
                                key=lambda item: -item[1])}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="small-cnn:112x84:8,full:630x504:1",
                        help="comma-separated variant:WIDTHxHEIGHT:batch")
    parser.add_argument("--steps", type=int, default=2)
    parser.add_argument("--warmup", type=int, default=1)
    parser.add_argument("--top", type=int, default=20, help="operators listed per case")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results_train_profile.md")
    args = parser.parse_args(argv)
    bench = _train_benchmark()
    load_before = os.getloadavg()[0]
    command = "python benchmarks/train_profile.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    lines = [
        "Profile of a CPU training step (forward, loss, backward, clipping, AdamW), fp32",
        "",
        f"- date: {datetime.date.today().isoformat()}; machine: {bench.machine()}; python "
        f"{platform.python_version()}, torch {torch.__version__}, torch threads {torch.get_num_threads()}",
        f"- command: {command.strip()}",
        f"- 1-minute load average when it started: {load_before:.1f}",
        f"- milliseconds per step, mean of {args.steps} profiled steps after {args.warmup}",
    ]
    with tempfile.TemporaryDirectory() as scratch:
        for number, case in enumerate(args.cases.split(",")):
            variant, size, batch = case.split(":")
            width, height = (int(v) for v in size.split("x"))
            run = bench.make_run(Path(scratch) / f"data{number}", int(batch) * 2 + 4, width, height)
            result = profile_case(run, variant, width, height, int(batch), args.steps, args.warmup)
            print(f"{case}: step {result['step_ms']:.0f} ms", file=sys.stderr)
            lines += ["", f"### {variant} at {width} x {height}, batch {batch}: step {result['step_ms']:.0f} ms", "",
                      "| part | forward | backward | both | share of step |", "| --- | ---: | ---: | ---: | ---: |"]
            for part, fwd, bwd in result["parts"]:
                lines.append(f"| {part} | {fwd:.1f} | {bwd:.1f} | {fwd + bwd:.1f} | "
                             f"{100 * (fwd + bwd) / result['step_ms']:.0f} % |")
            lines += ["", "| operator (self time) | ms | share of step |", "| --- | ---: | ---: |"]
            for name, value in result["operators"][:args.top]:
                lines.append(f"| {name} | {value:.1f} | {100 * value / result['step_ms']:.0f} % |")
    report = "\n".join(lines) + "\n"
    print(report)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(report, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
