"""The typed training configuration (`configs/*.yaml`): model, loss, data, optimiser, scheduler, loop.

Every field is a `typed_config.setting` with its docstring and its allowed bounds or options,
checked on parsing (`--print-config` shows them); fields
that do not change what a run computes are marked `run_only`, those a resumed run may change
`resumable` (`synthglass.identity`). A run writes its resolved configuration to `<run>/config.yaml`
and every checkpoint holds it, so evaluation rebuilds exactly what was trained. Unknown keys are
errors naming the file and the key. Any field can be overridden from the command line with
`--set dotted.key=value` (values parsed as YAML: `--set optim.lr=1e-4`,
`--set data.sources.0.root=renders/x`, `--set 'data.sources=[{kind: gs3d, root: data/gs3d}]'`).

Settings the paper does not give are this project's choices, marked "(project choice)".
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from synthglass import resources, typed_config
from synthglass.engine.losses import LossConfig
from synthglass.errors import UserError
from synthglass.model import network
from synthglass.typed_config import FieldError, section, setting


@dataclass
class ModelSection:
    """Which network to train: a named variant of `synthglass.model.network` plus field changes."""

    variant: str = setting(
        "full",
        "`full` (the paper's model), `seg-only` (no plane layers) or `tiny` (tests).",
        options=tuple(network.VARIANTS))
    overrides: dict[str, Any] = setting(
        {},
        "Changes to the variant's `MonoGlass3DConfig` fields, e.g. `{adaptive_fusion: false}` for"
        " an ablation row. `normalize_input` is set by the engine (the data pipeline normalises).")
    backbone_weights: str | None = setting(
        None,
        "Local Depth Anything V2 ViT-S (or DINOv2 ViT-S/14) checkpoint for the encoder; the paper"
        " initialises from Depth Anything V2. None keeps a random encoder (with a warning). "
        "Ignored when the run starts from `--init` or `--resume` (the checkpoint holds every "
        "weight).", resumable=True)

    def resolved(self) -> network.MonoGlass3DConfig:
        """The full architecture config: the variant's factory with `overrides` applied."""
        return resolve_model_config(self.variant, self.overrides)


@dataclass
class SourceSection:
    """One dataset of the training mixture."""

    kind: Literal["native", "gs3d"] = setting(
        doc="`native`: a `synthglass render` run folder; `gs3d`: a GS3D root with train/ and test/.")
    root: str = setting(doc="Folder of the dataset (relative paths are relative to the working directory).")
    weight: float = setting(
        1.0,
        "Mixture weight: the share of training samples drawn from this source is weight / (sum of"
        " weights) (weights are normalised). 0: validation only (e.g. watch the real validation "
        "split while training on renders alone).", 0.0)
    name: str | None = setting(None, "Label in logs and metrics (default: the root folder's name).")
    make: str | None = setting(None, "Command that creates `root`, shown when the folder is missing.")
    depth_from_planes: bool | None = setting(
        None,
        "After resizing, recompute glass depth from the (nearest-resized) plane labels and the "
        "scaled K instead of resizing the stored depth by nearest neighbour. None: True for "
        "native renders (their depth is plane-derived), False for GS3D (as the real data's "
        "reference loader).")
    validate: bool = setting(
        True,
        "Check every sample as it is read (files present, sizes agree, finite K and planes, a "
        "plane for every glass id). false: for a large set already checked with `synthglass "
        "validate`; its samples are read without these checks (a file that cannot be parsed is "
        "still an error, and `data.skip_bad` still skips it), so an inconsistent sample is "
        "trained on as it is.", run_only=True)

    @property
    def label(self) -> str:
        return self.name or Path(self.root).name or self.root

    @property
    def recompute_depth(self) -> bool:
        return self.kind == "native" if self.depth_from_planes is None else self.depth_from_planes


