"""The typed configuration of a domain-gap study (`configs/domain_gap*.yaml`, `synthglass ablate`).

A study trains MonoGlass3D in several ways and evaluates every run ("cell") on the same test
split of the target domain: the real dataset (GS3D layout), or, for tests and CPU demos, a
stand-in *proxy target domain* rendered from a deliberately different scene family and exported
to GS3D, labelled as a proxy in every output. Unknown keys are errors naming the file and the
key; `--set dotted.key=value` overrides any field (YAML values), as for training configs. Every
field is a `typed_config.setting` with its docstring and bounds, checked on parsing
(`--print-config` shows them).

Data paths are relative to the working directory (as in training configs); `base_train` is
looked up beside the study config first (`synthglass.resources`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from synthglass import family_config, identity, resources, typed_config
from synthglass.errors import UserError
from synthglass.job.worker import RenderSettings
from synthglass.labels.compute import LABEL_RULE
from synthglass.render.scene_spec import IMAGE_METHOD
from synthglass.study.recipes import RECIPES, SYNTHETIC_RECIPES
from synthglass.typed_config import bounds_of, section, setting

Source = Literal[tuple(RECIPES)]
"""A way to train a cell (`recipes.RECIPES`)."""
SyntheticSource = Literal[SYNTHETIC_RECIPES]
"""A way to train a cell that uses renders."""

PROXY_LABEL = "proxy target domain, not real data"
"""What every output says about a study whose target domain is the rendered stand-in."""


def _members_setting():
    """The `members` field of the proxy and synthetic sections."""
    return setting(None, "Of a mix family, the members drawn (their file stems, e.g. [corridor, atrium]; "
                         "weights kept); null: all of them. Lets the renders and the proxy target use "
                         "disjoint families.")


@dataclass
class RenderSection:
    """How a render set is made (`synthglass.job.worker.RenderSettings` plus job options; the
    defaults are those of `synthglass render`)."""

    width: int = setting(RenderSettings.width, "Image width in pixels (the paper trains at 630).",
                         **bounds_of(RenderSettings, "width"))
    height: int = setting(RenderSettings.height, "Image height in pixels (the paper trains at 504).",
                          **bounds_of(RenderSettings, "height"))
    spp: int = setting(RenderSettings.spp, "Samples per pixel of the path tracer (the default of "
                       "`synthglass render`).", **bounds_of(RenderSettings, "spp"))
    max_depth: int = setting(RenderSettings.max_depth, "Longest light path (light must pass glass).",
                             **bounds_of(RenderSettings, "max_depth"))
    rr_depth: int = setting(RenderSettings.rr_depth, "Path depth from which Russian roulette may end paths "
                            "(`synthglass render --rr-depth`).", added_later=True,
                            **bounds_of(RenderSettings, "rr_depth"))
    denoise: bool = setting(
        RenderSettings.denoise,
        "Open Image Denoise on the image (labels are never denoised), as `synthglass render` does by "
        "default.", added_later=True)
    workers: int = setting(1, "Render processes on this machine.", 1, run_only=True)
    variant: str | None = setting(
        None,
        "Mitsuba variant (None: automatic, see `synthglass render --variant`).", run_only=True)

    def settings(self) -> RenderSettings:
        """The render job's settings (the fields above keep their bounds)."""
        return RenderSettings(width=self.width, height=self.height, spp=self.spp, max_depth=self.max_depth,
                              rr_depth=self.rr_depth, denoise=self.denoise)

    def identity(self) -> dict:
        """What decides the pixels and labels, not how the job was run: the settings, the image
        method and the label rule (so a pool made by an older method or rule is never reused)."""
        settings = identity.result_identity(RenderSection, typed_config.to_plain(self))
        return {**settings, "method": IMAGE_METHOD, "labels": LABEL_RULE}


@dataclass
class RealSection:
    """The target domain: a GS3D root with train/ and test/."""

    root: str | None = setting(
        None,
        "Folder of the real dataset (GS3D layout, docs/CONVENTIONS.md). For a proxy target it may"
        " be null: the proxy is then built in `<out>/cache/proxy_target/`.")
    proxy: bool = setting(
        False,
        "The folder holds (or will hold) the rendered proxy target domain, not real data; implied"
        ' by a `proxy_target` section. Outputs then say "proxy target domain, not real data".')


