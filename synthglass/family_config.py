"""Typed, validated scene-family configurations (`synthglass/scenes/*.yaml`).

A family file names itself (`family`) and its builder (`builder`, a registered `Family`: see
`families()`) and fills sections whose fields are frozen dataclasses: the sections every builder
reads (COMMON_SECTIONS: camera, panes, lighting, materials, furniture, exterior, randomize, sensor,
declared here) and the builder's layout sections (its config class's `sections`, e.g. `room`, the
one layout section declared here, or `corridor`); a section the builder does not read is an error.
Every field is a `typed_config.setting`: a docstring (see `field_docs`), its allowed bounds or
options, and a default, so a family file lists only what differs. In YAML, a random quantity is a
`[lo, hi]` list (a scalar means fixed), a categorical choice is an `{option: weight}` map (a single
option name means that option always), probabilities are numbers in [0, 1]. A `builder: mix`
family instead lists `mix: [{file, weight}]` entries, paths relative to the mix file; a resolved
mix (`config_to_dict`) holds each member inline under `config`.

A family is declared in its own module of `synthglass.scene`: its layout section dataclass, a
FamilyConfig subclass with that section as a field (its `sections` and `lowest_ceilings`), the
builder function and `FAMILY = Family(name, config class, builder)`, listed once in
`synthglass.scene.builders.FAMILIES`. The room family's config is FamilyConfig itself. Existing
files stay valid because every field has a default.

Ablations: `with_knob_off(config, knob)` for a knob in KNOBS switches one randomisation off (in
every member of a mix); `config_to_dict` of the result is the derived family file to render.

Loading uses `yaml.safe_load`; `load_family(path, overrides)` applies `--set key=value` overrides
after the file (`family_with_changes` a nested mapping of them). Every problem is a `UserError`
whose one-line message names the file (or the override), the key path (e.g.
`camera.height_handheld_m`), the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, ClassVar

import numpy as np
import yaml

from synthglass import atomic, typed_config
from synthglass.errors import UserError
from synthglass.typed_config import (
    ConfigError,
    apply_override,
    apply_overrides,
    check_bounds,
    dotted_overrides,
    load_yaml,
    number,
    parse_dataclass,
    parse_value,
    section,
    setting,
    show,
    to_plain,
)

__all__ = [
    "COMMON_SECTIONS", "Choice", "Family", "FamilyConfig", "IntRange", "KNOBS", "MixMember", "Range",
    "builder_sections", "config_from_dict", "config_to_dict", "documented_yaml", "families",
    "family_with_changes", "field_docs", "fixed_camera", "load_family", "weighted_index",
    "with_knob_off",
]

# ----------------------------------------------------------------------------- value types


def weighted_index(rng: np.random.Generator, weights) -> int:
    """An index drawn with probability proportional to `weights` (non-negative, not all zero).

    The one weighted draw of `Choice.sample` and the scene builders (furniture areas, openings,
    camera sides and aims). Draws exactly one number (`rng.random()`), as
    `rng.choice(len(weights), p=...)` does, and gives the same index (tests/test_draws.py): the
    generator's later draws do not depend on which of the two a caller uses.
    """
    cumulative = np.cumsum(np.asarray(weights, dtype=np.float64))
    index = int(np.searchsorted(cumulative, rng.random() * cumulative[-1], side="right"))
    # u * total may round up to the total itself.
    return min(index, len(cumulative) - 1)


@dataclass(frozen=True)
class Range:
    """A real quantity drawn uniformly from [lo, hi] per scene; lo == hi means fixed."""

    lo: float
    hi: float

    def sample(self, rng: np.random.Generator) -> float:
        return self.lo if self.lo == self.hi else float(rng.uniform(self.lo, self.hi))

    def to_yaml(self):
        return self.lo if self.lo == self.hi else [self.lo, self.hi]

    @classmethod
    def from_config(cls, key: str, value, metadata) -> "Range":
        """`[lo, hi]` or one number (fixed), within the field's bounds."""
        return _parse_range(cls, key, value, metadata, integer=False)


@dataclass(frozen=True)
class IntRange:
    """An integer drawn uniformly from {lo, ..., hi} per scene."""

    lo: int
    hi: int

    def sample(self, rng: np.random.Generator) -> int:
        return self.lo if self.lo == self.hi else int(rng.integers(self.lo, self.hi + 1))

    def to_yaml(self):
        return self.lo if self.lo == self.hi else [self.lo, self.hi]

    @classmethod
    def from_config(cls, key: str, value, metadata) -> "IntRange":
        """`[lo, hi]` or one integer (fixed), within the field's bounds."""
        return _parse_range(cls, key, value, metadata, integer=True)


