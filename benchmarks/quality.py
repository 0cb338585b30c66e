"""Image quality per second for every family, with and without denoising, against cached references.

    python benchmarks/quality.py [--family default --family office ...] [--scenes 3]
                                 [--width 320 --height 256] [--spp 4,8,16,32,64]
                                 [--reference-spp 1024] [--rr-depth 5,3] [--cache DIR] [--markdown FILE]

For the first `--scenes` samples of each family (the render job's own scenes and seeds, sensor
effects off), renders a reference at `--reference-spp` as independent 128-spp passes with seeds
other than the measured renders' (their mean equals one render at that spp with the box filter),
then at each spp the job's image, once as the path tracer leaves it and once denoised (the guides
of `render_scene(..., guides=True)` and `denoise_hdr`, as `synthglass render`). Per image:
seconds, PSNR of the 8-bit sRGB image over the whole image and inside glass (`instances > 0` of
the labels), and the firefly share: pixels whose luminance, on the 8-bit sRGB output decoded to
linear, is more than 4x the reference's and above 0.25. Each PSNR is also given with the
reference's own noise (from its two halves) taken out, an estimate of the PSNR against the
noise-free image where the reference is short of the 36 dB that makes it negligible.

Everything is cached under `--cache` (reference passes and finished rows, keyed by a hash of
the scene as Mitsuba loads it; rows also by a hash of the renderer's source, synthglass/render,
so that a change to the guides or the denoiser is measured anew against the same references),
so an interrupted run resumes and `--references-only` can prepare the references first. Times
are seconds per image on a warm template: per spp the template is sized for all the scenes of the
run and its kernels compiled on one untimed render first (two, so that the guide pass replays its
frozen kernels as in a job after its first samples). `--rr-depth` measures every spp once per
depth from which Russian roulette may end paths (references start it at volpath's own depth 5,
whatever the default: roulette does not change the image the samples converge to, and their
cache stays valid). The load average is printed: other
processes share the cores.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from synthglass.render import ROULETTE_DEPTH, VOLPATH_RR_DEPTH  # constants only: no Mitsuba import

FAMILIES = ["default", "office", "corridor", "shopfront", "atrium", "stair", "curtain_wall",
            "meeting_room", "layered", "skylight"]
PASS_SPP = 128
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
# A firefly: decoded luminance above this multiple of the reference's and above FIREFLY_FLOOR.
FIREFLY_RATIO, FIREFLY_FLOOR = 4.0, 0.25
# The full reference's noise in dB above its two halves' PSNR: their difference has 4x its variance.
HALVES_TO_FULL_DB = 10.0 * np.log10(4.0)


def psnr(image: np.ndarray, reference: np.ndarray, mask: np.ndarray | None = None) -> float:
    """PSNR in dB of two uint8 images (peak 255) over `mask` (all pixels: None); NaN if empty."""
    error = (image.astype(np.float64) - reference.astype(np.float64)) ** 2
    if mask is not None:
        if not mask.any():
            return float("nan")
        error = error[mask]
    mse = float(np.mean(error))
    return float("inf") if mse == 0 else float(10.0 * np.log10(255.0 ** 2 / mse))


def without_reference_noise(measured: float, halves: float) -> float:
    """PSNR against the noise-free image, estimated from one against a noisy reference.

    The reference's noise is independent of the measured image's error, so their mean squared
    errors add; the full reference's noise is a quarter of its two halves' squared difference
    (6 dB above their PSNR). NaN where the reference's noise explains the whole error.
    """
    error = 10.0 ** (-measured / 10.0) - 10.0 ** (-(halves + HALVES_TO_FULL_DB) / 10.0)
    return float(-10.0 * np.log10(error)) if error > 0 else float("nan")


def firefly_share(image: np.ndarray, reference: np.ndarray) -> float:
    from synthglass.render.tonemap import srgb_to_linear

    luminance = srgb_to_linear(image) @ LUMINANCE
    limit = np.maximum(FIREFLY_RATIO * (srgb_to_linear(reference) @ LUMINANCE), FIREFLY_FLOOR)
    return float(np.mean(luminance > limit))


def scene_key(scene, args) -> str:
    """A hash of what Mitsuba loads for this scene (geometry, materials, lights, camera)."""
    from synthglass.render.scene_spec import scene_spec

    spec = scene_spec(scene, args.width, args.height, 1, args.max_depth, 0, VOLPATH_RR_DEPTH)
    digest = hashlib.sha256()
    for mesh in spec.meshes:
        digest.update(mesh.id.encode() + mesh.bsdf.encode() + repr(mesh.emitter).encode())
        digest.update(np.ascontiguousarray(mesh.vertices).tobytes())
    for image in spec.images.values():
        digest.update(np.ascontiguousarray(image).tobytes())
    digest.update(repr((spec.bsdfs, spec.emitters, spec.sensor, spec.integrator)).encode())
    return digest.hexdigest()[:16]


def render_code_key() -> str:
    """A hash of synthglass/render/*.py: the code that makes a row's image from a scene."""
    from synthglass import render

    digest = hashlib.sha256()
    for path in sorted(Path(render.__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()[:12]


def reference_passes(scene, args, folder: Path, seed: int, template) -> tuple[list[np.ndarray], float]:
    """The reference's 128-spp linear passes (cached one by one) and the seconds spent on new ones."""
    from synthglass.render.mitsuba import render_scene

    passes, seconds = [], 0.0
    for k in range(max(2, args.reference_spp // PASS_SPP)):
        path = folder / f"pass_{k:03d}.npy"
        if not path.is_file():
            start = time.perf_counter()
            linear = render_scene(scene, args.width, args.height, PASS_SPP, args.max_depth,
                                  seed=(seed + 7919 * (k + 1)) % 2**32, template=template,
                                  rr_depth=VOLPATH_RR_DEPTH)["rgb_linear"]
            seconds += time.perf_counter() - start
            np.save(folder / f".pass_{k:03d}.npy", linear)
            os.replace(folder / f".pass_{k:03d}.npy", path)
        passes.append(np.load(path))
    return passes, seconds


def measure(scene, args, spp: int, rr_depth: int, seed: int, reference: np.ndarray, glass: np.ndarray,
            template) -> dict:
    """One image's seconds (wall), core-seconds (this process's CPU time, all its threads: less
    sensitive to other processes than wall time), PSNRs and firefly share, plain and denoised."""
    import mitsuba as mi

    from synthglass.render.denoise import denoise_hdr
    from synthglass.render.mitsuba import _pixel_means, render_scene, specular_guides
    from synthglass.render.tonemap import tonemap_srgb8

    cpu = [time.process_time()]
    rendered = render_scene(scene, args.width, args.height, spp, args.max_depth, seed=seed, guides=True,
                            template=template, rr_depth=rr_depth)
    cpu.append(time.process_time())
    # The guide pass once more on its own, for its CPU time (render_scene times it only on the wall).
    rays = template.frozen("guides", specular_guides)(template.scene, mi.UInt32(seed), args.width, args.height)
    [_pixel_means(values, args.width, args.height) for values in rays]
    cpu.append(time.process_time())
    timings = rendered["timings"]
    start = time.perf_counter()
    denoised = tonemap_srgb8(denoise_hdr(rendered["rgb_linear"], rendered["albedo"], rendered["normal"]), 0.0)
    oidn_s = time.perf_counter() - start
    cpu.append(time.process_time())
    plain_s = timings["load_s"] + timings["render_s"] + timings["tonemap_s"]
    guides_cpu, oidn_cpu = cpu[2] - cpu[1], cpu[3] - cpu[2]
    row = {"render_s": timings["render_s"], "guides_s": timings["guides_s"], "oidn_s": oidn_s,
           "load": os.getloadavg()[0]}
    for mode, image, seconds, core_s in (
            ("plain", rendered["rgb"], plain_s, cpu[1] - cpu[0] - guides_cpu),
            ("denoised", denoised, plain_s + timings["guides_s"] + oidn_s, cpu[1] - cpu[0] + oidn_cpu)):
        row[mode] = {"s": seconds, "core_s": core_s, "psnr": psnr(image, reference),
                     "psnr_glass": psnr(image, reference, glass), "fireflies": firefly_share(image, reference)}
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--family", action="append", default=None, help="a family (repeatable; default all ten)")
    parser.add_argument("--scenes", type=int, default=3, help="scenes per family (sample indices 0..)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=256)
    parser.add_argument("--max-depth", type=int, default=12)
    parser.add_argument("--spp", default="4,8,16,32,64")
    parser.add_argument("--reference-spp", type=int, default=1024)
    parser.add_argument("--rr-depth", default=None,
                        help="comma-separated depths from which Russian roulette may end paths "
                             "(default: the render setting's default only)")
    parser.add_argument("--cache", type=Path, default=Path.home() / ".cache" / "synthglass" / "quality")
    parser.add_argument("--references-only", action="store_true", help="render the references and stop")
    parser.add_argument("--variant", default=None)
    parser.add_argument("--markdown", default=None, help="also write the report to this file")
    args = parser.parse_args()
    families = args.family or FAMILIES
    spps = [int(s) for s in args.spp.split(",")]
    depths = [int(d) for d in args.rr_depth.split(",")] if args.rr_depth else [ROULETTE_DEPTH]
    settings = [(spp, depth) for spp in spps for depth in depths]
    load_start = os.getloadavg()

    from synthglass import family_config
    from synthglass.job.worker import RenderWorker
    from synthglass.labels.compute import compute_labels
    from synthglass.render.denoise import denoise_hdr
    from synthglass.render.mitsuba import render_scene, reserve_scenes
    from synthglass.render.tonemap import tonemap_srgb8
    from synthglass.resources import scene_file
    from synthglass.scene import build_scene
    from synthglass.seeds import render_seed, scene_rng

    # Selects the variant; its template renders every image below (its family is not used).
    worker = RenderWorker(str(scene_file(families[0])), args.variant, None)
    template = worker.template
    cases = []  # (family, index, scene, seed, folder)
    for family in families:
        loaded = family_config.load_family(scene_file(family))
        for index in range(args.scenes):
            scene = build_scene(loaded, scene_rng(args.seed, index))
            folder = args.cache / (f"{family}-{index}-s{args.seed}-{args.width}x{args.height}-"
                                   f"d{args.max_depth}-{scene_key(scene, args)}")
            folder.mkdir(parents=True, exist_ok=True)
            cases.append((family, index, scene, render_seed(args.seed, index), folder))

    references, reference_s = {}, {}
    for family, index, scene, seed, folder in cases:
        passes, seconds = reference_passes(scene, args, folder, seed, template)
        if seconds:
            reference_s[(family, index)] = seconds
        halves = [tonemap_srgb8(np.mean(passes[part::2], axis=0), 0.0) for part in (0, 1)]
        glass = compute_labels(scene, args.width, args.height).instances > 0
        references[(family, index)] = (tonemap_srgb8(np.mean(passes, axis=0), 0.0), glass,
                                       psnr(halves[0], halves[1]), psnr(halves[0], halves[1], glass))
        print(f"reference {family} {index} ready ({seconds:.0f} s new)", file=sys.stderr, flush=True)
    if args.references_only:
        return 0

    rows: dict = {}
    code = render_code_key()

    def row_path(folder: Path, spp: int, depth: int) -> Path:
        # Volpath's own depth keeps the name rows had before the setting existed.
        depth_part = "" if depth == VOLPATH_RR_DEPTH else f"_rr{depth}"
        return folder / f"row_{args.reference_spp}_{spp}{depth_part}_{code}.json"

    for spp, depth in settings:
        todo = [case for case in cases if not row_path(case[4], spp, depth).is_file()]
        if todo:
            reserve_scenes(template, [case[2] for case in todo], args.width, args.height, spp, args.max_depth,
                           depth)
            # Untimed: the first render compiles, the first two guide passes record their frozen
            # kernels (the first fill after a build changes sizes), the first denoise loads OIDN.
            for seed in (1, 2):
                warm = render_scene(todo[0][2], args.width, args.height, spp, args.max_depth, seed=seed, guides=True,
                                    template=template, rr_depth=depth)
                denoise_hdr(warm["rgb_linear"], warm["albedo"], warm["normal"])
        for family, index, scene, seed, folder in cases:
            path = row_path(folder, spp, depth)
            if not path.is_file():
                reference, glass = references[(family, index)][:2]
                path.write_text(json.dumps(measure(scene, args, spp, depth, seed, reference, glass, template)))
                print(f"{family} {index} {spp} spp rr_depth {depth} done", file=sys.stderr, flush=True)
            rows[(family, index, spp, depth)] = json.loads(path.read_text())

    load_end = os.getloadavg()
    lines = [
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, python "
        f"{platform.python_version()}; variant {worker.variant}; "
        f"date {datetime.datetime.now().isoformat(timespec='minutes')}",
        f"command: python benchmarks/quality.py {' '.join(sys.argv[1:])}; renderer source {code}",
        f"load average (1/5/15 min) at start {' / '.join(f'{v:.2f}' for v in load_start)}, at end "
        f"{' / '.join(f'{v:.2f}' for v in load_end)}; 1-min load over the measured renders "
        f"{min(r['load'] for r in rows.values()):.1f}..{max(r['load'] for r in rows.values()):.1f} "
        "(other processes share these cores: times are upper bounds)",
        "",
        f"{args.scenes} scene(s) per family (indices 0..{args.scenes - 1}, seed {args.seed}), {args.width}x{args.height}, "
        f"sensor effects off, against a {args.reference_spp} spp reference; means over each family's scenes. "
        "core-s: CPU seconds of this process (all threads); \"vs 64 plain\": x those of 64 spp without "
        "denoising on the same scenes.",
        "",
        "| family | spp | rr_depth | denoise | s / image | core-s / image | core-s vs 64 plain | PSNR dB | PSNR glass dB | "
        "without the reference's noise, whole / glass dB | firefly share |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def mean(values):
        values = [v for v in values if np.isfinite(v)]
        return float(np.mean(values)) if values else float("nan")

    for family in families:
        indices = [index for f, index, *_ in cases if f == family]
        base = (mean([rows[(family, i, 64, depths[0])]["plain"]["core_s"] for i in indices])
                if 64 in spps else float("nan"))
        for spp, depth in settings:
            for mode in ("plain", "denoised"):
                cells = [rows[(family, i, spp, depth)][mode] for i in indices]
                core_s = mean([c["core_s"] for c in cells])
                clean = [without_reference_noise(c["psnr"], references[(family, i)][2])
                         for c, i in zip(cells, indices)]
                clean_glass = [without_reference_noise(c["psnr_glass"], references[(family, i)][3])
                               for c, i in zip(cells, indices)]
                lines.append(
                    f"| {family} | {spp} | {depth} | {'OIDN' if mode == 'denoised' else 'no'} | {mean([c['s'] for c in cells]):.2f} | "
                    f"{core_s:.2f} | {core_s / base:.2f} | {mean([c['psnr'] for c in cells]):.2f} | "
                    f"{mean([c['psnr_glass'] for c in cells]):.2f} | {mean(clean):.2f} / {mean(clean_glass):.2f} | "
                    f"{mean([c['fireflies'] for c in cells]):.1e} |")
    lines += ["", "| family | reference: PSNR of its two halves, whole / glass dB | its own noise at about "
              "(+6 dB), whole / glass | new reference s per image |", "|---|---|---|---|"]
    for family in families:
        cells = [references[(f, i)] for f, i, *_ in cases if f == family]
        whole, glass = mean([c[2] for c in cells]), mean([c[3] for c in cells])
        spent = [reference_s[key] for key in reference_s if key[0] == family]
        lines.append(f"| {family} | {whole:.2f} / {glass:.2f} | {whole + HALVES_TO_FULL_DB:.1f} / "
                     f"{glass + HALVES_TO_FULL_DB:.1f} | "
                     f"{(f'{np.mean(spent):.0f}' if spent else 'cached')} |")
    lines += ["", "Two independent halves differ by twice the variance of one; the full reference has half "
              "of it, so its own noise sits 6 dB above the halves' PSNR: rows near it are limited by the "
              "reference. \"Without the reference's noise\" subtracts that noise's squared error from the "
              "measured one, scene by scene (an estimate; a scene whose error the noise explains entirely "
              "is left out of the mean).", ""]
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
