"""Scene-family configs: the default family loads, round-trips, and bad files are one-line UserErrors."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from synthglass.family_config import (
    KNOBS,
    Choice,
    FamilyConfig,
    IntRange,
    Range,
    builder_sections,
    config_from_dict,
    config_to_dict,
    documented_yaml,
    field_docs,
    fixed_camera,
    load_family,
    with_knob_off,
)
from synthglass.errors import UserError
from synthglass.identity import config_digest

SCENES = Path(__file__).resolve().parents[1] / "synthglass" / "families"
DEFAULT = SCENES / "default.yaml"


def write(tmp_path: Path, text: str, name: str = "family.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def error_of(path: Path) -> str:
    with pytest.raises(UserError) as caught:
        load_family(path)
    message = str(caught.value)
    assert "\n" not in message
    return message


def test_default_family_loads_with_the_documented_values():
    config = load_family(DEFAULT)
    assert config.family == "default" and config.builder == "room"
    assert config.camera.height_handheld_m == Range(1.2, 1.8)
    assert config.camera.height_robot_m == Range(0.4, 0.8)
    assert config.panes.count == IntRange(1, 10)
    assert set(config.lighting.mode.options) == {"day", "night"}
    # Real camera: 1280 px of 4.8 um behind 6 mm -> fx = 1250 px -> 2 atan(640 / 1250).
    assert config.camera.fov_x_deg.lo == config.camera.fov_x_deg.hi == pytest.approx(54.2249, abs=1e-4)


def test_default_file_lists_every_field_with_a_docstring():
    raw = yaml.safe_load(DEFAULT.read_text())
    listed = {"family", "builder", "description"}
    for section, values in raw.items():
        if isinstance(values, dict):
            listed.add(section)
            listed.update(f"{section}.{key}" for key in values)
    docs = field_docs(builder="room")
    assert set(docs) == listed
    assert all(doc.strip() for doc in docs.values())


def test_resolved_config_round_trips_through_yaml(tmp_path):
    config = load_family(DEFAULT)
    path = write(tmp_path, yaml.safe_dump(config_to_dict(config), sort_keys=False), "config.yaml")
    again = load_family(path)
    assert again == config
    assert config_digest(config_to_dict(again)) == config_digest(config_to_dict(config))


def test_sha256_is_stable_and_follows_the_values():
    config = load_family(DEFAULT)
    assert config_digest(config_to_dict(config)) == config_digest(config_to_dict(load_family(DEFAULT)))
    camera = dataclasses.replace(config.camera, height_robot_m=Range(0.4, 0.7))
    changed = dataclasses.replace(config, camera=camera)
    assert config_digest(config_to_dict(changed)) != config_digest(config_to_dict(config))
    assert len(config_digest(config_to_dict(config))) == 64


def test_partial_file_keeps_defaults_and_scalars_are_fixed(tmp_path):
    path = write(tmp_path, "family: small\nroom:\n  width_m: 5\ncamera:\n  height_mode: robot\n")
    config = load_family(path)
    assert config.room.width_m == Range(5.0, 5.0)
    assert config.room.depth_m == FamilyConfig().room.depth_m
    assert config.camera.height_mode == Choice((("robot", 1.0),))


@pytest.mark.parametrize(
    "text, key, value",
    [
        ("family: f\ncamera:\n  heigth_handheld_m: [1.2, 1.8]\n", "camera.heigth_handheld_m", "[1.2, 1.8]"),
        ("family: f\ncamera:\n  height_handheld_m: [1.2, 9.5]\n", "camera.height_handheld_m", "9.5"),
        ("family: f\nroom:\n  width_m: [7, 5]\n", "room.width_m", "[7, 5]"),
        ("family: f\ncamera:\n  height_handheld_m: high\n", "camera.height_handheld_m", "high"),
        ("family: f\npanes:\n  count: [1, 2.5]\n", "panes.count", "2.5"),
        ("family: f\nmaterials:\n  textures: 3\n", "materials.textures", "3"),
        ("family: f\nlighting:\n  mode: {day: 1, dusk: 2}\n", "lighting.mode.dusk", "2"),
        ("family: f\nlighting:\n  mode: {day: -1}\n", "lighting.mode.day", "-1"),
        ("family: f\npanes:\n  partition_door_probability: 1.5\n", "panes.partition_door_probability", "1.5"),
        ("family: f\nroom: 4\n", "room", "4"),
        ("family: f\nbuilder: castle\n", "builder", "castle"),
        ("family: f\nlights: {}\n", "lights", "{}"),
        ("family: f\nroom:\n  height_m: 1.9\n", "room.height_m", "1.9"),
        ("family: f\nexterior:\n  buildings: 1e3\n", "exterior.buildings", "1e3"),
        ("family: f\ncamera:\n  multi_plane_min: [1, 3]\n", "camera.multi_plane_min", "[1, 3]"),
        ("family: f\ncamera:\n  multi_plane_probability: 2\n", "camera.multi_plane_probability", "2"),
        ("family: f\nbuilder: corridor\ncorridor:\n  setback_m: [0.2, 9]\n", "corridor.setback_m", "9"),
        ("family: f\nexterior:\n  building_width_m: [8, 2000]\n", "exterior.building_width_m", "2000"),
        ("family: f\nlighting:\n  sun_color_temperature_k: [1000, 6000]\n",
         "lighting.sun_color_temperature_k", "1000"),
        ("family: f\nmaterials:\n  wall_chroma: 2\n", "materials.wall_chroma", "2"),
        ("family: f\nmaterials:\n  carpet_colors: [[0.1, 0.2, 1.5]]\n", "materials.carpet_colors", "1.5"),
        ("family: f\nmaterials:\n  tile_colors: [[0.1, 0.2]]\n", "materials.tile_colors", "0.2"),
        ("family: f\npanes:\n  door_kick_rail_m: 1.5\n", "panes.door_kick_rail_m", "1.5"),
        ("family: f\ncamera:\n  overhead_offset_heading_deg: [0, 400]\n",
         "camera.overhead_offset_heading_deg", "400"),
        ("family: f\nbuilder: skylight\nskylight:\n  glass_ceiling_margin_m: 0.05\n",
         "skylight.glass_ceiling_margin_m", "0.05"),
        ("family: f\nbuilder: layered\nlayered:\n  exhibits: [0, 2]\n", "layered.exhibits", "[0, 2]"),
    ],
)
def test_bad_values_name_file_key_and_value(tmp_path, text, key, value):
    message = error_of(write(tmp_path, text))
    assert "family.yaml" in message
    assert key in message
    assert value in message


def test_missing_file_is_named(tmp_path):
    message = error_of(tmp_path / "nowhere.yaml")
    assert "nowhere.yaml" in message


def test_malformed_yaml_names_file_and_line(tmp_path):
    message = error_of(write(tmp_path, "family: f\ncamera:\n  fov_x_deg: [50, 60\n  roll_deg: 1\n"))
    assert "family.yaml" in message and "malformed YAML" in message and "line" in message


def test_top_level_must_be_a_mapping_with_a_family(tmp_path):
    assert "top level" in error_of(write(tmp_path, "- a\n- b\n"))
    assert "family" in error_of(write(tmp_path, "room: {}\n"))
    assert "family" in error_of(write(tmp_path, ""))


def test_mix_loads_members_relative_to_itself_and_round_trips(tmp_path):
    (tmp_path / "sub").mkdir()
    write(tmp_path / "sub", "family: small\nroom:\n  width_m: 5\n", "small.yaml")
    mix = write(tmp_path, "family: blend\nbuilder: mix\nmix:\n  - {file: sub/small.yaml, weight: 2}\n"
                f"  - {{file: {DEFAULT}, weight: 1}}\n", "mix.yaml")
    config = load_family(mix)
    assert [m.config.family for m in config.mix] == ["small", "default"]
    assert [m.weight for m in config.mix] == [2.0, 1.0]
    resolved = write(tmp_path, yaml.safe_dump(config_to_dict(config)), "resolved.yaml")
    assert load_family(resolved) == config


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("family: m\nbuilder: mix\nmix:\n  - {file: absent.yaml, weight: 1}\n", "absent.yaml"),
        ("family: m\nbuilder: mix\nmix:\n  - {file: mix.yaml, weight: 1}\n", "includes itself"),
        ("family: m\nbuilder: mix\nmix:\n  - {file: x.yaml, wieght: 1}\n", "mix[0].wieght"),
        ("family: m\nbuilder: mix\nmix: []\n", "mix"),
        ("family: m\nbuilder: mix\ncamera: {}\nmix:\n  - {file: x.yaml}\n", "camera"),
    ],
)
def test_bad_mix_entries_are_user_errors(tmp_path, text, fragment):
    message = error_of(write(tmp_path, text, "mix.yaml"))
    assert "mix.yaml" in message and fragment in message


def test_config_from_dict_names_its_source():
    with pytest.raises(UserError, match=r"run/config.yaml: unknown key room.size"):
        config_from_dict({"family": "x", "room": {"size": 3}}, "run/config.yaml")


# ----------------------------------------------------------------------------- families and knobs


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_family_file_loads_and_round_trips(tmp_path, path):
    config = load_family(path)
    assert config.family == path.stem
    again = write(tmp_path, documented_yaml(config, "derived"), "again.yaml")
    assert load_family(again) == config
    if config.builder != "mix":
        assert set(config_to_dict(config)) == {"family", "builder", "description"} | set(
            builder_sections(config.builder))


def test_a_section_the_builder_does_not_read_is_an_error(tmp_path):
    message = error_of(write(tmp_path, "family: f\nbuilder: room\ncorridor:\n  length_m: 12\n"))
    assert "corridor" in message and "builder room" in message
    # The same section is fine for its own builder.
    assert load_family(write(tmp_path, "family: f\nbuilder: corridor\ncorridor:\n  length_m: 12\n",
                             "c.yaml")).corridor.length_m == Range(12.0, 12.0)


@pytest.mark.parametrize(
    "text, key",
    [
        ("family: f\nbuilder: corridor\ncorridor:\n  height_m: 1.8\n", "corridor.height_m"),
        ("family: f\nbuilder: atrium\natrium:\n  level_height_m: 2.6\n  slab_thickness_m: 0.6\n",
         "atrium.level_height_m"),
        ("family: f\nbuilder: stair\nstair:\n  rise_m: 2.4\n", "stair.rise_m"),
        ("family: f\nbuilder: shopfront\nshopfront:\n  shop_height_m: 2.0\n", "shopfront.shop_height_m"),
        ("family: f\nbuilder: shopfront\nshopfront:\n  far_sidewalk_m: [2, 9]\n", "shopfront.far_sidewalk_m"),
        ("family: f\nbuilder: layered\nlayered:\n  layers: [2, 9]\n", "layered.layers"),
        ("family: f\nrandomize:\n  lighting: 0\n", "randomize.lighting"),
        ("family: f\npanes:\n  frame_profile: {round: 1}\n", "panes.frame_profile.round"),
        ("family: f\nbuilder: meeting_room\nmeeting_room:\n  outer_wall_elements: {partition: 1}\n",
         "meeting_room.outer_wall_elements.partition"),
        ("family: f\nbuilder: curtain_wall\ncurtain_wall:\n  transom_height_fraction: [0.2, 1.5]\n",
         "curtain_wall.transom_height_fraction"),
        ("family: f\nbuilder: stair\nstair:\n  window_probability: -0.1\n", "stair.window_probability"),
    ],
)
def test_bad_layout_values_name_file_and_key(tmp_path, text, key):
    message = error_of(write(tmp_path, text))
    assert "family.yaml" in message and key in message


def test_knobs_switch_off_one_randomisation_in_every_mix_member(tmp_path):
    mix = load_family(SCENES / "mix.yaml")
    assert KNOBS == ("materials", "lighting", "exterior", "distractors", "camera", "sensor")
    for knob in KNOBS:
        derived = with_knob_off(mix, knob)
        for member, original in zip(derived.mix, mix.mix):
            if knob == "sensor":
                assert member.config.sensor.enabled is False
                assert member.config.randomize == original.config.randomize
            else:
                assert getattr(member.config.randomize, knob) is False
                others = [k for k in KNOBS[:-1] if k != knob]
                assert all(getattr(member.config.randomize, k) for k in others)
                assert member.config.sensor == original.config.sensor
        # The derived family is a file like any other: written and read back equal.
        path = write(tmp_path, yaml.safe_dump(config_to_dict(derived), sort_keys=False), f"{knob}.yaml")
        assert load_family(path) == derived
        assert config_digest(config_to_dict(derived)) != config_digest(config_to_dict(mix))
    with pytest.raises(UserError, match="knob"):
        with_knob_off(mix, "weather")


def test_fixed_camera_puts_every_range_at_its_midpoint():
    camera = load_family(SCENES / "skylight.yaml").camera
    fixed = fixed_camera(camera)
    for name in ("height_handheld_m", "distance_to_glass_m", "pitch_handheld_deg", "roll_deg",
                 "oblique_angle_deg"):
        value = getattr(camera, name)
        assert getattr(fixed, name) == Range((value.lo + value.hi) / 2, (value.lo + value.hi) / 2)
    assert fixed.aim_extent == Range(0.0, 0.0)
    assert fixed.height_mode.options == ("handheld",)
    assert fixed.fov_x_deg == camera.fov_x_deg  # already fixed at the real camera's
    assert fixed.overhead_offset_heading_deg == Range(0.0, 0.0)
    # Square on: never along the glass, even where the family often looks along it.
    corridor = load_family(SCENES / "corridor.yaml").camera
    assert corridor.along_glass_probability > 0 and fixed_camera(corridor).along_glass_probability == 0.0
