"""Where a sample's render time goes: the template, Dr.Jit's tracing against kernel time, the
instances the kernel dispatches over, what the scene's content costs, and path lengths.

    python benchmarks/render_profile.py [--scene mix] [--n 6] [--width 224 --height 182] [--spp 16]
                                        [--repeats 2] [--no-content] [--no-paths]

One process, one render template sized for `--n` scenes of the family (as a worker sizes it).
Prints markdown tables:
- template: slots per kind (mesh slots with their BSDF class, emitter slots), i.e. the BSDF,
  texture, shape and emitter instances every vectorised call of the kernel is traced over;
- per scene: `mi.render` tracing (Python and Dr.Jit building the kernel), kernel execution (Dr.Jit's
  kernel history), compile time, Msamples/s of the kernel; the minimum over `--repeats`, because
  this machine's speed varies by up to 2x from run to run;
- content: each scene rendered plainly (`load_spec`, no template) with one thing changed, as the
  kernel's execution time relative to the unchanged scene: glass removed, opaque materials made
  plain diffuse (and each kind alone: principled plastics or conductors made diffuse, bitmap
  textures made their mean colour), area lights removed, the environment made a constant colour, max_depth 8 and 6,
  the `path` integrator (not a choice: it passes no direct light through glass);
- paths: the distribution of path lengths under BSDF sampling with volpath's Russian roulette
  (from depth 5, survival min(max throughput * eta^2, 0.95)), per pixel sample and per SIMD
  packet of 16 neighbouring samples (a packet of the megakernel runs until its longest path ends).
"""

from __future__ import annotations

import argparse
import copy
import datetime
import gc
import os
import platform
import sys
import time

import numpy as np

PACKET = 16


def _kernel_seconds(history) -> tuple[float, float]:
    """(execution, compile) seconds of Dr.Jit's kernel history entries."""
    execution = sum(h.get("execution_time", 0.0) for h in history) / 1000.0
    compile_s = sum(h.get("codegen_time", 0.0) + h.get("backend_time", 0.0) for h in history) / 1000.0
    return execution, compile_s


def _render_timed(mi, dr, scene, spp: int, seed: int) -> dict:
    dr.kernel_history()
    start = time.perf_counter()
    image = mi.render(scene, spp=spp, seed=seed)
    traced = time.perf_counter()
    pixels = np.array(image)
    done = time.perf_counter()
    execution, compile_s = _kernel_seconds(dr.kernel_history())
    return {"trace_s": traced - start, "run_s": done - traced, "exec_s": execution, "compile_s": compile_s,
            "mean": float(pixels[..., :3].mean())}


def _layout_table(template) -> list[str]:
    rows = ["| slots | kind | emitter | vertices, faces per slot |", "|---|---|---|---|"]
    for kind, count in template.layout.meshes.items():
        structure = kind.bsdf[0]
        label = structure[:90] + ("..." if len(structure) > 90 else "")
        rows.append(f"| {count} | `{label}` | {'area' if kind.emitter else ''} | {template.layout.sizes[kind]} |")
    for kind, count in template.layout.emitters.items():
        rows.append(f"| {count} | emitter `{kind.category}` | yes | |")
    meshes = sum(template.layout.meshes.values())
    emitters = sum(template.layout.emitters.values()) + sum(
        n for k, n in template.layout.meshes.items() if k.emitter is not None)
    textures = sum(n * k.bsdf[0].count("bitmap") for k, n in template.layout.meshes.items())
    rows.append(f"\n{meshes} shapes and BSDFs, {textures} bitmap textures, {emitters} emitters; "
                f"{len(template.layout.meshes)} mesh kinds")
    return rows


def _without(spec, change: str):
    """A copy of `spec` with one thing of its content changed (see the module doc)."""
    from synthglass.render.scene_spec import MeshSpec

    changed = copy.copy(spec)
    if change == "no glass":
        changed.meshes = [m for m in spec.meshes if not m.id.startswith("pane_")]
    elif change == "plain diffuse opaque":
        glass = {"thindielectric", "dielectric", "roughdielectric", "principledthin"}
        changed.bsdfs = {key: (value if value.get("type") in glass or key.startswith("emitter")
                               else {"type": "diffuse"}) for key, value in spec.bsdfs.items()}
    elif change in ("plastic as diffuse", "metal as diffuse", "textures as colours"):
        changed.bsdfs = {key: _opaque_changed(value, change, spec.images) for key, value in spec.bsdfs.items()}
    elif change == "no area lights":
        changed.meshes = [m if m.emitter is None or m.id == "pad_light" else
                          MeshSpec(m.id, m.vertices, m.faces, m.uvs, m.bsdf, None) for m in spec.meshes]
    elif change == "constant environment":
        changed.emitters = {key: ({"type": "constant"} if value.get("type") == "envmap" else value)
                            for key, value in spec.emitters.items()}
    elif change.startswith("max_depth"):
        changed.integrator = {**spec.integrator, "max_depth": int(change.split()[1])}
    elif change == "path integrator":
        changed.integrator = {**spec.integrator, "type": "path"}
    else:
        raise ValueError(change)
    return changed


