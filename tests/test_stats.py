"""`synthglass stats` on a small real run (and its GS3D export): counts equal to those computed here
directly from the label files, the files it writes, and one-line errors for bad input."""

from __future__ import annotations

import csv
import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import OpenEXR
import pytest
from PIL import Image

from synthglass.cli import main

TINY = ["--width", "64", "--height", "48", "--spp", "2", "--no-progress"]
N = 4


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("stats") / "run"
    assert main(["render", "--n", str(N), "--seed", "3", "--out", str(out), *TINY]) == 0
    return out


def labels_of(folder: Path) -> dict:
    """Per-image quantities straight from the label files (PIL, OpenEXR, json): plane ids of the
    pane ids present in instances.png, glass depth over depth.exr `glass` > 0, kinds of those panes."""
    instances = np.array(Image.open(folder / "instances.png"))
    panes = {plane["id"]: plane for plane in json.loads((folder / "planes.json").read_text())["planes"]}
    present = [int(pane_id) for pane_id in np.unique(instances) if pane_id != 0]
    with OpenEXR.File(str(folder / "depth.exr"), separate_channels=True) as exr_file:
        glass = np.array(exr_file.channels()["glass"].pixels, dtype=np.float32)
    meta = json.loads((folder / "meta.json").read_text())
    depth = glass[glass > 0]
    return {
        "planes": len({panes[pane_id]["plane_id"] for pane_id in present}),
        "panes": len(present),
        "kinds": Counter(panes[pane_id]["kind"] for pane_id in present),
        "depth": (float(depth.min()), float(depth.max())) if depth.size else None,
        "lighting": meta["lighting"],
        "environment": meta["environment"],
    }