def _parse_range(cls, key: str, value, metadata, integer: bool):
    lo, hi = metadata.get("bounds", (None, None))
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise ConfigError(key, f"{key} = {show(value)}: expected [lo, hi] (two numbers) or one number")
        first, second = (number(key, item, integer) for item in value)
    else:
        first = second = number(key, value, integer)
    if first > second:
        raise ConfigError(key, f"{key} = {show(value)}: lo is greater than hi")
    check_bounds(key, value, (first, second), lo, hi)
    return cls(first, second)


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
        return self.weights[weighted_index(rng, [weight for _, weight in self.weights])][0]

    def to_yaml(self) -> dict:
        return dict(self.weights)

    @classmethod
    def from_config(cls, key: str, value, metadata) -> "Choice":
        """An `{option: weight}` map over the field's options, or one option name (always)."""
        options = metadata["options"]
        if isinstance(value, str):
            value = {value: 1.0}
        if not isinstance(value, dict) or not value:
            raise ConfigError(
                key, f"{key} = {show(value)}: expected an {{option: weight}} map over {list(options)}"
            )
        pairs = []
        for option, weight in value.items():
            if option not in options:
                raise ConfigError(
                    f"{key}.{option}", f"{key}.{option} = {show(weight)}: unknown option {option!r}, "
                    f"allowed {list(options)}"
                )
            weight = number(f"{key}.{option}", weight, integer=False)
            check_bounds(f"{key}.{option}", weight, (weight,), 0.0, None)
            pairs.append((str(option), weight))
        if sum(weight for _, weight in pairs) <= 0:
            raise ConfigError(key, f"{key} = {show(value)}: at least one weight must be positive")
        # The schema's option order, not the file's, so that re-sorted YAML samples the same way.
        pairs.sort(key=lambda pair: list(options).index(pair[0]))
        return cls(tuple(pairs))


def probability(default: float, doc: str):
    return setting(default, doc + " (probability in [0, 1])", 0.0, 1.0)


# The real camera: 1280 px of 4.8 um behind a 6 mm lens, fx = 1250 px (CONVENTIONS.md).
REAL_FOV_X_DEG = 2.0 * math.degrees(math.atan(1280 * 4.8e-3 / 2.0 / 6.0))
REAL_ASPECT = 1280 / 1024

# Sections every builder reads; a family's config class adds its own layout `sections`.
COMMON_SECTIONS = ("camera", "panes", "lighting", "materials", "furniture", "exterior", "randomize",
                   "sensor")


# ----------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class CameraConfig:
    """Where the camera stands and looks; re-drawn until glass is in view (bounded attempts)."""

    fov_x_deg: Range = setting(
        Range(REAL_FOV_X_DEG, REAL_FOV_X_DEG),
        "horizontal field of view in degrees; fixed at the real camera's (fx 1250 px at 1280 px) "
        "because the network has no intrinsics input; a [lo, hi] range randomises focal length",
        10.0, 150.0)
    aspect_ratio: float = setting(
        REAL_ASPECT, "image width / height the visibility check assumes (the real 1280 x 1024 sensor)",
        0.2, 5.0)
    height_mode: Choice = setting(
        Choice.of(handheld=0.5, robot=0.5), "camera height band: handheld or robot-mounted",
        options=("handheld", "robot"))
    height_handheld_m: Range = setting(Range(1.2, 1.8), "camera height above the floor, handheld", 0.05, 5.0)
    height_robot_m: Range = setting(Range(0.4, 0.8), "camera height above the floor, robot-mounted", 0.05, 5.0)
    distance_to_glass_m: Range = setting(
        Range(0.4, 6.0), "perpendicular distance from the camera to the plane of the aimed glass",
        0.05, 100.0)
    oblique_angle_deg: Range = setting(
        Range(-55.0, 55.0), "horizontal angle between the aimed glass's normal and the line from the "
        "camera to the aim point (0 = square on)", -85.0, 85.0)
    yaw_jitter_deg: Range = setting(
        Range(-15.0, 15.0), "horizontal turn of the optical axis away from the aim point", -90.0, 90.0)
    pitch_handheld_deg: Range = setting(
        Range(-20.0, 15.0), "elevation of the optical axis above horizontal, handheld", -89.0, 89.0)
    pitch_robot_deg: Range = setting(
        Range(-5.0, 25.0), "elevation of the optical axis above horizontal, robot-mounted", -89.0, 89.0)
    roll_deg: Range = setting(Range(-3.0, 3.0), "rotation about the optical axis", -90.0, 90.0)
    aim_extent: Range = setting(
        Range(0.0, 0.8), "how far from the centre of the aimed glass the aim point lies, as a fraction "
        "of its half width and half height (a multi-plane view's point on the second plane: from that "
        "pane's point nearest to the aim point)", 0.0, 1.0)
    along_glass_probability: float = probability(
        0.0, "the optical axis runs along the aimed glass's plane (down a corridor, along a facade) "
        "instead of towards the aim point")
    min_glass_fraction: float = setting(
        0.03, "least fraction of the image that glass (ignoring occluders) must cover", 0.0, 1.0)
    multi_plane_probability: float = probability(
        0.6, "the view must show several glass planes (corner, oblique and along-the-wall views): "
        "enough distinct planes are the first hit of the visibility test's grid of rays, and the "
        "camera steps back from a chord between the aim point and a point on a pane of another plane "
        "so that both are in view (under ceiling glass it turns towards that pane instead); demanded "
        "only where the scene has several planes, and of the first multi_plane_attempts draws")
    multi_plane_min: IntRange = setting(
        IntRange(2, 3), "distinct glass planes a view that must show several shows at least (one fewer "
        "after each equal share of multi_plane_attempts, down to 2; never more than the scene has)",
        2, 50)
    second_aim_weight: Range = setting(
        Range(0.3, 0.7), "how far the optical axis of such a view under ceiling glass turns from the "
        "aim point towards the other plane's pane (0: not at all, 1: straight at it)", 0.0, 1.0)
    multi_plane_attempts: int = setting(
        40, "camera draws that demand several planes; later draws accept a view of one plane",
        0, 100000)
    max_attempts: int = setting(64, "camera draws before falling back to a square-on view", 1, 100000)


