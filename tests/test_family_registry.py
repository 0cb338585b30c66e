"""The family registry: each family is declared in its own module (layout section, config class,
builder, `FAMILY`) and found there by `scene.builders`; a mix names the member config whose builder
ran."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from synthglass import resources
from synthglass.errors import UserError
from synthglass.family_config import (
    COMMON_SECTIONS,
    FamilyConfig,
    MixMember,
    SensorConfig,
    builder_sections,
    families,
    load_family,
)
from synthglass.family_schema import Family
from synthglass.scene import FAMILIES, build_scene, build_scene_and_config, scene_rng
from synthglass.scene.builders import discover_families


def packaged_builders() -> set[str]:
    """The builders the packaged family files name (a mix names none)."""
    return {load_family(resources.find(resources.FAMILIES, name)).builder
            for name in resources.names(resources.FAMILIES) if name != "mix"}


def test_every_family_is_registered_under_its_name_with_its_config_class():
    assert families() is FAMILIES
    # Every family module is found, and only those: each builder has a packaged file, and back.
    assert set(FAMILIES) == packaged_builders()
    for name, family in FAMILIES.items():
        assert family.name == name
        assert issubclass(family.config, FamilyConfig)
        # Every layout section the family reads is a field of its config class.
        assert set(family.config.sections) <= {f.name for f in dataclasses.fields(family.config)}
        assert builder_sections(name) == COMMON_SECTIONS + family.config.sections


@pytest.mark.parametrize("name", [n for n in resources.names(resources.FAMILIES) if n != "mix"])
def test_a_family_file_parses_into_its_builders_config_class(name):
    config = load_family(resources.find(resources.FAMILIES, name))
    assert type(config) is FAMILIES[config.builder].config


def test_an_unknown_builder_lists_the_registered_ones(tmp_path):
    path = tmp_path / "f.yaml"
    path.write_text("family: f\nbuilder: castle\n")
    allowed = r"allowed \['atrium', 'corridor', .*'room', .*'stair', 'mix'\]"
    with pytest.raises(UserError, match=r"builder = 'castle': " + allowed):
        load_family(path)


def test_a_set_naming_a_section_of_another_builder_is_refused_as_in_a_file():
    default = resources.find(resources.FAMILIES, "default")
    refused = r"^--set corridor.length_m=12: section corridor is not read by builder room"
    with pytest.raises(UserError, match=refused):
        load_family(default, ["corridor.length_m=12"])
    corridor = load_family(resources.find(resources.FAMILIES, "corridor"), ["corridor.length_m=12"])
    assert corridor.corridor.length_m.lo == corridor.corridor.length_m.hi == 12.0


def test_a_mix_returns_the_member_config_whose_builder_ran():
    quiet = FamilyConfig(family="quiet", sensor=SensorConfig(enabled=False))
    noisy = FamilyConfig(family="noisy")
    mix = FamilyConfig(family="blend", builder="mix",
                       mix=(MixMember("quiet.yaml", 1.0, quiet), MixMember("noisy.yaml", 1.0, noisy)))
    members = {"quiet.yaml": quiet, "noisy.yaml": noisy}
    seen = set()
    for index in range(8):
        scene, built_by = build_scene_and_config(mix, scene_rng(3, index))
        assert built_by is members[scene.info["mix_member"]]
        seen.add(scene.info["mix_member"])
        again = build_scene(mix, scene_rng(3, index))
        assert again.info["mix_member"] == scene.info["mix_member"]
    assert seen == set(members)
    scene, built_by = build_scene_and_config(noisy, np.random.default_rng(0))
    assert built_by is noisy and "mix_member" not in scene.info


def write_module(folder, name: str, text: str) -> None:
    (folder / f"{name}.py").write_text(text)


def test_families_are_found_in_their_modules_in_the_order_of_the_module_names(tmp_path, monkeypatch):
    package = tmp_path / "fake_families"
    package.mkdir()
    (package / "__init__.py").write_text("")
    declare = "from synthglass.family_schema import Family, FamilyConfig\n" \
              "FAMILY = Family({name!r}, FamilyConfig, lambda config, rng: None)\n"
    write_module(package, "zeta", declare.format(name="zeta"))
    write_module(package, "alpha", declare.format(name="hall"))  # a builder's name need not be the module's
    write_module(package, "shared", "PART = 1\n")  # a shared part: no FAMILY, skipped
    monkeypatch.syspath_prepend(str(tmp_path))
    found = discover_families("fake_families")
    assert list(found) == ["hall", "zeta"]
    assert all(isinstance(family, Family) and family.name == name for name, family in found.items())


def test_a_builder_declared_twice_or_a_family_of_another_type_is_refused(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    declare = "from synthglass.family_schema import Family, FamilyConfig\n" \
              "FAMILY = Family('hall', FamilyConfig, lambda config, rng: None)\n"
    twice = tmp_path / "twice_families"
    twice.mkdir()
    (twice / "__init__.py").write_text("")
    write_module(twice, "first", declare)
    write_module(twice, "second", declare)
    with pytest.raises(ValueError, match=r"'hall' is declared twice: by twice_families.first and by "
                                         r"twice_families.second"):
        discover_families("twice_families")
    wrong = tmp_path / "wrong_families"
    wrong.mkdir()
    (wrong / "__init__.py").write_text("")
    write_module(wrong, "hall", "FAMILY = 'hall'\n")
    with pytest.raises(TypeError, match=r"wrong_families.hall.FAMILY is a str"):
        discover_families("wrong_families")


def test_a_scene_records_the_builder_its_config_names():
    for name in resources.names(resources.FAMILIES):
        config = load_family(resources.find(resources.FAMILIES, name))
        scene, built_by = build_scene_and_config(config, scene_rng(0, 0))
        assert scene.info["builder"] == built_by.builder
        assert scene.family == built_by.family
