"""One Mitsuba scene kept alive per process and refilled through `mi.traverse` for every sample.

Why: Dr.Jit compiles one megakernel per distinct scene *structure*. The number of shapes and
emitters, the classes and scalar (non-opaque) parameters of every live BSDF, shape and emitter,
texture resolutions, object ids and the data layout of its calls all end up in its code; opaque
parameter values do not. Loading a fresh scene per sample therefore compiled a new kernel (about
0.8 s on 2 cores) for every sample. A `SceneTemplate` holds a fixed set of *slots* instead:

- a mesh slot: one triangle mesh with its own BSDF (and, for area lights, its own `area`
  emitter); every mesh of a SceneSpec that shares a BSDF goes into one slot, each area light into
  a slot of its own;
- an emitter slot: the pad, an environment map, a directional or a point light.

Slots are grouped by *kind*: the plugin structure plus every scalar parameter that Mitsuba bakes
into code (read off `mi.traverse` of a freshly loaded plugin). A sample's values (geometry,
colours, IORs, textures, radiances, camera, emitter sampling weights) are written into the slots
of its kinds as fresh, evaluated variables, and the kernel stays the same. A scene that needs a
kind or more slots than the template has rebuilds it with room to spare (`_Layout.grown`);
`reserve` sizes it for many scenes at once, which a render job does before its first sample.

A mesh slot also has a fixed size: its kind's vertex and face capacity (the largest its scenes
needed, rounded up to a power of two), the unused part filled with zero-area triangles at the
hidden corner. With every variable's size fixed, a pass over the scene is the same sequence of
kernels for every sample, which `frozen` replays (Dr.Jit's `dr.freeze`) instead of tracing it
again: the denoiser's guide pass (BENCHMARKS.md, "fixed cost"). Not `mi.render` itself: its
replays gave wrong pixels in night scenes (about 2 % of them, tested with Mitsuba 3.9.1), so it is
traced per sample.

Pixels do not depend on the layout or on what was rendered before (tested): an empty mesh slot
holds a 1 mm square hidden in a corner of the fixed bounds (scene_spec.py), never hit, and an empty
emitter slot has sampling weight 0, which with the pads' fixed first and last emitters changes no
sample. Slots are filled in the SceneSpec's order, which is scene.xml's, so a sample renders the
same bytes as its scene.xml and as any other process that renders it.

Values are written as new variables in Dr.Jit's own memory (`_opaque`): Dr.Jit merges equal
literals into one variable (slots sharing one get another call-data layout) and maps NumPy arrays
in place (their addresses then decide the alignment compiled into loads); either made the kernel
depend on the sample's values.
"""

from __future__ import annotations

import gc
from dataclasses import dataclass, field

import drjit as dr
import mitsuba as mi
import numpy as np

from synthglass.render.scene_spec import (
    HIDDEN_LIGHT_VERTICES, PAD_EMITTER, PAD_LIGHT, RGB, Matrix, MeshSpec, Point, SceneSpec, TextureRef,
    Vector,
)

_QUAD = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
# Emitter slot categories in the order Mitsuba's emitter list (and scene.xml) has them; the pads
# (scene_spec.py) open and close the list.
_EMITTER_ORDER = {PAD_EMITTER: 0, "envmap": 1, "directional": 2, "point": 3}


def plugin_value(value, bitmap):
    """A SceneSpec plugin value as `mi.load_dict` takes it; bitmap(key) gives an image's mi.Bitmap."""
    if isinstance(value, dict):
        return {name: plugin_value(item, bitmap) for name, item in value.items()}
    if isinstance(value, RGB):
        return {"type": "rgb", "value": list(value.value)}
    if isinstance(value, Vector):
        return mi.ScalarVector3f(value.value)
    if isinstance(value, Point):
        return mi.ScalarPoint3f(value.value)
    if isinstance(value, Matrix):
        return mi.ScalarTransform4f(np.array(value.rows, dtype=np.float64))
    if isinstance(value, TextureRef):
        return bitmap(value.key)
    return value


def _is_opaque_value(value) -> bool:
    """Whether a traversed parameter is a Dr.Jit array or transform (data the kernel reads) rather
    than a Python or Scalar* value (baked into the kernel's code)."""
    name = type(value).__name__
    return (dr.is_array_v(value) or "Transform" in name) and not name.startswith("Scalar")


