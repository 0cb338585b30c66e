"""Atomic writes: the whole new file or the old one, a temporary name per process, nothing left over."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from synthglass import atomic


def test_a_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "record.json"
    target.write_text("old")
    atomic.write_text(target, "new ü")
    assert target.read_bytes() == "new ü".encode("utf-8")
    atomic.write_bytes(target, b"\x00\x01")
    assert target.read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.json"]


def test_a_failed_write_keeps_the_old_file_and_removes_its_temporary(tmp_path):
    target = tmp_path / "record.json"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic.replacing(target, fsync=True) as temporary:
            temporary.write_text("half")
            raise RuntimeError("the writer failed")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.json"]


def test_the_temporary_is_a_hidden_sibling_named_for_the_process(tmp_path):
    target = tmp_path / "sheet.png"
    with atomic.replacing(target, suffix=".tmp.png") as temporary:
        assert temporary == tmp_path / f".sheet.png.{os.getpid()}.tmp.png"
        temporary.write_bytes(b"png")
    assert target.read_bytes() == b"png" and not temporary.exists()


PACKAGE = Path(__file__).resolve().parents[1] / "synthglass"
# Modules that rename whole folders into place (a sample folder, a GS3D frame, a pool view, a
# proxy root, a copied training run): a folder is not a file that atomic.py writes.
FOLDER_RENAMES = {"formats/native.py", "formats/export_gs3d.py", "study/renders.py", "study/run.py"}


def test_every_file_the_package_replaces_goes_through_atomic():
    writers = set()
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        if re.search(r"os\.(replace|rename)\(|\.rename\(|\.replace\([^)]*(tmp|temporary)", text):
            writers.add(path.relative_to(PACKAGE).as_posix())
    assert writers - {"atomic.py"} <= FOLDER_RENAMES, "write files with synthglass.atomic"


def test_the_render_run_config_and_the_variant_cache_are_written_atomically(tmp_path, monkeypatch):
    from synthglass.job.run import prepare_run_folder
    from synthglass.render import variant

    prepare_run_folder(tmp_path / "run", {"n": 2})
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["config.yaml"]
    prepare_run_folder(tmp_path / "run", {"n": 2})  # the same config: the run is kept
    written = []
    real = atomic.write_text
    monkeypatch.setattr(atomic, "write_text", lambda path, text, **kw: (written.append(Path(path).name),
                                                                       real(path, text, **kw)))
    variant._write_disk_cache(tmp_path / "cache", "probe", variant.ProbeResult(True, "fine"))
    assert written == ["variant-probes.json"]
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == ["variant-probes.json"]
    assert variant._read_disk_cache(tmp_path / "cache")["probe"] == {"ok": True, "reason": "fine"}
