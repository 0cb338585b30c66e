"""`synthglass predict`: glass mask, depth, planes, overlay and point cloud for images."""

from __future__ import annotations

import argparse
from pathlib import Path

from synthglass.engine.instances import InstanceSettings
from synthglass.errors import UserError

NAME = "predict"
HELP = "predict glass (mask PNG, depth EXR, planes JSON, overlay PNG, PLY point cloud) in images"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("images", type=Path, nargs="+", metavar="IMAGE", help="RGB images (PNG, JPEG, ...)")
    parser.add_argument("--ckpt", type=Path, required=True, help="checkpoint written by synthglass train")
    camera = parser.add_mutually_exclusive_group()
    camera.add_argument("--camera", type=Path, default=None,
                        help="intrinsics: a camera.json (K, width, height) or a GS3D *_camera_config.json")
    camera.add_argument("--fov-x-deg", type=float, default=None,
                        help="horizontal field of view in degrees (principal point at the centre)")
    parser.add_argument("--out", type=Path, default=Path("predictions"), help="output folder (default predictions/)")
    parser.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads (default all cores)")
    parser.add_argument("--min-pixels", type=int, default=50, help="smallest glass instance in pixels (default 50)")


def run(args: argparse.Namespace) -> int:
    import torch

    from synthglass.engine.predict import predict  # deferred: loads torch

    if args.threads is not None:
        if args.threads < 1:
            raise UserError(f"--threads must be >= 1, got {args.threads}")
        torch.set_num_threads(args.threads)
    if args.min_pixels < 1:
        raise UserError(f"--min-pixels must be >= 1, got {args.min_pixels}")
    summaries = predict(args.ckpt, args.images, args.out, args.camera, args.fov_x_deg, args.device,
                        InstanceSettings(min_pixels=args.min_pixels))
    for summary in summaries:
        print(f"{summary['image']}: {summary['glass_pixels']} glass pixels, {summary['instances']} plane "
              f"instance(s) -> {args.out}/")
    return 0