def _structure(description, images) -> str:
    """The plugin tree of a description with its values left out (texture sizes kept)."""
    if isinstance(description, dict):
        items = (f"{key}:{_structure(value, images)}" for key, value in description.items())
        return "{" + ",".join(items) + "}"
    if isinstance(description, TextureRef):
        return f"image{tuple(images[description.key].shape)}"
    if isinstance(description, (RGB, Vector, Point, Matrix, float, int)) and not isinstance(description, bool):
        return "#"
    return repr(description)


def _signature(description: dict, images, params) -> tuple:
    """A plugin's kind: its structure plus the parameters Mitsuba bakes into code (params: the
    plugin's `mi.traverse`)."""
    baked = []
    for key in sorted(params.keys()):
        value = params[key]
        if key.endswith("sampling_weight"):
            continue  # an emitter's weight is read from a table of all emitters (data), not code
        if _is_opaque_value(value):
            shape = tuple(value.shape) if isinstance(value, mi.TensorXf) else ()
            baked.append((key, type(value).__name__, shape))
        else:
            baked.append((key, repr(value)))
    return (_structure(description, images), tuple(baked))


@dataclass(frozen=True)
class MeshKind:
    bsdf: tuple
    emitter: tuple | None
    has_uvs: bool
    pad: bool = False  # the closing pad light

    @property
    def rank(self) -> int:
        """Slot order: plain meshes, area lights, the pad light (Mitsuba lists their emitters so)."""
        return 2 if self.pad else int(self.emitter is not None)


@dataclass(frozen=True)
class EmitterKind:
    category: str
    signature: tuple


@dataclass
class _Example:
    """A plugin description with the images it names: what a slot of its kind is loaded from."""

    description: dict
    images: dict

    def load(self):
        return mi.load_dict(plugin_value(self.description, bitmap_loader(self.images)))


@dataclass
class _Fresh:
    """A sample's plugin loaded on its own, to read its kind and parameter values from."""

    example: _Example
    params: object  # mi.traverse of the loaded plugin
    kind: tuple


@dataclass
class _MeshGroup:
    """Meshes of one slot: all meshes sharing a BSDF, or one area light."""

    meshes: list[MeshSpec]
    bsdf: _Fresh
    emitter: _Fresh | None
    has_uvs: bool

    @property
    def kind(self) -> MeshKind:
        return MeshKind(self.bsdf.kind, self.emitter.kind if self.emitter else None, self.has_uvs,
                        self.meshes[0].id == PAD_LIGHT)

    @property
    def size(self) -> tuple[int, int]:
        return sum(len(m.vertices) for m in self.meshes), sum(len(m.faces) for m in self.meshes)


@dataclass
class _Needs:
    """Slots a SceneSpec (or several) needs per kind, the largest (vertices, faces) of a mesh slot
    per kind, and an example plugin per kind."""

    meshes: dict = field(default_factory=dict)
    emitters: dict = field(default_factory=dict)
    examples: dict = field(default_factory=dict)
    sizes: dict = field(default_factory=dict)

    def add(self, groups: list[_MeshGroup], emitters: list) -> None:
        count: dict = {}
        for group in groups:
            count[group.kind] = count.get(group.kind, 0) + 1
            self.examples.setdefault(group.kind, (group.bsdf.example, group.emitter.example if group.emitter else None))
            vertices, faces = group.size
            known = self.sizes.get(group.kind, (len(HIDDEN_LIGHT_VERTICES), len(_QUAD)))
            self.sizes[group.kind] = (max(known[0], vertices), max(known[1], faces))
        for kind, fresh in emitters:
            count[kind] = count.get(kind, 0) + 1
            self.examples.setdefault(kind, fresh.example)
        for kind, n in count.items():
            needs = self.meshes if isinstance(kind, MeshKind) else self.emitters
            needs[kind] = max(needs.get(kind, 0), n)


@dataclass
class TemplatePlan:
    """What a template is sized for: the slots, capacities and example plugins that some scenes
    need, and the film (sensor and integrator) they are rendered with. Plain data: a render job
    computes it once and hands it to every worker, so that no worker builds the warm-up scenes."""

    needs: _Needs
    film: SceneSpec  # a spec with the scenes' sensor and integrator and no content


