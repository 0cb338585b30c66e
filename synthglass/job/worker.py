"""One render worker: what a process holds to render samples of a family, and one sample's stages.

A `RenderWorker` is made once per process that renders (the job's own process, each worker-pool
process, each Ray actor): it loads the family, selects the Mitsuba variant and keeps the render
template (render/template.py) from sample to sample. `render_sample` runs the stages of one sample
in order: build (the scene from its seed) -> render (path tracing, denoising) -> labels (exact
geometry) -> sensor (camera effects on the RGB) -> write (the native sample folder). Everything
random about a sample comes from its named streams in seeds.py.
"""

from __future__ import annotations

import errno
import os
import pickle
import socket
import time
import traceback
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from synthglass import family_config, seeds
from synthglass.errors import UserError
from synthglass.formats import native
from synthglass.labels.compute import compute_labels
from synthglass.render import MIN_MAX_DEPTH, ROULETTE_DEPTH, VOLPATH_RR_DEPTH
from synthglass.render.denoise import denoise_hdr, require_denoiser
from synthglass.render.scene_spec import INTEGRATOR
from synthglass.render.sensor import apply_sensor, sensor_active
from synthglass.render.tonemap import tonemap_srgb8
from synthglass.render.variant import select_variant
from synthglass.scene import build_scene, build_scene_and_config
from synthglass.typed_config import out_of_bounds, setting

# Before its first sample a worker sizes its Mitsuba template (render/template.py) for this many
# scenes of its family, drawn from a fixed seed: every process of every run of the family then
# builds the same template, compiles its kernels once (or finds them in Dr.Jit's disk cache), and
# rarely has to grow it. Scene building is cheap next to one kernel compilation.
TEMPLATE_WARMUP_SCENES = 32
TEMPLATE_WARMUP_SEED = 0


@dataclass
class RenderSettings:
    """What decides the pixels of a sample besides the scene (all part of the run's identity).

    The one place of the render settings' defaults and allowed ranges (each field's `setting`),
    for every front end that makes render settings: the command line checks them with
    `validate`, a study's render section declares the same bounds (`typed_config.bounds_of`)."""

    width: int = setting(630, "Image width in pixels.", 16)
    height: int = setting(504, "Image height in pixels.", 16)
    spp: int = setting(16, "Samples per pixel (with denoising: BENCHMARKS.md, \"Denoising\").", 1)
    max_depth: int = setting(12, "Longest light path (at least 2: light must pass glass).", MIN_MAX_DEPTH)
    rr_depth: int = setting(
        ROULETTE_DEPTH, "Path depth from which Russian roulette may end paths (volpath's rr_depth; "
        "earlier is cheaper and noisier: BENCHMARKS.md, \"Russian roulette from an earlier depth\").", 1)
    save_scene: bool = setting(False, "Also write each sample's Mitsuba scene.xml and meshes.")
    denoise: bool = setting(
        True, "Open Image Denoise on the HDR image, with albedo/normal guides (labels untouched).")

    def range_errors(self, name: Callable[[str], str] = str) -> list[str]:
        """One line per setting out of its bounds, each setting called `name(field)` (a YAML key
        by default; the command line's flags in `validate`)."""
        return [f"{name(field)} = {value}: out of range, allowed {allowed}"
                for field, value, allowed in out_of_bounds(self)]

    def validate(self) -> None:
        """UserError naming the command-line flag of the first setting out of range, or the
        missing denoiser."""
        errors = self.range_errors(lambda field: "--" + field.replace("_", "-"))
        if errors:
            raise UserError(errors[0])
        if self.denoise:
            require_denoiser()

    @property
    def film(self) -> tuple[int, int, int, int, int]:
        """(width, height, spp, max_depth, rr_depth): what a render template is built for."""
        return (self.width, self.height, self.spp, self.max_depth, self.rr_depth)

    def integrator_record(self) -> dict:
        """The path-depth settings as run records and meta.json hold them: `rr_depth` only when it
        is not volpath's own (records made at it before the setting existed stay as they were)."""
        record = {"max_depth": self.max_depth}
        if self.rr_depth != VOLPATH_RR_DEPTH:
            record["rr_depth"] = self.rr_depth
        return record


