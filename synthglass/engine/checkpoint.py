"""Training checkpoints: plain dicts of tensors, numbers and strings, written atomically.

A checkpoint loads with `torch.load(path, map_location="cpu", weights_only=True)` (no pickled
objects): it holds

- `format`: "synthglass-checkpoint/1";
- `model_variant`, `model_config` (every `MonoGlass3DConfig` field), `train_config` (the resolved
  training config as a mapping) and `config_origin` (the file it came from);
- `model`, `optimizer`, `scheduler`, `scaler` state dicts (`scaler` empty without fp16);
- `rng`: {"torch": uint8 tensor, "cuda": [uint8 tensors]};
- `progress`: {"epoch", "batch", "step", "nonfinite_steps", "best_value", "best_epoch",
  "finished", "seconds"}: the next epoch and batch to run, the optimiser steps done, the selection
  state, and the training seconds of every process that trained the run up to this checkpoint.

Files are written to a temporary name in the same folder, flushed to disk, then renamed over
the target (`os.replace`), so a run killed while saving leaves the previous file intact.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import torch

from synthglass import atomic
from synthglass.errors import UserError
from synthglass.model import network

FORMAT = "synthglass-checkpoint/1"


class CheckpointError(UserError):
    """A checkpoint that is missing, unreadable, or made for another model."""


def save(path: Path | str, payload: dict) -> None:
    """Write `payload` to `path` atomically (temporary file, fsync, os.replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic.replacing(path, fsync=True) as temporary, open(temporary, "wb") as handle:
        torch.save({"format": FORMAT, **payload}, handle)


def load(path: Path | str) -> dict:
    """Read a checkpoint on the CPU (weights_only). Raises CheckpointError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:  # torch raises several types for unreadable or unsafe files; their text is torch's
        raise CheckpointError(f"{path}: not a readable synthglass checkpoint (give a best.pt or last.pt "
                              "written by synthglass train)") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise CheckpointError(f"{path}: format is {found!r}, expected {FORMAT!r} (a file written by "
                              "synthglass train)")
    for key in ("model_variant", "model_config", "model"):
        if key not in payload:
            raise CheckpointError(f"{path}: checkpoint has no {key!r}")
    return payload


def model_config_to_dict(config: network.MonoGlass3DConfig) -> dict:
    """Every field of a model config as plain values (tuples as lists)."""
    return {f.name: _plain(getattr(config, f.name)) for f in dataclasses.fields(config)}


def model_config_from_dict(data: dict, path: Path | str) -> network.MonoGlass3DConfig:
    """The model config saved in a checkpoint; unknown or missing fields are a CheckpointError."""
    fields = {f.name: f for f in dataclasses.fields(network.MonoGlass3DConfig)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise CheckpointError(f"{path}: model config has fields this code does not know: {unknown}")
    values = {name: tuple(value) if isinstance(value, list) else value for name, value in data.items()}
    return network.MonoGlass3DConfig(**values)


def _plain(value):
    return list(value) if isinstance(value, tuple) else value


def config_differences(saved: dict, wanted: dict) -> list[str]:
    """`field: saved != wanted` for every field that differs between two plain model configs."""
    names = sorted(set(saved) | set(wanted))
    return [f"{name}: {saved.get(name)!r} != {wanted.get(name)!r}"
            for name in names if saved.get(name) != wanted.get(name)]


def check_compatible(payload: dict, path: Path | str, variant: str,
                     config: network.MonoGlass3DConfig, origin: str) -> None:
    """Raise CheckpointError, naming both configs, unless the checkpoint holds this architecture.

    The comparison is field by field over the model configs (the variant name alone may hide
    overrides); `normalize_input` is excluded (the engine sets it).
    """
    saved = dict(payload["model_config"])
    wanted = model_config_to_dict(config)
    saved.pop("normalize_input", None)
    wanted.pop("normalize_input", None)
    differences = config_differences(saved, wanted)
    if differences:
        shown = "; ".join(differences[:6]) + (f"; ... {len(differences) - 6} more" if len(differences) > 6 else "")
        raise CheckpointError(
            f"{path} holds model variant {payload['model_variant']!r} (config "
            f"{payload.get('config_origin', '?')}), but {origin} asks for variant {variant!r}: "
            f"checkpoint != config in {shown}"
        )


def rng_state() -> dict:
    """The torch CPU and CUDA generator states (the engine uses no other global generator)."""
    return {
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
    }


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    if torch.cuda.is_available() and state.get("cuda"):
        if len(state["cuda"]) == torch.cuda.device_count():
            torch.cuda.set_rng_state_all(state["cuda"])
