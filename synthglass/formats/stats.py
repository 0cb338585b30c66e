"""Dataset statistics: the quantities of the paper's dataset statistics figure, for a native run or
a GS3D root, so that a synthetic set can be put beside the real one.

Per image: planes (distinct plane ids with visible pixels), panes (visible pane ids), glass pixels,
the glass depth range (min and max z over pixels with glass depth > 0, metres), pane kinds,
lighting (day/night/...) and environment (indoor/outdoor). A GS3D frame has no pane ids, kinds,
lighting or environment: those are "unknown" there (panes are not counted).

`write_stats(root, out)` writes `stats.json` (counts, histograms, shares, min/max, the paper's
reference numbers), `per_image.csv` and `stats.png` (a figure of six panels).
"""

from __future__ import annotations

import csv
import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synthglass.errors import DataError, UserError
from synthglass.formats import gs3d, native, png

UNKNOWN = "unknown"
# Per-image depth histograms: bins of this width from 0 m, the same for every dataset (comparable).
DEPTH_BIN_M = 0.5
DEPTH_RANGE_M = 20.0
# The real dataset as the paper describes it (section "Dataset Information").
PAPER_REFERENCE = {
    "frames": 1437,
    "planes_per_image": {"min": 1, "max": 10},
    "glass_depth_m": {"min": 0.07, "max": 17.76},
    "night_share_of_scenes": 21 / 50,
}
CSV_COLUMNS = ("name", "family", "lighting", "environment", "planes", "panes", "glass_pixels",
               "depth_min_m", "depth_max_m")


@dataclass
class ImageStats:
    """The statistics of one image. panes is None where unknown (GS3D); depth_min_m and
    depth_max_m are None without labelled glass depth; pane_kinds: visible panes per kind."""

    name: str
    planes: int
    panes: int | None
    glass_pixels: int
    depth_min_m: float | None
    depth_max_m: float | None
    pane_kinds: dict[str, int] = field(default_factory=dict)
    lighting: str = UNKNOWN
    environment: str = UNKNOWN
    family: str = UNKNOWN


def _depth_range(glass_depth: np.ndarray) -> tuple[float | None, float | None]:
    labelled = glass_depth[np.isfinite(glass_depth) & (glass_depth > 0)]
    if labelled.size == 0:
        return None, None
    return float(labelled.min()), float(labelled.max())


# ----------------------------------------------------------------------------- per image


def native_image_stats(folder: Path) -> ImageStats:
    """Statistics of one native sample folder (planes and kinds from planes.json `pixels`)."""
    sample = native.read_sample(folder)
    visible = [plane for plane in sample.planes if int(plane.get("pixels", 0)) > 0]
    depth_min, depth_max = _depth_range(sample.glass_depth)
    return ImageStats(
        name=folder.name,
        planes=len({int(plane["plane_id"]) for plane in visible}),
        panes=len(visible),
        glass_pixels=int(np.count_nonzero(sample.instances)),
        depth_min_m=depth_min,
        depth_max_m=depth_max,
        pane_kinds=dict(Counter(str(plane.get("kind", UNKNOWN)) for plane in visible)),
        lighting=str(sample.meta.get("lighting", UNKNOWN)),
        environment=str(sample.meta.get("environment", UNKNOWN)),
        family=str(sample.meta.get("scene", UNKNOWN)),
    )


def gs3d_image_stats(name: str, folder: Path) -> ImageStats:
    """Statistics of one GS3D frame folder: planes from the mask, depth from depth.txt."""
    files = gs3d.frame_files(folder)
    plane_ids = gs3d.plane_ids_from_mask(png.read_gray8(files["mask"]))
    glass_depth = gs3d.read_text_array(files["depth"]).astype(np.float32)  # as read_frame stores it
    if glass_depth.shape != plane_ids.shape:
        raise DataError(f"{files['depth']}: table is {glass_depth.shape[1]}x{glass_depth.shape[0]}, "
                        f"mask is {plane_ids.shape[1]}x{plane_ids.shape[0]}")
    depth_min, depth_max = _depth_range(glass_depth)
    return ImageStats(
        name=name,
        planes=int(np.count_nonzero(np.unique(plane_ids))),
        panes=None,
        glass_pixels=int(np.count_nonzero(plane_ids)),
        depth_min_m=depth_min,
        depth_max_m=depth_max,
        family=gs3d.sequence_of(name),
    )


# ----------------------------------------------------------------------------- datasets


def detect_format(root: Path) -> str:
    """"synthglass/1" for a native run, "GS3D" for a real-layout root; UserError otherwise."""
    if not root.is_dir():
        raise UserError(f"{root}: no such folder (give a run folder or a GS3D root)")
    if (root / "config.yaml").is_file() or native.list_samples(root):
        return native.FORMAT
    if (root / "train").is_dir() or (root / "test").is_dir():
        return "GS3D"
    raise UserError(f"{root}: neither a synthglass run (config.yaml, 000000/ ...) nor a GS3D root "
                    "(train/, test/)")


