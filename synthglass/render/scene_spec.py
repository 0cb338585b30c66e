"""A Scene as Mitsuba will see it: triangle meshes, BSDF and emitter plugin descriptions, sensor.

This is the one translation from `synthglass.scene` to Mitsuba's vocabulary. Two back ends read
it: `render/mitsuba.py` turns it into live objects for `mi.load_dict`, `render/scene_xml.py`
writes it as `scene.xml` with PLY meshes. Both therefore load exactly the same triangles, UVs,
BSDFs and seeds. No mitsuba import here: plugin descriptions are plain dicts whose values are
Python scalars, strings, nested plugin dicts, or the small value types below.

Geometry: every Rect is a 2-triangle mesh (4 vertices), every Box a 12-triangle mesh (24
vertices, 4 per face, so face normals stay flat and each face has its own UVs). Triangles wind
counter-clockwise seen from the rect's front, so Mitsuba's face normal is `Rect.normal` (area
lights emit that way; slabs' normals point out of the glass).

Materials (roughness is the GGX alpha throughout):
- Pane, thickness 0: `thindielectric` (clear) or `principledthin` with spec_trans 1 (rough);
  tint = specular transmittance. Slab: a closed box, each of its two interfaces transmitting
  sqrt(tint), so that light through the slab gets tint. Rough slabs are `roughdielectric`; a smooth
  slab's faces are `thindielectric` sheets (see `face_ior`): a `dielectric` box passes no
  next-event estimation, so lamps lit the floor behind it only through paths that happened to hit
  a lamp after two refractions, which at 16-64 spp are fireflies. What the sheets lose is the
  refraction offset (about a pixel for 10-20 mm glass at 630x504).
- Material "diffuse" -> `diffuse`, "plastic" -> `principled` (metallic 0, specular 0.5, i.e. a
  dielectric coat of IOR 1.5; its perceptual roughness is sqrt(alpha)), "metal" ->
  `roughconductor` (`conductor` at 0), all inside `twosided` (walls are seen from both sides).
  A texture replaces base_color and tiles in metres through the mesh UVs: one tile is
  `texture_size_m` wide and texture_size_m * h / w tall, its top-left pixel at the rect's
  (-axis_u, +axis_v) corner, columns along axis_u, rows along -axis_v.

Lights: standalone emitters come in a fixed order (the pad, the environment, suns, points), then
the area lights as meshes, then the pad light; a plain sky is an environment map of one colour.
Every spec also holds `bounds` (two zero-area triangles fixing the bounding box) and the two dark
pads (see PAD_WEIGHT): with them, render/template.py can render every scene of a family with one
compiled kernel and still give each sample the pixels of its own plain load (and of scene.xml).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from synthglass.render import MIN_MAX_DEPTH, ROULETTE_DEPTH, VOLPATH_RR_DEPTH
from synthglass.scene.lighting import SKY_SHAPE
from synthglass.scene.types import (
    AreaLight, Box, Camera, GlassMaterial, Material, PointLight, Rect, Scene, SkyLight, SunLight,
)

INTEGRATOR = "volpath"
IMAGE_METHOD = 4
"""Version of how the pixels are made, recorded beside LABEL_RULE: 1 = slabs as `dielectric`
boxes, denoiser guides from the first hit; 2 = slabs as boxes of `thindielectric` faces, guides
that follow specular chains, denoiser input clipped at white (BENCHMARKS.md, "Clean images by
default"); 3 = area lights of one radiance in one emitting mesh (same light, other noise);
4 = Russian roulette from depth 3 (`render.ROULETTE_DEPTH`), not volpath's 5 (the same image in
expectation, other noise)."""
# Two dark lights in every scene, first and last in Mitsuba's emitter list, with a tiny sampling
# weight: Mitsuba compiles the first and last light of nonzero weight into its code, and these
# keep both ends fixed, so that the zero-weight lights of render/template.py's empty slots change
# neither the code nor any sample. (They take 2e-6 of the light samples and add nothing.)
PAD_WEIGHT = 1e-6
PAD_EMITTER = "pad"
PAD_LIGHT = "pad_light"
# Every scene's bounding box includes the cube [-BOUNDS_M, BOUNDS_M]^3 (two zero-area triangles
# at its corners, never hit): a sun's shadow rays start on the box's bounding sphere, and a box
# that does not change from scene to scene keeps both that sphere and the compiled code fixed.
BOUNDS_M = 2000.0
# A 1 mm square just inside the bounds' far corner, facing away from everything: where the last
# pad light and every empty area-light slot sit (an area light needs a surface; none can be seen).
HIDDEN_LIGHT_VERTICES = np.array(
    [[0.0, 0.0, 0.0], [0.0, 0.001, 0.0], [0.001, 0.001, 0.0], [0.001, 0.0, 0.0]], dtype=np.float32
) + np.float32(BOUNDS_M - 1.0)
# Faces of a Rect's 4 corners (Rect.corners() order) as 2 counter-clockwise triangles.
_QUAD_FACES = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)


@dataclass(frozen=True)
class RGB:
    """A linear RGB colour property."""

    value: tuple[float, float, float]


@dataclass(frozen=True)
class Vector:
    """A 3D direction property (e.g. a directional emitter's `direction`)."""

    value: tuple[float, float, float]


@dataclass(frozen=True)
class Point:
    """A 3D position property (e.g. a point emitter's `position`)."""

    value: tuple[float, float, float]


@dataclass(frozen=True)
class Matrix:
    """A 4x4 transform property (e.g. `to_world`), row-major float64 values.

    A matrix rather than Mitsuba's look_at: the XML parser evaluates look_at in double precision,
    load_dict's ScalarTransform4f.look_at in single, and the last bit of the camera then differs.
    """

    rows: tuple[tuple[float, float, float, float], ...]


@dataclass(frozen=True)
class TextureRef:
    """An image of `SceneSpec.images` by key, used as a `bitmap` texture or an `envmap`."""

    key: str


@dataclass(eq=False)
class MeshSpec:
    """One shape. vertices (V, 3) float32 world metres, faces (F, 3) uint32, uvs (V, 2) float32 or
    None, bsdf: key into SceneSpec.bsdfs, emitter: an `area` plugin dict or None."""

    id: str
    vertices: np.ndarray
    faces: np.ndarray
    uvs: np.ndarray | None
    bsdf: str
    emitter: dict | None = None


@dataclass(eq=False)
class SceneSpec:
    """Everything Mitsuba loads for one image; plugin dicts in `mi.load_dict` form (see module doc).

    bsdfs: id -> plugin dict (shared by the meshes naming it); images: key -> (h, w, 3) float32
    linear RGB (the very arrays of the Scene, not copies); emitters: id -> plugin dict of the
    lights that are not shapes; sensor and integrator: plugin dicts.
    """

    meshes: list[MeshSpec]
    bsdfs: dict[str, dict]
    images: dict[str, np.ndarray]
    emitters: dict[str, dict]
    sensor: dict
    integrator: dict


_PAD = {"type": "point", "position": Point((0.0, 0.0, 0.0)), "intensity": RGB((0.0, 0.0, 0.0)),
        "sampling_weight": PAD_WEIGHT}
# The black surface of area lights and of the bounds (never seen lit).
_UNLIT = {"type": "diffuse", "reflectance": RGB((0.0, 0.0, 0.0))}
_PAD_LIGHT = {"type": "area", "radiance": RGB((0.0, 0.0, 0.0)), "sampling_weight": PAD_WEIGHT}


def face_ior(ior: float) -> float:
    """The IOR of a smooth slab's face: a thin sheet reflecting at normal incidence what one
    interface of `ior` reflects (a sheet of single-interface reflectance r reflects 2r / (1 + r))."""
    single = ((float(ior) - 1.0) / (float(ior) + 1.0)) ** 2
    root = float(np.sqrt(single / (2.0 - single)))
    return (1.0 + root) / (1.0 - root)


def _rgb(color) -> RGB:
    return RGB(tuple(float(c) for c in color))


def _vec(values) -> tuple[float, float, float]:
    return tuple(float(v) for v in np.asarray(values, dtype=np.float64))


def safe_name(name: str) -> str:
    """A name usable in a shape id and a file name: letters, digits, '_' and '-' only."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", str(name)).strip("-") or "unnamed"


def _rect_uvs(rect: Rect, tile_width: float, tile_height: float) -> np.ndarray:
    """(4, 2) UVs of Rect.corners(): metres from the (-u, +v) corner, divided by the tile size."""
    width, height = rect.size
    across = np.array([0.0, width, width, 0.0]) / tile_width
    down = np.array([height, height, 0.0, 0.0]) / tile_height
    return np.stack([across, down], axis=1)


def _mesh(rects: list[Rect], tile: tuple[float, float] | None):
    """Vertices, faces and UVs (None without a tile size) of rects, 4 vertices each."""
    vertices = np.concatenate([r.corners() for r in rects]).astype(np.float32)
    faces = np.concatenate([_QUAD_FACES + 4 * i for i in range(len(rects))]).astype(np.uint32)
    uvs = None
    if tile is not None:
        uvs = np.concatenate([_rect_uvs(r, *tile) for r in rects]).astype(np.float32)
    return vertices, faces, uvs


def _faces_of(shape: Rect | Box) -> list[Rect]:
    if isinstance(shape, Rect):
        return [shape]
    if isinstance(shape, Box):
        return shape.faces()
    raise TypeError(f"cannot render a {type(shape).__name__}: only Rect and Box")


def glass_bsdf(glass: GlassMaterial, slab: bool) -> dict:
    """Plugin dict of a pane's glass (see module doc)."""
    tint = np.clip(np.asarray(glass.tint, dtype=np.float64), 0.0, 1.0)
    ior = float(glass.ior)
    rough = float(glass.roughness) > 0.0
    if slab and rough:
        return {"type": "roughdielectric", "int_ior": ior, "ext_ior": 1.0,
                "specular_transmittance": _rgb(np.sqrt(tint)), "distribution": "ggx",
                "alpha": float(glass.roughness)}
    if slab:
        return {"type": "thindielectric", "int_ior": face_ior(ior), "ext_ior": 1.0,
                "specular_transmittance": _rgb(np.sqrt(tint))}
    if not rough:
        return {"type": "thindielectric", "int_ior": ior, "ext_ior": 1.0,
                "specular_transmittance": _rgb(tint)}
    # principledthin's roughness is perceptual: alpha = roughness^2.
    return {"type": "principledthin", "base_color": _rgb(tint), "spec_trans": 1.0, "eta": ior,
            "roughness": float(np.sqrt(glass.roughness))}


def opaque_bsdf(material: Material, texture: TextureRef | None) -> dict:
    """Plugin dict of an opaque material, wrapped in `twosided`; texture replaces base_color."""
    color = texture_plugin(texture) if texture is not None else _rgb(material.base_color)
    alpha = float(material.roughness)
    if material.kind == "diffuse":
        inner = {"type": "diffuse", "reflectance": color}
    elif material.kind == "plastic":
        # Not `roughplastic`: its constructor integrates a Fresnel table (about 40 ms per
        # material, a quarter second per room); principled's dielectric coat costs nothing to load.
        inner = {"type": "principled", "base_color": color, "roughness": float(np.sqrt(alpha)),
                 "metallic": 0.0, "specular": 0.5}
    elif material.kind == "metal":
        # material "none": a perfect mirror, tinted by specular_reflectance.
        if alpha > 0:
            inner = {"type": "roughconductor", "distribution": "ggx", "alpha": alpha}
        else:
            inner = {"type": "conductor"}
        inner.update(material="none", specular_reflectance=color)
    else:
        raise ValueError(
            f"material {material.name!r} has unknown kind {material.kind!r} (diffuse, plastic, metal)"
        )
    return {"type": "twosided", "material": inner}


def texture_plugin(texture: TextureRef) -> dict:
    """A linear, repeating, bilinear `bitmap` texture of an image in SceneSpec.images."""
    return {"type": "bitmap", "bitmap": texture, "raw": True, "filter_type": "bilinear",
            "wrap_mode": "repeat"}


class _Registry:
    """Collects BSDFs and images, giving equal descriptions one id so that shapes share them."""

    def __init__(self) -> None:
        self.bsdfs: dict[str, dict] = {}
        self.images: dict[str, np.ndarray] = {}
        self._bsdf_ids: dict[str, str] = {}
        self._image_ids: dict[int, str] = {}
        self._sources: list = []

    def image(self, array: np.ndarray) -> TextureRef:
        # By identity: builders that reuse one texture array get one Mitsuba bitmap.
        identity = id(array)  # stays valid: self._sources keeps the object alive
        key = self._image_ids.get(identity)
        if key is None:
            image = np.asarray(array)
            if image.ndim != 3 or image.shape[2] != 3:
                raise ValueError(f"textures and sky images must be (h, w, 3), got {image.shape}")
            key = f"image_{len(self.images)}"
            self._image_ids[identity] = key
            self._sources.append(array)
            self.images[key] = image
        return TextureRef(key)

    def bsdf(self, description: dict, prefix: str) -> str:
        signature = repr(description)
        key = self._bsdf_ids.get(signature)
        if key is None:
            key = f"{prefix}_{len(self.bsdfs)}"
            self._bsdf_ids[signature] = key
            self.bsdfs[key] = description
        return key


def _tile_size(material: Material) -> tuple[float, float]:
    height, width = np.asarray(material.texture).shape[:2]
    size = float(material.texture_size_m)
    if not size > 0:
        raise ValueError(f"material {material.name!r}: texture_size_m must be > 0, got {size}")
    return size, size * height / width


def _area_light_meshes(lights: dict, unlit: str) -> list[MeshSpec]:
    """One emitting mesh per radiance: {radiance: [(light index, rect)]} in first-seen order.

    Why one mesh rather than one per light: every emitter (and its mesh and BSDF) is a separate
    instance that Dr.Jit traces and dispatches over in every light-sampling call, and a room of
    lamps held a hundred or more (BENCHMARKS.md, "Where a sample's time goes"). A merged mesh is
    picked with the sampling weight of the lights it holds, then a point on it by area: for lights
    of one size this is the same distribution as picking one of them, then a point on it.
    The mesh is named after its first light.
    """
    meshes = []
    for radiance, members in lights.items():
        vertices, faces, uvs = _mesh([rect for _, rect in members], None)
        emitter = {"type": "area", "radiance": radiance}
        if len(members) > 1:
            emitter["sampling_weight"] = float(len(members))
        meshes.append(MeshSpec(f"light_{members[0][0]}", vertices, faces, uvs, unlit, emitter))
    return meshes


def sensor_to_world(camera: Camera) -> np.ndarray:
    """4x4 to_world of Mitsuba's perspective sensor (columns left, up, forward, origin), taken from
    the camera's OpenCV world_to_camera (rows -left, -up, forward; CONVENTIONS), so that the
    renderer and the labels share one frame."""
    rotation = camera.world_to_camera()[:3, :3]
    to_world = np.eye(4)
    to_world[:3, 0] = -rotation[0]
    to_world[:3, 1] = -rotation[1]
    to_world[:3, 2] = rotation[2]
    to_world[:3, 3] = camera.origin
    return to_world


def scene_spec(scene: Scene, width: int, height: int, spp: int, max_depth: int, seed: int,
               rr_depth: int = ROULETTE_DEPTH) -> SceneSpec:
    """The SceneSpec of `scene` rendered at width x height, spp samples, path depth max_depth,
    Russian roulette from depth `rr_depth`.

    seed: the sampler's seed (reduced modulo 2**32); Mitsuba is then run with its own seed 0, so
    the exported scene.xml, rendered plainly, repeats the same samples.
    """
    if width < 1 or height < 1 or spp < 1:
        raise ValueError(f"need width, height, spp >= 1, got {width}x{height} at {spp} spp")
    if max_depth < MIN_MAX_DEPTH:
        raise ValueError(f"max_depth must be at least {MIN_MAX_DEPTH} (light must pass glass), "
                         f"got {max_depth}")
    if rr_depth < 1:
        raise ValueError(f"rr_depth must be at least 1, got {rr_depth}")
    registry = _Registry()
    meshes: list[MeshSpec] = []

    for pane in sorted(scene.panes, key=lambda p: p.id):
        slab = pane.thickness > 0
        vertices, faces, uvs = _mesh(_faces_of(pane.box()) if slab else [pane.rect], None)
        key = registry.bsdf(glass_bsdf(pane.glass, slab), "glass")
        meshes.append(MeshSpec(f"pane_{pane.id}", vertices, faces, uvs, key))

    for index, surface in enumerate(scene.surfaces):
        material = surface.material
        texture = registry.image(material.texture) if material.texture is not None else None
        tile = _tile_size(material) if texture is not None else None
        vertices, faces, uvs = _mesh(_faces_of(surface.shape), tile)
        key = registry.bsdf(opaque_bsdf(material, texture), "material")
        meshes.append(MeshSpec(f"surface_{index}_{safe_name(surface.name)}", vertices, faces, uvs, key))

    # Standalone emitters in a fixed order (environment, suns, points, pad): the order of Mitsuba's
    # emitter list decides which light a sample picks, and render/template.py fills its slots so.
    environment: dict[str, dict] = {}
    suns: dict[str, dict] = {}
    points: dict[str, dict] = {}
    skies = [light for light in scene.lights if isinstance(light, SkyLight)]
    if len(skies) > 1:
        raise ValueError(f"Mitsuba takes one environment light per scene, this scene has {len(skies)}")
    area_lights: dict[RGB, list[tuple[int, Rect]]] = {}
    for index, light in enumerate(scene.lights):
        if isinstance(light, AreaLight):
            area_lights.setdefault(_rgb(light.radiance), []).append((index, light.rect))
        elif isinstance(light, SunLight):
            suns[f"light_{index}"] = {"type": "directional", "direction": Vector(_vec(light.direction)),
                                      "irradiance": _rgb(light.irradiance)}
        elif isinstance(light, PointLight):
            points[f"light_{index}"] = {"type": "point", "position": Point(_vec(light.position)),
                                        "intensity": _rgb(light.intensity)}
        elif isinstance(light, SkyLight):
            # A plain sky is a uniform image of the usual sky size: one environment kind per family.
            image = light.image if light.image is not None else np.broadcast_to(
                np.asarray(light.radiance, dtype=np.float32), (*SKY_SHAPE, 3))
            environment[f"light_{index}"] = {"type": "envmap", "bitmap": registry.image(image)}
        else:
            raise TypeError(f"cannot render a light of type {type(light).__name__}")
    emitters = {PAD_EMITTER: dict(_PAD), **environment, **suns, **points}
    meshes.extend(_area_light_meshes(area_lights, registry.bsdf(_UNLIT, "emitter_surface")))

    corners = np.repeat(np.array([[-BOUNDS_M] * 3, [BOUNDS_M] * 3], dtype=np.float32), 2, axis=0)
    unlit = registry.bsdf(_UNLIT, "emitter_surface")
    meshes.append(MeshSpec("bounds", corners, np.array([[0, 1, 0], [2, 3, 2]], dtype=np.uint32), None, unlit))
    meshes.append(MeshSpec(PAD_LIGHT, HIDDEN_LIGHT_VERTICES.copy(), _QUAD_FACES.copy(), None, unlit, dict(_PAD_LIGHT)))

    camera = scene.camera
    sensor = {
        "type": "perspective",
        "fov": float(camera.fov_x_deg),
        "fov_axis": "x",
        "to_world": Matrix(tuple(tuple(float(x) for x in row) for row in sensor_to_world(camera))),
        "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed) % 2**32},
        "film": {
            "type": "hdrfilm", "width": int(width), "height": int(height), "pixel_format": "rgb",
            "component_format": "float32", "rfilter": {"type": "box"},
        },
    }
    integrator = {"type": INTEGRATOR, "max_depth": int(max_depth)}
    if rr_depth != VOLPATH_RR_DEPTH:  # volpath's own depth: specs made at it stay as they were
        integrator["rr_depth"] = int(rr_depth)
    return SceneSpec(meshes, registry.bsdfs, registry.images, emitters, sensor, integrator)
