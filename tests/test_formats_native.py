"""The native format synthglass/1: exact round trips, deterministic bytes, named errors."""

from __future__ import annotations

import json
import os
import socket
import struct
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from synthglass.errors import DataError
from synthglass.formats import exr, native, png
from tests.examples import example_sample


def _write(folder: Path, seed: int = 0, **overrides) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    kwargs = example_sample(np.random.default_rng(seed))
    kwargs.update(overrides)
    native.write_sample(folder, **kwargs)
    return kwargs


def test_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(1)
    linear = rng.random((64, 80, 3)).astype(np.float32) * 4
    written = _write(tmp_path / "000000", rgb_linear=linear)
    sample = native.read_sample(tmp_path / "000000")
    np.testing.assert_array_equal(sample.rgb, written["rgb"])
    assert sample.rgb.dtype == np.uint8 and sample.instances.dtype == np.uint16
    np.testing.assert_array_equal(sample.instances, written["instances"])
    for name in ("glass_depth", "scene_depth", "centerness"):
        assert getattr(sample, name).dtype == np.float32
        np.testing.assert_array_equal(getattr(sample, name), written[name])
    np.testing.assert_array_equal(sample.rgb_linear, linear)
    # JSON floats are written as shortest repr: they come back bit for bit.
    assert sample.planes == json.loads(json.dumps(written["planes"]))
    np.testing.assert_array_equal(sample.K, written["camera"]["K"])
    np.testing.assert_array_equal(sample.camera["world_to_camera"], written["camera"]["world_to_camera"])
    assert sample.meta == written["meta"]
    assert sample.scene_family == "example"


def test_plane_ids_follow_planes_json(tmp_path):
    written = _write(tmp_path / "000000")
    sample = native.read_sample(tmp_path / "000000")
    expected = np.zeros(written["instances"].shape, dtype=np.int64)
    for plane in written["planes"]:
        expected[written["instances"] == plane["id"]] = plane["plane_id"]
    np.testing.assert_array_equal(sample.plane_ids(), expected)
    assert set(np.unique(expected)) == {0, 1, 2}  # panes 1 and 2 share plane 1


def test_two_writes_give_identical_bytes_whatever_the_dict_order(tmp_path):
    first = _write(tmp_path / "a", rgb_linear=np.ones((64, 80, 3), np.float32))
    meta = dict(reversed(list(first["meta"].items())))
    meta["render"] = dict(reversed(list(meta["render"].items())))
    camera = dict(reversed(list(first["camera"].items())))
    planes = [dict(reversed(list(plane.items()))) for plane in first["planes"]]
    _write(tmp_path / "b", meta=meta, camera=camera, planes=planes, rgb_linear=np.ones((64, 80, 3), np.float32))
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == sorted(native.REQUIRED_FILES + (native.RGB_LINEAR_FILE,))
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_json_key_order_and_text(tmp_path):
    _write(tmp_path / "s")
    camera_text = (tmp_path / "s" / "camera.json").read_text()
    assert list(json.loads(camera_text)) == ["K", "width", "height", "world_to_camera", "fov_x_deg"]
    assert camera_text.endswith("}\n")
    planes = json.loads((tmp_path / "s" / "planes.json").read_text())["planes"]
    assert list(planes[0]) == ["id", "plane_id", "kind", "normal", "d", "theta", "corners", "pixels"]
    meta = json.loads((tmp_path / "s" / "meta.json").read_text())
    assert list(meta)[:4] == ["format", "index", "seed", "scene"] and meta["format"] == "synthglass/1"


def test_uint16_png_is_true_16_bit(tmp_path):
    ids = np.array([[0, 1, 255, 256], [300, 4095, 65535, 7]], dtype=np.uint16)
    png.write_png(tmp_path / "ids.png", ids)
    data = (tmp_path / "ids.png").read_bytes()
    # IHDR follows the 8-byte signature and the chunk length/type: width, height, bit depth, colour type.
    width, height, bit_depth, colour_type = struct.unpack(">IIBB", data[16:26])
    assert (width, height, bit_depth, colour_type) == (4, 2, 16, 0)
    back = png.read_gray16(tmp_path / "ids.png")
    assert back.dtype == np.uint16
    np.testing.assert_array_equal(back, ids)


def test_exr_is_float_zip_and_readable_by_openexr_directly(tmp_path):
    values = np.linspace(-3, 1e6, 20, dtype=np.float32).reshape(4, 5)
    exr.write_exr(tmp_path / "d.exr", {"scene": values, "glass": values * 0.5})
    with OpenEXR.File(str(tmp_path / "d.exr"), separate_channels=True) as exr_file:
        header = exr_file.header()
        channels = exr_file.channels()
        assert header["compression"] == OpenEXR.ZIP_COMPRESSION
        assert {name: channel.type() for name, channel in channels.items()} == {
            "glass": OpenEXR.FLOAT,
            "scene": OpenEXR.FLOAT,
        }
        np.testing.assert_array_equal(channels["glass"].pixels, values * 0.5)