@dataclass(frozen=True)
class RoomConfig:
    """The room shell: an axis-aligned box, x in [0, width], z in [0, depth], y in [0, height]."""

    width_m: Range = setting(Range(4.0, 10.0), "room extent along x", 2.0, 200.0)
    depth_m: Range = setting(Range(4.0, 12.0), "room extent along z", 2.0, 200.0)
    height_m: Range = setting(Range(2.5, 3.6), "floor to ceiling", 2.0, 50.0)

    def sample(self, rng) -> tuple[float, float, float]:
        """(width, depth, height) of one room, drawn in that order from `rng`."""
        return self.width_m.sample(rng), self.depth_m.sample(rng), self.height_m.sample(rng)


@dataclass(frozen=True)
class PanesConfig:
    """Glass: how many panes and in which elements (window bands, doors, partitions)."""

    count: IntRange = setting(IntRange(1, 10), "glass panes in the scene", 1, 100)
    elements: Choice = setting(
        Choice.of(window_band=0.45, door=0.2, partition=0.35),
        "kinds of glass element, drawn until the pane count is used up: window_band (a row of "
        "windows separated by mullions in an outer wall), door (glass door leaves in an outer wall), "
        "partition (a floor-to-ceiling glass wall across the room; at most one)",
        options=("window_band", "door", "partition"))
    window_panes: IntRange = setting(IntRange(1, 5), "panes side by side in one window band", 1, 50)
    window_pane_width_m: Range = setting(Range(0.6, 1.6), "width of one window pane", 0.1, 20.0)
    window_full_height_probability: float = probability(
        0.25, "a window band runs from floor to ceiling")
    window_sill_m: Range = setting(Range(0.3, 1.0), "height of a window opening above the floor", 0.0, 20.0)
    window_height_m: Range = setting(
        Range(1.0, 2.2), "height of a window opening (clipped to fit below the ceiling)", 0.2, 50.0)
    window_transom_probability: float = probability(
        0.2, "a tall window band is split by a transom into an upper and a lower row (coplanar)")
    door_leaves: IntRange = setting(IntRange(1, 2), "leaves of a glass door", 1, 2)
    door_width_m: Range = setting(Range(0.8, 1.1), "width of one door leaf", 0.3, 5.0)
    door_height_m: Range = setting(
        Range(2.0, 2.4), "height of a door leaf (clipped below the ceiling)", 1.0, 10.0)
    partition_panes: IntRange = setting(IntRange(2, 6), "panes side by side in a partition", 1, 50)
    partition_pane_width_m: Range = setting(Range(0.8, 1.6), "width of one partition pane", 0.2, 20.0)
    partition_frameless_probability: float = probability(
        0.3, "partition panes are butt-jointed without mullions")
    partition_base_probability: float = probability(
        0.25, "a partition stands on a solid base instead of reaching the floor")
    partition_base_height_m: Range = setting(Range(0.8, 1.1), "height of a partition's solid base", 0.1, 5.0)
    partition_door_probability: float = probability(
        0.3, "one partition pane is a door leaf (only without a base)")
    frame_width_m: Range = setting(Range(0.04, 0.1), "face width of frames around glass", 0.005, 1.0)
    mullion_width_m: Range = setting(Range(0.04, 0.1), "face width of mullions between panes", 0.005, 1.0)
    frame_depth_m: Range = setting(Range(0.06, 0.15), "depth of frames and mullions across the glass", 0.01, 1.0)
    thickness_m: Range = setting(Range(0.0, 0.0), "glass thickness; 0 = thin sheet", 0.0, 0.1)
    ior: Range = setting(Range(1.45, 1.55), "index of refraction of the glass", 1.0, 3.0)
    tint_strength: Range = setting(
        Range(0.0, 0.08), "how far the transmittance departs from white towards green/blue", 0.0, 1.0)
    roughness: Range = setting(Range(0.0, 0.0), "glass surface roughness; 0 = clear", 0.0, 1.0)
    slab_probability: float = probability(
        1.0, "an element whose thickness_m is > 0 is a closed slab (dielectric) of that thickness, "
        "else a thin sheet")
    tint_color: Choice = setting(
        Choice.of(float_glass=1.0), "hue of the tint: float_glass (green to blue-grey), grey or bronze",
        options=("float_glass", "grey", "bronze"))
    coated_probability: float = probability(
        0.0, "an element's glass has a reflective (solar-control) coating")
    coated_reflectance: Range = setting(
        Range(0.1, 0.3), "reflectance at normal incidence of each face of coated glass (plain glass: "
        "0.04), rendered as the index of refraction with that Fresnel reflectance", 0.01, 0.8)
    frame_profile: Choice = setting(
        Choice.of(box=1.0), "cross-section of frames and mullions: box (a rectangular bar), beaded "
        "(a bar plus glazing beads lapping over the glass edge on both faces), patch (frameless "
        "glass held by small plates at its corners; used where an element allows it)",
        options=("box", "beaded", "patch"))
    bead_width_m: Range = setting(Range(0.01, 0.025), "how far a glazing bead laps over the glass", 0.002, 0.2)
    frosted_band_probability: float = probability(
        0.0, "a vertical pane carries a frosted band across its width (a separate coplanar pane of "
        "rough glass: same plane, own pane id)")
    frosted_band_center_m: Range = setting(
        Range(0.9, 1.6), "height of a frosted band's centre above the floor", 0.0, 20.0)
    frosted_band_height_m: Range = setting(Range(0.08, 0.5), "height of a frosted band", 0.01, 5.0)
    frosted_roughness: Range = setting(Range(0.15, 0.5), "roughness of frosted glass", 0.01, 1.0)
    dirt_probability: float = probability(
        0.0, "a pane is dirty or smudged: a slight uniform roughness (rough glass passes no direct "
        "sunlight in the renderer: keep it rare on sunlit windows)")
    dirt_roughness: Range = setting(Range(0.003, 0.03), "roughness of a dirty pane", 0.0, 1.0)
    sticker_probability: float = probability(
        0.0, "a pane carries stickers: opaque decals 1 to 3 mm in front of one face (not glass)")
    sticker_count: IntRange = setting(IntRange(1, 4), "stickers on a pane that has them", 1, 50)
    sticker_size_m: Range = setting(Range(0.05, 0.35), "side of a sticker", 0.01, 2.0)


