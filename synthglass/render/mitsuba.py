"""Render a Scene with Mitsuba 3: the project's only path tracer.

`render_scene` writes the scene's `SceneSpec` (see scene_spec.py: meshes, BSDFs, emitters) into
the caller's `SceneTemplate` (template.py: one live Mitsuba scene refilled per sample, so that
Dr.Jit compiles its kernels once per family rather than once per sample) and renders it with
`volpath` and a `box` reconstruction filter (the default Gaussian filter splats samples into
neighbouring pixels in a thread-dependent order, so LLVM renders would differ from run to run).
`pixel_hits` loads a one-off scene with one shape per MeshSpec (`optimize=False`, so the loader
never merges panes that share a BSDF: pane k stays the shape `pane_<k>`) and frees it.

Call `synthglass.render.variant.select_variant` once per process before anything here.
"""

from __future__ import annotations

import gc
import time

import drjit as dr
import mitsuba as mi
import numpy as np

from synthglass.render import MIN_MAX_DEPTH, ROULETTE_DEPTH, tonemap
from synthglass.render.scene_spec import SceneSpec, scene_spec
from synthglass.render.template import SceneTemplate, TemplatePlan, bitmap_loader, mesh_of, plugin_value
from synthglass.scene.types import Scene

# Samples per pixel of the albedo/normal guide pass (surface quantities: a few samples anti-alias).
GUIDE_SPP = 4
# A guide ray passes at most this many specular surfaces (a double-glazed slab has four faces).
GUIDE_BOUNCES = 8
# Scalar variants (no vectorised rays): the `aov` integrator's first-hit guides.
GUIDE_AOVS = "albedo:albedo,normal:sh_normal"
# The BSDF's first and last event for its sample1 (reflection, then transmission): the guide pass
# samples both and follows the one that carries more light.
_FIRST_EVENT, _LAST_EVENT = 0.0, 0.99999


def load_spec(spec: SceneSpec) -> mi.Scene:
    """A one-off live Mitsuba scene of `spec`, one shape per MeshSpec (ids kept): for first-hit
    queries. Renders go through a SceneTemplate instead."""
    bitmap = bitmap_loader(spec.images)
    bsdfs = {key: mi.load_dict(plugin_value(description, bitmap)) for key, description in spec.bsdfs.items()}
    description: dict = {
        "type": "scene",
        "integrator": plugin_value(spec.integrator, bitmap),
        "sensor": plugin_value(spec.sensor, bitmap),
    }
    for key, emitter in spec.emitters.items():
        description[key] = plugin_value(emitter, bitmap)
    for mesh in spec.meshes:
        emitter = mi.load_dict(plugin_value(mesh.emitter, bitmap)) if mesh.emitter is not None else None
        description[mesh.id] = mesh_of(mesh, bsdfs[mesh.bsdf], emitter)
    return mi.load_dict(description, optimize=False)


def _free() -> None:
    """Collect what the caller's `del` left in reference cycles, so that no Mitsuba object of a
    one-off scene stays registered (its ids would enter the next kernels)."""
    gc.collect()


def reserve_scenes(template: SceneTemplate, scenes, width: int, height: int, spp: int, max_depth: int,
                   rr_depth: int = ROULETTE_DEPTH) -> None:
    """Size `template` for `scenes` before rendering (see SceneTemplate.reserve): a render job
    passes scenes of its family, so that its samples compile nothing new."""
    plan = template_plan(scenes, width, height, spp, max_depth, rr_depth)
    if plan is not None:
        template.reserve_plan(plan)


def template_plan(scenes, width: int, height: int, spp: int, max_depth: int,
                  rr_depth: int = ROULETTE_DEPTH) -> TemplatePlan | None:
    """The SceneTemplate plan for `scenes` at this film (None in scalar variants, which render
    without a template): plain data, made once per job and handed to its workers."""
    if mi.variant().startswith("scalar"):
        return None
    return SceneTemplate.plan(scene_spec(scene, width, height, spp, max_depth, 0, rr_depth) for scene in scenes)