def collect_stats(root: Path | str, progress=None) -> tuple[str, list[ImageStats]]:
    """(format, per-image statistics) of every sample of a run or every frame of a GS3D root.

    progress: optional wrapper of an iterable (e.g. tqdm). UserError (DataError for a bad file,
    naming it) when there is nothing to count.
    """
    root = Path(root)
    data_format = detect_format(root)
    wrap = progress or (lambda items: items)
    if data_format == native.FORMAT:
        indices = native.list_samples(root)
        if not indices:
            raise UserError(f"{root}: the run has no finished samples yet")
        images = [native_image_stats(native.sample_folder(root, i)) for i in wrap(indices)]
    else:
        frames = [frame for split in gs3d.SPLITS if (root / split).is_dir()
                  for frame in gs3d.list_frames(root, split)]
        if not frames:
            raise UserError(f"{root}: no frames in train/ or test/")
        images = [gs3d_image_stats(name, folder) for name, folder in wrap(frames)]
    return data_format, images


def _summary_of(values: list[float]) -> dict:
    if not values:
        return {"count": 0, "min": None, "max": None, "mean": None, "median": None}
    array = np.asarray(values, dtype=np.float64)
    # Counts stay integers in the JSON; depths are floats.
    extreme = int if all(isinstance(value, int) for value in values) else float
    return {"count": int(array.size), "min": extreme(min(values)), "max": extreme(max(values)),
            "mean": float(array.mean()), "median": float(np.median(array))}


def _integer_histogram(values: list[int]) -> dict[str, int]:
    """{"0": count, "1": count, ...} from 0 to the largest value, empty bins included."""
    counts = Counter(values)
    return {str(k): counts.get(k, 0) for k in range(max(values, default=-1) + 1)}


def depth_bin_edges(largest: float | None) -> list[float]:
    """Fixed-width bins from 0 m up to max(DEPTH_RANGE_M, largest), in steps of DEPTH_BIN_M."""
    top = max(DEPTH_RANGE_M, math.ceil((largest or 0.0) / DEPTH_BIN_M) * DEPTH_BIN_M)
    count = int(round(top / DEPTH_BIN_M))
    return [round(i * DEPTH_BIN_M, 6) for i in range(count + 1)]


def _depth_histogram(values: list[float], edges: list[float]) -> dict:
    counts, _ = np.histogram(np.asarray(values, dtype=np.float64), bins=np.asarray(edges))
    return {"edges_m": edges, "counts": counts.astype(int).tolist()}


def _shares(labels: list[str]) -> dict:
    counts = Counter(labels)
    total = len(labels)
    return {"counts": dict(sorted(counts.items())),
            "shares": {key: value / total for key, value in sorted(counts.items())}}


def summarize(images: list[ImageStats], source: str, data_format: str) -> dict:
    """The JSON statistics of a dataset from its per-image statistics (see the module docstring)."""
    with_depth = [image for image in images if image.depth_min_m is not None]
    minima = [image.depth_min_m for image in with_depth]
    maxima = [image.depth_max_m for image in with_depth]
    spans = [image.depth_max_m - image.depth_min_m for image in with_depth]
    edges = depth_bin_edges(max(maxima, default=None))
    planes = [image.planes for image in images]
    known_panes = [image.panes for image in images if image.panes is not None]
    kinds = Counter()
    images_with_kind = Counter()
    for image in images:
        kinds.update(image.pane_kinds)
        images_with_kind.update(kind_name for kind_name, count in image.pane_kinds.items() if count > 0)
    if data_format == "GS3D":
        kinds = Counter({UNKNOWN: sum(planes)})
    return {
        "source": source,
        "format": data_format,
        "images": len(images),
        "images_with_glass": sum(1 for image in images if image.glass_pixels > 0),
        "images_with_glass_depth": len(with_depth),
        "planes_per_image": {**_summary_of(planes), "histogram": _integer_histogram(planes)},
        "panes_per_image": ({**_summary_of(known_panes), "histogram": _integer_histogram(known_panes)}
                            if known_panes else None),
        "glass_depth_m": {
            "min": min(minima, default=None),
            "max": max(maxima, default=None),
            "per_image_min": {**_summary_of(minima), "histogram": _depth_histogram(minima, edges)},
            "per_image_max": {**_summary_of(maxima), "histogram": _depth_histogram(maxima, edges)},
            "per_image_span": {**_summary_of(spans), "histogram": _depth_histogram(spans, edges)},
        },
        "pane_kinds": {
            "unit": "planes" if data_format == "GS3D" else "visible panes",
            "counts": dict(sorted(kinds.items())),
            "shares": {name: count / max(1, sum(kinds.values())) for name, count in sorted(kinds.items())},
            "images_with": dict(sorted(images_with_kind.items())),
        },
        "lighting": _shares([image.lighting for image in images]),
        "environment": _shares([image.environment for image in images]),
        "families": _shares([image.family for image in images]),
        "paper_reference": PAPER_REFERENCE,
    }