@dataclass(frozen=True)
class LightingConfig:
    """Day (sky and sun through windows) or night (ceiling area lights), and the exposure."""

    mode: Choice = setting(Choice.of(day=0.6, night=0.4), "lighting condition: day (sun and sky), "
                        "overcast (a bright grey sky, no sun) or night (interior and street lights)",
                        options=("day", "overcast", "night"))
    sky_radiance: Range = setting(Range(0.5, 2.0), "day sky radiance at the horizon", 0.0, 1000.0)
    night_sky_radiance: Range = setting(Range(0.0, 0.03), "night sky radiance", 0.0, 1000.0)
    overcast_sky_radiance: Range = setting(
        Range(0.8, 3.0), "overcast sky radiance at the horizon (the zenith is brighter)", 0.0, 1000.0)
    sun_irradiance: Range = setting(Range(3.0, 10.0), "sun irradiance (day)", 0.0, 10000.0)
    sun_elevation_deg: Range = setting(Range(10.0, 65.0), "sun elevation above the horizon", 0.0, 90.0)
    sun_through_window_probability: float = probability(
        0.7, "the sun's azimuth is chosen so that it shines in through an outer glass element")
    ceiling_light_radiance: Range = setting(Range(5.0, 20.0), "radiance of a ceiling panel", 0.0, 10000.0)
    ceiling_light_size_m: Range = setting(Range(0.3, 0.8), "side of a square ceiling panel", 0.05, 5.0)
    ceiling_light_spacing_m: Range = setting(Range(1.8, 3.2), "distance between ceiling panels", 0.3, 50.0)
    color_temperature_k: Range = setting(Range(2700.0, 6500.0), "colour temperature of the ceiling lights",
                                      1500.0, 12000.0)
    lights_on_by_day_probability: float = probability(
        0.4, "the ceiling lights are on in daylight too (always when no glass looks outside)")
    exposure_key: float = setting(
        0.18, "linear value the log-average image radiance is exposed to (scene.exposure_ev)", 0.01, 1.0)
    exposure_jitter_ev: Range = setting(Range(-0.5, 0.5), "random stops added to the exposure", -10.0, 10.0)


@dataclass(frozen=True)
class MaterialsConfig:
    """Surface looks; `textures: false` gives plain colours everywhere."""

    textures: bool = setting(True, "procedural numpy textures (false: plain colours)")
    texture_px: int = setting(128, "side of each procedural texture in pixels", 8, 2048)
    floor: Choice = setting(Choice.of(wood=0.35, tiles=0.25, carpet=0.2, concrete=0.2), "floor finish",
                         options=("wood", "tiles", "carpet", "concrete"))
    walls: Choice = setting(Choice.of(plaster=0.5, paint=0.3, brick=0.2), "wall finish",
                         options=("plaster", "paint", "brick"))
    frames: Choice = setting(Choice.of(aluminium=0.4, white=0.3, black=0.2, wood=0.1),
                          "frame finish: colour = a random painted colour",
                          options=("aluminium", "white", "black", "wood", "bronze", "grey", "colour"))
    wall_albedo: Range = setting(Range(0.45, 0.85), "brightness of walls and ceiling", 0.0, 1.0)


@dataclass(frozen=True)
class FurnitureConfig:
    """Boxes that stand in the room and can occlude glass."""

    enabled: bool = setting(True, "place furniture")
    count: IntRange = setting(IntRange(2, 10), "furniture items tried (fewer when the room is full)", 0, 200)
    kinds: Choice = setting(
        Choice.of(table=0.25, chair=0.1, shelf=0.15, cabinet=0.2, person=0.15, plant=0.15),
        "kinds of furniture and distractors: bench, bin and car are street objects; crate is a "
        "people-sized box", options=("table", "chair", "shelf", "cabinet", "person", "plant", "bench",
                                     "bin", "car", "crate"))
    near_glass_probability: float = probability(0.35, "an item is placed just in front of glass")


