"""Export a Scene as a Mitsuba 3 `scene.xml` with its meshes (PLY) and images (EXR) beside it.

The file describes the same SceneSpec that `render_scene` renders (same triangles, UVs, BSDFs,
lights in the same order, sensor, sampler seed), so `mi.render(mi.load_file(".../scene.xml"))`
repeats the sample's render on the same machine, variant and thread count. Layout, all paths relative to the XML file:

    scene.xml
    meshes/<shape id>.ply      binary PLY, float32 positions, UVs as vertex properties s, t
    textures/<image key>.exr   float32 linear RGB (textures and the sky's environment map)

Shape ids are those of the render: `pane_<k>`, `surface_<i>_<name>`, `light_<i>`, plus `bounds`
and `pad_light` (see scene_spec.py: they are never seen and keep the render's light sampling).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mitsuba as mi
import numpy as np
import trimesh

from synthglass.render import ROULETTE_DEPTH
from synthglass.render.scene_spec import (
    RGB, Matrix, MeshSpec, Point, SceneSpec, TextureRef, Vector, scene_spec,
)
from synthglass.scene.types import Scene

MITSUBA_XML_VERSION = "3.0.0"

# XML element of each plugin type the SceneSpec uses.
_PLUGIN_TAGS = {
    **dict.fromkeys(
        ["diffuse", "twosided", "principled", "conductor", "roughconductor", "dielectric",
         "roughdielectric", "thindielectric", "principledthin"], "bsdf"),
    **dict.fromkeys(["area", "directional", "point", "constant", "envmap"], "emitter"),
    "bitmap": "texture",
    "perspective": "sensor",
    "hdrfilm": "film",
    "box": "rfilter",
    "independent": "sampler",
    "volpath": "integrator",
    "aov": "integrator",
}
# Nested plugins whose parameter name means something to their parent (others stay unnamed).
_NAMED_TAGS = {"texture"}


def _number(value: float) -> str:
    return repr(float(value))  # shortest text that reads back as the same double


def _triple(values) -> str:
    return ", ".join(_number(v) for v in values)


class _XmlWriter:
    def __init__(self, image_files: dict[str, str]) -> None:
        self.image_files = image_files

    def plugin(self, parent: ET.Element, description: dict, name: str | None = None,
               plugin_id: str | None = None) -> ET.Element:
        kind = description["type"]
        tag = _PLUGIN_TAGS[kind]
        element = ET.SubElement(parent, tag, type=kind)
        if name is not None and tag in _NAMED_TAGS:
            element.set("name", name)
        if plugin_id is not None:
            element.set("id", plugin_id)
        for key, value in description.items():
            if key != "type":
                self.value(element, key, value)
        return element

    def value(self, parent: ET.Element, name: str, value) -> None:
        if isinstance(value, dict):
            self.plugin(parent, value, name)
        elif isinstance(value, bool):
            ET.SubElement(parent, "boolean", name=name, value="true" if value else "false")
        elif isinstance(value, int):
            ET.SubElement(parent, "integer", name=name, value=str(value))
        elif isinstance(value, float):
            ET.SubElement(parent, "float", name=name, value=_number(value))
        elif isinstance(value, str):
            ET.SubElement(parent, "string", name=name, value=value)
        elif isinstance(value, RGB):
            ET.SubElement(parent, "rgb", name=name, value=_triple(value.value))
        elif isinstance(value, Vector):
            ET.SubElement(parent, "vector", name=name, value=_triple(value.value))
        elif isinstance(value, Point):
            ET.SubElement(parent, "point", name=name, value=_triple(value.value))
        elif isinstance(value, Matrix):
            transform = ET.SubElement(parent, "transform", name=name)
            ET.SubElement(transform, "matrix", value=" ".join(_number(x) for row in value.rows for x in row))
        elif isinstance(value, TextureRef):
            # In a file the image is named by its path, whatever the in-memory parameter is called.
            ET.SubElement(parent, "string", name="filename", value=self.image_files[value.key])
        else:
            raise TypeError(f"cannot write {name}={value!r} to Mitsuba XML")


def _write_ply(mesh: MeshSpec, path: Path) -> None:
    shape = trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces, process=False)
    if mesh.uvs is not None:
        shape.vertex_attributes["s"] = np.ascontiguousarray(mesh.uvs[:, 0], dtype=np.float32)
        shape.vertex_attributes["t"] = np.ascontiguousarray(mesh.uvs[:, 1], dtype=np.float32)
    # A mesh attribute keeps Mitsuba's loader from merging meshes that share a BSDF (which would
    # lose pane ids and shuffle emitters); its value is each triangle's rect within the shape.
    shape.face_attributes["part_x"] = (np.arange(len(mesh.faces)) // 2).astype(np.float32)
    path.write_bytes(shape.export(file_type="ply", encoding="binary", include_attributes=True))


def write_spec_xml(spec: SceneSpec, folder: Path) -> Path:
    """Write `spec` as folder/scene.xml plus meshes/ and textures/; returns the XML's path."""
    folder = Path(folder)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    image_files = {}
    if spec.images:
        (folder / "textures").mkdir(exist_ok=True)
    for key, image in spec.images.items():
        relative = f"textures/{key}.exr"
        mi.Bitmap(np.ascontiguousarray(image, dtype=np.float32)).write(str(folder / relative))
        image_files[key] = relative
    writer = _XmlWriter(image_files)

    root = ET.Element("scene", version=MITSUBA_XML_VERSION)
    writer.plugin(root, spec.integrator)
    writer.plugin(root, spec.sensor)
    for key, description in spec.bsdfs.items():
        writer.plugin(root, description, plugin_id=key)
    # Emitters in the order load_spec gives them: it decides which light each sample picks.
    for key, description in spec.emitters.items():
        writer.plugin(root, description, plugin_id=key)
    for mesh in spec.meshes:
        relative = f"meshes/{mesh.id}.ply"
        _write_ply(mesh, folder / relative)
        shape = ET.SubElement(root, "shape", type="ply", id=mesh.id)
        ET.SubElement(shape, "string", name="filename", value=relative)
        ET.SubElement(shape, "boolean", name="face_normals", value="true")
        ET.SubElement(shape, "ref", id=mesh.bsdf)
        if mesh.emitter is not None:
            writer.plugin(shape, mesh.emitter)
    ET.indent(root)
    path = folder / "scene.xml"
    path.write_bytes(ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n")
    return path


def write_scene_xml(scene: Scene, folder: Path, width: int, height: int, spp: int, max_depth: int,
                    seed: int, rr_depth: int = ROULETTE_DEPTH) -> Path:
    """Write the Mitsuba scene that `render_scene(scene, width, height, spp, max_depth, seed,
    rr_depth=rr_depth)` renders as folder/scene.xml (+ meshes/, textures/); returns the XML's path."""
    return write_spec_xml(scene_spec(scene, width, height, spp, max_depth, seed, rr_depth), folder)