@dataclass
class ProxyTargetSection:
    """How the stand-in target domain is made when its folder is missing: a scene family (with
    changes that set it apart from the synthetic family), rendered and exported to GS3D."""

    family: str = setting(
        "default",
        "Scene family file, or a packaged family's name (`synthglass families`).")
    members: list[str] | None = _members_setting()
    changes: dict[str, Any] = setting(
        {},
        "Nested keys merged into the family (e.g. `{lighting: {mode: night}}`): what makes the "
        "proxy domain differ from the renders the models are trained on. Validated as a family "
        "file.")
    n: int = setting(64, "Frames rendered (split into train/ and test/ by the export).", 2)
    seed: int = setting(1000, "Run seed of the proxy render (keep it apart from the synthetic family's).")
    test_fraction: float = setting(0.25, "Share of frames in test/ (the split every cell is evaluated on).",
                                   0.0, 1.0, lo_open=True, hi_open=True)
    frames_per_sequence: int = setting(
        4,
        "Consecutive frames grouped into one GS3D sequence, so that validation and "
        "`real_fraction` work on sequences as with the real dataset.", 1)
    render: RenderSection = section(RenderSection, "How the proxy target's frames are rendered.")


@dataclass
class SyntheticSection:
    """The renders that pretrain (or are mixed into) the models."""

    family: str = setting(
        "default",
        "Scene family file, or a packaged family's name (`synthglass families`).")
    members: list[str] | None = _members_setting()
    seed: int = setting(0, "Run seed of the renders (every size is a prefix of the same run).")
    size: int | None = setting(
        None,
        "Training images of the synthetic set used by the source, real-budget and knob rows "
        "(default: the largest of `matrix.synthetic_sizes`).", 1)
    render: RenderSection = section(RenderSection, "How the synthetic renders are made.")


@dataclass
class StageSection:
    """Overrides of the training config for one stage (`--set` syntax: `key=value`)."""

    set: list[str] = setting([], "")


@dataclass
class MatrixSection:
    """Which cells the study runs (rows of its tables)."""

    sources: list[Source] = setting(
        list(RECIPES),
        "Source rows (each at every real fraction, synthetic_only once).")
    real_fractions: list[float] = setting(
        [0.1, 0.25, 0.5, 1.0],
        "Shares of the real training split (nested subsets of whole sequences, "
        "data.real_fraction).", 0.0, 1.0, lo_open=True)
    synthetic_sizes: list[int] = setting(
        [],
        "Training images of the synthetic scale rows (empty: no scale study).", 1)
    scale_sources: list[SyntheticSource] = setting(
        ["synthetic_only", "pretrain_finetune"],
        "Sources of the scale rows.")
    scale_real_fraction: float | None = setting(
        None,
        "Real fraction of the scale rows that use real data (default: the smallest real "
        "fraction).", 0.0, 1.0, lo_open=True)
    knobs: list[str] = setting(
        [],
        'Scene-family knobs (synthglass.family_config.KNOBS) switched off one at a time, or ["all"].')
    knob_sources: list[SyntheticSource] = setting(
        ["synthetic_only"],
        "Sources of the leave-one-out rows (synthetic_only measures what each knob buys "
        "zero-shot).")
    knob_real_fraction: float | None = setting(
        None,
        "Real fraction of the knob rows that use real data (default: the smallest real fraction).",
        0.0, 1.0, lo_open=True)
    knob_synthetic_size: int | None = setting(
        None,
        "Training images of every pool of the leave-one-out rows, the every-knob baseline row "
        "included (default: synthetic.size); smaller than the main pool keeps the knob-off renders "
        "affordable.", 1)
    seeds: list[int] = setting(
        [0],
        "Training seeds: every cell runs once per seed; tables show mean ± standard deviation.")
    share_pretraining: bool = setting(
        False,
        "Outside the main pool (the scale rows' other sizes, the knob rows' pools) every seed "
        "fine-tunes from one pretraining, the first seed's: their spread is then the fine-tuning's "
        "alone (results.md's `± over` column says so per row). False: every seed pretrains.")
    mix_ratio: float = setting(
        0.5,
        "Share of synthetic samples drawn into each epoch (and so, on average, each batch) of a "
        "`mixed` cell; the rest are real.", 0.0, 1.0, lo_open=True, hi_open=True)

    def __post_init__(self):
        for name in ("sources", "seeds", "scale_sources", "knob_sources", "real_fractions", "synthetic_sizes",
                     "knobs"):
            values = getattr(self, name)
            if len(set(values)) != len(values):
                raise ValueError(f"{name} = {values}: has repeated entries")
        if not self.sources:
            raise ValueError("sources is empty: name at least one of " + ", ".join(RECIPES))
        if not self.seeds:
            raise ValueError("seeds is empty: name at least one training seed")

    @property
    def smallest_fraction(self) -> float:
        return min(self.real_fractions) if self.real_fractions else 1.0