@dataclass(frozen=True)
class ExteriorConfig:
    """What windows look out on: ground, buildings, sky."""

    enabled: bool = setting(True, "ground and buildings outside (false: only the sky)")
    ground_below_floor_m: Range = setting(Range(0.05, 12.0), "height of the room's floor above the ground "
                                       "outside (upper storeys)", 0.01, 500.0)
    ground: Choice = setting(Choice.of(grass=0.4, asphalt=0.4, paving=0.2), "ground outside",
                          options=("grass", "asphalt", "paving"))
    buildings: IntRange = setting(IntRange(3, 12), "buildings around the room", 0, 200)
    building_distance_m: Range = setting(Range(10.0, 60.0), "distance of a building from the room", 1.0, 5000.0)
    building_height_m: Range = setting(Range(6.0, 40.0), "building height", 1.0, 1000.0)
    trees: IntRange = setting(IntRange(0, 0), "trees (a trunk and a crown of boxes) outside", 0, 200)
    tree_distance_m: Range = setting(Range(4.0, 30.0), "distance of a tree from the building", 1.0, 5000.0)
    tree_height_m: Range = setting(Range(4.0, 12.0), "tree height", 1.0, 100.0)


@dataclass(frozen=True)
class RandomizeConfig:
    """Ablation knobs: each `false` replaces one kind of randomisation by a fixed, neutral choice,
    drawn from its own random stream, so that the rest of every scene stays the same."""

    materials: bool = setting(
        True, "random materials and procedural textures (false: plain grey diffuse surfaces by role, "
        "materials.NEUTRAL_GREYS)")
    lighting: bool = setting(
        True, "random lighting and exposure (false: day, a clear sky of radiance 1, the sun at 45 deg "
        "elevation from a fixed azimuth, lamps of 4000 K on, exposure metered without jitter)")
    exterior: bool = setting(
        True, "scenery outside (false: no ground, buildings, trees or street furniture beyond the "
        "site itself, and a constant sky)")
    distractors: bool = setting(True, "furniture, plants, people and street objects (false: none)")
    camera: bool = setting(
        True, "random camera poses (false: config.fixed_camera: every range at its midpoint, aimed "
        "square on at a pane's centre from the most probable height band)")


@dataclass(frozen=True)
class SensorConfig:
    """Camera effects on the RGB only (synthglass.render.sensor), in a camera's order: vignetting and blur
    (lens), shot and read noise (sensor, fractions of full scale: linear 1.0 = white), white
    balance; then 8-bit sRGB and JPEG. Each effect has a switch; all off = the clean render."""

    enabled: bool = setting(True, "apply sensor effects at all (false: the clean render, byte for byte)")
    vignetting: bool = setting(True, "darken towards the image corners (cos^4 falloff of the lens)")
    vignetting_strength: Range = setting(
        Range(0.05, 0.3), "fraction of light lost in the farthest image corner", 0.0, 1.0)
    blur: bool = setting(True, "Gaussian lens blur (defocus, lens softness)")
    blur_probability: float = probability(0.3, "a sample is blurred")
    blur_sigma_px: Range = setting(
        Range(0.3, 1.0), "blur standard deviation in pixels of the rendered image", 0.0, 20.0)
    noise: bool = setting(True, "shot and read noise on the linear image")
    shot_noise: Range = setting(
        Range(0.002, 0.01), "shot noise standard deviation at full scale (grows with the square root "
        "of the signal)", 0.0, 0.5)
    read_noise: Range = setting(
        Range(0.0005, 0.003), "read noise standard deviation (the same at every signal level)", 0.0, 0.5)
    white_balance: bool = setting(True, "white-balance error: per-channel gains on the linear image")
    gain_red: Range = setting(Range(0.92, 1.08), "gain of the red channel", 0.1, 10.0)
    gain_green: Range = setting(Range(1.0, 1.0), "gain of the green channel", 0.1, 10.0)
    gain_blue: Range = setting(Range(0.92, 1.08), "gain of the blue channel", 0.1, 10.0)
    jpeg: bool = setting(True, "JPEG compression artefacts (encode and decode with Pillow)")
    jpeg_probability: float = probability(0.3, "a sample is JPEG-compressed")
    jpeg_quality: IntRange = setting(IntRange(75, 95), "JPEG quality", 1, 100)


@dataclass(frozen=True)
class MixMember:
    """One family of a mix, drawn with probability weight / sum of weights."""

    file: str
    weight: float
    config: "FamilyConfig"


