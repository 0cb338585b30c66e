"""`synthglass validate`: clean data passes, each broken rule is reported per sample with exit 1,
and what the GS3D format allows (unnormalised planes, few decimals, odd mask values) passes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from synthglass import cli
from synthglass.formats import validation
from synthglass.formats import exr, gs3d, native
from tests.examples import example_sample
from synthglass.formats.export_gs3d import export_run


def _run(root: Path, count: int = 3) -> Path:
    root.mkdir(parents=True)
    for index in range(count):
        folder = native.sample_folder(root, index)
        folder.mkdir()
        native.write_sample(folder, **example_sample(np.random.default_rng(index), index=index))
    return root


def _validate(path: Path, capsys, *extra) -> tuple[int, str]:
    status = cli.main(["validate", str(path), "--no-progress", *extra])
    return status, capsys.readouterr().out


def test_clean_native_run_and_its_export_pass(tmp_path, capsys):
    run = _run(tmp_path / "run")
    status, out = _validate(run, capsys)
    assert status == 0 and "native" in out and "checked 3 samples" in out and "0 errors" in out
    export_run(run, tmp_path / "gs3d", test_fraction=0.5)
    status, out = _validate(tmp_path / "gs3d", capsys)
    assert status == 0 and "gs3d" in out and "checked 3 samples" in out and "0 errors" in out


def _drop_depth_labels(sample: Path, count: int = 12) -> None:
    """Give `count` glass pixels of a native sample depth 0 (glass without a depth label)."""
    channels = exr.read_exr(sample / "depth.exr")
    glass_depth = channels["glass"].copy()
    rows, columns = np.nonzero(glass_depth)
    glass_depth[rows[:count], columns[:count]] = 0.0
    exr.write_exr(sample / "depth.exr", {"glass": glass_depth, "scene": channels["scene"]})


def test_glass_without_a_depth_label_passes_with_a_note(tmp_path, capsys):
    """A slab's edge seen grazing is glass with depth 0 (CONVENTIONS), as the real format allows."""
    run = _run(tmp_path / "run", count=2)
    _drop_depth_labels(run / "000000")
    report = validation.validate(run)
    assert report.errors == []
    assert [(p.sample, p.check, p.message) for p in report.notes] == [
        ("000000", "depth", "12 glass pixels without depth")]
    status, out = _validate(run, capsys)
    assert status == 0 and "0 errors" in out and "glass pixels without depth" in out
    export_run(run, tmp_path / "gs3d", test_fraction=0.0)
    report = validation.validate(tmp_path / "gs3d")
    assert report.errors == [] and any("12 glass pixels without depth" in p.message for p in report.notes)