@dataclass
class EvalSection:
    """The test pass of every cell (`synthglass eval` on the target's test split)."""

    batch_size: int = setting(4, "Images per forward pass.", 1)
    workers: int = setting(0, "DataLoader processes.", 0)


@dataclass
class ReportSection:
    """What results.md and the plots show."""

    table_metrics: list[str] = setting(
        [
        "iou", "f1", "seg_mae", "ber", "abs_rel", "depth_mae", "rmse", "delta1", "delta2", "delta3"],
        "Metric columns of results.md (flat names of `synthglass.engine.evaluate.METRIC_NAMES`).")
    plot_metrics: list[str] = setting(
        ["iou", "delta1", "abs_rel"],
        "Metrics drawn in the plots, one panel each.")
    sheet_real_fraction: float | None = setting(
        None,
        "Real fraction of the contact sheet (`contact_sheet.png`): the test predictions of real_only "
        "beside pretrain_finetune at this fraction, first seed, once both are finished (default: "
        "the smallest real fraction).")
    sheet_frames: int = setting(8, "Test frames on the contact sheet.")
    hardest_groups: int = setting(
        3,
        "Test groups per plot metric in the hardest-test-groups section of results.md: the GS3D "
        "sequences (render families) where the cells of the first table score worst; 0 leaves it out.", 0)


@dataclass
class AblationConfig:
    """A whole domain-gap study."""

    description: str = setting("", "Free text: what the study is for.")
    real: RealSection = section(RealSection, "The target domain: a GS3D root with train/ and test/.")
    proxy_target: ProxyTargetSection | None = setting(
        None,
        "How to make the proxy target domain (needed when the proxy's folder does not exist yet).")
    synthetic: SyntheticSection = section(SyntheticSection, "The renders that pretrain (or are mixed into) the models.")
    base_train: str = setting(
        "finetune_real.yaml",
        "Training config every run starts from (model, optimiser, schedule, image size): a path "
        "beside this file or from the working directory, or a packaged config's name.")
    set: list[str] = setting(
        [],
        "Overrides of base_train for every run (`key=value`, as `synthglass train --set`).")
    pretrain: StageSection = section(
        StageSection,
        "Extra overrides of the synthetic pretraining (the synthetic_only cells' runs).")
    finetune: StageSection = section(
        StageSection,
        "Extra overrides of the runs on real data (real_only, pretrain_finetune, mixed).")
    from_pretraining: StageSection = section(
        StageSection,
        "Extra overrides, after finetune.set, of the runs that start from a pretraining's weights "
        "(pretrain_finetune), e.g. a lower learning rate than training from scratch wants.")
    matrix: MatrixSection = section(MatrixSection, "Which cells the study runs (rows of its tables).")
    eval: EvalSection = section(EvalSection, "The test pass of every cell.")
    report: ReportSection = section(ReportSection, "What results.md and the plots show.")
    cache: str | None = setting(
        None,
        "Folder of renders, exports and pretraining runs shared between cells (and between "
        "studies that name the same folder); default `<out>/cache`.")

    @property
    def is_proxy(self) -> bool:
        return self.real.proxy or self.proxy_target is not None

    @property
    def target_label(self) -> str:
        return PROXY_LABEL if self.is_proxy else "real data"

    @property
    def synthetic_size(self) -> int | None:
        """Training images of the synthetic set of the source, budget and knob rows."""
        if self.synthetic.size is not None:
            return self.synthetic.size
        return max(self.matrix.synthetic_sizes) if self.matrix.synthetic_sizes else None

    @property
    def knob_size(self) -> int | None:
        """Training images of the pools of the leave-one-out rows."""
        return self.matrix.knob_synthetic_size or self.synthetic_size

    @property
    def scale_fraction(self) -> float:
        return self.matrix.scale_real_fraction or self.matrix.smallest_fraction

    @property
    def knob_fraction(self) -> float:
        return self.matrix.knob_real_fraction or self.matrix.smallest_fraction


