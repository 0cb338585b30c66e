"""The training config: the paper's settings in configs/, overrides, unknown keys, round trips."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from synthglass.cli import main
from synthglass.engine.train_config import config_from_dict, config_to_dict, dump_config, load_config
from synthglass.errors import UserError

TRAIN = Path(__file__).resolve().parents[1] / "synthglass" / "configs"


@pytest.mark.parametrize("name", ["pretrain_synthetic.yaml", "finetune_real.yaml"])
def test_paper_settings(name):
    config = load_config(TRAIN / name)
    assert (config.data.width, config.data.height) == (630, 504)
    assert config.optim.backbone_lr == 5e-6 and config.optim.lr == 5e-5
    assert config.scheduler.factor == 0.95 and config.scheduler.patience == 8
    assert config.train.epochs == 230
    assert config.model.variant == "full"
    # Model selection and the scheduler watch validation quantities, never test ones.
    assert config.scheduler.monitor.startswith("val/") and config.train.select_metric.startswith("val/")
    resolved = config.model.resolved()
    assert resolved.channels == 256 and resolved.normalize_input is False


def test_smoke_config_is_tiny():
    config = load_config(TRAIN / "smoke.yaml")
    assert config.model.variant == "tiny"
    assert (config.data.width, config.data.height) == (84, 70)
    assert config.train.max_steps <= 3
    assert config.data.sources[0].make.startswith("synthglass render")


def test_overrides_set_typed_values(tmp_path):
    config = load_config(TRAIN / "smoke.yaml", [
        "optim.lr=1e-4", "data.batch_size=3", "data.sources.0.root=/somewhere/else",
        "model.overrides.channels=16", "train.max_steps=null", "optim.betas=[0.8, 0.99]",
        "data.sources=[{kind: gs3d, root: data/x, weight: 2}]",
    ])
    assert config.optim.lr == pytest.approx(1e-4) and isinstance(config.optim.lr, float)
    assert config.data.batch_size == 3
    assert config.model.resolved().channels == 16
    assert config.train.max_steps is None
    assert config.optim.betas == (0.8, 0.99)
    assert [(s.kind, s.root, s.weight) for s in config.data.sources] == [("gs3d", "data/x", 2.0)]


@pytest.mark.parametrize("override, words", [
    ("optim.learning_rate=1", ["optim.learning_rate", "unknown"]),
    ("data.sources.3.root=x", ["index 3"]),
    ("data.batch_size=two", ["data.batch_size", "integer"]),
    ("data.width=85", ["multiple of 14"]),
    ("model.variant=huge", ["huge", "tiny"]),
    ("model.overrides.chanels=3", ["model.overrides.chanels", "unknown"]),
    ("scheduler.mode=sideways", ["scheduler.mode", "min"]),
    ("nonsense", ["KEY=VALUE"]),
])
def test_bad_overrides_are_user_errors(override, words):
    with pytest.raises(UserError) as error:
        load_config(TRAIN / "smoke.yaml", [override])
    message = str(error.value)
    assert "\n" not in message and "--set" in message
    for word in words:
        assert word in message


@pytest.mark.parametrize("override, message", [
    ("data.width=7", "data.width = 7: out of range, allowed [14, inf]"),
    ("data.width=85", "data.width = 85: must be a multiple of 14 (the ViT patch)"),
    ("data.val_fraction=1.0", "data.val_fraction = 1.0: out of range, allowed [0.0, 1.0)"),
    ("data.val_fraction=0.95",
     "data.val_fraction = 0.95: native_test_fraction + val_fraction must be below 1 (native_test_fraction = 0.1)"),
    ("data.real_fraction=0", "data.real_fraction = 0: out of range, allowed (0.0, 1.0]"),
    ("data.sources.0.weight=-1", "data.sources.0.weight = -1: out of range, allowed [0.0, inf]"),
    ("data.max_samples=0", "data.max_samples = 0: out of range, allowed [1, inf]"),
    ("optim.grad_clip=0", "optim.grad_clip = 0: out of range, allowed (0.0, inf]"),
    ("scheduler.factor=1", "scheduler.factor = 1: out of range, allowed (0.0, 1.0)"),
    ("train.stop_patience=0", "train.stop_patience = 0: out of range, allowed [1, inf]"),
    ("model.variant=huge", "model.variant = 'huge': allowed ['full', 'seg-only', 'small', 'small-cnn', 'tiny']"),
])
def test_bounds_are_checked_on_parsing_with_one_line_naming_the_key(override, message):
    with pytest.raises(UserError) as error:
        load_config(TRAIN / "smoke.yaml", [override])
    assert str(error.value) == f"--set {override}: {message}"
    assert load_config(TRAIN / "smoke.yaml", ["data.max_samples=null"]).data.max_samples is None


def test_bounds_are_declared_on_the_fields_and_printed_with_the_config(capsys):
    from synthglass.engine import train_config
    from synthglass.typed_config import bounds_of

    assert bounds_of(train_config.DataSection, "real_fraction") == {"lo": 0.0, "hi": 1.0, "lo_open": True,
                                                                   "hi_open": False}
    assert bounds_of(train_config.OptimSection, "lr")["lo"] == 0.0
    # No range is checked by hand: only the data section keeps rules across its fields.
    for name in ("ModelSection", "SourceSection", "OptimSection", "SchedulerSection", "TrainSection"):
        assert "__post_init__" not in vars(getattr(train_config, name))
    assert main(["train", "--config", str(TRAIN / "smoke.yaml"), "--print-config"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[printed.index("  real_fraction: 1.0") - 1] == "  # allowed (0.0, 1.0]"
    assert printed[printed.index("  factor: 0.95") - 1] == "  # allowed (0.0, 1.0)"
    assert printed[printed.index('  variant: "tiny"') - 1].startswith("  # allowed ['full',")


def test_unknown_key_in_file_names_file_and_key(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("train:\n  epochs: 3\n  epoks: 4\n")
    with pytest.raises(UserError) as error:
        load_config(path)
    assert str(path) in str(error.value) and "train.epoks" in str(error.value)


def test_cli_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("optim: {lr: -1.0}\n")
    assert main(["train", "--config", str(path), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "synthglass train: error:" in err
    assert not (tmp_path / "run").exists()


def test_round_trip_through_yaml():
    config = load_config(TRAIN / "finetune_real.yaml", ["model.overrides.adaptive_fusion=false"])
    again = config_from_dict(yaml.safe_load(dump_config(config)), "dumped")
    assert again == config
    assert config_to_dict(again)["model"]["overrides"] == {"adaptive_fusion": False}


def test_print_config_shows_every_field(capsys):
    assert main(["train", "--config", str(TRAIN / "smoke.yaml"), "--set", "train.seed=5", "--print-config"]) == 0
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed["train"]["seed"] == 5
    assert set(printed) == {"description", "model", "loss", "data", "optim", "scheduler", "train"}
    assert "seg_stage_weights" in printed["loss"]


def test_missing_data_folder_says_how_to_make_it(tmp_path, capsys):
    code = main(["train", "--config", str(TRAIN / "smoke.yaml"), "--out", str(tmp_path / "run"),
                 "--set", f"data.sources.0.root={tmp_path / 'absent'}"])
    assert code == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and "synthglass render --n 8" in err


def test_source_validate_defaults_to_true_and_unknown_keys_stay_errors():
    config = load_config(TRAIN / "smoke.yaml")
    assert config.data.sources[0].validate is True and config.data.mix_per_batch is False
    config = load_config(TRAIN / "smoke.yaml", [
        "data.sources=[{kind: gs3d, root: data/x, validate: false}, {kind: native, root: renders/y}]",
        "data.mix_per_batch=true"])
    assert [s.validate for s in config.data.sources] == [False, True] and config.data.mix_per_batch is True
    assert config_from_dict(yaml.safe_load(dump_config(config)), "dumped") == config
    for override, words in (("data.sources.0.validat=false", ["data.sources.0.validat", "unknown"]),
                            ("data.sources.0.validate=sometimes", ["data.sources.0.validate"]),
                            ("data.mix_per_batch=7", ["data.mix_per_batch"])):
        with pytest.raises(UserError) as error:
            load_config(TRAIN / "smoke.yaml", [override])
        assert "\n" not in str(error.value) and all(word in str(error.value) for word in words), str(error.value)