def warmup_plan(family, settings: RenderSettings, warmup_scenes: int):
    """(settings.film, the render template's plan for `warmup_scenes` scenes of `family`): what
    every worker of a job sizes its template for (None as the plan in scalar variants). Needs a
    selected Mitsuba variant."""
    from synthglass.render.mitsuba import template_plan  # deferred: loads mitsuba and drjit

    # Builders always return a scene (they fall back rather than fail): an error here is a bug
    # and fails the sample like any other.
    scenes = [build_scene(family, seeds.scene_rng(TEMPLATE_WARMUP_SEED, i)) for i in range(int(warmup_scenes))]
    return settings.film, template_plan(scenes, *settings.film)


def write_plan(plan: tuple, folder: Path) -> str:
    """Write `warmup_plan`'s result into `folder` for worker processes; returns the file's path.

    A file rather than a process argument: a spawned process reads its arguments from a pipe, and
    the parent blocks writing more than the pipe holds (the plan holds texture examples) to a child
    that has not started reading. `folder` is the job's own private temporary folder: the file is
    this job's data for its own processes (pickled, as multiprocessing pickles their arguments),
    never a file of a run folder or from elsewhere."""
    path = Path(folder) / "template-plan.pickle"
    with open(path, "wb") as handle:
        pickle.dump(plan, handle, protocol=pickle.HIGHEST_PROTOCOL)
    return str(path)


def read_plan(path: str) -> tuple:
    """The plan `write_plan` wrote (see there: only ever a file of the job's private folder)."""
    with open(path, "rb") as handle:
        return pickle.load(handle)


class RenderWorker:
    """A process's means to render samples of one family: the family config, the Mitsuba variant
    it selected, and its render template, sized for the family before the first sample (for at
    most `warmup_scenes` scenes: a short run sizes it for as many as it renders).

    plan: `warmup_plan`'s result when the job computed it once for all its workers, or the path of
    the file `write_plan` wrote it to; without it (or for another film) the worker computes it."""

    def __init__(self, scene_file: str, variant: str | None, threads: int | None,
                 warmup_scenes: int = TEMPLATE_WARMUP_SCENES, plan: tuple | str | None = None):
        self.family = family_config.load_family(Path(scene_file))
        self.warmup_scenes = int(warmup_scenes)
        self.plan = read_plan(plan) if isinstance(plan, str) else plan
        self.variant = select_variant(variant, threads=threads)
        # deferred: loads mitsuba and drjit, which must come after the variant is selected
        from synthglass.render.template import SceneTemplate

        self.template = SceneTemplate()
        self.sized_for: tuple | None = None  # the film the template was sized for

    def close(self) -> None:
        """Free the template's Mitsuba scene and kernels (a next job in this process builds anew)."""
        self.template.close()

    def render_sample(self, out: str, index: int, seed: int, settings: RenderSettings, config_sha256: str) -> dict:
        """Render, label and write sample `index` of the run with seed `seed` into `out`; returns
        its manifest record."""
        clock = _Stopwatch()
        if self.sized_for != settings.film:
            with clock("template_s"):
                self._size_template(settings)
        with clock("build_s"):
            scene, sensor = self._build(seed, index)
        rgb, linear = self._render(scene, seed, index, settings, clock)
        with clock("labels_s"):
            labels = compute_labels(scene, settings.width, settings.height)
        rgb, sensor_record = _apply_sensor(rgb, linear, sensor, seed, index, float(labels.K[0, 0]), clock)
        with clock("write_s"):
            _write(Path(out), index, seed, config_sha256, settings, scene, labels, rgb, sensor_record)
        return {
            "index": index,
            "variant": self.variant,
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "panes_visible": int(sum(1 for p in labels.planes if p["pixels"] > 0)),
            "timings": {k: round(float(v), 4) for k, v in clock.timings.items()},
        }

    def render_safely(self, out: str, index: int, seed: int, settings: RenderSettings, config_sha256: str) -> dict:
        """render_sample, with an exception turned into a failure record (so a worker survives it)."""
        try:
            return self.render_sample(out, index, seed, settings, config_sha256)
        except Exception as error:  # noqa: BLE001 - recorded and retried by the job
            if _is_disk_full(error):
                # No point in trying the next sample; render_sample already removed its partial folder.
                return {"index": index, "fatal": f"no space left on the device writing {out}"}
            return _failure_record(index, error)

    # The stages -------------------------------------------------------------------------------

    def _size_template(self, settings: RenderSettings) -> None:
        if self.plan is None or self.plan[0] != settings.film:
            self.plan = warmup_plan(self.family, settings, self.warmup_scenes)
        if self.plan[1] is not None:
            self.template.reserve_plan(self.plan[1])
        self.sized_for = settings.film

    def _build(self, seed: int, index: int):
        """(the Scene of sample `index`, the sensor section of the family config that built it: its
        mix member's in a mix family)."""
        scene, built_by = build_scene_and_config(self.family, seeds.scene_rng(seed, index))
        return scene, built_by.sensor

    def _render(self, scene, seed: int, index: int, settings: RenderSettings, clock: "_Stopwatch"):
        """(rgb (H, W, 3) uint8 sRGB, linear (H, W, 3) float32 HDR): the path tracer's image, or
        with `settings.denoise` the denoised one (the camera sees the final radiance)."""
        from synthglass.render.mitsuba import render_scene  # deferred: loads mitsuba and drjit

        rendered = render_scene(scene, settings.width, settings.height, settings.spp, settings.max_depth,
                                seed=seeds.render_seed(seed, index), guides=settings.denoise,
                                template=self.template, rr_depth=settings.rr_depth)
        clock.timings.update(rendered.get("timings", {}))
        if not settings.denoise:
            return rendered["rgb"], rendered["rgb_linear"]
        with clock("denoise_s"):
            linear = denoise_hdr(rendered["rgb_linear"], rendered["albedo"], rendered["normal"])
            rgb = tonemap_srgb8(linear, 0.0)
        return rgb, linear


