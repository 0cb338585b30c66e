"""Typed, validated scene-family configurations (`scenes/*.yaml`).

A family file names itself (`family`) and its builder (`builder`, a name in BUILDER_NAMES that
`synthglass.scene.builders.BUILDERS` implements) and fills sections (`camera`, `room`, `panes`,
`lighting`, `materials`, `furniture`, `exterior`) whose fields are the frozen dataclasses below.
Every field carries a docstring (`field.metadata["doc"]`, see `field_docs`), its allowed bounds or
options, and a default, so a family file lists only what differs. In YAML, a random quantity is a
`[lo, hi]` list (a scalar means fixed), a categorical choice is an `{option: weight}` map (a single
option name means that option always), probabilities are numbers in [0, 1]. A `builder: mix`
family instead lists `mix: [{file, weight}]` entries, paths relative to the mix file; a resolved
mix (`config_to_dict`) holds each member inline under `config`.

New families add a builder name and, where they need them, new section dataclasses (one field in
FamilyConfig each); existing files stay valid because every field has a default.

Loading uses `yaml.safe_load`; every problem is a `UserError` whose one-line message names the
file, the key path (e.g. `camera.height_handheld_m`), the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from synthglass.errors import UserError

__all__ = [
    "BUILDER_NAMES", "Choice", "FamilyConfig", "IntRange", "MixMember", "Range",
    "config_from_dict", "config_sha256", "config_to_dict", "field_docs", "load_family",
]

# ----------------------------------------------------------------------------- value types


@dataclass(frozen=True)
class Range:
    """A real quantity drawn uniformly from [lo, hi] per scene; lo == hi means fixed."""

    lo: float
    hi: float

    def sample(self, rng: np.random.Generator) -> float:
        return self.lo if self.lo == self.hi else float(rng.uniform(self.lo, self.hi))

    def to_yaml(self):
        return self.lo if self.lo == self.hi else [self.lo, self.hi]


@dataclass(frozen=True)
class IntRange:
    """An integer drawn uniformly from {lo, ..., hi} per scene."""

    lo: int
    hi: int

    def sample(self, rng: np.random.Generator) -> int:
        return self.lo if self.lo == self.hi else int(rng.integers(self.lo, self.hi + 1))

    def to_yaml(self):
        return self.lo if self.lo == self.hi else [self.lo, self.hi]


@dataclass(frozen=True)
class Choice:
    """A categorical choice: (option, weight) pairs; weights need not sum to 1."""

    weights: tuple[tuple[str, float], ...]

    @staticmethod
    def of(**weights: float) -> "Choice":
        return Choice(tuple((name, float(weight)) for name, weight in weights.items()))

    @property
    def options(self) -> tuple[str, ...]:
        return tuple(name for name, weight in self.weights if weight > 0)

    def sample(self, rng: np.random.Generator) -> str:
        names = [name for name, _ in self.weights]
        cumulative = np.cumsum([weight for _, weight in self.weights])
        index = int(np.searchsorted(cumulative, rng.random() * cumulative[-1], side="right"))
        return names[min(index, len(names) - 1)]

    def to_yaml(self) -> dict:
        return dict(self.weights)


def knob(default, doc: str, lo=None, hi=None, options=None):
    """A config field: default, docstring, allowed bounds (numbers, ranges) or options (choices)."""
    return field(default=default, metadata={"doc": doc, "bounds": (lo, hi), "options": options})


def section(cls, doc: str):
    return field(default_factory=cls, metadata={"doc": doc})


def _probability(default: float, doc: str):
    return knob(default, doc + " (probability in [0, 1])", 0.0, 1.0)


# The real camera: 1280 px of 4.8 um behind a 6 mm lens, fx = 1250 px (CONVENTIONS.md).
REAL_FOV_X_DEG = 2.0 * math.degrees(math.atan(1280 * 4.8e-3 / 2.0 / 6.0))
REAL_ASPECT = 1280 / 1024

# Builders a family may name; synthglass.scene.builders.BUILDERS implements each of them.
BUILDER_NAMES = ("room",)


# ----------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class CameraConfig:
    """Where the camera stands and looks; re-drawn until glass is in view (bounded attempts)."""

    fov_x_deg: Range = knob(
        Range(REAL_FOV_X_DEG, REAL_FOV_X_DEG),
        "horizontal field of view in degrees; fixed at the real camera's (fx 1250 px at 1280 px) "
        "because the network has no intrinsics input; a [lo, hi] range randomises focal length",
        10.0, 150.0)
    aspect_ratio: float = knob(
        REAL_ASPECT, "image width / height the visibility check assumes (the real 1280 x 1024 sensor)",
        0.2, 5.0)
    height_mode: Choice = knob(
        Choice.of(handheld=0.5, robot=0.5), "camera height band: handheld or robot-mounted",
        options=("handheld", "robot"))
    height_handheld_m: Range = knob(Range(1.2, 1.8), "camera height above the floor, handheld", 0.05, 5.0)
    height_robot_m: Range = knob(Range(0.4, 0.8), "camera height above the floor, robot-mounted", 0.05, 5.0)
    distance_to_glass_m: Range = knob(
        Range(0.4, 6.0), "perpendicular distance from the camera to the plane of the aimed glass",
        0.05, 100.0)
    oblique_angle_deg: Range = knob(
        Range(-55.0, 55.0), "horizontal angle between the aimed glass's normal and the line from the "
        "camera to the aim point (0 = square on)", -85.0, 85.0)
    yaw_jitter_deg: Range = knob(
        Range(-15.0, 15.0), "horizontal turn of the optical axis away from the aim point", -90.0, 90.0)
    pitch_handheld_deg: Range = knob(
        Range(-20.0, 15.0), "elevation of the optical axis above horizontal, handheld", -89.0, 89.0)
    pitch_robot_deg: Range = knob(
        Range(-5.0, 25.0), "elevation of the optical axis above horizontal, robot-mounted", -89.0, 89.0)
    roll_deg: Range = knob(Range(-3.0, 3.0), "rotation about the optical axis", -90.0, 90.0)
    aim_extent: Range = knob(
        Range(0.0, 0.8), "how far from the centre of the aimed glass the aim point lies, as a fraction "
        "of its half width and half height", 0.0, 1.0)
    min_glass_fraction: float = knob(
        0.03, "least fraction of the image that glass (ignoring occluders) must cover", 0.0, 1.0)
    max_attempts: int = knob(64, "camera draws before falling back to a square-on view", 1, 100000)


@dataclass(frozen=True)
class RoomConfig:
    """The room shell: an axis-aligned box, x in [0, width], z in [0, depth], y in [0, height]."""

    width_m: Range = knob(Range(4.0, 10.0), "room extent along x", 2.0, 200.0)
    depth_m: Range = knob(Range(4.0, 12.0), "room extent along z", 2.0, 200.0)
    height_m: Range = knob(Range(2.5, 3.6), "floor to ceiling", 2.0, 50.0)


@dataclass(frozen=True)
class PanesConfig:
    """Glass: how many panes and in which elements (window bands, doors, partitions)."""

    count: IntRange = knob(IntRange(1, 10), "glass panes in the scene", 1, 100)
    elements: Choice = knob(
        Choice.of(window_band=0.45, door=0.2, partition=0.35),
        "kinds of glass element, drawn until the pane count is used up: window_band (a row of "
        "windows separated by mullions in an outer wall), door (glass door leaves in an outer wall), "
        "partition (a floor-to-ceiling glass wall across the room; at most one)",
        options=("window_band", "door", "partition"))
    window_panes: IntRange = knob(IntRange(1, 5), "panes side by side in one window band", 1, 50)
    window_pane_width_m: Range = knob(Range(0.6, 1.6), "width of one window pane", 0.1, 20.0)
    window_full_height_probability: float = _probability(
        0.25, "a window band runs from floor to ceiling")
    window_sill_m: Range = knob(Range(0.3, 1.0), "height of a window opening above the floor", 0.0, 20.0)
    window_height_m: Range = knob(
        Range(1.0, 2.2), "height of a window opening (clipped to fit below the ceiling)", 0.2, 50.0)
    window_transom_probability: float = _probability(
        0.2, "a tall window band is split by a transom into an upper and a lower row (coplanar)")
    door_leaves: IntRange = knob(IntRange(1, 2), "leaves of a glass door", 1, 2)
    door_width_m: Range = knob(Range(0.8, 1.1), "width of one door leaf", 0.3, 5.0)
    door_height_m: Range = knob(
        Range(2.0, 2.4), "height of a door leaf (clipped below the ceiling)", 1.0, 10.0)
    partition_panes: IntRange = knob(IntRange(2, 6), "panes side by side in a partition", 1, 50)
    partition_pane_width_m: Range = knob(Range(0.8, 1.6), "width of one partition pane", 0.2, 20.0)
    partition_frameless_probability: float = _probability(
        0.3, "partition panes are butt-jointed without mullions")
    partition_base_probability: float = _probability(
        0.25, "a partition stands on a solid base instead of reaching the floor")
    partition_base_height_m: Range = knob(Range(0.8, 1.1), "height of a partition's solid base", 0.1, 5.0)
    partition_door_probability: float = _probability(
        0.3, "one partition pane is a door leaf (only without a base)")
    frame_width_m: Range = knob(Range(0.04, 0.1), "face width of frames around glass", 0.005, 1.0)
    mullion_width_m: Range = knob(Range(0.04, 0.1), "face width of mullions between panes", 0.005, 1.0)
    frame_depth_m: Range = knob(Range(0.06, 0.15), "depth of frames and mullions across the glass", 0.01, 1.0)
    thickness_m: Range = knob(Range(0.0, 0.0), "glass thickness; 0 = thin sheet", 0.0, 0.1)
    ior: Range = knob(Range(1.45, 1.55), "index of refraction of the glass", 1.0, 3.0)
    tint_strength: Range = knob(
        Range(0.0, 0.08), "how far the transmittance departs from white towards green/blue", 0.0, 1.0)
    roughness: Range = knob(Range(0.0, 0.0), "glass surface roughness; 0 = clear", 0.0, 1.0)


@dataclass(frozen=True)
class LightingConfig:
    """Day (sky and sun through windows) or night (ceiling area lights), and the exposure."""

    mode: Choice = knob(Choice.of(day=0.6, night=0.4), "lighting condition", options=("day", "night"))
    sky_radiance: Range = knob(Range(0.5, 2.0), "day sky radiance at the horizon", 0.0, 1000.0)
    night_sky_radiance: Range = knob(Range(0.0, 0.03), "night sky radiance", 0.0, 1000.0)
    sun_irradiance: Range = knob(Range(3.0, 10.0), "sun irradiance (day)", 0.0, 10000.0)
    sun_elevation_deg: Range = knob(Range(10.0, 65.0), "sun elevation above the horizon", 0.0, 90.0)
    sun_through_window_probability: float = _probability(
        0.7, "the sun's azimuth is chosen so that it shines in through an outer glass element")
    ceiling_light_radiance: Range = knob(Range(5.0, 20.0), "radiance of a ceiling panel", 0.0, 10000.0)
    ceiling_light_size_m: Range = knob(Range(0.3, 0.8), "side of a square ceiling panel", 0.05, 5.0)
    ceiling_light_spacing_m: Range = knob(Range(1.8, 3.2), "distance between ceiling panels", 0.3, 50.0)
    color_temperature_k: Range = knob(Range(2700.0, 6500.0), "colour temperature of the ceiling lights",
                                      1500.0, 12000.0)
    lights_on_by_day_probability: float = _probability(
        0.4, "the ceiling lights are on in daylight too (always when no glass looks outside)")
    exposure_key: float = knob(
        0.18, "linear value the log-average image radiance is exposed to (scene.exposure_ev)", 0.01, 1.0)
    exposure_jitter_ev: Range = knob(Range(-0.5, 0.5), "random stops added to the exposure", -10.0, 10.0)


@dataclass(frozen=True)
class MaterialsConfig:
    """Surface looks; `textures: false` gives plain colours everywhere."""

    textures: bool = knob(True, "procedural numpy textures (false: plain colours)")
    texture_px: int = knob(128, "side of each procedural texture in pixels", 8, 2048)
    floor: Choice = knob(Choice.of(wood=0.35, tiles=0.25, carpet=0.2, concrete=0.2), "floor finish",
                         options=("wood", "tiles", "carpet", "concrete"))
    walls: Choice = knob(Choice.of(plaster=0.5, paint=0.3, brick=0.2), "wall finish",
                         options=("plaster", "paint", "brick"))
    frames: Choice = knob(Choice.of(aluminium=0.4, white=0.3, black=0.2, wood=0.1), "frame finish",
                          options=("aluminium", "white", "black", "wood"))
    wall_albedo: Range = knob(Range(0.45, 0.85), "brightness of walls and ceiling", 0.0, 1.0)


@dataclass(frozen=True)
class FurnitureConfig:
    """Boxes that stand in the room and can occlude glass."""

    enabled: bool = knob(True, "place furniture")
    count: IntRange = knob(IntRange(2, 10), "furniture items tried (fewer when the room is full)", 0, 200)
    kinds: Choice = knob(
        Choice.of(table=0.25, chair=0.1, shelf=0.15, cabinet=0.2, person=0.15, plant=0.15),
        "kinds of furniture", options=("table", "chair", "shelf", "cabinet", "person", "plant"))
    near_glass_probability: float = _probability(0.35, "an item is placed just in front of glass")


@dataclass(frozen=True)
class ExteriorConfig:
    """What windows look out on: ground, buildings, sky."""

    enabled: bool = knob(True, "ground and buildings outside (false: only the sky)")
    ground_below_floor_m: Range = knob(Range(0.05, 12.0), "height of the room's floor above the ground "
                                       "outside (upper storeys)", 0.01, 500.0)
    ground: Choice = knob(Choice.of(grass=0.4, asphalt=0.4, paving=0.2), "ground outside",
                          options=("grass", "asphalt", "paving"))
    buildings: IntRange = knob(IntRange(3, 12), "buildings around the room", 0, 200)
    building_distance_m: Range = knob(Range(10.0, 60.0), "distance of a building from the room", 1.0, 5000.0)
    building_height_m: Range = knob(Range(6.0, 40.0), "building height", 1.0, 1000.0)


@dataclass(frozen=True)
class MixMember:
    """One family of a mix, drawn with probability weight / sum of weights."""

    file: str
    weight: float
    config: "FamilyConfig"


@dataclass(frozen=True)
class FamilyConfig:
    """A scene family: a builder and the distributions it samples from."""

    family: str = knob("default", "name of the family (recorded in every sample's meta.json)")
    builder: str = knob("room", "builder function that turns this config into scenes",
                        options=BUILDER_NAMES + ("mix",))
    description: str = knob("", "free text")
    camera: CameraConfig = section(CameraConfig, "camera placement and intrinsics")
    room: RoomConfig = section(RoomConfig, "room shell")
    panes: PanesConfig = section(PanesConfig, "glass panes, frames and mullions")
    lighting: LightingConfig = section(LightingConfig, "lights and exposure")
    materials: MaterialsConfig = section(MaterialsConfig, "surface materials and textures")
    furniture: FurnitureConfig = section(FurnitureConfig, "occluding furniture")
    exterior: ExteriorConfig = section(ExteriorConfig, "scenery behind outer glass")
    mix: tuple[MixMember, ...] = ()

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
# Keys of the top level that are not sections.
_HEADER_KEYS = ("family", "builder", "description")


class _ConfigError(Exception):
    """A problem at a key path; `load_family` adds the file name and raises UserError."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key
        self.message = message