def test_stats_match_counts_from_the_label_files(run, capsys):
    assert main(["stats", str(run), "--no-progress"]) == 0
    assert "4 images" in capsys.readouterr().out
    out = run / "stats"
    assert sorted(p.name for p in out.iterdir()) == ["per_image.csv", "stats.json", "stats.png"]
    summary = json.loads((out / "stats.json").read_text())
    expected = [labels_of(run / f"{index:06d}") for index in range(N)]
    assert summary["format"] == "synthglass/1" and summary["images"] == N

    planes = [e["planes"] for e in expected]
    histogram = summary["planes_per_image"]["histogram"]
    assert {int(k): v for k, v in histogram.items() if v} == dict(Counter(planes))
    assert sum(histogram.values()) == N and len(histogram) == max(planes) + 1
    assert (summary["planes_per_image"]["min"], summary["planes_per_image"]["max"]) == (min(planes), max(planes))
    assert summary["panes_per_image"]["mean"] == pytest.approx(np.mean([e["panes"] for e in expected]))

    ranges = [e["depth"] for e in expected if e["depth"] is not None]
    depth = summary["glass_depth_m"]
    assert summary["images_with_glass_depth"] == len(ranges)
    assert depth["min"] == min(low for low, _ in ranges) and depth["max"] == max(high for _, high in ranges)
    assert depth["per_image_span"]["mean"] == pytest.approx(np.mean([high - low for low, high in ranges]))
    # Histogram of per-image maxima: 0.5 m bins from 0.
    bins = Counter(math.floor(high / 0.5) for _, high in ranges)
    counts = depth["per_image_max"]["histogram"]["counts"]
    assert {i: c for i, c in enumerate(counts) if c} == dict(bins)
    assert depth["per_image_max"]["histogram"]["edges_m"][:3] == [0.0, 0.5, 1.0]

    kinds = sum((e["kinds"] for e in expected), Counter())
    assert summary["pane_kinds"]["counts"] == dict(kinds)
    total = sum(kinds.values())
    assert summary["pane_kinds"]["shares"] == pytest.approx({k: v / total for k, v in kinds.items()})
    lighting = Counter(e["lighting"] for e in expected)
    assert summary["lighting"]["counts"] == dict(lighting)
    assert summary["lighting"]["shares"] == pytest.approx({k: v / N for k, v in lighting.items()})
    assert summary["environment"]["counts"] == dict(Counter(e["environment"] for e in expected))

    with open(out / "per_image.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["name"] for row in rows] == [f"{index:06d}" for index in range(N)]
    for row, e in zip(rows, expected):
        assert int(row["planes"]) == e["planes"] and int(row["panes"]) == e["panes"]
        if e["depth"] is not None:
            assert (float(row["depth_min_m"]), float(row["depth_max_m"])) == pytest.approx(e["depth"])

    with Image.open(out / "stats.png") as figure:
        assert figure.format == "PNG" and figure.width > 600 and figure.height > 400


def test_stats_of_the_gs3d_export_agree_and_report_unknown_kinds(run, tmp_path):
    gs3d = tmp_path / "gs3d"
    assert main(["export", str(run), "--to", "gs3d", "--out", str(gs3d), "--test-fraction", "0.5",
                 "--no-progress"]) == 0
    out = tmp_path / "real-stats"
    assert main(["stats", str(gs3d), "--out", str(out), "--no-progress"]) == 0
    summary = json.loads((out / "stats.json").read_text())
    expected = [labels_of(run / f"{index:06d}") for index in range(N)]
    assert summary["format"] == "GS3D" and summary["images"] == N
    histogram = summary["planes_per_image"]["histogram"]
    assert {int(k): v for k, v in histogram.items() if v} == dict(Counter(e["planes"] for e in expected))
    ranges = [e["depth"] for e in expected if e["depth"] is not None]
    assert summary["glass_depth_m"]["min"] == min(low for low, _ in ranges)
    assert summary["glass_depth_m"]["max"] == max(high for _, high in ranges)
    assert summary["lighting"]["shares"] == {"unknown": 1.0}
    assert summary["environment"]["shares"] == {"unknown": 1.0}
    assert set(summary["pane_kinds"]["counts"]) == {"unknown"} and summary["panes_per_image"] is None


def error_line(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    message = capsys.readouterr().err.strip()
    assert message.startswith("synthglass stats: error:") and "\n" not in message
    return message


def test_bad_input_is_a_one_line_error(run, tmp_path, capsys):
    assert "no such folder" in error_line(capsys, ["stats", str(tmp_path / "nowhere")])
    (tmp_path / "empty").mkdir()
    assert "neither a synthglass run" in error_line(capsys, ["stats", str(tmp_path / "empty")])
    (tmp_path / "fresh").mkdir()
    (tmp_path / "fresh" / "config.yaml").write_text("format: synthglass/1\n")
    assert "no finished samples" in error_line(capsys, ["stats", str(tmp_path / "fresh"), "--no-progress"])

    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "config.yaml").write_bytes((run / "config.yaml").read_bytes())
    sample = broken / "000000"
    sample.mkdir()
    for path in (run / "000000").iterdir():
        (sample / path.name).write_bytes(path.read_bytes())
    (sample / "planes.json").write_text("{not json")
    assert "planes.json" in error_line(capsys, ["stats", str(broken), "--no-progress"])

    (tmp_path / "file").write_text("x")
    assert "not a folder" in error_line(capsys, ["stats", str(run), "--out", str(tmp_path / "file"),
                                                 "--no-progress"])


def test_summary_of_hand_made_images_has_the_hand_counted_histograms():
    from synthglass.formats.stats import ImageStats, summarize

    images = [
        ImageStats("a", planes=2, panes=3, glass_pixels=10, depth_min_m=0.07, depth_max_m=17.76,
                   pane_kinds={"window": 2, "door": 1}, lighting="night", environment="indoor"),
        ImageStats("b", planes=5, panes=5, glass_pixels=4, depth_min_m=1.2, depth_max_m=1.3,
                   pane_kinds={"partition": 5}, lighting="day", environment="outdoor"),
        ImageStats("c", planes=0, panes=0, glass_pixels=0, depth_min_m=None, depth_max_m=None,
                   lighting="day", environment="indoor"),
    ]
    summary = summarize(images, "hand", "synthglass/1")
    assert summary["planes_per_image"]["histogram"] == {"0": 1, "1": 0, "2": 1, "3": 0, "4": 0, "5": 1}
    assert summary["images_with_glass"] == 2 and summary["images_with_glass_depth"] == 2
    depth = summary["glass_depth_m"]
    assert (depth["min"], depth["max"]) == (0.07, 17.76)
    assert depth["per_image_span"]["max"] == pytest.approx(17.69)
    counts = depth["per_image_max"]["histogram"]["counts"]
    assert len(counts) == 40 and counts[2] == 1 and counts[35] == 1 and sum(counts) == 2
    assert summary["pane_kinds"]["counts"] == {"door": 1, "partition": 5, "window": 2}
    assert summary["pane_kinds"]["images_with"] == {"door": 1, "partition": 1, "window": 1}
    assert summary["lighting"]["shares"] == pytest.approx({"day": 2 / 3, "night": 1 / 3})
    assert summary["environment"]["counts"] == {"indoor": 2, "outdoor": 1}
    # A depth beyond 20 m widens the bins in 0.5 m steps.
    images[0].depth_max_m = 23.2
    assert summarize(images, "hand", "synthglass/1")["glass_depth_m"]["per_image_max"]["histogram"][
        "edges_m"][-1] == 23.5