@dataclass(frozen=True)
class FamilyConfig:
    """A scene family: a builder and the distributions it samples from.

    Every builder reads the header and the common sections; this class is the room family's own
    config (`room` is its layout section). Another family's config is a subclass that adds its
    layout sections as fields and says which layout sections it reads (`sections`) and where
    its ceilings are (`lowest_ceilings`). A mix is this class with `builder: mix` and `mix`
    entries (its sections unused)."""

    # The layout sections the builder reads besides COMMON_SECTIONS.
    sections: ClassVar[tuple[str, ...]] = ("room",)

    family: str = setting("default", "name of the family (recorded in every sample's meta.json)")
    builder: str = setting("room", "builder function that turns this config into scenes")
    description: str = setting("", "free text")
    camera: CameraConfig = section(CameraConfig, "camera placement and intrinsics")
    room: RoomConfig = section(RoomConfig, "room shell")
    panes: PanesConfig = section(PanesConfig, "glass panes, frames and mullions")
    lighting: LightingConfig = section(LightingConfig, "lights and exposure")
    materials: MaterialsConfig = section(MaterialsConfig, "surface materials and textures")
    furniture: FurnitureConfig = section(FurnitureConfig, "occluding furniture")
    exterior: ExteriorConfig = section(ExteriorConfig, "scenery behind outer glass")
    sensor: SensorConfig = section(SensorConfig, "camera effects on the RGB (labels untouched)")
    randomize: RandomizeConfig = section(RandomizeConfig, "ablation knobs: switch one randomisation off")
    mix: tuple[MixMember, ...] = ()

    def lowest_ceilings(self) -> list[tuple[str, Range, float]]:
        """(key, range, allowance) of each floor-to-ceiling height of the builder: the camera must
        fit below range.lo - allowance."""
        return [("room.height_m", self.room.height_m, 0.0)]


@dataclass(frozen=True)
class Family:
    """A builder a family file may name (`builder: <name>`): the FamilyConfig subclass its files
    parse into and the function that samples one Scene of such a config from a generator."""

    name: str
    config: type[FamilyConfig]
    build: Callable  # (config, np.random.Generator) -> synthglass.scene.types.Scene


def families() -> dict[str, Family]:
    """The registered families by builder name, in the order error messages list them."""
    # Imported here: the family modules import this one for their config sections.
    from synthglass.scene.builders import FAMILIES

    return FAMILIES


@functools.cache
def _any_family() -> type:
    """One dataclass with the fields of every family's config class: the keys a family file or a
    `--set` may name whatever its builder (a section the builder does not read is refused when
    the result is parsed, with the same message as in a file)."""
    subclasses = tuple(dict.fromkeys(f.config for f in families().values() if f.config is not FamilyConfig))
    return dataclass(frozen=True)(type("AnyFamilyConfig", subclasses, {})) if subclasses else FamilyConfig


_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
# Keys of the top level that are not sections.
_HEADER_KEYS = ("family", "builder", "description")


# ----------------------------------------------------------------------------- families


def config_from_dict(data, source: str = "<dict>", _stack: tuple[Path, ...] = ()) -> FamilyConfig:
    """A FamilyConfig from a parsed YAML mapping (e.g. a run's resolved config.yaml).

    `source` names the file in error messages and anchors the relative paths of a mix.
    Raises UserError.
    """
    return _checked(data, source, Path(source).parent, _stack)


def _checked(data, shown: str, folder: Path, stack: tuple[Path, ...]) -> FamilyConfig:
    """`_family_from_dict` with its ConfigError as a UserError naming `shown`."""
    try:
        return _family_from_dict(data, shown, folder, stack)
    except ConfigError as error:
        raise UserError(f"{shown}: {error.message}") from None


def _family_from_dict(data, source: str, folder: Path, stack: tuple[Path, ...]) -> FamilyConfig:
    """`folder` anchors the relative paths of a mix's members."""
    if not isinstance(data, dict):
        raise ConfigError("", f"expected a mapping at the top level, got {show(data)}")
    if "family" not in data:
        raise ConfigError("family", "missing key family (the family's name)")
    family = data["family"]
    if not isinstance(family, str) or not _NAME.match(family):
        raise ConfigError("family", f"family = {show(family)}: expected a name of letters, digits, _ . -")
    builder = data.get("builder", "room")
    if builder not in families() and builder != "mix":
        raise ConfigError("builder", f"builder = {show(builder)}: allowed {list(families()) + ['mix']}")
    if builder == "mix":
        extra = sorted(set(data) - set(_HEADER_KEYS) - {"mix"})
        if extra:
            raise ConfigError(extra[0], f"unknown key {extra[0]} in a mix family (allowed: family, "
                                         "builder, description, mix)")
        description = parse_value(str, data.get("description", ""), "description")
        members = _parse_mix(data.get("mix"), source, folder, stack)
        return FamilyConfig(family=family, builder="mix", description=description, mix=members)
    if "mix" in data:
        raise ConfigError(
            "mix", f"mix = {show(data['mix'])}: only a family with builder: mix has mix entries")
    sections = {key: value for key, value in data.items() if key not in ("family", "builder")}
    used = builder_sections(builder)
    for key in sections:
        if key in _section_names() and key not in used:
            raise ConfigError(key, f"section {key} is not read by builder {builder} (its sections: "
                                    f"{sorted(used)})")
    # Every family's keys count as known, so that an unknown key is named against all of them.
    known = [f.name for f in dataclasses.fields(_any_family())]
    config = parse_dataclass(families()[builder].config, sections, known=known)
    config = dataclasses.replace(config, family=family, builder=builder)
    _check_consistency(config)
    return config