def render_scene(
    scene: Scene, width: int, height: int, spp: int, max_depth: int, seed: int, guides: bool = False,
    template: SceneTemplate | None = None, rr_depth: int = ROULETTE_DEPTH,
) -> dict:
    """Path-trace `scene` at width x height with spp samples per pixel and paths of max_depth.

    seed: the sample's render seed (the sampler's seed, reduced modulo 2**32): equal arguments give
    equal pixels on the same machine, variant and thread count.
    template: the SceneTemplate to render through in vectorised variants, kept by the caller from
    sample to sample so that its kernels are compiled once (a render worker holds one); None: a
    template for this call alone. The pixels are the same either way.
    rr_depth: the path depth from which Russian roulette may end paths (volpath's default 5).

    Returns a dict:
      rgb_linear: (H, W, 3) float32 linear radiance times 2**scene.exposure_ev (non-finite -> 0)
      rgb: (H, W, 3) uint8 sRGB of rgb_linear (clipped, tonemap.tonemap_srgb8)
      albedo, normal: (H, W, 3) float32, only with guides=True: albedo and world-frame shading
        normal (averaged over the pixel, so not unit at edges) of the first non-specular surface
        along the pixel's rays (see `specular_guides`), for a denoiser; they do not change rgb
      timings: wall seconds: load_s (Scene -> Mitsuba, loading), render_s (path tracing and
        reading the image back), tonemap_s, and guides_s with guides=True
    """
    start = time.perf_counter()
    spec = scene_spec(scene, width, height, spp, max_depth, seed, rr_depth)
    one_off = mi.variant().startswith("scalar")
    if one_off:
        # Nothing is compiled in scalar variants: a one-off scene (its sampler holds the seed).
        mi_scene, render_seed = load_spec(spec), 0
    else:
        # The template's sampler is shared; this sample's seed goes to the render (as data).
        own_template = template is None
        if own_template:
            template = SceneTemplate()
        mi_scene = template.load(spec)
        render_seed = int(spec.sensor["sampler"]["seed"])
    loaded = time.perf_counter()
    image = mi.render(mi_scene, spp=spp, seed=render_seed)
    radiance = np.array(image, dtype=np.float32)[..., :3]
    del image
    rendered = time.perf_counter()
    result = {}
    timings = {"load_s": loaded - start, "render_s": rendered - loaded}
    if guides:
        if one_off:
            aov = mi.load_dict({"type": "aov", "aovs": GUIDE_AOVS})
            channels = np.array(mi.render(mi_scene, integrator=aov, spp=GUIDE_SPP), dtype=np.float32)
            result["albedo"], result["normal"] = channels[..., 0:3], channels[..., 3:6]
            del aov, channels
        else:
            rays = template.frozen("guides", specular_guides)(mi_scene, mi.UInt32(render_seed), width, height)
            result["albedo"], result["normal"] = (_pixel_means(values, width, height) for values in rays)
            del rays
        result["albedo"] = np.ascontiguousarray(result["albedo"])
        result["normal"] = np.ascontiguousarray(result["normal"])
        timings["guides_s"] = time.perf_counter() - rendered
    del mi_scene
    if one_off:
        _free()  # (the template collects before its next render anyway)
    elif own_template:
        template.close()
    start = time.perf_counter()
    linear = tonemap.apply_exposure(radiance, scene.exposure_ev)
    result["rgb_linear"] = linear
    result["rgb"] = tonemap.tonemap_srgb8(linear)
    timings["tonemap_s"] = time.perf_counter() - start
    result["timings"] = timings
    return result