@dataclass
class _Layout:
    """Slot counts per kind, in slot order, the (vertices, faces) capacity of each mesh kind's
    slots, and the example each kind's slots are loaded from."""

    meshes: dict = field(default_factory=dict)
    emitters: dict = field(default_factory=dict)
    examples: dict = field(default_factory=dict)
    sizes: dict = field(default_factory=dict)

    def fits(self, needs: _Needs) -> bool:
        return (all(self.meshes.get(k, 0) >= n for k, n in needs.meshes.items())
                and all(self.emitters.get(k, 0) >= n for k, n in needs.emitters.items())
                and all(self.sizes.get(k, (0, 0))[0] >= v and self.sizes.get(k, (0, 0))[1] >= f
                        for k, (v, f) in needs.sizes.items()))

    def grown(self, needs: _Needs) -> "_Layout":
        meshes = dict(self.meshes)
        for kind, need in needs.meshes.items():
            meshes[kind] = max(meshes.get(kind, 0), _room(need))
        emitters = dict(self.emitters)
        for kind, need in needs.emitters.items():
            if kind.category == "envmap":  # one environment emitter per scene: a new kind replaces the old
                emitters = {k: n for k, n in emitters.items() if k.category != "envmap"}
                emitters[kind] = 1
            else:
                emitters[kind] = max(emitters.get(kind, 0), _room(need))
        sizes = dict(self.sizes)
        for kind, (vertices, faces) in needs.sizes.items():
            known = sizes.get(kind, (0, 0))
            sizes[kind] = (max(known[0], _room(vertices)), max(known[1], _room(faces)))
        return _Layout(dict(sorted(meshes.items(), key=lambda item: item[0].rank)),
                       dict(sorted(emitters.items(), key=lambda item: _EMITTER_ORDER[item[0].category])),
                       {**self.examples, **needs.examples}, sizes)


def _room(need: int) -> int:
    """Slots for `need` (>= 1): the next power of two, so that growth happens a few times only."""
    return 1 << max(0, int(need) - 1).bit_length()


def bitmap_loader(images: dict):
    """bitmap(key) for plugin_value: one mi.Bitmap per image key."""
    cache: dict[str, mi.Bitmap] = {}

    def bitmap(key):
        if key not in cache:
            # Writable too: Mitsuba refuses read-only arrays (as Ray hands a job's plan to actors).
            cache[key] = mi.Bitmap(np.require(images[key], dtype=np.float32, requirements=["C", "W"]))
        return cache[key]

    return bitmap


def _images_named(description, images: dict) -> dict:
    """The images a plugin description refers to."""
    if isinstance(description, dict):
        named = {}
        for value in description.values():
            named.update(_images_named(value, images))
        return named
    if isinstance(description, TextureRef):
        return {description.key: images[description.key]}
    return {}


def _film_key(spec: SceneSpec) -> tuple:
    """What a template is built for: film, samples per pixel and integrator."""
    return (repr(spec.sensor["film"]), spec.sensor["sampler"]["sample_count"], repr(spec.integrator))


