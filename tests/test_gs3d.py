"""The GS3D layout: a hand-made fixture read as the reference loader reads it, native -> GS3D ->
reader equality, the export command, sequences of N frames, and named errors for bad frames."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from synthglass import cli
from synthglass.data.schema import sample_from_gs3d, sample_from_native
from synthglass.formats.splits import gs3d_split
from synthglass.errors import DataError, UserError
from synthglass.formats import gs3d, native
from tests.examples import example_sample
from synthglass.formats.export_gs3d import RECORD_FILE, export_run


# ----------------------------------------------------------------------------- a hand-made frame


def _hand_made_frame(root: Path, sequence: str = "bag_a", frame: str = "17") -> Path:
    """A 6 x 5 frame written without the project's writer: planes stored scaled and with the
    non-canonical sign, a mask value 50 (not glass for the reference loader), C^2 in the file."""
    folder = root / "train" / sequence / frame
    folder.mkdir(parents=True)
    image = np.arange(6 * 5 * 3, dtype=np.uint8).reshape(5, 6, 3)
    Image.fromarray(image).save(folder / f"{frame}_image.png")
    mask = np.zeros((5, 6), dtype=np.uint8)
    mask[1:3, 1:4] = 101  # plane 1
    mask[3:5, 4:6] = 103  # plane 3
    mask[0, 5] = 50  # neither glass nor a plane id
    Image.fromarray(mask, mode="L").save(folder / f"{frame}_mask.png")
    # Plane 1: n = (0, 0, -1), d = 2 stored as -3 * [0, 0, -1, 2] (n_z > 0: must be flipped).
    # Plane 3: n = (0.6, 0, -0.8), d = 4 stored as 2 * [...]. Plane 9 has no pixels (allowed).
    planes = {"1": [0, 0, 3, -6], "3": [1.2, 0.0, -1.6, 8.0], "9": [0, 1, 0, 1]}
    (folder / f"{frame}_plane.json").write_text(json.dumps(planes))
    depth = np.where(mask > 100, 2.5, 0.0)
    (folder / f"{frame}_depth.txt").write_text("\n".join(" ".join(f"{x:.3f}" for x in row) for row in depth) + "\n")
    squared = np.where(mask > 100, 0.25, 0.0)  # C = 0.5
    (folder / f"{frame}_centerness.txt").write_text("\n".join(" ".join(str(x) for x in row) for row in squared))
    (folder / f"{frame}_pc_depth_map.txt").write_text("1 1 2.5\n2 1 2.5\n")
    camera = {"camera_internal": {"fx": 10.0, "fy": 11.0, "cx": 2.5, "cy": 2.0}, "other": "ignored"}
    (folder / f"{frame}_camera_config.json").write_text(json.dumps(camera))
    return folder


def test_hand_made_frame_is_read_as_the_reference_loader_reads_it(tmp_path):
    folder = _hand_made_frame(tmp_path)
    frame = gs3d.read_frame(folder, name="train/bag_a/17", with_points=True)
    expected_ids = np.zeros((5, 6), dtype=np.int64)
    expected_ids[1:3, 1:4] = 1
    expected_ids[3:5, 4:6] = 3
    np.testing.assert_array_equal(frame.plane_ids, expected_ids)
    assert sorted(frame.planes) == [1, 3, 9]
    normal, offset = frame.planes[1]
    np.testing.assert_allclose(normal, [0, 0, -1], atol=1e-15)
    assert offset == pytest.approx(2.0)
    normal, offset = frame.planes[3]
    np.testing.assert_allclose(normal, [0.6, 0.0, -0.8], atol=1e-15)
    assert offset == pytest.approx(4.0)
    np.testing.assert_allclose(frame.centerness, np.where(expected_ids > 0, 0.5, 0.0), atol=1e-7)
    np.testing.assert_allclose(frame.glass_depth, np.where(expected_ids > 0, 2.5, 0.0))
    np.testing.assert_array_equal(frame.K, [[10, 0, 2.5], [0, 11, 2], [0, 0, 1]])
    assert frame.points.shape == (2, 3)
    assert frame.image[0, 0].tolist() == [0, 1, 2]
    sample = sample_from_gs3d(frame)
    # theta2 of (0.6, 0, -0.8) is atan2(0.6, 0.8); theta1 = 0; d = 4.
    assert sample["plane_map"][:, 4, 5].tolist() == pytest.approx([0.0, np.arctan2(0.6, 0.8), 4.0], abs=1e-6)
    assert sample["plane_map"][:, 0, 0].tolist() == [0.0, 0.0, 0.0]
    assert sample["name"] == "train/bag_a/17" and sample["source"] == "gs3d"


def test_list_frames_orders_and_skips_and_refuses_links_out(tmp_path):
    _hand_made_frame(tmp_path, "bag_b", "2")
    _hand_made_frame(tmp_path, "bag_a", "10")
    _hand_made_frame(tmp_path, "bag_a", "09")
    (tmp_path / "train" / "bag_a" / ".tmp-000001-5").mkdir()
    (tmp_path / "train" / "README").write_text("not a sequence")
    names = [name for name, _ in gs3d.list_frames(tmp_path, "train")]
    assert names == ["train/bag_a/09", "train/bag_a/10", "train/bag_b/2"]
    outside = tmp_path.parent / f"{tmp_path.name}-outside"
    outside.mkdir()
    (tmp_path / "train" / "bag_b" / "3").symlink_to(outside, target_is_directory=True)
    with pytest.raises(DataError, match="resolves outside the dataset root"):
        gs3d.list_frames(tmp_path, "train")


@pytest.mark.parametrize(
    "damage, message",
    [
        ("truncate_image", r"17_image\.png: unreadable or truncated PNG"),
        ("zero_normal", r"17_plane\.json: plane 3 has a zero normal"),
        ("id_without_plane", r"17_mask\.png: plane id\(s\) \[3\] have no plane in 17_plane\.json"),
        ("missing_depth", r"17_depth\.txt: file is missing"),
        ("ragged_depth", r"17_depth\.txt: unreadable number table"),
        ("small_depth", r"17_depth\.txt: table is 6x4, image is 6x5"),
        ("no_fx", r"17_camera_config\.json: camera_internal\.fx must be a finite number"),
        ("one_point", r"17_pc_depth_map\.txt: expected at least 2 rows"),
    ],
)
def test_bad_frames_name_the_file_and_the_problem(tmp_path, damage, message):
    folder = _hand_made_frame(tmp_path)
    files = gs3d.frame_files(folder)
    if damage == "truncate_image":
        files["image"].write_bytes(files["image"].read_bytes()[:60])
    elif damage == "zero_normal":
        files["plane"].write_text(json.dumps({"1": [0, 0, -1, 2], "3": [0, 0, 0, 4]}))
    elif damage == "id_without_plane":
        files["plane"].write_text(json.dumps({"1": [0, 0, -1, 2]}))
    elif damage == "missing_depth":
        files["depth"].unlink()
    elif damage == "ragged_depth":
        files["depth"].write_text("1 2 3\n4 5\n")
    elif damage == "small_depth":
        files["depth"].write_text("\n".join(["0 0 0 0 0 0"] * 4))
    elif damage == "no_fx":
        files["camera"].write_text(json.dumps({"camera_internal": {"fy": 1, "cx": 1, "cy": 1}}))
    elif damage == "one_point":
        files["points"].write_text("1 1 2.5\n")
    with pytest.raises(DataError, match=message):
        gs3d.read_frame(folder, with_points=True)


# ----------------------------------------------------------------------------- native -> GS3D


def _native_run(run: Path, count: int = 4, **kwargs) -> Path:
    run.mkdir(parents=True)
    for index in range(count):
        folder = native.sample_folder(run, index)
        folder.mkdir()
        native.write_sample(folder, **example_sample(np.random.default_rng(index), index=index, **kwargs))
    return run


def _expected_split(index: int, test_fraction: float) -> str:
    digest = hashlib.sha256(f"synthglass-index/{index}".encode()).digest()
    return "test" if int.from_bytes(digest[:8], "big") / 2**64 < test_fraction else "train"


def test_native_to_gs3d_to_reader_equals_native_reader(tmp_path):
    run = _native_run(tmp_path / "run", scene="office")
    export_run(run, tmp_path / "gs3d", test_fraction=0.5)
    for index in range(4):
        split = _expected_split(index, 0.5)
        folder = tmp_path / "gs3d" / split / "office" / f"{index:06d}"
        original = native.read_sample(native.sample_folder(run, index))
        frame = gs3d.read_frame(folder, with_points=True)
        np.testing.assert_array_equal(frame.image, original.rgb)
        np.testing.assert_array_equal(frame.plane_ids, original.plane_ids())
        np.testing.assert_array_equal(frame.glass_depth, original.glass_depth)  # 9 digits: float32 exact
        np.testing.assert_allclose(frame.centerness, original.centerness, rtol=0, atol=1e-7)
        np.testing.assert_allclose(frame.K, original.K, rtol=0, atol=1e-12)
        for pane in original.planes:
            normal, offset = frame.planes[pane["plane_id"]]
            np.testing.assert_allclose(normal, pane["normal"], atol=1e-15)
            assert offset == pytest.approx(pane["d"], abs=1e-15)
        # Sparse points: on glass, with the glass depth there.
        u, v = frame.points[:, 0].astype(int), frame.points[:, 1].astype(int)
        assert len(frame.points) >= 2 and np.all(original.plane_ids()[v, u] > 0)
        np.testing.assert_array_equal(frame.points[:, 2].astype(np.float32), original.glass_depth[v, u])
        # The training dicts of both readers agree.
        a, b = sample_from_native(original), sample_from_gs3d(frame)
        for key in ("image", "glass_mask", "plane_id", "glass_depth", "K", "valid", "depth_valid"):
            np.testing.assert_allclose(a[key].numpy(), b[key].numpy(), atol=1e-6, err_msg=key)
        np.testing.assert_allclose(a["plane_map"].numpy(), b["plane_map"].numpy(), atol=1e-6)
        np.testing.assert_allclose(a["centerness"].numpy(), b["centerness"].numpy(), atol=1e-7)


def test_exported_files_have_the_layouts_syntax(tmp_path):
    run = _native_run(tmp_path / "run", count=1)
    export_run(run, tmp_path / "gs3d", test_fraction=0.0)
    folder = tmp_path / "gs3d" / "train" / "example" / "000000"
    original = native.read_sample(native.sample_folder(run, 0))
    mask = np.asarray(Image.open(folder / "000000_mask.png"))
    assert Image.open(folder / "000000_mask.png").mode == "L"
    np.testing.assert_array_equal(mask, np.where(original.plane_ids() > 0, original.plane_ids() + 100, 0))
    rows = (folder / "000000_depth.txt").read_text().splitlines()
    assert len(rows) == 64 and all(len(row.split(" ")) == 80 for row in rows)
    squared = np.array([[float(x) for x in row.split()] for row in (folder / "000000_centerness.txt").read_text().splitlines()])
    np.testing.assert_allclose(squared, original.centerness.astype(np.float64) ** 2, rtol=1e-8)
    planes = json.loads((folder / "000000_plane.json").read_text())
    assert sorted(planes) == ["1", "2"] and all(len(value) == 4 for value in planes.values())
    internal = json.loads((folder / "000000_camera_config.json").read_text())["camera_internal"]
    assert internal == {"fx": original.K[0, 0], "fy": original.K[1, 1], "cx": original.K[0, 2], "cy": original.K[1, 2]}
    assert (tmp_path / "gs3d" / "test").is_dir() and not any((tmp_path / "gs3d" / "test").iterdir())
    record = json.loads((tmp_path / "gs3d" / RECORD_FILE).read_text())
    assert record["frames"] == {"train": [0], "test": []}


def test_sparse_points_are_padded_to_two_rows(tmp_path):
    ids = np.zeros((4, 5), dtype=np.int64)
    depth = np.zeros((4, 5))
    np.testing.assert_array_equal(gs3d.sample_points(ids, depth), np.zeros((2, 3)))
    ids[0, 0], depth[0, 0] = 1, 3.0
    points = gs3d.sample_points(ids, depth)
    # Padding first, so the reference loader's last write at (0, 0) is the real point.
    np.testing.assert_array_equal(points, [[0, 0, 0], [0, 0, 3.0]])


def test_plane_ids_above_155_are_renumbered(tmp_path):
    kwargs = example_sample(np.random.default_rng(0))
    for pane in kwargs["planes"]:
        pane["plane_id"] += 200  # plane ids 201, 202
    folder = tmp_path / "run" / "000000"
    folder.mkdir(parents=True)
    native.write_sample(folder, **kwargs)
    summary = export_run(tmp_path / "run", tmp_path / "gs3d", test_fraction=0.0)
    assert summary.renumbered == [0]
    frame = gs3d.read_frame(tmp_path / "gs3d" / "train" / "example" / "000000")
    original = native.read_sample(folder).plane_ids()
    np.testing.assert_array_equal(frame.plane_ids, np.where(original > 0, original - 200, 0))


def test_export_command_refuses_bad_input_and_completes_its_own_export(tmp_path, capsys):
    run = _native_run(tmp_path / "run", count=3)
    out = tmp_path / "gs3d"
    assert cli.main(["export", str(run), "--to", "gs3d", "--out", str(out), "--no-progress"]) == 0
    # Same run, same fraction: completes (here: keeps all three).
    native.write_sample(_mkdir(run / "000003"), **example_sample(np.random.default_rng(3), index=3))
    assert cli.main(["export", str(run), "--to", "gs3d", "--out", str(out), "--no-progress"]) == 0
    assert "kept 3 already exported" in capsys.readouterr().out
    assert len([p for p in out.glob("*/example/*")]) == 4
    # A different fraction, a foreign folder, a bad fraction, a missing run: exit 2, nothing written.
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    for argv in (
        ["export", str(run), "--to", "gs3d", "--out", str(out), "--test-fraction", "0.5"],
        ["export", str(run), "--to", "gs3d", "--out", str(foreign)],
        ["export", str(run), "--to", "gs3d", "--out", str(tmp_path / "new"), "--test-fraction", "1.5"],
        ["export", str(tmp_path / "nothing"), "--to", "gs3d", "--out", str(tmp_path / "new")],
    ):
        assert cli.main(argv) == 2
        error = capsys.readouterr().err
        assert error.startswith("synthglass export: error: ") and error.count("\n") == 1
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    assert not (tmp_path / "new").exists()
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["export", str(run), "--to", "tarball", "--out", str(tmp_path / "new")])
    assert exit_info.value.code == 2


def test_export_skips_bad_samples_when_asked(tmp_path, capsys):
    run = _native_run(tmp_path / "run", count=3)
    (run / "000001" / "depth.exr").write_bytes(b"not an exr")
    assert cli.main(["export", str(run), "--to", "gs3d", "--out", str(tmp_path / "a"), "--no-progress"]) == 2
    assert "000001/depth.exr: unreadable or truncated EXR" in capsys.readouterr().err
    assert cli.main(["export", str(run), "--to", "gs3d", "--out", str(tmp_path / "b"), "--no-progress",
                     "--skip-bad"]) == 1
    assert "000001: " in capsys.readouterr().err
    record = json.loads((tmp_path / "b" / RECORD_FILE).read_text())
    assert list(record["skipped"]) == ["000001"]
    assert len(list((tmp_path / "b").glob("*/example/*"))) == 2


def _mkdir(folder: Path) -> Path:
    folder.mkdir()
    return folder


# ----------------------------------------------------------------------------- sequences of N frames


def _mixed_run(run: Path, families: dict[int, str]) -> Path:
    run.mkdir(parents=True, exist_ok=True)
    for index, family in families.items():
        native.write_sample(_mkdir(run / f"{index:06d}"),
                            **example_sample(np.random.default_rng(index), index=index, scene=family))
    return run


def _layout(root: Path) -> dict[str, str]:
    """Frame -> "split/sequence" of every frame of an export."""
    return {frame.name: f"{split}/{frame.parent.name}" for split in gs3d.SPLITS
            for _, frame in gs3d.list_frames(root, split)}


FAMILIES = {index: ("office" if index < 9 else "corridor") for index in range(12)}


def test_frames_per_sequence_cuts_each_split_and_family_into_runs_of_n(tmp_path):
    run = _mixed_run(tmp_path / "run", FAMILIES)
    export_run(run, tmp_path / "gs3d", test_fraction=0.3, frames_per_sequence=2)
    expected, counters = {}, {}
    for index in range(12):
        split, family = _expected_split(index, 0.3), FAMILIES[index]
        position = counters.get((split, family), 0)
        counters[(split, family)] = position + 1
        expected[f"{index:06d}"] = f"{split}/{family}-{split}{position // 2:03d}"
    layout = _layout(tmp_path / "gs3d")
    assert layout == expected
    sequences = set(layout.values())
    assert len(sequences) > 4 and all(list(layout.values()).count(s) <= 2 for s in sequences)
    # Frames of each sequence are consecutive native samples of its split and family.
    for sequence in sequences:
        members = sorted(int(name) for name, where in layout.items() if where == sequence)
        split, family = sequence.split("/")[0], FAMILIES[members[0]]
        between = [i for i in range(members[0], members[-1] + 1)
                   if _expected_split(i, 0.3) == split and FAMILIES[i] == family]
        assert between == members
    # Validation carved from whole training sequences: none of its sequences is trained on.
    record = gs3d_split(tmp_path / "gs3d", val_fraction=0.3)
    val_sequences = {gs3d.sequence_of(name) for name in record["val"]}
    assert val_sequences and not val_sequences & {gs3d.sequence_of(name) for name in record["train"]}
    assert record["test"] == sorted(f"{where}/{name}" for name, where in layout.items()
                                    if where.startswith("test/"))
    assert json.loads((tmp_path / "gs3d" / RECORD_FILE).read_text())["frames_per_sequence"] == 2


def test_frames_per_sequence_export_follows_a_run_that_fills_a_gap(tmp_path):
    partial = {index: family for index, family in FAMILIES.items() if index not in (1, 2)}
    run = _mixed_run(tmp_path / "run", partial)
    out = tmp_path / "gs3d"
    export_run(run, out, test_fraction=0.3, frames_per_sequence=3)
    before = _layout(out)
    _mixed_run(run, {1: FAMILIES[1], 2: FAMILIES[2]})  # samples finished late (another shard)
    summary = export_run(run, out, test_fraction=0.3, frames_per_sequence=3)
    assert sorted(summary.written["train"] + summary.written["test"]) == [1, 2]
    export_run(run, tmp_path / "fresh", test_fraction=0.3, frames_per_sequence=3)
    assert _layout(out) == _layout(tmp_path / "fresh") != before
    assert sum(len(gs3d.list_frames(out, split)) for split in gs3d.SPLITS) == 12  # moved, not copied
    assert all(any(sequence.iterdir()) for split in gs3d.SPLITS for sequence in (out / split).iterdir())
    moved = next(name for name in before if before[name] != _layout(out)[name])
    frame = out / _layout(out)[moved] / moved
    np.testing.assert_array_equal(gs3d.read_frame(frame).image, native.read_sample(run / moved).rgb)


def test_frames_per_sequence_bad_values_exit_2_with_one_line(tmp_path, capsys):
    run = _native_run(tmp_path / "run", count=3)
    out = tmp_path / "gs3d"
    for value in ("0", "-2", "2.5", "many"):
        with pytest.raises(SystemExit) as exit_info:
            cli.main(["export", str(run), "--to", "gs3d", "--out", str(out), "--frames-per-sequence", value])
        assert exit_info.value.code == 2
        error = capsys.readouterr().err
        assert error.count("\n") == 1 and "--frames-per-sequence: must be a whole number >= 1" in error
    assert not out.exists()
    with pytest.raises(UserError, match="whole number >= 1"):
        export_run(run, out, frames_per_sequence=0)
    # The default keeps one sequence per family; another length into the same export is refused.
    assert cli.main(["export", str(run), "--to", "gs3d", "--out", str(out), "--no-progress"]) == 0
    assert set(_layout(out).values()) <= {"train/example", "test/example"}
    for argv in (["--to", "gs3d", "--out", str(out), "--frames-per-sequence", "2"],
                 ["--to", "webdataset", "--out", str(tmp_path / "wds"), "--frames-per-sequence", "2"]):
        assert cli.main(["export", str(run), *argv, "--no-progress"]) == 2
        error = capsys.readouterr().err
        assert error.startswith("synthglass export: error: ") and error.count("\n") == 1