def _check(config: AblationConfig, origin: str) -> None:
    """Checks across sections; UserError naming the file and the key."""
    from synthglass.engine import evaluate  # deferred: loads torch and timm

    needs_synthetic = (any(RECIPES[s].uses_synthetic for s in config.matrix.sources) or config.matrix.knobs
                       or config.matrix.synthetic_sizes)
    if needs_synthetic and config.synthetic_size is None:
        raise UserError(f"{origin}: synthetic.size is null and matrix.synthetic_sizes is empty: give the "
                        "number of synthetic training images")
    if config.real.root is None and not config.is_proxy:
        raise UserError(f"{origin}: real.root is null: name the real dataset's folder (GS3D layout)")
    known = set(evaluate.METRIC_NAMES)
    for key in ("table_metrics", "plot_metrics"):
        for name in getattr(config.report, key):
            if name not in known:
                raise UserError(f"{origin}: report.{key}: unknown metric {name!r}; known: {sorted(known)}")
    if config.matrix.knobs:
        knobs = available_knobs()
        unknown = [k for k in config.matrix.knobs if k != "all" and k not in knobs]
        if unknown or ("all" in config.matrix.knobs and len(config.matrix.knobs) > 1):
            raise UserError(f"{origin}: matrix.knobs = {config.matrix.knobs}: allowed ['all'] or a list of "
                            f"{knobs}")


def available_knobs() -> list[str]:
    """Names of the scene-family knobs (`synthglass.family_config.KNOBS`)."""
    return list(family_config.KNOBS)


def knob_list(config: AblationConfig) -> list[str]:
    """The knobs of the leave-one-out rows, `all` expanded."""
    if config.matrix.knobs == ["all"]:
        return available_knobs()
    return list(config.matrix.knobs)


def config_from_dict(data, origin: str = "<dict>") -> AblationConfig:
    """A checked AblationConfig from a mapping; UserError naming `origin`."""
    try:
        config = typed_config.parse_dataclass(AblationConfig, data)
    except typed_config.ConfigError as error:
        raise UserError(f"{origin}: {error.message}") from None
    _check(config, origin)
    return config


def load_config(path: Path | str, overrides: list[str] = ()) -> AblationConfig:
    """Read a study config (a file, or a packaged config by name; yaml.safe_load) and apply `--set`
    overrides in order; `base_train` is resolved beside it. UserError."""
    path = resources.config_file(path)
    data = typed_config.load_yaml(path, f"config file not found: {path}")
    config = typed_config.apply_overrides(data, AblationConfig, overrides, config_from_dict, str(path))
    # A packaged study names its packaged training config by file name, whatever the working directory.
    config.base_train = str(resources.config_file(config.base_train, beside=path.parent))
    return config


def config_to_dict(config: AblationConfig) -> dict:
    return typed_config.to_plain(config)


def documented_config(config: AblationConfig) -> str:
    """YAML text of a study config with every field's docstring as a comment (`--print-config`)."""
    return typed_config.documented_yaml(AblationConfig, config_to_dict(config))
