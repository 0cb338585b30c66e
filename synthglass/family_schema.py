"""The schema of scene-family configurations: value types, sections, `FamilyConfig`, `Family`.

The sections every builder reads (COMMON_SECTIONS: camera, panes, lighting, materials, furniture,
exterior, randomize, sensor) and the room family's layout section are declared here; another
family declares its layout section and its FamilyConfig subclass in its own module of
`synthglass.scene`, which imports this one. Every field is a `typed_config.setting`: a docstring,
its allowed bounds or options, and a default, so a family file lists only what differs. In YAML,
a random quantity is a `[lo, hi]` list (a scalar means fixed), a categorical choice is an
`{option: weight}` map (a single option name means that option always), a set of colours picked
uniformly is a list of `[r, g, b]` (`Colors`), probabilities are numbers in [0, 1].

Ablations: `with_knob_off(config, knob)` for a knob in KNOBS switches one randomisation off (in
every member of a mix); `fixed_camera` is the camera with its randomisation off.

Reading, writing and documenting family files needs every registered family, so it sits above
the families, in `synthglass.family_config`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np

from synthglass.errors import UserError
from synthglass.typed_config import ConfigError, check_bounds, number, section, setting, show

__all__ = [
    "COMMON_SECTIONS", "CameraConfig", "Choice", "Colors", "ExteriorConfig", "Family", "FamilyConfig",
    "FurnitureConfig", "IntRange", "KNOBS", "LightingConfig", "MaterialsConfig", "MixMember", "PanesConfig",
    "REAL_ASPECT", "REAL_FOV_X_DEG", "RandomizeConfig", "Range", "RoomConfig", "SensorConfig", "fixed_camera", "probability",
    "weighted_index", "with_knob_off",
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

    def sample(self, rng: np.random.Generator, size: int | None = None):
        """One number (or an array of `size`), drawn as `rng.uniform(lo, hi[, size])`; nothing is
        drawn when the range is fixed."""
        if size is not None:
            return np.full(size, self.lo) if self.lo == self.hi else rng.uniform(self.lo, self.hi, size)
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


@dataclass(frozen=True)
class Colors:
    """Linear RGB colours, one picked uniformly per scene."""

    values: tuple[tuple[float, float, float], ...]

    def sample(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """One colour, drawn as `rng.choice(values)` draws (one `rng.integers`); nothing is drawn
        when there is one."""
        return self.values[0] if len(self.values) == 1 else self.values[int(rng.integers(len(self.values)))]

    def to_yaml(self) -> list:
        return [list(color) for color in self.values]

    @classmethod
    def from_config(cls, key: str, value, metadata) -> "Colors":
        """A list of `[r, g, b]` colours (or one colour), each channel in [0, 1]."""
        if isinstance(value, (list, tuple)) and len(value) == 3 and not any(
                isinstance(item, (list, tuple)) for item in value):
            value = [value]
        if not isinstance(value, (list, tuple)) or not value or not all(
                isinstance(color, (list, tuple)) and len(color) == 3 for color in value):
            raise ConfigError(key, f"{key} = {show(value)}: expected a list of [r, g, b] colours")
        colors = tuple(tuple(number(key, channel, integer=False) for channel in color) for color in value)
        check_bounds(key, value, [channel for color in colors for channel in color], 0.0, 1.0)
        return cls(colors)


def probability(default: float, doc: str, **marks):
    return setting(default, doc + " (probability in [0, 1])", 0.0, 1.0, **marks)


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
    overhead_offset_heading_deg: Range = setting(
        Range(-180.0, 180.0), "under ceiling-like glass: the heading (from +z towards +x) in which the "
        "camera stands off from below the aim point, by the oblique angle", -360.0, 360.0, added_later=True)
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
    window_transom_height_fraction: Range = setting(
        Range(0.55, 0.75), "height of a transom's middle above the band's glass bottom, as a fraction of "
        "the glass height", 0.1, 0.9, added_later=True)
    door_leaves: IntRange = setting(IntRange(1, 2), "leaves of a glass door", 1, 2)
    door_width_m: Range = setting(Range(0.8, 1.1), "width of one door leaf", 0.3, 5.0)
    door_height_m: Range = setting(
        Range(2.0, 2.4), "height of a door leaf (clipped below the ceiling)", 1.0, 10.0)
    door_kick_rail_m: Range = setting(
        Range(0.05, 0.25), "height of the solid rail at the foot of a glass door leaf", 0.01, 0.9,
        added_later=True)
    partition_panes: IntRange = setting(IntRange(2, 6), "panes side by side in a partition", 1, 50)
    partition_pane_width_m: Range = setting(Range(0.8, 1.6), "width of one partition pane", 0.2, 20.0)
    partition_position: Range = setting(
        Range(0.35, 0.65), "where a partition across the room stands, as a fraction of the room's "
        "extent across it", 0.05, 0.95, added_later=True)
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
    tint_hue: Range = setting(
        Range(0.0, 1.0), "where the tint lies within its tint_color: float_glass from green (0) to "
        "blue-grey (1), grey from bluish (0) to neutral (1); bronze ignores it", 0.0, 1.0, added_later=True)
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
    patch_plate_size_m: Range = setting(
        Range(0.05, 0.09), "side of the square plates that clamp patch-held glass at its corners",
        0.01, 0.5, added_later=True)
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
        0.0, "a pane carries stickers: opaque decals just off one face (not glass)")
    sticker_count: IntRange = setting(IntRange(1, 4), "stickers on a pane that has them", 1, 50)
    sticker_size_m: Range = setting(Range(0.05, 0.35), "width of a sticker", 0.01, 2.0)
    sticker_aspect: Range = setting(
        Range(0.4, 1.5), "height / width of a sticker", 0.05, 20.0, added_later=True)
    sticker_offset_m: Range = setting(
        Range(0.001, 0.003), "gap between a pane's stickers and its face", 0.0005, 0.05, added_later=True)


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
    day_zenith_brightness: Range = setting(
        Range(0.5, 1.0), "brightness of the day sky's blue zenith (its white horizon: 1)", 0.0, 4.0,
        added_later=True)
    cloud_cover: Range = setting(
        Range(0.0, 1.0), "how much of the day sky's cloud pattern shows as cloud (0: none)", 0.0, 1.0,
        added_later=True)
    sun_turn_rad: Range = setting(
        Range(-0.9, 0.9), "turn of the sun's azimuth away from straight in through the element it "
        "shines through, in radians", -math.pi / 2, math.pi / 2, added_later=True)
    sun_color_temperature_k: Range = setting(
        Range(4500.0, 6000.0), "colour temperature of the sun", 1500.0, 12000.0, added_later=True)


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
    wall_shade: Range = setting(
        Range(0.9, 1.0), "brightness of the wall colour as a fraction of wall_albedo", 0.0, 1.5,
        added_later=True)
    wall_chroma: float = setting(
        0.08, "how far each channel of the wall colour departs from its brightness (a fraction, "
        "drawn per channel in [-chroma, chroma]; the same for the other *_chroma)", 0.0, 1.0,
        added_later=True)
    frame_paint_brightness: Range = setting(
        Range(0.08, 0.6), "brightness of painted frames (frames: colour)", 0.0, 1.0, added_later=True)
    frame_paint_chroma: float = setting(0.8, "chroma of painted frames", 0.0, 1.0, added_later=True)
    fabric_brightness: Range = setting(
        Range(0.05, 0.6), "brightness of the fabric colours (seats, clothes, awnings)", 0.0, 1.0,
        added_later=True)
    fabric_chroma: float = setting(0.6, "chroma of the fabric colours", 0.0, 1.0, added_later=True)
    plastic_brightness: Range = setting(
        Range(0.1, 0.8), "brightness of the plastic colours (furniture, bins, plant pots)", 0.0, 1.0,
        added_later=True)
    plastic_chroma: float = setting(0.4, "chroma of the plastic colours", 0.0, 1.0, added_later=True)
    decal_brightness: Range = setting(
        Range(0.02, 0.9), "brightness of the sticker colours", 0.0, 1.0, added_later=True)
    decal_chroma: float = setting(0.7, "chroma of the sticker colours", 0.0, 1.0, added_later=True)
    wood_jitter: float = setting(
        0.3, "how far each channel of a wood texture's colour departs from its brown (a fraction, "
        "drawn per channel; the same for the other *_jitter)", 0.0, 1.0, added_later=True)
    tile_colors: Colors = setting(
        Colors(((0.75, 0.75, 0.75), (0.5, 0.5, 0.5), (0.3, 0.3, 0.3))),
        "colours of floor tiles and paving, one picked per texture", added_later=True)
    tile_jitter: float = setting(0.15, "colour jitter of tiles and paving", 0.0, 1.0, added_later=True)
    brick_jitter: float = setting(0.25, "colour jitter of bricks", 0.0, 1.0, added_later=True)
    carpet_colors: Colors = setting(
        Colors(((0.12, 0.14, 0.2), (0.25, 0.22, 0.2), (0.2, 0.08, 0.07))),
        "colours of carpet, one picked per texture", added_later=True)
    carpet_jitter: float = setting(0.3, "colour jitter of carpet", 0.0, 1.0, added_later=True)
    concrete_grey: Range = setting(Range(0.25, 0.5), "brightness of concrete", 0.0, 1.0, added_later=True)
    facade_colors: Colors = setting(
        Colors(((0.55, 0.52, 0.47), (0.3, 0.3, 0.32), (0.45, 0.3, 0.22))),
        "wall colours of the facades of buildings outside, one picked per texture", added_later=True)
    facade_jitter: float = setting(0.2, "colour jitter of a facade's wall", 0.0, 1.0, added_later=True)
    facade_window_jitter: float = setting(
        0.3, "colour jitter of a facade's windows", 0.0, 1.0, added_later=True)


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
    near_glass_gap_m: Range = setting(
        Range(0.2, 1.0), "distance from the glass to an item in front of it, beyond the item's larger half "
        "extent", 0.0, 20.0, added_later=True)
    near_glass_yaw_deg: Range = setting(
        Range(-180.0, 180.0), "heading of an item in front of glass", -180.0, 180.0, added_later=True)
    wall_probability: float = probability(
        0.3, "an item not in front of glass stands with its back to an edge of its floor, facing in, "
        "else anywhere on it (shelves and cabinets always stand at an edge)", added_later=True)
    free_headings_deg: tuple[float, ...] = setting(
        (0.0, 90.0, 180.0, 270.0), "headings an item standing anywhere on its floor is turned to, one "
        "drawn uniformly (0: square to the x and z walls)", added_later=True)
    free_yaw_jitter_rad: Range = setting(
        Range(-0.2, 0.2), "turn in radians added to such an item's heading", -math.pi, math.pi,
        added_later=True)
    table_width_m: Range = setting(Range(0.8, 2.0), "width of a table", 0.2, 10.0, added_later=True)
    table_depth_m: Range = setting(Range(0.6, 1.0), "depth of a table", 0.2, 10.0, added_later=True)
    table_height_m: Range = setting(Range(0.72, 0.76), "height of a table's top", 0.1, 3.0, added_later=True)
    table_wood_probability: float = probability(0.6, "a table's top is wood, else plastic", added_later=True)
    chair_width_m: Range = setting(Range(0.42, 0.5), "width and depth of a chair's seat", 0.1, 2.0,
                                   added_later=True)
    chair_seat_height_m: Range = setting(Range(0.43, 0.47), "height of a chair's seat", 0.1, 2.0,
                                         added_later=True)
    chair_back_height_m: Range = setting(Range(0.35, 0.5), "height of a chair's back above its seat",
                                         0.01, 2.0, added_later=True)
    shelf_width_m: Range = setting(Range(0.8, 1.6), "width of a bookcase", 0.1, 10.0, added_later=True)
    shelf_depth_m: Range = setting(Range(0.3, 0.45), "depth of a bookcase", 0.1, 5.0, added_later=True)
    shelf_height_m: Range = setting(
        Range(1.2, 2.2), "height of a bookcase (clipped to 0.3 m below the lowest ceiling)", 0.3, 20.0,
        added_later=True)
    shelf_wood_probability: float = probability(0.5, "a bookcase is wood, else plastic", added_later=True)
    shelf_books_per_board: IntRange = setting(
        IntRange(0, 8), "books tried on one board of a bookcase (fewer when the board is full)", 0, 200,
        added_later=True)
    shelf_first_book_inset_m: Range = setting(
        Range(0.0, 0.1), "gap between a bookcase's side and the first book on a board", 0.0, 5.0,
        added_later=True)
    shelf_book_gap_m: Range = setting(Range(0.0, 0.02), "gap between neighbouring books", 0.0, 1.0,
                                      added_later=True)
    book_width_m: Range = setting(Range(0.02, 0.06), "thickness of a book along its board", 0.005, 1.0,
                                  added_later=True)
    book_height_m: Range = setting(
        Range(0.15, 0.3), "height of a book (a book taller than its compartment ends the board)",
        0.01, 2.0, added_later=True)
    book_depth_m: Range = setting(
        Range(0.12, 0.25), "depth of a book (clipped to the bookcase's depth less 4 cm)", 0.01, 2.0,
        added_later=True)
    cabinet_width_m: Range = setting(Range(0.5, 1.2), "width of a cabinet", 0.1, 10.0, added_later=True)
    cabinet_depth_m: Range = setting(Range(0.4, 0.6), "depth of a cabinet", 0.1, 10.0, added_later=True)
    cabinet_height_m: Range = setting(
        Range(0.7, 1.9), "height of a cabinet (clipped to 0.3 m below the lowest ceiling)", 0.1, 20.0,
        added_later=True)
    cabinet_plastic_probability: float = probability(0.6, "a cabinet is plastic, else wood", added_later=True)
    person_height_m: Range = setting(Range(1.55, 1.9), "height of a person", 0.3, 3.0, added_later=True)
    person_half_width_m: Range = setting(Range(0.2, 0.25), "half a person's width across the shoulders",
                                         0.07, 1.0, added_later=True)
    person_half_depth_m: Range = setting(Range(0.1, 0.14), "half a person's depth, chest to back",
                                         0.04, 1.0, added_later=True)
    person_skin_brightness: Range = setting(
        Range(0.25, 1.0), "brightness of a person's skin tone, as a fraction of the lightest", 0.0, 1.0,
        added_later=True)
    plant_pot_width_m: Range = setting(Range(0.25, 0.45), "width of a plant's square pot", 0.05, 5.0,
                                       added_later=True)
    plant_pot_height_m: Range = setting(Range(0.25, 0.45), "height of a plant's pot", 0.05, 5.0,
                                        added_later=True)
    plant_crown_width_ratio: Range = setting(
        Range(1.2, 1.8), "width of a plant's crown as a multiple of its pot's", 0.1, 20.0, added_later=True)
    plant_crown_height_m: Range = setting(
        Range(0.4, 1.2), "height of a plant's crown (clipped so that the plant ends 0.3 m below the lowest "
        "ceiling)", 0.05, 20.0, added_later=True)
    bench_width_m: Range = setting(Range(1.2, 2.0), "width of a bench", 0.3, 20.0, added_later=True)
    bench_depth_m: Range = setting(Range(0.4, 0.6), "depth of a bench's seat", 0.1, 5.0, added_later=True)
    bench_seat_height_m: Range = setting(Range(0.42, 0.48), "height of a bench's seat", 0.1, 2.0,
                                         added_later=True)
    bin_width_m: Range = setting(Range(0.35, 0.6), "side of a bin's square footprint", 0.05, 5.0,
                                 added_later=True)
    bin_height_m: Range = setting(Range(0.8, 1.1), "height of a bin", 0.05, 5.0, added_later=True)
    car_width_m: Range = setting(Range(1.7, 1.9), "width of a car", 0.5, 5.0, added_later=True)
    car_length_m: Range = setting(Range(3.8, 4.8), "length of a car", 2.1, 30.0, added_later=True)
    car_body_height_m: Range = setting(
        Range(0.8, 1.0), "height of the top of a car's body (its cabin sits on it)", 0.35, 5.0,
        added_later=True)
    car_paint_color: Range = setting(Range(0.02, 0.7), "each channel of a car's paint colour (linear RGB)",
                                     0.0, 1.0, added_later=True)
    crate_width_m: Range = setting(Range(0.35, 0.6), "width of a crate", 0.05, 5.0, added_later=True)
    crate_depth_m: Range = setting(Range(0.25, 0.5), "depth of a crate", 0.05, 5.0, added_later=True)
    crate_height_m: Range = setting(Range(1.4, 1.95), "height of a crate", 0.05, 5.0, added_later=True)

    def __post_init__(self):
        if not self.free_headings_deg:
            raise ValueError("free_headings_deg = []: give at least one heading")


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
    building_width_m: Range = setting(
        Range(8.0, 30.0), "width of a building's face towards the site", 1.0, 1000.0, added_later=True)
    building_depth_m: Range = setting(
        Range(8.0, 20.0), "depth of a building away from the site", 1.0, 1000.0, added_later=True)
    building_turn_rad: Range = setting(
        Range(-0.3, 0.3), "turn of a building away from facing the site, in radians", -math.pi, math.pi,
        added_later=True)
    tree_trunk_width_m: Range = setting(
        Range(0.2, 0.5), "side of a tree's square trunk", 0.02, 5.0, added_later=True)
    tree_trunk_fraction: Range = setting(
        Range(0.35, 0.55), "height of a tree's trunk as a fraction of the tree's height", 0.05, 0.95,
        added_later=True)
    tree_crown_width_fraction: Range = setting(
        Range(0.5, 0.9), "width of a tree's crown as a fraction of the crown's height", 0.05, 5.0,
        added_later=True)
    street_lamp_spacing_m: Range = setting(
        Range(12.0, 20.0), "distance between lamp posts along a street (builders with a street: "
        "shopfront; the same for the other street_* and opposite_*)", 2.0, 1000.0, added_later=True)
    street_lamp_height_m: Range = setting(Range(4.5, 6.5), "height of a lamp post", 1.0, 50.0,
                                          added_later=True)
    street_tree_height_m: Range = setting(
        Range(4.0, 8.0), "height of a tree along the kerb (how many: trees)", 1.0, 100.0, added_later=True)
    opposite_building_width_m: Range = setting(
        Range(6.0, 15.0), "width of a building across the street", 1.0, 1000.0, added_later=True)
    opposite_building_height_m: Range = setting(
        Range(8.0, 25.0), "height of a building across the street", 1.0, 1000.0, added_later=True)
    opposite_building_depth_m: Range = setting(
        Range(8.0, 14.0), "depth of a building across the street", 1.0, 1000.0, added_later=True)


@dataclass(frozen=True)
class RandomizeConfig:
    """Ablation knobs: each `false` replaces one kind of randomisation by a fixed, neutral choice,
    drawn from its own random stream, so that the rest of every scene stays the same."""

    materials: bool = setting(
        True, "random materials and procedural textures (false: plain grey diffuse surfaces by role, "
        "materials.NEUTRAL_GREYS)")
    lighting: bool = setting(
        True, "random lighting and exposure (false: day, a clear sky of radiance 1, the sun of 5500 K at "
        "45 deg elevation from a fixed azimuth, lamps of 4000 K on in every lamp area (each upper-storey "
        "room of a shopfront has one), exposure metered without jitter)")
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

# Randomisation knobs for ablations: the `randomize` switches, then the sensor effects.
KNOBS = tuple(f.name for f in dataclasses.fields(RandomizeConfig)) + ("sensor",)


def with_knob_off(config: FamilyConfig, knob: str) -> FamilyConfig:
    """`config` with one randomisation knob (a name in KNOBS) switched off; a mix gets it in every
    member. The result is an ordinary config: `family_config.config_to_dict` writes it as a derived
    family file (a mix inline, members under `config`), and `config_from_dict` reads that back equal.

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
    aim at the pane's centre (aim_extent 0) with no turn towards a second plane and no view along
    the glass, the height band of the largest weight (the first on a tie). What still varies is
    which pane and side the camera faces and which floor it stands on."""
    best = max(weight for _, weight in camera.height_mode.weights)
    mode = next(name for name, weight in camera.height_mode.weights if weight == best)
    ranges = {f.name: _middle(getattr(camera, f.name)) for f in dataclasses.fields(camera)
              if isinstance(getattr(camera, f.name), Range)}
    ranges["aim_extent"] = Range(0.0, 0.0)
    # Square on at the aimed pane: no turning towards a second plane.
    return dataclasses.replace(camera, height_mode=Choice(((mode, 1.0),)), multi_plane_probability=0.0,
                               along_glass_probability=0.0, **ranges)
