"""Packaged scene families and configs: found by name from any folder, copied to edit, and a
config's references resolved beside it; a user's own files win over packaged names."""

from __future__ import annotations

import pytest

from synthglass import resources
from synthglass.cli import main
from synthglass.engine import train_config
from synthglass.errors import UserError
from synthglass.family_config import load_family
from synthglass.study import study_config


@pytest.fixture
def elsewhere(tmp_path, monkeypatch):
    """A working directory outside the checkout, so nothing resolves against the repository."""
    folder = tmp_path / "elsewhere"
    folder.mkdir()
    monkeypatch.chdir(folder)
    return folder


def test_packaged_names_resolve_from_any_folder(elsewhere):
    assert {"mix", "default", "office"} <= set(resources.names(resources.FAMILIES))
    assert {"smoke", "domain_gap", "domain_gap_smoke"} <= set(resources.names(resources.CONFIGS))
    assert resources.scene_file(None) == resources.folder(resources.FAMILIES) / "mix.yaml"
    assert resources.scene_file("office.yaml").parent == resources.folder(resources.FAMILIES)
    assert len(load_family(resources.scene_file(None)).mix) >= 10  # the mix finds its members beside it
    assert train_config.load_config("smoke").model.variant == "tiny"


def test_a_packaged_study_finds_its_training_config_beside_it(elsewhere):
    (elsewhere / "smoke.yaml").write_text("not: a training config\n")  # must not be picked up
    config = study_config.load_config("domain_gap_smoke")
    assert config.base_train == str(resources.folder(resources.CONFIGS) / "smoke.yaml")


def test_user_files_win_and_keep_resolving_against_the_working_directory(elsewhere):
    own = elsewhere / "office.yaml"
    own.write_text("family: mine\nbuilder: room\n")
    assert resources.scene_file("office.yaml") == own.relative_to(elsewhere)
    (elsewhere / "configs").mkdir()
    (elsewhere / "configs" / "base.yaml").write_text("description: mine\n")
    (elsewhere / "studies").mkdir()
    study = elsewhere / "studies" / "study.yaml"  # base_train is not beside it: the working directory's
    study.write_text("real: {proxy: true}\nsynthetic: {size: 2}\nbase_train: configs/base.yaml\n")
    assert study_config.load_config(study).base_train == "configs/base.yaml"


def test_copies_keep_their_references(elsewhere):
    assert main(["families", "--copy", "scenes"]) == 0
    assert main(["configs", "--copy", "configs"]) == 0
    assert len(load_family(elsewhere / "scenes" / "mix.yaml").mix) >= 10
    copied = elsewhere / "configs" / "domain_gap_smoke.yaml"
    assert study_config.load_config(copied).base_train == str(elsewhere / "configs" / "smoke.yaml")


def test_listing_names_every_packaged_file(capsys):
    assert main(["families"]) == 0
    out = capsys.readouterr().out
    assert all(f"  {name} " in out for name in resources.names(resources.FAMILIES))
    assert main(["configs"]) == 0
    assert "domain_gap_smoke" in capsys.readouterr().out


@pytest.mark.parametrize("args, expected", [
    (["render", "--n", "1", "--scene", "no_such_family"], "office"),
    (["render", "--n", "1", "--scene", "missing/file.yaml"], "does not exist"),
    (["train", "--config", "no_such_config", "--print-config"], "smoke"),
    (["ablate", "--config", "no_such_study", "--print-config"], "domain_gap"),
])
def test_unknown_names_are_one_line_listing_the_packaged_ones(elsewhere, capsys, args, expected):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert expected in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not any(elsewhere.iterdir())


def test_copy_refuses_to_overwrite(elsewhere, capsys):
    (elsewhere / "scenes").mkdir()
    (elsewhere / "scenes" / "office.yaml").write_text("mine\n")
    assert main(["families", "--copy", "scenes"]) == 2
    assert "would overwrite" in capsys.readouterr().err
    assert sorted(p.name for p in (elsewhere / "scenes").iterdir()) == ["office.yaml"]
    with pytest.raises(UserError, match="would overwrite"):
        resources.copy_to(resources.FAMILIES, elsewhere / "scenes")
