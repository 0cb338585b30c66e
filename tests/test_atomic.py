"""Atomic writes: the whole new file or the old one, a temporary name per process, nothing left over."""

from __future__ import annotations

import os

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