@dataclass
class DataSection:
    """Datasets, splits, sizes and augmentation."""

    sources: list[SourceSection] = setting(
        [],
        "The training mixture (at least one source). Every source's validation split is evaluated"
        " separately every `train.val_every` epochs; test splits are never read by training.")
    width: int = setting(
        630,
        "Training and evaluation image width in pixels (the paper: 630), a multiple of 14.", 14)
    height: int = setting(
        504,
        "Training and evaluation image height in pixels (the paper: 504), a multiple of 14.", 14)
    batch_size: int = setting(
        4,
        "Images per process and step (project choice: 4 per GPU; the paper trains on 4 GPUs and "
        "does not give its batch size).", 1)
    val_batch_size: int | None = setting(None, "Images per validation step (default: batch_size).", 1)
    num_workers: int = setting(
        4,
        "DataLoader worker processes per training process (0: load in the main process).", 0, run_only=True)
    val_fraction: float = setting(
        0.1,
        "Share of each source's training data held out as its validation split (whole sequences "
        "for GS3D, whole scene seeds for renders: the datasets' deterministic split); its sum "
        "with `native_test_fraction` is below 1.", 0.0, 1.0, hi_open=True)
    native_test_fraction: float = setting(
        0.1,
        "Share of a render run held out as its test split (by the split key of the sample index; "
        "keep it equal to the `synthglass export --test-fraction` of its GS3D export).",
        0.0, 1.0, hi_open=True)
    real_fraction: float = setting(
        1.0,
        "Share of the training split of every GS3D (real) source that is used, a deterministic "
        "subset (nested: a smaller fraction is a subset of a larger one) for data-size ablations.",
        0.0, 1.0, lo_open=True)
    real_fraction_unit: Literal["sequence", "frame"] = setting(
        "sequence",
        "What `real_fraction` counts: whole sequences (frames of a sequence are near-duplicates, "
        "so this measures data size honestly) or single frames.")
    max_samples: int | None = setting(
        None,
        "At most this many training samples per source (a deterministic subset), None: all.", 1)
    max_val_samples: int | None = setting(
        None, "At most this many validation samples per source, None: all.", 1)
    samples_per_epoch: int | None = setting(
        None,
        "Samples drawn from the mixture per epoch (default: the summed size of the training "
        "splits). With several sources, each sample's source is drawn by weight.", 1)
    mix_per_batch: bool = setting(
        False,
        "false: the weights hold exactly per epoch and per batch on average (each position's "
        "source drawn from a shuffled epoch schedule). true: every batch of every process holds "
        "exactly round(weight share x batch_size) samples of each source (largest remainders when"
        " the rounded counts do not sum to batch_size; exact ties rotate between the tied sources"
        " from batch to batch), so each source's epoch share is its per-batch count / batch_size."
        " A source that would get 0 samples per batch is an error. Deterministic from train.seed "
        "and resumed exactly; it changes the data order, so a run keeps the value it started "
        "with.", added_later=True)
    hflip: float = setting(
        0.5,
        "Probability of a horizontal flip (labels, plane angles and K flip with the image).", 0.0, 1.0)
    vflip: float = setting(
        0.5,
        "Probability of a vertical flip (project choice: 0.5, as the paper's reference code "
        "trains).", 0.0, 1.0)
    photometric: bool = setting(True, "Random brightness, contrast, saturation and hue changes (image only).")
    cache_dir: str | None = setting(
        None,
        "Folder for parsed GS3D frames (one subfolder per source): the text tables of a real 1280"
        " x 1024 frame dominate its loading time; later epochs read the cache. None: no cache.", run_only=True)
    sample_cache: bool = setting(
        True,
        "Keep every training and validation sample read and resized in the run folder "
        "(sample_cache/, .npy, 37 bytes per pixel at the training size) after its first read, so "
        "later epochs only augment (synthglass.data.sample_cache). Same samples either way.",
        run_only=True, added_later=True)
    sample_cache_dir: str | None = setting(
        None,
        "Folder for the sample cache instead of the run folder: runs on the same data can share it "
        "(entries are named by their source files and the resize settings). None: <run>/sample_cache.",
        run_only=True, added_later=True)
    skip_bad: bool = setting(
        False,
        "Replace a sample whose files are unreadable by another one (counted and logged) instead "
        "of stopping the run.")

    def __post_init__(self):
        """The rules that are not a field's bounds (those are declared on the fields)."""
        for name in ("width", "height"):
            if getattr(self, name) % 14:
                raise FieldError(name, getattr(self, name), "must be a multiple of 14 (the ViT patch)")
        if self.native_test_fraction + self.val_fraction >= 1.0:
            raise FieldError("val_fraction", self.val_fraction, "native_test_fraction + val_fraction must be "
                             f"below 1 (native_test_fraction = {self.native_test_fraction})")
        labels = [source.label for source in self.sources]
        if len(set(labels)) != len(labels):
            raise FieldError("sources", labels, "sources need distinct names (set `name` per source)")


@dataclass
class OptimSection:
    """AdamW with two parameter groups (the paper: backbone 5e-6, the rest 5e-5)."""

    backbone_lr: float = setting(5e-6, "Learning rate of the DINOv2 encoder (0 freezes it).", 0.0)
    lr: float = setting(5e-5, "Learning rate of every other layer (0 freezes them).", 0.0)
    weight_decay: float = setting(
        0.01,
        "AdamW weight decay, both groups (project choice: PyTorch's AdamW default).", 0.0)
    betas: tuple[float, float] = setting((0.9, 0.999), "AdamW betas (PyTorch's defaults).")
    grad_clip: float | None = setting(
        1.0,
        "Clip the global gradient norm to this value (project choice), None: no clipping.",
        0.0, lo_open=True)


@dataclass
class SchedulerSection:
    """Reduce-on-plateau: lr x factor when `monitor` has not improved for `patience` epochs."""

    factor: float = setting(
        0.95, "Multiplicative decay (the paper: 0.95).", 0.0, 1.0, lo_open=True, hi_open=True)
    patience: int = setting(8, "Validations without improvement before a decay (the paper: 8 epochs).", 0)
    monitor: str = setting(
        "val/loss",
        'Quantity watched (project choice; the paper says "the loss"): `val/loss` is the total '
        "loss on the validation splits, the mean over sources. Any key of the validation log "
        "works, e.g. `val/iou`, `val/<source>/abs_rel`.")
    mode: Literal["min", "max"] = setting(
        "min",
        "Whether `monitor` improves downwards (losses, errors) or upwards (IoU, delta1).")