def _opaque_changed(bsdf: dict, change: str, images: dict) -> dict:
    """One kind of opaque material changed (`twosided` wrappers of `scene_spec.opaque_bsdf`):
    principled plastics, or (rough) conductors, made diffuse of the same colour or texture; or
    every bitmap texture made its mean colour."""
    if bsdf.get("type") != "twosided":
        return bsdf
    inner = bsdf["material"]
    kind = inner.get("type")
    if change == "plastic as diffuse" and kind == "principled":
        inner = {"type": "diffuse", "reflectance": inner["base_color"]}
    elif change == "metal as diffuse" and kind in ("conductor", "roughconductor"):
        inner = {"type": "diffuse", "reflectance": inner["specular_reflectance"]}
    elif change == "textures as colours":
        inner = {key: _mean_colour(value, images) for key, value in inner.items()}
    return {**bsdf, "material": inner}


def _mean_colour(value, images: dict):
    """A `bitmap` texture plugin dict (its image in `images`, SceneSpec.images) as its mean RGB;
    anything else as it is."""
    from synthglass.render.scene_spec import RGB

    if isinstance(value, dict) and value.get("type") == "bitmap":
        mean = np.asarray(images[value["bitmap"].key], dtype=np.float64).reshape(-1, 3).mean(axis=0)
        return RGB(tuple(float(v) for v in mean))
    return value


CHANGES = ("no glass", "plain diffuse opaque", "plastic as diffuse", "metal as diffuse", "textures as colours",
           "no area lights", "constant environment", "max_depth 8",
           "max_depth 6", "path integrator")