def _show(value) -> str:
    text = json.dumps(value, default=str) if not isinstance(value, str) else repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _bounds_text(lo, hi) -> str:
    return f"[{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}]"


# ----------------------------------------------------------------------------- parsing values


def _number(key: str, value, integer: bool) -> float | int:
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint = ""
        if isinstance(value, str):
            try:
                float(value)
                hint = " (YAML reads exponents without a dot as text: write e.g. 1.0e-3)"
            except ValueError:
                pass
        raise _ConfigError(key, f"{key} = {_show(value)}: expected {kind}{hint}")
    if integer and isinstance(value, float):
        if not value.is_integer():
            raise _ConfigError(key, f"{key} = {_show(value)}: expected an integer")
        value = int(value)
    if not integer and not math.isfinite(value):
        raise _ConfigError(key, f"{key} = {_show(value)}: expected a finite number")
    return int(value) if integer else float(value)


def _check_bounds(key: str, shown, values, lo, hi) -> None:
    for value in values:
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise _ConfigError(key, f"{key} = {_show(shown)}: out of range, allowed {_bounds_text(lo, hi)}")


def _parse_range(key: str, value, lo, hi, integer: bool):
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise _ConfigError(key, f"{key} = {_show(value)}: expected [lo, hi] (two numbers) or one number")
        first, second = (_number(key, item, integer) for item in value)
    else:
        first = second = _number(key, value, integer)
    if first > second:
        raise _ConfigError(key, f"{key} = {_show(value)}: lo is greater than hi")
    _check_bounds(key, value, (first, second), lo, hi)
    return (IntRange if integer else Range)(first, second)