@dataclass
class TrainSection:
    """The loop: length, validation, checkpoints, precision, threads, robustness."""

    epochs: int = setting(230, "Epochs (the paper: 230).", 1, resumable=True)
    max_steps: int | None = setting(
        None,
        "Stop after this many optimiser steps in total (smoke runs, benchmarks), None: no limit.", 1,
        resumable=True)
    val_every: int = setting(1, "Validate every this many epochs (and after the last one).", 1)
    stop_patience: int | None = setting(
        None,
        "The plateau rule: stop when this many validations in a row have not improved "
        "`select_metric` (its best stays best.pt); `epochs` is then only the upper bound, and a run "
        "it stopped stays stopped when resumed. None: always run `epochs`.", 1, added_later=True)
    select_metric: str = setting(
        "val/loss",
        "Validation quantity that picks `best.pt` (project choice: the validation total loss).")
    select_mode: Literal["min", "max"] = setting(
        "min",
        "Whether a smaller or a larger `select_metric` is better.")
    checkpoint_every: int = setting(
        0,
        "Also write `last.pt` every this many steps inside an epoch (0: at epoch ends only).", 0,
        run_only=True)
    log_every: int = setting(1, "Write a CSV / TensorBoard row every this many steps.", 1, run_only=True)
    seed: int = setting(
        0,
        "Seed of model initialisation, data order and augmentation (each derived from it).")
    amp: Literal["auto", "off", "bf16", "fp16"] = setting(
        "auto",
        "Mixed precision on GPU: auto picks bf16 where supported, else fp16 with loss scaling. "
        "Always off on CPU.")
    threads: int | None = setting(
        None,
        "torch CPU threads per process (None: all cores, divided among local processes).", 1, run_only=True)
    max_nonfinite_steps: int = setting(
        20,
        "A NaN or Inf loss (or gradient) skips its step; the run stops with an error after this "
        "many skipped steps.", 0)
    progress: bool = setting(
        True,
        "Progress bar per epoch (rank 0 only) with the loss and images/s.", run_only=True)


@dataclass
class TrainConfig:
    """A whole training run."""

    description: str = setting("", "Free text: what the run is for.", run_only=True)
    model: ModelSection = section(ModelSection, "Which network to train.")
    loss: LossConfig = section(
        LossConfig,
        "Loss weights and terms (`synthglass.engine.losses.LossConfig`; the paper's defaults).")
    data: DataSection = section(DataSection, "Datasets, splits, sizes and augmentation.")
    optim: OptimSection = section(OptimSection, "AdamW with two parameter groups.")
    scheduler: SchedulerSection = section(SchedulerSection, "Reduce-on-plateau learning-rate decay.")
    train: TrainSection = section(TrainSection, "The loop: length, validation, checkpoints, precision.")


def resolve_model_config(variant: str, overrides: dict) -> network.MonoGlass3DConfig:
    """The variant's config with `overrides` (typed against MonoGlass3DConfig); the data pipeline
    hands the network ImageNet-normalised images, so `normalize_input` is always False."""
    hints = typing.get_type_hints(network.MonoGlass3DConfig)
    changes = {}
    for name, value in overrides.items():
        if name not in hints:
            raise typed_config.ConfigError(f"model.overrides.{name}", f"unknown key model.overrides.{name}; "
                                    f"known keys: {sorted(hints)}")
        if name == "normalize_input":
            continue
        changes[name] = typed_config.parse_value(hints[name], value, f"model.overrides.{name}")
    changes["normalize_input"] = False
    return network.VARIANTS[variant](**changes)


def config_from_dict(data, origin: str = "<dict>") -> TrainConfig:
    """A checked TrainConfig from a mapping; `origin` names the file in errors. Raises UserError."""
    try:
        config = typed_config.parse_dataclass(TrainConfig, data)
        config.model.resolved()  # unknown or ill-typed overrides fail here, with the file named
    except typed_config.ConfigError as error:
        raise UserError(f"{origin}: {error.message}") from None
    return config


def config_to_dict(config: TrainConfig) -> dict:
    """Plain YAML-safe mapping of a config (the inverse of `config_from_dict`)."""
    return typed_config.to_plain(config)


def load_config(path: Path | str, overrides: list[str] = ()) -> TrainConfig:
    """Read a YAML config (a file, or a packaged config by name) and apply `--set` overrides in
    order. Raises UserError."""
    path = resources.config_file(path)
    data = typed_config.load_yaml(path, f"config file not found: {path}")
    return typed_config.apply_overrides(data, TrainConfig, overrides, config_from_dict, str(path))


def dump_config(config: TrainConfig) -> str:
    """YAML text of a config, every field present (what `<run>/config.yaml` holds)."""
    return yaml.safe_dump(config_to_dict(config), sort_keys=False, default_flow_style=None)


def documented_config(config: TrainConfig) -> str:
    """YAML text of a config with every field's docstring as a comment (`--print-config`)."""
    return typed_config.documented_yaml(TrainConfig, config_to_dict(config))