# ----------------------------------------------------------------------------- files


def _json_text(value, indent: int = 0) -> str:
    """Indented JSON with lists of numbers kept on one line (histograms stay readable)."""
    pad, inner = "  " * indent, "  " * (indent + 1)
    if isinstance(value, dict) and value:
        items = [f"{inner}{json.dumps(str(key))}: {_json_text(item, indent + 1)}"
                 for key, item in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list) and any(isinstance(item, (dict, list)) for item in value):
        return "[\n" + ",\n".join(inner + _json_text(item, indent + 1) for item in value) + "\n" + pad + "]"
    return json.dumps(value, allow_nan=False)


def write_per_image_csv(images: list[ImageStats], path: Path) -> None:
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(CSV_COLUMNS)
        for image in images:
            row = {**image.__dict__}
            writer.writerow(["" if row[key] is None else row[key] for key in CSV_COLUMNS])


def plot_stats(summary: dict, images: list[ImageStats], path: Path) -> None:
    """A PNG of six panels: (a) planes per image, (b) per-image glass depth range, (c) histograms
    of per-image min and max depth, (d) pane kinds, (e) lighting, (f) environment."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    figure = Figure(figsize=(15, 8.5), dpi=100)
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, 3).ravel()
    figure.suptitle(f"{summary['source']} ({summary['format']}, {summary['images']} images)")

    histogram = summary["planes_per_image"]["histogram"]
    axes[0].bar([int(k) for k in histogram], list(histogram.values()), color="tab:blue")
    axes[0].set(title="(a) planes per image", xlabel="planes", ylabel="images")
    axes[0].xaxis.set_major_locator(MaxNLocator(integer=True))
    paper = PAPER_REFERENCE
    axes[0].axvspan(paper["planes_per_image"]["min"] - 0.5, paper["planes_per_image"]["max"] + 0.5,
                    color="grey", alpha=0.12, label="real dataset's range (paper)")
    axes[0].legend()

    ranges = sorted((image.depth_min_m, image.depth_max_m) for image in images
                    if image.depth_min_m is not None)
    if ranges:
        low, high = np.array(ranges).T
        order = np.arange(len(ranges))
        axes[1].vlines(order, low, high, color="tab:green", linewidth=max(0.3, min(3.0, 300 / len(ranges))))
    axes[1].set(title="(b) glass depth range per image (sorted by min)", xlabel="image", ylabel="depth (m)")

    depth = summary["glass_depth_m"]
    for key, colour, label in (("per_image_min", "tab:cyan", "min"), ("per_image_max", "tab:red", "max")):
        edges = np.array(depth[key]["histogram"]["edges_m"])
        axes[2].stairs(depth[key]["histogram"]["counts"], edges, color=colour, label=f"per-image {label}")
    axes[2].set(title="(c) per-image min and max glass depth", xlabel="depth (m)", ylabel="images")
    for value in paper["glass_depth_m"].values():
        axes[2].axvline(value, color="grey", linestyle="--", linewidth=1)
    axes[2].plot([], [], color="grey", linestyle="--", label="real dataset's min, max (paper)")
    axes[2].legend()
    for axis in axes:
        axis.yaxis.set_major_locator(MaxNLocator(integer=True))
    axes[1].yaxis.set_major_locator(MaxNLocator())
    axes[1].xaxis.set_major_locator(MaxNLocator(integer=True))

    for axis, key, title in ((axes[3], "pane_kinds", f"(d) pane kinds ({summary['pane_kinds']['unit']})"),
                             (axes[4], "lighting", "(e) lighting"),
                             (axes[5], "environment", "(f) environment")):
        counts = summary[key]["counts"]
        axis.bar(list(counts), list(counts.values()), color="tab:orange")
        total = max(1, sum(counts.values()))
        for position, value in enumerate(counts.values()):
            axis.annotate(f"{100 * value / total:.0f}%", (position, value), ha="center", va="bottom")
        axis.set(title=title, ylabel="count")
        axis.set_ylim(0, 1.12 * max(counts.values(), default=1))
    figure.tight_layout()
    figure.savefig(path)


def write_stats(root: Path | str, out: Path | str | None = None, progress=None) -> dict:
    """Compute the statistics of a run or GS3D root and write stats.json, per_image.csv and
    stats.png into `out` (default: <root>/stats). Returns the summary."""
    root = Path(root)
    data_format, images = collect_stats(root, progress)
    out = Path(out) if out is not None else root / "stats"
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is an existing file, not a folder")
    summary = summarize(images, str(root), data_format)
    try:
        out.mkdir(parents=True, exist_ok=True)
        text = _json_text(summary) + "\n"
        (out / "stats.json").write_text(text, encoding="utf-8")
        write_per_image_csv(images, out / "per_image.csv")
        plot_stats(summary, images, out / "stats.png")
    except OSError as error:
        raise UserError(f"cannot write the statistics into {out}: {error.strerror or error}") from None
    return summary