def _path_lengths(mi, dr, scene, width: int, height: int, spp: int, max_depth: int, seed: int) -> np.ndarray:
    """Depth at which each of width*height*spp BSDF-sampled paths ends (volpath's roulette rule)."""
    count = width * height * spp
    sensor = scene.sensors()[0]
    sampler = mi.load_dict({"type": "independent", "seed": seed})
    sampler.seed(seed, count)
    lane = dr.arange(mi.UInt32, count)
    pixel = lane // spp
    film = mi.Point2f((mi.Float(pixel % width) + sampler.next_1d()) / width,
                      (mi.Float(pixel // width) + sampler.next_1d()) / height)
    ray, _ = sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), film, mi.Point2f(0.5, 0.5))
    throughput, eta = mi.Spectrum(1.0), mi.Float(1.0)
    active = mi.Bool(True)
    depth = np.zeros(count, dtype=np.int32)
    context = mi.BSDFContext()
    for bounce in range(max_depth):
        si = scene.ray_intersect(ray, active)
        active &= si.is_valid()
        depth += np.array(active, dtype=np.int32)
        bsdf = si.bsdf(ray)
        sample, weight = bsdf.sample(context, si, sampler.next_1d(), sampler.next_2d(), active)
        throughput *= weight
        eta *= sample.eta
        active &= dr.any(throughput != 0.0)
        if bounce + 1 >= 5:  # volpath's rr_depth
            q = dr.minimum(dr.max(throughput) * eta * eta, 0.95)
            survive = sampler.next_1d() < q
            throughput /= dr.select(survive, q, 1.0)
            active &= survive
        ray = si.spawn_ray(si.to_world(sample.wo))
        dr.eval(ray, throughput, eta, active)
    return depth


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", default="mix")
    parser.add_argument("--n", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=224)
    parser.add_argument("--height", type=int, default=182)
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--max-depth", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--no-content", action="store_true", help="skip the content table")
    parser.add_argument("--no-paths", action="store_true", help="skip the path-length table")
    args = parser.parse_args()

    from synthglass.job.worker import RenderWorker
    from synthglass.resources import scene_file

    worker = RenderWorker(str(scene_file(args.scene)), None, None)
    import drjit as dr
    import mitsuba as mi

    from synthglass.render.mitsuba import load_spec, reserve_scenes
    from synthglass.render.scene_spec import scene_spec
    from synthglass.scene import build_scene
    from synthglass.seeds import scene_rng

    width, height, spp, depth = args.width, args.height, args.spp, args.max_depth
    samples = width * height * spp
    load_start = os.getloadavg()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}, "
          f"variant {mi.variant()}, Dr.Jit {dr.__version__}, Mitsuba {mi.__version__}; {datetime.datetime.now():%Y-%m-%d %H:%M}")
    print(f"command: python benchmarks/render_profile.py {' '.join(sys.argv[1:])}")
    scenes = [build_scene(worker.family, scene_rng(args.seed, i)) for i in range(args.n)]
    start = time.perf_counter()
    reserve_scenes(worker.template, scenes, width, height, spp, depth)
    print(f"\n{args.scene}, {args.n} scenes (seed {args.seed}), {width}x{height}, {spp} spp, max_depth {depth}; "
          f"template sized in {time.perf_counter() - start:.1f} s\n")
    print("\n".join(_layout_table(worker.template)))

    dr.set_flag(dr.JitFlag.KernelHistory, True)
    print("\n| scene | family | shapes | BSDFs | textures | emitters | trace s | kernel s | compile s "
          "| Msamples/s (kernel) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    traced = []
    for index, scene in enumerate(scenes):
        spec = scene_spec(scene, width, height, spp, depth, index)
        runs = []
        for _ in range(args.repeats + 1):  # the first run of a scene may trace more (first fill)
            runs.append(_render_timed(mi, dr, worker.template.load(spec), spp, index))
        best = {key: min(r[key] for r in runs[1:]) for key in ("trace_s", "exec_s", "compile_s")}
        traced.append(best)
        emitters = len(spec.emitters) + sum(m.emitter is not None for m in spec.meshes)
        print(f"| {index} | {scene.family} | {len(spec.meshes)} | {len(spec.bsdfs)} | {len(spec.images)} | {emitters} "
              f"| {best['trace_s']:.2f} | {best['exec_s']:.2f} | {best['compile_s']:.2f} "
              f"| {samples / best['exec_s'] / 1e6:.2f} |")
    print(f"| median | | | | | | {np.median([t['trace_s'] for t in traced]):.2f} "
          f"| {np.median([t['exec_s'] for t in traced]):.2f} | | "
          f"{np.median([samples / t['exec_s'] / 1e6 for t in traced]):.2f} |")
    worker.close()

    if not args.no_content:
        print("\nKernel time with one thing changed, relative to the scene as it is (plain loads, "
              f"minimum of {args.repeats}):\n")
        print("| scene | family | as is, s | " + " | ".join(CHANGES) + " |")
        print("|---|---|---|" + "---|" * len(CHANGES))
        ratios = {change: [] for change in CHANGES}
        for index, scene in enumerate(scenes):
            spec = scene_spec(scene, width, height, spp, depth, index)
            cells = []
            for change in (None, *CHANGES):
                variant = spec if change is None else _without(spec, change)
                times = []
                for _ in range(args.repeats):
                    mi_scene = load_spec(variant)
                    times.append(_render_timed(mi, dr, mi_scene, spp, index)["exec_s"])
                    del mi_scene
                    gc.collect()
                cells.append(min(times))
            for change, value in zip(CHANGES, cells[1:]):
                ratios[change].append(value / cells[0])
            print(f"| {index} | {scene.family} | {cells[0]:.2f} | "
                  + " | ".join(f"{value / cells[0]:.2f}" for value in cells[1:]) + " |")
        print("| median | | | " + " | ".join(f"{np.median(ratios[c]):.2f}" for c in CHANGES) + " |")

    if not args.no_paths:
        print("\nPath lengths (BSDF sampling, volpath's roulette), share of pixel samples and of "
              f"{PACKET}-sample packets by the depth at which they end:\n")
        print("| scene | family | mean | per sample: 1-2 | 3-4 | 5-8 | 9+ | packet max: 1-2 | 3-4 | 5-8 | 9+ "
              "| packet work / sample work |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        bins = [(0, 2), (3, 4), (5, 8), (9, 99)]
        for index, scene in enumerate(scenes):
            mi_scene = load_spec(scene_spec(scene, width, height, 1, depth, index))
            lengths = _path_lengths(mi, dr, mi_scene, width, height, spp, depth, index)
            del mi_scene
            gc.collect()
            packets = lengths[: len(lengths) // PACKET * PACKET].reshape(-1, PACKET).max(axis=1)
            share = [np.mean((lengths >= lo) & (lengths <= hi)) for lo, hi in bins]
            packet_share = [np.mean((packets >= lo) & (packets <= hi)) for lo, hi in bins]
            print(f"| {index} | {scene.family} | {lengths.mean():.2f} | "
                  + " | ".join(f"{100 * s:.0f}%" for s in share) + " | "
                  + " | ".join(f"{100 * s:.0f}%" for s in packet_share)
                  + f" | {packets.mean() / max(lengths.mean(), 1e-9):.2f} |")
    load_end = os.getloadavg()
    print("\nload average (1/5/15 min) at start " + " / ".join(f"{v:.2f}" for v in load_start)
          + ", at end " + " / ".join(f"{v:.2f}" for v in load_end))
    return 0


if __name__ == "__main__":
    sys.exit(main())