class SceneTemplate:
    """A live Mitsuba scene of fixed slots for one film size, spp and integrator.

    `load(spec)` writes a SceneSpec into the slots (rebuilding the template first when the spec
    does not fit) and returns the live scene, ready for `mi.render(scene, seed=...)`.
    `reserve(specs)` sizes the template for many specs at once, before any is rendered;
    `plan(specs)` computes what it sizes for, and `reserve_plan` sizes for a plan made elsewhere.
    `rebuilds` counts template builds, the occasions on which new kernels get compiled.
    """

    def __init__(self) -> None:
        self.layout = _Layout()
        self.scene = None
        self.params = None
        self.rebuilds = 0
        self._film = None
        self._box = None
        self._slots_meshes: dict[MeshKind, list[str]] = {}
        self._slots_emitters: dict[EmitterKind, list[str]] = {}
        self._frozen: dict = {}

    # Reading a spec --------------------------------------------------------------------------

    @staticmethod
    def _fresh(description: dict, images: dict, bitmap) -> _Fresh:
        params = mi.traverse(mi.load_dict(plugin_value(description, bitmap)))
        example = _Example(description, _images_named(description, images))
        return _Fresh(example, params, _signature(description, images, params))

    @classmethod
    def _read(cls, spec: SceneSpec):
        bitmap = bitmap_loader(spec.images)
        bsdfs = {key: cls._fresh(d, spec.images, bitmap) for key, d in spec.bsdfs.items()}
        groups: list[_MeshGroup] = []
        shared: dict = {}
        for mesh in spec.meshes:
            has_uvs = mesh.uvs is not None
            if mesh.emitter is not None:
                emitter = cls._fresh(mesh.emitter, spec.images, bitmap)
                groups.append(_MeshGroup([mesh], bsdfs[mesh.bsdf], emitter, has_uvs))
                continue
            group = shared.get((mesh.bsdf, has_uvs))
            if group is None:
                group = shared[(mesh.bsdf, has_uvs)] = _MeshGroup([], bsdfs[mesh.bsdf], None, has_uvs)
                groups.append(group)
            group.meshes.append(mesh)
        # Standalone emitters in the SceneSpec's order (pad, environment, suns, points).
        emitters = []
        for key, description in spec.emitters.items():
            fresh = cls._fresh(description, spec.images, bitmap)
            category = PAD_EMITTER if key == PAD_EMITTER else description["type"]
            emitters.append((EmitterKind(category, fresh.kind), fresh))
        return groups, emitters

    # Building the template -------------------------------------------------------------------

    @classmethod
    def plan(cls, specs) -> TemplatePlan | None:
        """The plan of a template for every spec in `specs` (of one film); None without specs.
        Loads each spec's plugins on their own to read their kinds: no template is built."""
        needs, first = _Needs(), None
        for spec in specs:
            first = first or spec
            needs.add(*cls._read(spec))
            gc.collect()
        if first is None:
            return None
        return TemplatePlan(needs, SceneSpec([], {}, {}, {}, first.sensor, first.integrator))

    def reserve_plan(self, plan: TemplatePlan) -> None:
        """Size the template for `plan` and build it once, so that rendering its scenes (and
        scenes like them) compiles no more kernels."""
        self._make_room(plan.film, plan.needs)

    def reserve(self, specs) -> None:
        """Size the template for every spec in `specs` (of one film): reserve_plan(plan(specs))."""
        plan = self.plan(specs)
        if plan is not None:
            self.reserve_plan(plan)

    def _make_room(self, spec: SceneSpec, needs: _Needs) -> None:
        """Rebuild unless the live template is for this spec's film and has the slots `needs`."""
        same_film = self.scene is not None and _film_key(spec) == self._film
        if not (same_film and self.layout.fits(needs)):
            self._build(spec, (self.layout if same_film else _Layout()).grown(needs))

    def _build(self, spec: SceneSpec, layout: _Layout) -> None:
        self.close()
        description: dict = {
            "type": "scene",
            "integrator": plugin_value(spec.integrator, None),
            # Seed 0 here; each sample's seed is passed to mi.render (it is not a kernel constant).
            "sensor": plugin_value({**spec.sensor, "sampler": {**spec.sensor["sampler"], "seed": 0}}, None),
        }
        self._slots_meshes, self._slots_emitters = {}, {}
        # Ids sort in slot order, so Mitsuba's emitter list has the same order however it reads them.
        for rank, (kind, count) in enumerate(layout.emitters.items()):
            names = [f"e{rank:03d}_{index:04d}" for index in range(count)]
            for name in names:
                description[name] = layout.examples[kind].load()
            self._slots_emitters[kind] = names
        for rank, (kind, count) in enumerate(layout.meshes.items()):
            bsdf_example, emitter_example = layout.examples[kind]
            names = [f"s{rank:03d}_{index:04d}" for index in range(count)]
            for name in names:
                emitter = emitter_example.load() if emitter_example is not None else None
                description[name] = _slot_mesh(name, kind.has_uvs, bsdf_example.load(), emitter)
            self._slots_meshes[kind] = names
        self.scene = mi.load_dict(description, optimize=False)
        self.params = mi.traverse(self.scene)
        # Loaded values are literals, each compiled into its slot's code; made opaque, every slot
        # of a kind runs one function whatever it holds (and whether a sample used it yet).
        for key in self.params.keys():
            if _is_opaque_value(self.params[key]):
                self.params[key] = _opaque(self.params[key])
        self.params.update()
        self.layout = layout
        self._film = _film_key(spec)
        self._box = None
        self.rebuilds += 1
        del description
        gc.collect()

    def close(self) -> None:
        """Drop the live scene and its kernels (a closed template rebuilds on the next load)."""
        if self.scene is None:
            return
        self.scene = None
        self.params = None
        self._frozen = {}
        gc.collect()
        dr.flush_kernel_cache()

    # Rendering -------------------------------------------------------------------------------

    def frozen(self, name: str, function):
        """`function(scene, seed: mi.UInt32, ...)` frozen for this build of the template: the first
        call traces it, later calls (other samples, same sizes) replay its kernels."""
        if name not in self._frozen:
            # Recordings are of this build's variables: a rebuild drops them (close()). Few input
            # layouts occur (the first fill, then the fixed one); more would mean a leak.
            self._frozen[name] = dr.freeze(function, limit=4)
        return self._frozen[name]

    # Filling ---------------------------------------------------------------------------------

    def load(self, spec: SceneSpec) -> mi.Scene:
        """The template holding `spec`: geometry, materials, lights and camera written in."""
        groups, emitters = self._read(spec)
        needs = _Needs()
        needs.add(groups, emitters)
        self._make_room(spec, needs)
        self._fill(spec, groups, emitters)
        # Emitters read the scene's bounding sphere once (a sun's shadow rays start on it, as a
        # constant of the code); it is refreshed only when the box changes, i.e. after a rebuild
        # (SceneSpec's bounds keep it fixed otherwise), so the kernel stays the same.
        bbox = self.scene.bbox()
        box = (tuple(bbox.min), tuple(bbox.max))
        if box != self._box:
            for emitter in self.scene.emitters():
                emitter.set_scene(self.scene)
            self._box = box
        del groups, emitters, needs
        gc.collect()  # the fresh plugins must not stay registered: their ids would enter the kernel
        return self.scene

    def _fill(self, spec: SceneSpec, groups: list[_MeshGroup], emitters) -> None:
        params = self.params
        used: set[str] = set()
        taken: dict = {}

        def next_slot(slots, kind):
            index = taken.get(kind, 0)
            taken[kind] = index + 1
            return slots[kind][index]

        for group in groups:
            name = next_slot(self._slots_meshes, group.kind)
            used.add(name)
            vertices = np.concatenate([m.vertices for m in group.meshes])
            starts = np.cumsum([0] + [len(m.vertices) for m in group.meshes[:-1]])
            faces = np.concatenate([m.faces + s for m, s in zip(group.meshes, starts)])
            uvs = np.concatenate([m.uvs for m in group.meshes]) if group.has_uvs else None
            _set_geometry(params, name, *_padded(self.layout.sizes[group.kind], vertices, faces, uvs))
            _copy(params, f"{name}.bsdf.", group.bsdf.params)
            if group.emitter is not None:
                _copy(params, f"{name}.emitter.", group.emitter.params)
                weight = group.emitter.example.description.get("sampling_weight", 1.0)
                params[f"{name}.emitter.sampling_weight"] = float(weight)
        for kind, fresh in emitters:
            name = next_slot(self._slots_emitters, kind)
            used.add(name)
            _copy(params, f"{name}.", fresh.params)
            params[f"{name}.sampling_weight"] = float(fresh.example.description.get("sampling_weight", 1.0))
        # Slots this sample leaves empty: the hidden square, never sampled. Hidden rather than
        # degenerate: which slots hold no area would otherwise change the code.
        for kind, names in self._slots_meshes.items():
            for name in names:
                if name in used:
                    continue
                uvs = np.zeros((4, 2), np.float32) if kind.has_uvs else None
                _set_geometry(params, name, *_padded(self.layout.sizes[kind], HIDDEN_LIGHT_VERTICES, _QUAD, uvs))
                if kind.emitter is not None:
                    params[f"{name}.emitter.sampling_weight"] = 0.0
        for names in self._slots_emitters.values():
            for name in names:
                if name not in used:
                    params[f"{name}.sampling_weight"] = 0.0
        sensor = spec.sensor
        params["sensor.x_fov"] = _opaque(mi.Float(float(sensor["fov"])))
        params["sensor.to_world"] = _opaque(mi.AffineTransform4f(np.array(sensor["to_world"].rows, dtype=np.float64)))
        params.update()


