"""The family registry: each family is declared in its own module (layout section, config class,
builder) and registered once; a mix names the member config whose builder ran."""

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
from synthglass.scene import FAMILIES, build_scene, build_scene_and_config, scene_rng


def test_every_family_is_registered_under_its_name_with_its_config_class():
    assert families() is FAMILIES
    assert list(FAMILIES) == ["room", "corridor", "shopfront", "atrium", "stair", "curtain_wall",
                              "meeting_room", "layered", "skylight"]
    for name, family in FAMILIES.items():
        assert family.name == name
        assert issubclass(family.config, FamilyConfig)
        # Every layout section the family reads is a field of its config class.
        assert set(family.config.sections) <= {f.name for f in dataclasses.fields(family.config)}
        assert builder_sections(name) == COMMON_SECTIONS + family.config.sections


@pytest.mark.parametrize("name", [n for n in resources.names(resources.SCENES) if n != "mix"])
def test_a_family_file_parses_into_its_builders_config_class(name):
    config = load_family(resources.find(resources.SCENES, name))
    assert type(config) is FAMILIES[config.builder].config


def test_an_unknown_builder_lists_the_registered_ones(tmp_path):
    path = tmp_path / "f.yaml"
    path.write_text("family: f\nbuilder: castle\n")
    allowed = r"allowed \['room', 'corridor', .*'skylight', 'mix'\]"
    with pytest.raises(UserError, match=r"builder = 'castle': " + allowed):
        load_family(path)


def test_a_set_naming_a_section_of_another_builder_is_refused_as_in_a_file():
    default = resources.find(resources.SCENES, "default")
    refused = r"^--set corridor.length_m=12: section corridor is not read by builder room"
    with pytest.raises(UserError, match=refused):
        load_family(default, ["corridor.length_m=12"])
    corridor = load_family(resources.find(resources.SCENES, "corridor"), ["corridor.length_m=12"])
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