def _parse_choice(key: str, value, options) -> Choice:
    if isinstance(value, str):
        value = {value: 1.0}
    if not isinstance(value, dict) or not value:
        raise _ConfigError(
            key, f"{key} = {_show(value)}: expected an {{option: weight}} map over {list(options)}"
        )
    pairs = []
    for option, weight in value.items():
        if option not in options:
            raise _ConfigError(
                f"{key}.{option}", f"{key}.{option} = {_show(weight)}: unknown option {option!r}, "
                f"allowed {list(options)}"
            )
        weight = _number(f"{key}.{option}", weight, integer=False)
        _check_bounds(f"{key}.{option}", weight, (weight,), 0.0, None)
        pairs.append((str(option), weight))
    if sum(weight for _, weight in pairs) <= 0:
        raise _ConfigError(key, f"{key} = {_show(value)}: at least one weight must be positive")
    # The schema's option order, not the file's, so that re-sorted YAML samples the same way.
    pairs.sort(key=lambda pair: list(options).index(pair[0]))
    return Choice(tuple(pairs))


def _parse_field(key: str, hint, value, meta):
    lo, hi = meta.get("bounds", (None, None))
    if hint is Range:
        return _parse_range(key, value, lo, hi, integer=False)
    if hint is IntRange:
        return _parse_range(key, value, lo, hi, integer=True)
    if hint is Choice:
        return _parse_choice(key, value, meta["options"])
    if hint is bool:
        if not isinstance(value, bool):
            raise _ConfigError(key, f"{key} = {_show(value)}: expected true or false")
        return value
    if hint in (int, float):
        number = _number(key, value, integer=hint is int)
        _check_bounds(key, value, (number,), lo, hi)
        return number
    if hint is str:
        if not isinstance(value, str):
            raise _ConfigError(key, f"{key} = {_show(value)}: expected text")
        options = meta.get("options")
        if options is not None and value not in options:
            raise _ConfigError(key, f"{key} = {_show(value)}: allowed {list(options)}")
        return value
    if dataclasses.is_dataclass(hint):
        return _parse_section(hint, value, key)
    raise TypeError(f"no parser for field type {hint!r} at {key}")