def _parse_mix(entries, source: str, folder: Path, stack: tuple[Path, ...]) -> tuple[MixMember, ...]:
    if not isinstance(entries, list) or not entries:
        raise ConfigError("mix", f"mix = {show(entries)}: expected a list of {{file, weight}} entries")
    members = []
    for index, entry in enumerate(entries):
        key = f"mix[{index}]"
        if not isinstance(entry, dict):
            raise ConfigError(key, f"{key} = {show(entry)}: expected {{file, weight}}")
        unknown = sorted(set(entry) - {"file", "weight", "config"})
        if unknown:
            raise ConfigError(f"{key}.{unknown[0]}", f"unknown key {key}.{unknown[0]} (= "
                               f"{show(entry[unknown[0]])}); known keys: ['config', 'file', 'weight']")
        file = entry.get("file")
        if not isinstance(file, str) or not file:
            raise ConfigError(f"{key}.file", f"{key}.file = {show(file)}: expected a path to a family file")
        weight = number(f"{key}.weight", entry.get("weight", 1.0), integer=False)
        check_bounds(f"{key}.weight", weight, (weight,), 0.0, None)
        if "config" in entry:  # a resolved mix (a run's config.yaml) holds its members inline
            member = config_from_dict(entry["config"], f"{source} ({key}.config)", stack)
        else:
            member_path = folder / file
            if not member_path.is_file():
                raise ConfigError(f"{key}.file", f"{key}.file = {show(file)}: no such scene family file "
                                                  f"({member_path})")
            member = _load(member_path, stack)
        if member.builder == "mix":
            raise ConfigError(f"{key}.file", f"{key}.file = {show(file)}: a mix cannot contain a mix")
        members.append(MixMember(file=file, weight=weight, config=member))
    if sum(member.weight for member in members) <= 0:
        raise ConfigError("mix", "mix: at least one weight must be positive")
    return tuple(members)


def _check_consistency(config: FamilyConfig) -> None:
    """Checks that involve several fields (each message still names one key)."""
    camera = config.camera
    top = max(camera.height_handheld_m.hi, camera.height_robot_m.hi)
    for key, ceiling, allowance in config.lowest_ceilings():
        if ceiling.lo - allowance < top + 0.3:
            extra = f" plus {allowance} m of slab" if allowance else ""
            raise ConfigError(
                key, f"{key} = {show(ceiling.to_yaml())}: must exceed the highest camera height "
                f"({top} m) by 0.3 m{extra}"
            )


def _load(path: Path, stack: tuple[Path, ...], overrides=()) -> FamilyConfig:
    resolved = path.resolve()
    if path.is_file() and resolved in stack:
        raise UserError(f"{path}: mix includes itself")
    data = load_yaml(path, f"{path}: no such scene family file")
    stack = stack + (resolved,)
    return apply_overrides(data, _any_family(), overrides,
                           lambda data, shown: _checked(data, shown, path.parent, stack), str(path))


def load_family(path, overrides=()) -> FamilyConfig:
    """Load and validate a scene family file, then apply `--set KEY=VALUE` overrides (dotted keys,
    YAML values) in order. Raises UserError naming file (or override), key and value."""
    return _load(Path(path), (), overrides)


def family_with_changes(config: FamilyConfig, changes: dict, origin: str) -> FamilyConfig:
    """`config` with a nested mapping of changes (e.g. `{lighting: {mode: night}}`) applied as
    overrides: a mapping below a section changes that section's keys, any other value (a range, a
    choice map) replaces the field. Raises UserError naming `origin` and the key. A mix takes
    `family` and `description` itself, and each section's changes go to every member whose builder
    reads that section."""
    if config.builder == "mix":
        return _mix_with_changes(config, changes, origin)
    data = config_to_dict(config)
    for path, value in dotted_overrides(_any_family(), changes):
        apply_override(data, _any_family(), path, value, origin)
    return config_from_dict(data, origin)


def member_name(member: MixMember) -> str:
    """How a mix member is named in `mix_members`: its file's stem (`corridor` for corridor.yaml)."""
    return Path(member.file).stem


def mix_members(config: FamilyConfig, names, origin: str) -> FamilyConfig:
    """The mix `config` restricted to the members `names` (`member_name`), their weights kept (so
    each is drawn with weight / sum of the kept weights). Raises UserError naming `origin` when
    `config` is no mix or a name is none of its members."""
    names = list(names)
    if config.builder != "mix":
        raise UserError(f"{origin}: members = {names}: family {config.family} is no mix (builder: "
                        f"{config.builder}); name a mix family, e.g. mix")
    known = [member_name(m) for m in config.mix]
    unknown = [name for name in names if name not in known]
    if unknown or not names:
        raise UserError(f"{origin}: members = {names}: {unknown[0] if unknown else 'empty'}"
                        f"{' is no member of ' + config.family if unknown else ''}; its members: {known}")
    kept = tuple(m for m in config.mix if member_name(m) in names)
    return config_from_dict(config_to_dict(dataclasses.replace(config, mix=kept)), origin)