def test_broken_native_samples_are_listed_per_sample(tmp_path, capsys):
    run = _run(tmp_path / "run", count=5)
    # 000000: depth off its plane by 1 %.
    channels = exr.read_exr(run / "000000" / "depth.exr")
    exr.write_exr(run / "000000" / "depth.exr", {"glass": channels["glass"] * 1.01, "scene": channels["scene"]})
    # 000001: a plane stored with the non-canonical sign (readable, but not the format).
    planes = json.loads((run / "000001" / "planes.json").read_text())
    planes["planes"][2]["normal"] = [-x for x in planes["planes"][2]["normal"]]
    planes["planes"][2]["d"] = -planes["planes"][2]["d"]
    (run / "000001" / "planes.json").write_text(json.dumps(planes))
    # 000002: centerness above 1.
    centerness = exr.read_exr(run / "000002" / "centerness.exr")["C"]
    exr.write_exr(run / "000002" / "centerness.exr", {"C": centerness * 3})
    # 000003: truncated image.
    data = (run / "000003" / "rgb.png").read_bytes()
    (run / "000003" / "rgb.png").write_bytes(data[: len(data) // 3])
    status, out = _validate(run, capsys)
    assert status == 1
    rows = {line.split()[0]: line for line in out.splitlines() if line[:6].isdigit()}
    assert sorted(rows) == ["000000", "000001", "000002", "000003"]
    assert "depth vs plane" in rows["000000"] and "depth.exr" in rows["000000"]
    assert "plane form" in rows["000001"] and "pane 3: plane is not in canonical sign" in rows["000001"]
    assert "centerness" in rows["000002"] and "outside [0, 1]" in rows["000002"]
    assert "readable" in rows["000003"] and "rgb.png" in rows["000003"]
    assert "4 errors in 4 samples" in out


def _loosen_like_real_data(frame: Path) -> None:
    """What the real format allows: planes scaled and sign-flipped, depth with 3 decimals, a mask
    value below 101."""
    files = gs3d.frame_files(frame)
    planes = json.loads(files["plane"].read_text())
    files["plane"].write_text(json.dumps({key: [-2.5 * x for x in value] for key, value in planes.items()}))
    depth = np.loadtxt(files["depth"])
    np.savetxt(files["depth"], depth, fmt="%.3f")
    from PIL import Image

    mask = np.asarray(Image.open(files["mask"])).copy()
    mask[0, 0] = 40
    Image.fromarray(mask).save(files["mask"])


def test_gs3d_root_tolerates_what_the_format_allows_and_reports_breaks(tmp_path, capsys):
    run = _run(tmp_path / "run", count=4)
    root = tmp_path / "gs3d"
    export_run(run, root, test_fraction=0.0)
    frames = [folder for _, folder in gs3d.list_frames(root, "train")]
    for frame in frames:
        _loosen_like_real_data(frame)
    status, out = _validate(root, capsys)
    assert status == 0 and "0 errors" in out
    assert "note: ids: N pixels hold mask values N..N (read as no glass) (4 samples" in out
    # Now break rules: a mask id without a plane, negative C^2, depth that is not the plane's.
    files = [gs3d.frame_files(frame) for frame in frames]
    planes = json.loads(files[0]["plane"].read_text())
    files[0]["plane"].write_text(json.dumps({"1": planes["1"]}))
    squared = np.loadtxt(files[1]["centerness"])
    squared[5, 5] = -0.5
    np.savetxt(files[1]["centerness"], squared)
    depth = np.loadtxt(files[2]["depth"])
    np.savetxt(files[2]["depth"], depth * 1.05, fmt="%.3f")
    status, out = _validate(root, capsys, "--show-notes")
    assert status == 1
    rows = [line for line in out.splitlines() if line.startswith("train/")]
    names = [f"train/example/{frame.name}" for frame in frames]
    assert any(r.startswith(names[0]) and "readable" in r and "have no plane" in r for r in rows)
    assert any(r.startswith(names[1]) and "centerness" in r and "C^2 outside [0, 1]" in r for r in rows)
    assert any(r.startswith(names[2]) and "depth vs plane" in r for r in rows)
    assert any(r.startswith(names[3]) and "note" in r for r in rows)  # --show-notes lists notes
    assert not any(r.startswith(names[3]) and " error " in r for r in rows)


def test_depth_tolerance_is_a_stated_option(tmp_path, capsys):
    run = _run(tmp_path / "run", count=1)
    channels = exr.read_exr(run / "000000" / "depth.exr")
    exr.write_exr(run / "000000" / "depth.exr", {"glass": channels["glass"] * 1.001, "scene": channels["scene"]})
    assert _validate(run, capsys)[0] == 1
    status, out = _validate(run, capsys, "--depth-rtol", "0.002")
    assert status == 0 and "within 0.002 z + 1e-06 m" in out


def test_a_folder_of_neither_kind_is_a_user_error(tmp_path, capsys):
    (tmp_path / "thing").mkdir()
    assert cli.main(["validate", str(tmp_path / "thing")]) == 2
    assert "neither a native run" in capsys.readouterr().err
    with pytest.raises(Exception):
        validation.detect_kind(tmp_path / "missing")


@pytest.mark.slow
def test_a_real_render_validates_exports_and_loads_the_same_from_both_layouts(tmp_path, capsys):
    import subprocess
    import sys

    import torch

    from synthglass.data.datasets import GS3DDataset, NativeDataset
    from synthglass.data.transforms import evaluation_transform

    run = tmp_path / "run"
    command = [sys.executable, "-m", "synthglass", "render", "--n", "2", "--out", str(run), "--width", "80",
               "--height", "64", "--spp", "4", "--no-progress"]
    subprocess.run(command, check=True, capture_output=True, timeout=300)
    assert _validate(run, capsys)[0] == 0
    assert cli.main(["export", str(run), "--to", "gs3d", "--out", str(tmp_path / "gs3d"), "--test-fraction", "0",
                     "--no-progress"]) == 0
    assert _validate(tmp_path / "gs3d", capsys)[0] == 0
    synthetic = NativeDataset(run, transform=evaluation_transform(70, 56))
    names = [name for name, _ in gs3d.list_frames(tmp_path / "gs3d", "train")]
    real = GS3DDataset(tmp_path / "gs3d", names=names, transform=evaluation_transform(70, 56))
    for position, name in enumerate(names):
        a, b = synthetic[int(name.split("/")[-1])], real[position]
        for key in ("image", "plane_id", "plane_map", "glass_depth", "centerness", "K", "depth_valid"):
            torch.testing.assert_close(a[key], b[key], rtol=1e-6, atol=1e-6, msg=key)