def _parse_section(cls, data, prefix: str):
    """An instance of dataclass `cls` from a YAML mapping; missing keys keep their defaults."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise _ConfigError(prefix, f"{prefix} = {_show(data)}: expected a mapping of keys")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values = {}
    for name, value in data.items():
        key = f"{prefix}.{name}" if prefix else str(name)
        if name not in fields:
            raise _ConfigError(
                key, f"unknown key {key} (= {_show(value)}); known keys: {sorted(fields)}"
            )
        values[name] = _parse_field(key, hints[name], value, fields[name].metadata)
    return cls(**values)


# ----------------------------------------------------------------------------- families


def config_from_dict(data, source: str = "<dict>", _stack: tuple[Path, ...] = ()) -> FamilyConfig:
    """A FamilyConfig from a parsed YAML mapping (e.g. a run's resolved config.yaml).

    `source` names the file in error messages and anchors the relative paths of a mix.
    Raises UserError.
    """
    try:
        return _family_from_dict(data, source, _stack)
    except _ConfigError as error:
        raise UserError(f"{source}: {error.message}") from None


def _family_from_dict(data, source: str, stack: tuple[Path, ...]) -> FamilyConfig:
    if not isinstance(data, dict):
        raise _ConfigError("", f"expected a mapping at the top level, got {_show(data)}")
    if "family" not in data:
        raise _ConfigError("family", "missing key family (the family's name)")
    family = data["family"]
    if not isinstance(family, str) or not _NAME.match(family):
        raise _ConfigError("family", f"family = {_show(family)}: expected a name of letters, digits, _ . -")
    builder = data.get("builder", "room")
    if builder not in BUILDER_NAMES and builder != "mix":
        raise _ConfigError("builder", f"builder = {_show(builder)}: allowed {list(BUILDER_NAMES) + ['mix']}")
    if builder == "mix":
        extra = sorted(set(data) - set(_HEADER_KEYS) - {"mix"})
        if extra:
            raise _ConfigError(extra[0], f"unknown key {extra[0]} in a mix family (allowed: family, "
                                         "builder, description, mix)")
        description = _parse_field("description", str, data.get("description", ""), {})
        members = _parse_mix(data.get("mix"), source, stack)
        return FamilyConfig(family=family, builder="mix", description=description, mix=members)
    if "mix" in data:
        raise _ConfigError(
            "mix", f"mix = {_show(data['mix'])}: only a family with builder: mix has mix entries")
    sections = {key: value for key, value in data.items() if key not in ("family", "builder")}
    config = _parse_section(FamilyConfig, sections, "")
    config = dataclasses.replace(config, family=family, builder=builder)
    _check_consistency(config)
    return config


def _parse_mix(entries, source: str, stack: tuple[Path, ...]) -> tuple[MixMember, ...]:
    if not isinstance(entries, list) or not entries:
        raise _ConfigError("mix", f"mix = {_show(entries)}: expected a list of {{file, weight}} entries")
    members = []
    for index, entry in enumerate(entries):
        key = f"mix[{index}]"
        if not isinstance(entry, dict):
            raise _ConfigError(key, f"{key} = {_show(entry)}: expected {{file, weight}}")
        unknown = sorted(set(entry) - {"file", "weight", "config"})
        if unknown:
            raise _ConfigError(f"{key}.{unknown[0]}", f"unknown key {key}.{unknown[0]} (= "
                               f"{_show(entry[unknown[0]])}); known keys: ['config', 'file', 'weight']")
        file = entry.get("file")
        if not isinstance(file, str) or not file:
            raise _ConfigError(f"{key}.file", f"{key}.file = {_show(file)}: expected a path to a family file")
        weight = _number(f"{key}.weight", entry.get("weight", 1.0), integer=False)
        _check_bounds(f"{key}.weight", weight, (weight,), 0.0, None)
        if "config" in entry:  # a resolved mix (a run's config.yaml) holds its members inline
            member = config_from_dict(entry["config"], f"{source} ({key}.config)", stack)
        else:
            member_path = Path(source).parent / file
            if not member_path.is_file():
                raise _ConfigError(f"{key}.file", f"{key}.file = {_show(file)}: no such scene family file "
                                                  f"({member_path})")
            member = _load(member_path, stack)
        if member.builder == "mix":
            raise _ConfigError(f"{key}.file", f"{key}.file = {_show(file)}: a mix cannot contain a mix")
        members.append(MixMember(file=file, weight=weight, config=member))
    if sum(member.weight for member in members) <= 0:
        raise _ConfigError("mix", "mix: at least one weight must be positive")
    return tuple(members)


def _check_consistency(config: FamilyConfig) -> None:
    """Checks that involve several fields (each message still names one key)."""
    camera, room = config.camera, config.room
    top = max(camera.height_handheld_m.hi, camera.height_robot_m.hi)
    if room.height_m.lo < top + 0.3:
        raise _ConfigError(
            "room.height_m", f"room.height_m = {_show(room.height_m.to_yaml())}: must exceed the highest "
            f"camera height ({top} m) by 0.3 m"
        )


def _load(path: Path, stack: tuple[Path, ...]) -> FamilyConfig:
    shown = str(path)
    if not path.is_file():
        raise UserError(f"{shown}: no such scene family file")
    resolved = path.resolve()
    if resolved in stack:
        raise UserError(f"{shown}: mix includes itself")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise UserError(f"{shown}: cannot read: {error}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise UserError(f"{shown}: malformed YAML{where}: {problem}") from None
    return config_from_dict(data, shown, stack + (resolved,))


def load_family(path) -> FamilyConfig:
    """Load and validate a scene family file. Raises UserError naming file, key and value."""
    return _load(Path(path), ())


# ----------------------------------------------------------------------------- writing


def _value_to_plain(value):
    if isinstance(value, (Range, IntRange, Choice)):
        return value.to_yaml()
    if dataclasses.is_dataclass(value):
        return {f.name: _value_to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    return value


def config_to_dict(config: FamilyConfig) -> dict:
    """The resolved configuration as plain YAML/JSON data; `config_from_dict` reads it back equal."""
    if config.builder == "mix":
        return {
            "family": config.family,
            "builder": "mix",
            "description": config.description,
            "mix": [
                {"file": m.file, "weight": m.weight, "config": config_to_dict(m.config)} for m in config.mix
            ],
        }
    data = _value_to_plain(config)
    del data["mix"]
    return data


def config_sha256(config: FamilyConfig) -> str:
    """Hex SHA-256 of the resolved configuration (canonical JSON: sorted keys, no spaces)."""
    text = json.dumps(config_to_dict(config), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def field_docs(cls=FamilyConfig, prefix: str = "") -> dict[str, str]:
    """{key path: docstring} of every field, for documentation and `--help` texts."""
    docs = {}
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        if f.name == "mix":
            continue
        docs[key] = f.metadata.get("doc", "")
        if dataclasses.is_dataclass(hints[f.name]) and hints[f.name] not in (Range, IntRange, Choice):
            docs.update(field_docs(hints[f.name], key))
    return docs
