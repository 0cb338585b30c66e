"""Config identities: pinned hashes of fixed configs (the ids that exist on disk), differences,
and the fields that do not change results, marked on the fields themselves."""

from __future__ import annotations

from pathlib import Path

import pytest

from synthglass import identity, resources
from synthglass.cli import main
from synthglass.commands.render import overridden_family
from synthglass.engine.train_config import TrainConfig, config_to_dict, load_config
from synthglass.errors import UserError
from synthglass.family_config import family_with_changes, load_family
from synthglass.job import run as render_job
from synthglass.study import cells as study_cells, renders as study_renders
from synthglass.study.study_config import load_config as load_study


@pytest.mark.parametrize("name, sha", [
    ("default", "d20905c470a8c3b6b504035ded41194af87c010c91577d51b997d4e64740c603"),
    ("mix", "7ddeb4e93d67a9dbf2938c8836edbf59d71f27c7afae7ac764093cb2a577ed7d"),
    ("corridor", "74784619419f9811d1bca5a54e98250d33d99ce6a83b633af4694eb9d3116ac3"),
])
def test_render_run_hash_is_pinned(name, sha):
    """The config_sha256 that every sample's meta.json of a default render run records (changed
    on 2026-12-17, on purpose, when runs began to record the label rule and the image method, and
    on 2026-12-22 with image methods 3 and 4)."""
    scene_file = resources.scene_file(name)
    job = render_job.RenderJob(scene_file=scene_file, out=Path("unused"), n=1)
    assert render_job.config_hash(render_job.run_config(job, load_family(scene_file))) == sha


def test_study_cell_ids_are_pinned():
    """Ids of the smoke study's cells, pretraining, render pool and proxy target (the config
    mechanism's unification kept them; recording the label rule and image method in every render
    identity changed them on purpose, as does every new image method: pools of older renders are not
    reused)."""
    config = load_study("domain_gap_smoke")
    sets = study_renders.SyntheticSets(config, Path("/unused/cache"))
    proxy = identity.config_digest(study_renders.proxy_identity(config), 8)
    planner = study_cells.Planner(config, "smoke", {"proxy_target": proxy}, sets.identity)
    cells = study_cells.expand_cells(config)
    assert proxy == "ca97f8c3" and sets.pool_folder(None).name == "default-ab159593"
    assert [planner.cell_id(cell) for cell in cells] == [
        "real_only-f0.5-s0-dd4c6924", "real_only-f1-s0-f12bf9e6",
        "pretrain_finetune-n6-f0.5-s0-f264f165", "pretrain_finetune-n6-f1-s0-0dfb27ec"]
    assert planner.pretrain_id(study_cells.pretrain_of(cells[-1], config)) == "pretrain-n6-s0-3f16d32d"


def test_a_run_of_an_older_label_rule_or_image_method_is_not_resumed(tmp_path):
    """A run folder whose config.yaml predates the recorded rule and method (as every run made
    before 2026-12-17 does) is refused with the reason, and left as it is."""
    import yaml

    scene_file = resources.scene_file("default")
    out = tmp_path / "run"
    job = render_job.RenderJob(scene_file=scene_file, out=out, n=1)
    config = render_job.run_config(job, load_family(scene_file))
    older = {key: value for key, value in config.items() if key != "labels"}
    older["render"] = {key: value for key, value in config["render"].items() if key != "method"}
    out.mkdir()
    (out / "config.yaml").write_text(yaml.safe_dump(older, sort_keys=True))
    before = (out / "config.yaml").read_bytes()
    with pytest.raises(UserError, match="labels") as error:
        render_job.prepare_run_folder(out, config)
    assert "render.method" in str(error.value)
    assert (out / "config.yaml").read_bytes() == before
    render_job.prepare_run_folder(out / "new", config)  # a fresh folder takes the current config
    assert yaml.safe_load((out / "new" / "config.yaml").read_text())["labels"] == config["labels"]


def test_digest_spellings():
    assert identity.config_digest({"b": 1, "a": [1, 2]}) == identity.config_digest({"a": [1, 2], "b": 1})
    assert len(identity.config_digest({}, 8)) == 8
    assert identity.config_digest({"a": 1}) != identity.config_digest({"a": 1}, compact=False)


