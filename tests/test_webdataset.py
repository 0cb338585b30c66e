"""WebDataset export: shards round-trip every file byte for byte, are deterministic, split where told."""

from __future__ import annotations

import io
import re
import shutil
import tarfile
from pathlib import Path

import pytest

from synthglass.cli import main
from synthglass.errors import DataError, UserError
from synthglass.formats.webdataset import RECORD_FILE, export_webdataset, read_webdataset

TINY = ["--width", "48", "--height", "32", "--spp", "2", "--no-progress", "--seed", "5"]
# WebDataset's default grouping (its `base_plus_ext`): key = name up to the first dot of the base name.
WEBDATASET_NAME = re.compile(r"^((?:.*/|)[^.]+)[.]([^/]*)$")


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """Three real samples; --save-scene adds files in sub-folders (meshes/)."""
    out = tmp_path_factory.mktemp("wds") / "run"
    assert main(["render", "--n", "3", "--out", str(out), "--save-scene", *TINY]) == 0
    return out


def files_on_disk(sample: Path) -> dict[str, bytes]:
    return {path.relative_to(sample).as_posix(): path.read_bytes()
            for path in sample.rglob("*") if path.is_file()}


def shard_keys(shard: Path) -> list[str]:
    with tarfile.open(shard) as tar:
        return list(dict.fromkeys(WEBDATASET_NAME.match(name).group(1) for name in tar.getnames()))


def test_every_file_of_every_sample_comes_back_byte_identical(run, tmp_path):
    shards = export_webdataset(run, tmp_path / "wds", samples_per_shard=2)
    samples = list(read_webdataset(shards))
    assert [key for key, _ in samples] == ["000000", "000001", "000002"]
    for key, files in samples:
        expected = files_on_disk(run / key)
        assert any("/" in name for name in expected)  # the sub-folder files are part of the check
        assert "rgb.png" in expected and "meta.json" in expected
        assert files == expected


def test_webdatasets_own_grouping_sees_one_sample_per_key_in_contiguous_members(run, tmp_path):
    (shard,) = export_webdataset(run, tmp_path / "wds", samples_per_shard=10)
    with tarfile.open(shard) as tar:
        members = tar.getmembers()
    keys = [WEBDATASET_NAME.match(member.name).group(1) for member in members]
    assert keys == sorted(keys)  # contiguous: each key's files form one run of members
    assert sorted(set(keys)) == ["000000", "000001", "000002"]
    extensions = {WEBDATASET_NAME.match(m.name).group(2) for m in members if m.name.startswith("000001.")}
    assert {"rgb.png", "instances.png", "depth.exr", "planes.json", "meta.json"} <= extensions
    assert all(m.isreg() and m.mtime == 0 and m.uid == 0 and m.gid == 0 and m.mode == 0o644 for m in members)


def test_two_exports_of_one_run_are_the_same_bytes(run, tmp_path):
    first = export_webdataset(run, tmp_path / "a", samples_per_shard=2)
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)  # new file times and inode order must not matter
    second = export_webdataset(copy, tmp_path / "b", samples_per_shard=2)
    assert [p.name for p in first] == [p.name for p in second] == ["shard-000000.tar", "shard-000001.tar"]
    assert [p.read_bytes() for p in first] == [p.read_bytes() for p in second]
    assert not list((tmp_path / "a").glob(".*"))  # no temporary files left


def test_shard_boundaries_follow_samples_per_shard_and_skip_missing_indices(run, tmp_path):
    shards = export_webdataset(run, tmp_path / "one", samples_per_shard=1)
    assert [shard_keys(s) for s in shards] == [["000000"], ["000001"], ["000002"]]
    shards = export_webdataset(run, tmp_path / "two", samples_per_shard=2)
    assert [shard_keys(s) for s in shards] == [["000000", "000001"], ["000002"]]
    gap = tmp_path / "gap"
    shutil.copytree(run, gap)
    shutil.rmtree(gap / "000001")
    shards = export_webdataset(gap, tmp_path / "gapped", samples_per_shard=2)
    assert [shard_keys(s) for s in shards] == [["000000", "000002"]]


def test_re_export_rewrites_and_drops_stale_shards_and_a_foreign_out_is_refused(run, tmp_path):
    out = tmp_path / "wds"
    assert len(export_webdataset(run, out, samples_per_shard=1)) == 3
    assert [p.name for p in export_webdataset(run, out, samples_per_shard=2)] == [
        "shard-000000.tar", "shard-000001.tar"]
    expected = sorted([RECORD_FILE, "shard-000000.tar", "shard-000001.tar"])
    assert sorted(p.name for p in out.iterdir()) == expected
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(UserError, match="not empty"):
        export_webdataset(run, foreign, samples_per_shard=2)
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    with pytest.raises(UserError, match="samples-per-shard"):
        export_webdataset(run, tmp_path / "zero", samples_per_shard=0)


def write_tar(path: Path, members: list[tuple[str, bytes]]) -> Path:
    with tarfile.open(path, "w") as tar:
        for name, data in members:
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return path


def test_reader_refuses_scattered_samples_and_unsafe_names(tmp_path):
    scattered = write_tar(tmp_path / "scattered.tar", [("a.x", b"1"), ("b.x", b"2"), ("a.y", b"3")])
    with pytest.raises(DataError, match="not contiguous"):
        list(read_webdataset([scattered]))
    escaping = write_tar(tmp_path / "escaping.tar", [("a.%2E%2E%2Fetc", b"1")])
    with pytest.raises(DataError, match="unsafe"):
        list(read_webdataset([escaping]))
    fine = write_tar(tmp_path / "fine.tar", [("a.x", b"1"), ("a.y", b"2"), ("b.x", b"3")])
    assert list(read_webdataset([fine])) == [("a", {"x": b"1", "y": b"2"}), ("b", {"x": b"3"})]


def test_export_command_writes_shards_and_refuses_a_bad_shard_size(run, tmp_path, capsys):
    from synthglass.cli import main

    out = tmp_path / "cli"
    assert main(["export", str(run), "--to", "webdataset", "--out", str(out), "--samples-per-shard", "2",
                 "--no-progress"]) == 0
    shards = sorted(out.glob("shard-*.tar"))
    assert len(shards) == (len(list(run.glob("0*"))) + 1) // 2
    assert "tar shard" in capsys.readouterr().out
    bad = tmp_path / "bad"
    assert main(["export", str(run), "--to", "webdataset", "--out", str(bad), "--samples-per-shard", "0"]) == 2
    assert not bad.exists()