def _mix_with_changes(config: FamilyConfig, changes: dict, origin: str) -> FamilyConfig:
    own = {key: value for key, value in changes.items() if key in ("family", "description")}
    sections = {key: value for key, value in changes.items() if key not in own}
    for name in sections:
        if not any(name in builder_sections(member.config.builder) for member in config.mix):
            raise UserError(f"{origin}: no member of the mix {config.family} reads {name!r} "
                            f"(its members: {', '.join(m.file for m in config.mix)})")
    members = []
    for member in config.mix:
        read = {name: value for name, value in sections.items()
                if name in builder_sections(member.config.builder)}
        if read:
            member = dataclasses.replace(
                member, config=family_with_changes(member.config, read, f"{origin}, mix member {member.file}"))
        members.append(member)
    # Read back through the parser, so the changed mix is checked like a file (its name included).
    return config_from_dict(config_to_dict(dataclasses.replace(config, mix=tuple(members), **own)), origin)


# ----------------------------------------------------------------------------- writing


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
    data = to_plain(config)
    del data["mix"]
    for name in _section_names():  # a builder's file holds only the sections it reads
        if name in data and name not in builder_sections(config.builder):
            del data[name]
    return data


def write_derived_family(folder: Path, stem: str, data: dict) -> Path:
    """`folder/<stem>-<hash>.yaml` holding the resolved family `data` (`config_to_dict`), written
    once: the hash names its content, so every process deriving the same family reads one file."""
    from synthglass.identity import config_digest

    path = folder / f"{stem}-{config_digest(data, 8)}.yaml"
    if not path.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        atomic.write_text(path, yaml.safe_dump(data, sort_keys=False))
    return path


def documented_yaml(config: FamilyConfig, header: str = "") -> str:
    """The resolved family as a YAML file with every field's docstring as a comment above it
    (`header` becomes the leading comment lines). A mix is written plainly (members inline)."""
    data = config_to_dict(config)
    if config.builder == "mix":
        lines = [f"# {line}".rstrip() for line in header.splitlines()]
        return "\n".join(lines + [yaml.safe_dump(data, sort_keys=False)])
    return typed_config.documented_yaml(type(config), data, header)


def field_docs(builder: str | None = None) -> dict[str, str]:
    """{key path: docstring} of every field, for documentation and `--help` texts; with `builder`,
    of the header and the sections that builder reads only."""
    def skip(name: str) -> bool:
        return name == "mix" or (builder is not None and name in _section_names()
                                 and name not in builder_sections(builder))

    family = families().get(builder)
    return typed_config.field_docs(family.config if family else _any_family(), skip=skip)


# ----------------------------------------------------------------------------- sections and knobs

def _section_names() -> tuple[str, ...]:
    """Every section of every family's config (a field holding a section dataclass)."""
    return COMMON_SECTIONS + tuple(dict.fromkeys(
        name for family in families().values() for name in family.config.sections))


def builder_sections(builder: str) -> tuple[str, ...]:
    """The sections a builder reads (a family file of that builder may give only these)."""
    family = families().get(builder)
    return COMMON_SECTIONS + (family.config.sections if family else ())


# Randomisation knobs for ablations: the `randomize` switches, then the sensor effects.
KNOBS = tuple(f.name for f in dataclasses.fields(RandomizeConfig)) + ("sensor",)


def with_knob_off(config: FamilyConfig, knob: str) -> FamilyConfig:
    """`config` with one randomisation knob (a name in KNOBS) switched off; a mix gets it in every
    member. The result is an ordinary config: `config_to_dict` writes it as a derived family file
    (a mix inline, members under `config`), and `config_from_dict` reads that back equal.

    `sensor` sets `sensor.enabled: false`; every other knob sets `randomize.<knob>: false`.
    Raises UserError for an unknown knob.
    """
    if knob not in KNOBS:
        raise UserError(f"unknown randomisation knob {knob!r}: allowed {list(KNOBS)}")
    if config.builder == "mix":
        members = tuple(dataclasses.replace(m, config=with_knob_off(m.config, knob)) for m in config.mix)
        return dataclasses.replace(config, mix=members)
    if knob == "sensor":
        return dataclasses.replace(config, sensor=dataclasses.replace(config.sensor, enabled=False))
    return dataclasses.replace(config, randomize=dataclasses.replace(config.randomize, **{knob: False}))


def _middle(value: Range) -> Range:
    middle = 0.5 * (value.lo + value.hi)
    return Range(middle, middle)


def fixed_camera(camera: CameraConfig) -> CameraConfig:
    """The camera of `randomize.camera: false`: every pose and intrinsics range at its midpoint, the
    aim at the pane's centre (aim_extent 0) with no turn towards a second plane, the height band of
    the largest weight (the first on a tie). What still varies is which pane and side the camera
    faces."""
    best = max(weight for _, weight in camera.height_mode.weights)
    mode = next(name for name, weight in camera.height_mode.weights if weight == best)
    ranges = {f.name: _middle(getattr(camera, f.name)) for f in dataclasses.fields(camera)
              if isinstance(getattr(camera, f.name), Range)}
    ranges["aim_extent"] = Range(0.0, 0.0)
    # Square on at the aimed pane: no turning towards a second plane.
    return dataclasses.replace(camera, height_mode=Choice(((mode, 1.0),)), multi_plane_probability=0.0,
                               **ranges)
