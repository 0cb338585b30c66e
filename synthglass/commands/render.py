"""`synthglass render`: the main job — N labelled samples of a scene family."""

from __future__ import annotations

import argparse
from pathlib import Path

from synthglass import family_config, resources
from synthglass.job.run import SAMPLES_PER_WORKER, RenderJob, Shard, run_job
from synthglass.job.worker import RenderSettings

NAME = "render"
HELP = "render N labelled samples of a scene family (resumes an interrupted run)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    defaults = RenderSettings()  # the one place of the render defaults
    parser.add_argument("--n", type=int, required=True, help="number of samples in the run (indices 0..N-1)")
    parser.add_argument("--scene", default=None,
                        help="scene family: a YAML file or a packaged name, see synthglass families "
                             "(default mix)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a field of the scene family (dotted keys, YAML values; repeatable), "
                             "e.g. --set lighting.mode=night --set 'room.width_m=[5, 8]'")
    parser.add_argument("--out", type=Path, default=None, help="run folder (default: renders/<family>)")
    parser.add_argument("--seed", type=int, default=0, help="run seed; sample i uses (seed, i) (default 0)")
    parser.add_argument("--width", type=int, default=defaults.width,
                        help=f"image width in pixels (default {defaults.width})")
    parser.add_argument("--height", type=int, default=defaults.height,
                        help=f"image height in pixels (default {defaults.height})")
    parser.add_argument("--spp", type=int, default=defaults.spp,
                        help=f"samples per pixel (default {defaults.spp}, denoised: chosen in BENCHMARKS.md)")
    parser.add_argument("--max-depth", type=int, default=defaults.max_depth,
                        help=f"longest light path (default {defaults.max_depth})")
    parser.add_argument("--rr-depth", type=int, default=defaults.rr_depth,
                        help=f"path depth from which Russian roulette may end paths (default "
                             f"{defaults.rr_depth}; earlier: cheaper, noisier; BENCHMARKS.md)")
    parser.add_argument("--variant", default=None,
                        help="Mitsuba variant: auto (default), llvm_ad_rgb, scalar_rgb or cuda_ad_rgb")
    parser.add_argument("--workers", type=int, default=1, help="render processes on this machine (default 1)")
    parser.add_argument("--samples-per-worker", type=int, default=SAMPLES_PER_WORKER,
                        help="replace a worker process after this many samples, to keep memory flat "
                             f"(default {SAMPLES_PER_WORKER})")
    parser.add_argument("--stall-timeout", type=float, default=None,
                        help="seconds without a result before a worker counts as stalled, is stopped and its "
                             "sample retried (default: the larger of 600 s and 10x the slowest sample so far)")
    parser.add_argument("--shard", default="0/1", help="render only shard i of K (i/K), e.g. a Slurm array task")
    parser.add_argument("--threads", type=int, default=None,
                        help="render threads per worker (default: cores / workers; 1 per Ray task)")
    parser.add_argument("--backend", default="local", choices=["local", "ray"],
                        help="local processes (default) or Ray tasks over a cluster")
    parser.add_argument("--address", default=None,
                        help="Ray cluster address (default: start a local Ray cluster)")
    parser.add_argument("--save-scene", action="store_true", help="also write scene.xml and meshes per sample")
    parser.add_argument("--denoise", action=argparse.BooleanOptionalAction, default=True,
                        help="denoise the RGB image with Intel Open Image Denoise (default; labels are "
                             "never denoised); --no-denoise keeps the path tracer's image")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    scene_file = resources.scene_file(args.scene)
    shard = Shard.parse(args.shard)
    out = args.out if args.out is not None else Path("renders") / scene_file.stem
    if args.overrides:
        scene_file = overridden_family(scene_file, args.overrides, out)
    job = RenderJob(
        scene_file=scene_file,
        out=out,
        n=args.n,
        seed=args.seed,
        settings=RenderSettings(
            width=args.width, height=args.height, spp=args.spp, max_depth=args.max_depth,
            rr_depth=args.rr_depth, save_scene=args.save_scene, denoise=args.denoise,
        ),
        variant=args.variant,
        workers=args.workers,
        shard=shard,
        progress=not args.no_progress,
        backend=args.backend,
        ray_address=args.address,
        threads=args.threads,
        samples_per_worker=args.samples_per_worker,
        stall_timeout=args.stall_timeout,
    )
    return run_job(job)


def overridden_family(scene_file: Path, overrides: list[str], out: Path) -> Path:
    """The family of `scene_file` with `--set` overrides, written as a derived family file into
    the run folder (a hidden file named by its content, so every render process, Ray tasks on
    other hosts included, reads the same family). Raises UserError before writing anything."""
    data = family_config.config_to_dict(family_config.load_family(scene_file, overrides))
    return family_config.write_derived_family(out, f".family-{scene_file.stem}", data)