def test_differences_walk_mappings_and_lists_of_mappings():
    old = {"a": {"b": 1, "c": [1, 2]}, "s": [{"root": "x"}], "gone": 3}
    new = {"a": {"b": 2, "c": [1, 3]}, "s": [{"root": "y"}]}
    assert identity.differences(old, new) == [
        ("a.b", 1, 2), ("a.c", [1, 2], [1, 3]), ("gone", 3, None), ("s.0.root", "x", "y")]


def test_run_only_and_added_later_fields_leave_the_identity():
    plain = config_to_dict(load_config("smoke"))
    kept = identity.result_identity(TrainConfig, plain)
    assert "description" not in kept and "threads" not in kept["train"] and "seed" in kept["train"]
    assert "validate" not in kept["data"]["sources"][0] and "root" in kept["data"]["sources"][0]
    assert "mix_per_batch" not in kept["data"]  # at its default
    plain["data"]["mix_per_batch"] = True
    assert identity.result_identity(TrainConfig, plain)["data"]["mix_per_batch"] is True


def test_resumable_fields_come_from_their_marks():
    assert identity.may_change_on_resume(TrainConfig, "train.epochs")
    assert identity.may_change_on_resume(TrainConfig, "data.sources.1.validate")
    assert not identity.may_change_on_resume(TrainConfig, "optim.lr")
    assert not identity.may_change_on_resume(TrainConfig, "data.mix_per_batch")
    assert not identity.may_change_on_resume(TrainConfig, "model.overrides.channels")
    assert "data.sources.*.validate" in identity.resumable_keys(TrainConfig)


def test_family_changes_are_typed_overrides():
    family = load_family(resources.scene_file("default"))
    changed = family_with_changes(family, {"lighting": {"mode": {"night": 1}}, "room": {"width_m": [5, 6]}},
                                  "changes")
    assert changed.lighting.mode.options == ("night",) and changed.room.width_m.lo == 5.0
    assert changed.lighting.sun_irradiance == family.lighting.sun_irradiance
    with pytest.raises(UserError, match=r"^changes: unknown key lighting\.colour"):
        family_with_changes(family, {"lighting": {"colour": 1}}, "changes")


def test_changes_to_a_mix_reach_the_members_that_read_them():
    """A proxy target of a mix: common sections change in every member, a layout section in the
    members whose builder reads it; a section no member reads is refused."""
    mix = load_family(resources.scene_file("mix"))
    changed = family_with_changes(mix, {"family": "proxy-mix", "lighting": {"mode": {"night": 1}},
                                        "corridor": {"length_m": [12, 14]}}, "changes")
    assert changed.family == "proxy-mix" and len(changed.mix) == len(mix.mix)
    assert all(member.config.lighting.mode.options == ("night",) for member in changed.mix)
    corridors = [member.config for member in changed.mix if member.config.builder == "corridor"]
    assert corridors and all(config.corridor.length_m.lo == 12.0 for config in corridors)
    others = {m.file: m.config for m in mix.mix}
    for member in changed.mix:  # nothing else moved
        assert member.config.camera == others[member.file].camera
    with pytest.raises(UserError, match="no member of the mix"):
        family_with_changes(mix, {"tunnel": {"length_m": [1, 2]}}, "changes")
    with pytest.raises(UserError, match="lighting.colour"):
        family_with_changes(mix, {"lighting": {"colour": 1}}, "changes")


def test_render_set_overrides_the_family(tmp_path, capsys):
    path = overridden_family(resources.scene_file("default"), ["lighting.mode=night", "room.width_m=[5, 6]"],
                             tmp_path / "run")
    family = load_family(path)
    assert path.parent == tmp_path / "run" and path.name.startswith(".family-default-")
    assert family.lighting.mode.options == ("night",) and family.room.width_m.hi == 6.0
    code = main(["render", "--n", "1", "--scene", "default", "--out", str(tmp_path / "bad"), "--set", "room.width_m=[9, 5]"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "--set room.width_m=[9, 5]" in err and "room.width_m" in err and "lo is greater than hi" in err
    assert not (tmp_path / "bad").exists()
