"""`synthglass train`: train (pretrain, fine-tune with --init, or resume) from a YAML config."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "train"
HELP = "train MonoGlass3D from a YAML config (fine-tune with --init, continue with --resume)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, required=True,
                        help="training config: a YAML file or a packaged name (synthglass configs)")
    parser.add_argument("--init", type=Path, default=None,
                        help="start from the weights of this checkpoint (fine-tuning from pretraining)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --out from its last.pt exactly where it stopped")
    parser.add_argument("--out", type=Path, default=None, help="run folder (default: runs/<config name>)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config field, dotted keys, YAML values (repeatable), "
                             "e.g. --set optim.lr=1e-4 --set data.sources.0.root=renders/x")
    parser.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"],
                        help="auto: the local rank's GPU when CUDA is available, else CPU")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch CPU threads per process (overrides train.threads; default all cores)")
    parser.add_argument("--print-config", action="store_true",
                        help="print the resolved config (after --set), every field with its docstring, and exit")


def run(args: argparse.Namespace) -> int:
    from synthglass.engine import train_config  # deferred: loads torch
    from synthglass.engine.train import train  # deferred: loads torch

    overrides = list(args.overrides)
    if args.threads is not None:
        overrides.append(f"train.threads={args.threads}")
    config = train_config.load_config(args.config, overrides)
    if args.print_config:
        print(train_config.documented_config(config), end="")
        return 0
    out = args.out if args.out is not None else Path("runs") / args.config.stem
    summary = train(config, out, init=args.init, resume=args.resume, device=args.device,
                    origin=str(args.config))
    if summary["is_main"]:
        print(closing_line(summary, config.train.select_metric))
    return 0


def closing_line(summary: dict, select_metric: str) -> str:
    """What was trained and where its checkpoints are."""
    out = Path(summary["out"])
    steps = summary["steps"]
    done = f"{steps} step{'s' if steps != 1 else ''} in {summary['seconds']:.1f} s"
    if summary["best_value"] is None:
        best = "no best.pt (nothing was validated)"
    else:
        best = (f"best {out / 'best.pt'} ({select_metric} {summary['best_value']:.4f} after epoch "
                f"{summary['best_epoch'] + 1})")
    return f"trained {done}; {best}; last {out / 'last.pt'}"