def specular_guides(mi_scene: mi.Scene, seed: mi.UInt32, width: int, height: int) -> tuple:
    """(albedo mi.Color3f, normal mi.Vector3f) of the denoiser's guides: GUIDE_SPP jittered rays
    per pixel (box filter, as the render), pixel after pixel (see _pixel_means).

    A glass pane is a window or a mirror, not a wall: OIDN's guidance for perfectly specular
    surfaces is to describe the first non-specular surface behind them. So each ray follows the
    specular event that carries more light (Fresnel reflectance times the reflection's colour
    against transmittance times the tint: through clear glass, off a mirror, off a coated, tinted
    facade or glass seen at grazing angles) to the first surface that is not a delta BSDF, and
    takes its diffuse reflectance, times the tint picked up on the way, and its shading normal.
    Rays that escape, or pass more than GUIDE_BOUNCES specular surfaces, give 0. Vectorised
    variants only; `SceneTemplate.frozen` replays it per sample.
    """
    sensor = mi_scene.sensors()[0]
    count = width * height * GUIDE_SPP
    lane = dr.arange(mi.UInt32, count)
    pixel = lane // GUIDE_SPP
    rng = mi.PCG32(count, mi.UInt64(seed), mi.UInt64(lane))
    film = mi.Point2f((mi.Float(pixel % width) + rng.next_float32()) / width,
                      (mi.Float(pixel // width) + rng.next_float32()) / height)
    ray, _ = sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), film, mi.Point2f(0.5, 0.5))
    tint = mi.Color3f(1.0)
    albedo, normal = mi.Color3f(0.0), mi.Vector3f(0.0)
    active = mi.Bool(True)
    # One symbolic loop rather than GUIDE_BOUNCES unrolled bounces: Dr.Jit traces its body (and
    # every BSDF of the template in its calls) once, not once per bounce (BENCHMARKS.md, "Where a
    # sample's time goes").
    state = dr.while_loop(
        state=(ray, tint, albedo, normal, active, mi.UInt32(0)),
        cond=lambda ray, tint, albedo, normal, active, bounce: active & (bounce < GUIDE_BOUNCES),
        body=lambda *state: _guide_bounce(mi_scene, *state),
        labels=("ray", "tint", "albedo", "normal", "active", "bounce"),
        label="specular_guides",
    )
    return state[2], state[3]


def _guide_bounce(mi_scene: mi.Scene, ray, tint, albedo, normal, active, bounce):
    """One step of specular_guides' loop: a non-delta surface ends the ray with its guides, a delta
    one passes it on along its stronger event."""
    context = mi.BSDFContext()
    first_event, last_event = mi.Float(_FIRST_EVENT), mi.Float(_LAST_EVENT)
    sample2 = mi.Point2f(0.5)  # a delta BSDF's direction does not depend on it
    si = mi_scene.ray_intersect(ray, active)
    bsdf = si.bsdf(ray)
    hit = active & si.is_valid()
    specular = mi.has_flag(bsdf.flags(), mi.BSDFFlags.Delta)
    surface = hit & ~specular
    albedo = dr.select(surface, tint * bsdf.eval_diffuse_reflectance(si, surface), albedo)
    normal = dr.select(surface, si.sh_frame.n, normal)
    active = hit & specular
    # With both events enabled a sample's weight times its pdf is the light that event carries.
    reflected, reflected_weight = bsdf.sample(context, si, first_event, sample2, active)
    passed, passed_weight = bsdf.sample(context, si, last_event, sample2, active)
    reflect = mi.luminance(reflected_weight) * reflected.pdf > mi.luminance(passed_weight) * passed.pdf
    weight = dr.select(reflect, reflected_weight, passed_weight)
    tint = dr.select(active, tint * weight, tint)
    ray = si.spawn_ray(si.to_world(dr.select(reflect, reflected.wo, passed.wo)))
    return ray, tint, albedo, normal, active, bounce + 1


def _pixel_means(values, width: int, height: int) -> np.ndarray:
    """(H, W, 3) float32 mean of specular_guides' GUIDE_SPP rays per pixel."""
    return np.array(values, dtype=np.float32).T.reshape(height, width, GUIDE_SPP, 3).mean(axis=2)


def _pixel_film_positions(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Film positions ((u + 0.5) / W, (v + 0.5) / H) of all pixel centres, row-major."""
    v, u = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    return ((u.ravel() + 0.5) / width).astype(np.float32), ((v.ravel() + 0.5) / height).astype(np.float32)


def pixel_hits(scene: Scene, width: int, height: int) -> dict:
    """First shape hit by one ray through each pixel centre, traced through Mitsuba's own sensor.

    Returns {"ids": list of the Mitsuba scene's shape ids, "index": (H, W) int32 into ids, -1 where
    the ray escapes, "shape_id": (H, W) str array ("" where it escapes), "position": (H, W, 3)
    float64 world hit points si.p (0 where it escapes)}. The ground truth of label tests.
    """
    # One sample per pixel; the integrator's path depth is never used (rays are only intersected).
    mi_scene = load_spec(scene_spec(scene, width, height, 1, MIN_MAX_DEPTH, 0))
    sensor = mi_scene.sensors()[0]
    shapes = list(mi_scene.shapes())
    ids = [shape.id() for shape in shapes]
    film_u, film_v = _pixel_film_positions(width, height)
    count = width * height
    index = np.full(count, -1, dtype=np.int32)
    position = np.zeros((count, 3), dtype=np.float64)
    if mi.variant().startswith("scalar"):
        for i in range(count):
            ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(film_u[i], film_v[i]), mi.Point2f(0.5, 0.5))
            si = mi_scene.ray_intersect(ray)
            if si.is_valid():
                index[i] = ids.index(si.shape.id())
                position[i] = np.array(si.p, dtype=np.float64)
    else:
        ray, _ = sensor.sample_ray(
            mi.Float(0.0), mi.Float(0.5), mi.Point2f(film_u, film_v), mi.Point2f(0.5, 0.5)
        )
        si = mi_scene.ray_intersect(ray)
        valid = np.array(si.is_valid(), dtype=bool)
        position[valid] = np.array(si.p, dtype=np.float64).T[valid]
        for k, shape in enumerate(shapes):
            index[np.array(si.shape == mi.ShapePtr(shape), dtype=bool) & valid] = k
        del ray, si
    del sensor, shapes, mi_scene
    _free()
    names = np.array(ids + [""])
    index = index.reshape(height, width)
    return {
        "ids": ids,
        "index": index,
        "shape_id": names[index],
        "position": position.reshape(height, width, 3),
    }