def _apply_sensor(rgb, linear, sensor, seed: int, index: int, focal_px: float, clock: "_Stopwatch"):
    """(rgb as the camera records it, the record of the effects drawn): effects act on the RGB
    only, from the sample's sensor stream; labels are done by now."""
    if not sensor_active(sensor):
        return rgb, {}
    with clock("sensor_s"):
        sensor_rgb, record = apply_sensor(linear, sensor, seeds.sensor_rng(seed, index), focal_px)
    # With every effect skipped by its probability the record is empty: keep the clean bytes.
    return (sensor_rgb if record else rgb), record


def _write(out: Path, index: int, seed: int, config_sha256: str, settings: RenderSettings, scene, labels,
           rgb: np.ndarray, sensor_record: dict) -> None:
    """The sample folder `<out>/<index:06d>`, appearing only when complete."""
    render_seed = seeds.render_seed(seed, index)
    camera = native.camera_record(labels.K, labels.world_to_camera, settings.width, settings.height,
                                  scene.camera.fov_x_deg)
    render = {
        "integrator": INTEGRATOR,
        "spp": settings.spp,
        **settings.integrator_record(),
        "width": settings.width,
        "height": settings.height,
        "sample_seed": render_seed,
        "exposure_ev": float(scene.exposure_ev),
        "denoise": settings.denoise,
    }
    meta = native.meta_record(index=index, seed=seed, config_sha256=config_sha256, scene_family=scene.family,
                              render=render, lighting=scene.lighting, environment=scene.environment,
                              sensor=sensor_record, info=scene.info)
    with native.new_sample_folder(out, index) as folder:
        native.write_sample(
            folder,
            rgb=rgb,
            instances=labels.instances,
            glass_depth=labels.glass_depth,
            scene_depth=labels.scene_depth,
            centerness=labels.centerness,
            planes=labels.planes,
            camera=camera,
            meta=meta,
        )
        if settings.save_scene:
            from synthglass.render.scene_xml import write_scene_xml  # deferred: loads mitsuba and drjit

            write_scene_xml(scene, folder, settings.width, settings.height, settings.spp, settings.max_depth,
                            render_seed, settings.rr_depth)


class _Stopwatch:
    """Wall seconds per stage: `with clock("build_s"): ...` records into `clock.timings`."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str):
        start = time.perf_counter()
        yield
        self.timings[name] = time.perf_counter() - start


def _is_disk_full(error: BaseException) -> bool:
    """ENOSPC/EDQUOT, also when a library (OpenEXR) reports it as a RuntimeError message."""
    if isinstance(error, OSError) and error.errno in (errno.ENOSPC, errno.EDQUOT):
        return True
    return "No space left on device" in str(error) or "Disk quota exceeded" in str(error)


def _failure_record(index: int, error: BaseException) -> dict:
    return {
        "index": index,
        "error": f"{error.__class__.__name__}: {error}",
        "traceback": traceback.format_exc(limit=8),
        "host": socket.gethostname(),
    }