def _bad_sample(tmp_path: Path) -> Path:
    folder = tmp_path / "000003"
    _write(folder)
    return folder


def test_truncated_png_names_the_file(tmp_path):
    folder = _bad_sample(tmp_path)
    data = (folder / "rgb.png").read_bytes()
    (folder / "rgb.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match=r"000003/rgb\.png: unreadable or truncated PNG"):
        native.read_sample(folder)


def test_truncated_exr_names_the_file(tmp_path):
    folder = _bad_sample(tmp_path)
    data = (folder / "depth.exr").read_bytes()
    (folder / "depth.exr").write_bytes(data[: len(data) - 40])
    with pytest.raises(DataError, match=r"000003/depth\.exr: unreadable or truncated EXR"):
        native.read_sample(folder)


def test_exr_missing_a_channel_names_file_and_channel(tmp_path):
    folder = _bad_sample(tmp_path)
    exr.write_exr(folder / "depth.exr", {"glass": np.zeros((64, 80), np.float32)})
    with pytest.raises(DataError, match=r"000003/depth\.exr: missing EXR channel\(s\) scene"):
        native.read_sample(folder)


def test_missing_file_is_named(tmp_path):
    folder = _bad_sample(tmp_path)
    (folder / "centerness.exr").unlink()
    with pytest.raises(DataError, match=r"000003/centerness\.exr: file is missing"):
        native.read_sample(folder)


def test_zero_normal_is_named(tmp_path):
    folder = _bad_sample(tmp_path)
    content = json.loads((folder / "planes.json").read_text())
    content["planes"][1]["normal"] = [0.0, 0.0, 0.0]
    (folder / "planes.json").write_text(json.dumps(content))
    with pytest.raises(DataError, match=r"000003/planes\.json: plane id 2 has a zero normal"):
        native.read_sample(folder)


def test_pane_id_without_plane_is_named(tmp_path):
    folder = _bad_sample(tmp_path)
    content = json.loads((folder / "planes.json").read_text())
    content["planes"] = [plane for plane in content["planes"] if plane["id"] != 3]
    (folder / "planes.json").write_text(json.dumps(content))
    with pytest.raises(DataError, match=r"000003/instances\.png: pane id\(s\) \[3\] have no plane"):
        native.read_sample(folder)


def test_image_size_must_match_camera(tmp_path):
    folder = _bad_sample(tmp_path)
    png.write_png(folder / "instances.png", np.zeros((64, 81), np.uint16))
    with pytest.raises(DataError, match=r"instances\.png: image is 81x64, camera\.json says 80x64"):
        native.read_sample(folder)


def test_list_samples_and_manifests(tmp_path):
    for name in ("000002", "000010", ".tmp-000011-123", "notes", "00001"):
        (tmp_path / name).mkdir()
    (tmp_path / "000004").write_text("a file, not a sample folder")
    assert native.list_samples(tmp_path) == [2, 10]
    (tmp_path / "manifest-0of2.jsonl").write_text('{"index": 2, "seconds": 1.0}\n{"index": 10}\n')
    # A shard killed while appending leaves a partial last line.
    (tmp_path / "manifest-1of2.jsonl").write_text('{"index": 2, "seconds": 3.0}\n{"index": 5, "sec')
    (tmp_path / "failures-1of2.jsonl").write_text('{"index": 7, "error": "boom"}\n')
    records = native.read_manifests(tmp_path)
    assert list(records.finished) == [2, 10]
    assert records.finished[2]["seconds"] == 3.0
    assert records.failures == [{"index": 7, "error": "boom"}]
    (tmp_path / "manifest-1of2.jsonl").write_text('{"index": 2}\nnot json\n{"index": 3}\n')
    with pytest.raises(DataError, match=r"manifest-1of2\.jsonl: line 2 is not valid JSON"):
        native.read_manifests(tmp_path)


def test_a_new_sample_folder_appears_only_when_complete(tmp_path):
    final = native.sample_folder(tmp_path, 3)
    with native.new_sample_folder(tmp_path, 3) as folder:
        (folder / "meta.json").write_text("{}")
        assert not final.exists()
        assert [(host, pid) for _, host, pid in native.temporary_folders(tmp_path)] == [
            (socket.gethostname(), os.getpid())]
    assert (final / "meta.json").read_text() == "{}"
    assert list(native.temporary_folders(tmp_path)) == []
    with pytest.raises(RuntimeError, match="half-written"):
        with native.new_sample_folder(tmp_path, 4) as folder:
            (folder / "meta.json").write_text("{}")
            raise RuntimeError("half-written")
    assert not native.sample_folder(tmp_path, 4).exists() and list(native.temporary_folders(tmp_path)) == []