def mesh_of(spec: MeshSpec, bsdf, emitter) -> mi.Mesh:
    """A Mitsuba triangle mesh of a MeshSpec (flat face normals), with its BSDF and emitter."""
    props = mi.Properties("mesh")
    props["face_normals"] = True
    props["bsdf"] = bsdf
    if emitter is not None:
        props["emitter"] = emitter
    mesh = mi.Mesh(spec.id, len(spec.vertices), len(spec.faces), props,
                   has_vertex_texcoords=spec.uvs is not None)
    params = mi.traverse(mesh)
    params["vertex_positions"] = np.ascontiguousarray(spec.vertices, dtype=np.float32).ravel()
    params["faces"] = np.ascontiguousarray(spec.faces, dtype=np.uint32).ravel()
    if spec.uvs is not None:
        params["vertex_texcoords"] = np.ascontiguousarray(spec.uvs, dtype=np.float32).ravel()
    params.update()
    return mesh


def _slot_mesh(name: str, has_uvs: bool, bsdf, emitter) -> mi.Mesh:
    """An empty slot's mesh: the hidden square (scene_spec.HIDDEN_LIGHT_VERTICES)."""
    uvs = np.zeros((4, 2), np.float32) if has_uvs else None
    return mesh_of(MeshSpec(name, HIDDEN_LIGHT_VERTICES, _QUAD, uvs, ""), bsdf, emitter)


def _padded(size: tuple[int, int], vertices: np.ndarray, faces: np.ndarray, uvs: np.ndarray | None):
    """A slot's geometry at its capacity `size` (vertices, faces): extra vertices at the hidden
    corner, extra faces degenerate (zero area: never hit, never sampled) on the first of them."""
    capacity, face_capacity = size
    extra = capacity - len(vertices)
    corner = len(vertices)
    vertices = np.concatenate([vertices, np.repeat(HIDDEN_LIGHT_VERTICES[:1], extra, axis=0)])
    faces = np.concatenate([faces, np.full((face_capacity - len(faces), 3), corner if extra else 0, np.uint32)])
    if uvs is not None:
        uvs = np.concatenate([uvs, np.zeros((extra, 2), np.float32)])
    return vertices, faces, uvs


def _set_geometry(params, name: str, vertices: np.ndarray, faces: np.ndarray, uvs: np.ndarray | None) -> None:
    # Lists, not NumPy arrays: see _opaque.
    params[f"{name}.vertex_positions"] = mi.Float(np.asarray(vertices, dtype=np.float32).ravel().tolist())
    params[f"{name}.faces"] = mi.UInt(np.asarray(faces, dtype=np.uint32).ravel().tolist())
    if uvs is not None:
        params[f"{name}.vertex_texcoords"] = mi.Float(np.asarray(uvs, dtype=np.float32).ravel().tolist())


def _opaque(value):
    """A copy of a Dr.Jit value in Dr.Jit's own memory, one new variable per component.

    Not `dr.make_opaque` on the value: Dr.Jit gives equal literals one variable, and slots that
    share a variable get another call-data layout (another kernel) than slots that do not. Not a
    NumPy array either: Dr.Jit maps NumPy's memory, and compiles loads from it with an alignment
    that depends on where NumPy put it. A Python list is copied.
    """
    name = type(value).__name__
    if "Transform" in name:
        return type(value)(_opaque(value.matrix))
    if isinstance(value, mi.TensorXf):
        return mi.TensorXf(_opaque(value.array), value.shape)
    if dr.depth_v(value) > 1:  # a static array of JIT arrays: Color3f, Point3f, Matrix4f rows
        return type(value)(*[_opaque(value[i]) for i in range(len(value))])
    return type(value)(np.array(value).ravel().tolist())


def _copy(params, prefix: str, source) -> None:
    """Write a fresh plugin's opaque parameters into the template's slot `prefix`."""
    for key in source.keys():
        value = source[key]
        if _is_opaque_value(value):
            params[prefix + key] = _opaque(value)
