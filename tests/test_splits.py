"""Which frames are train, validation and test (formats/splits): the assignments of existing
inputs are pinned (a change to the rule would silently move frames between splits of runs already
trained on); splits are disjoint and cover every frame, subsets are nested, and a run's saved
split record holds what the rule gives."""

from __future__ import annotations

from pathlib import Path

import pytest

from synthglass.engine.loaders import build_splits, save_split_records, source_split
from synthglass.engine.train_config import DataSection, SourceSection
from synthglass.formats import gs3d, jsonio
from synthglass.formats.splits import (capped, gs3d_split, index_split, native_split, real_fraction_subset,
                                       split_members, validation_sequences)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A native run of 30 sample folders (listing needs nothing inside them)."""
    root = tmp_path_factory.mktemp("run")
    for index in range(30):
        (root / f"{index:06d}").mkdir()
    return root


@pytest.fixture(scope="module")
def gs3d_root(tmp_path_factory) -> Path:
    """A GS3D root: training sequences seq0..seq7 of frames f0..f2, one test frame."""
    root = tmp_path_factory.mktemp("gs3d")
    for sequence in range(8):
        for frame in range(3):
            (root / "train" / f"seq{sequence}" / f"f{frame}").mkdir(parents=True)
    (root / "test" / "other" / "f0").mkdir(parents=True)
    return root


def split_of(kind: str, root: Path, **settings) -> tuple[list, list, list]:
    source = SourceSection(kind=kind, root=str(root))
    split = source_split(source, DataSection(sources=[source], width=28, height=28, **settings))
    return split.train, split.val, split.test


def frames(*items: str) -> list[str]:
    """"seq2:012" -> train/seq2/f0, f1, f2."""
    return [f"train/{sequence}/f{frame}" for item in items for sequence, numbers in [item.split(":")]
            for frame in numbers]


def test_index_split_assignments_are_pinned():
    expected = "trttt vvttt ttttt tvttt ttrtt tvttt".replace(" ", "")
    letter = {"train": "t", "val": "v", "test": "r"}
    assert "".join(letter[index_split(i, 0.1, 0.1)] for i in range(30)) == expected


def test_native_split_assignments_are_pinned(run_dir):
    train, val, test = split_of("native", run_dir)
    assert val == [5, 6, 16, 26] and test == [1, 22]
    assert train == sorted(set(range(30)) - set(val) - set(test))
    assert split_of("native", run_dir, native_test_fraction=0.2, val_fraction=0.3, max_samples=5,
                    max_val_samples=3) == ([12, 17, 19, 23, 29], [0, 10, 21], [1, 5, 6, 16, 22, 26])


def test_gs3d_split_assignments_are_pinned(gs3d_root):
    test = ["test/other/f0"]
    assert split_of("gs3d", gs3d_root) == (frames("seq0:012", "seq1:012", "seq3:012", "seq4:012", "seq5:012",
                                                  "seq6:012", "seq7:012"), frames("seq2:012"), test)
    val = frames("seq2:012", "seq3:012")
    assert split_of("gs3d", gs3d_root, val_fraction=0.3, real_fraction=0.5) == (
        frames("seq4:012", "seq6:012", "seq7:012"), val, test)
    assert split_of("gs3d", gs3d_root, val_fraction=0.2, real_fraction=0.3, real_fraction_unit="frame") == (
        frames("seq1:12", "seq4:1", "seq5:0", "seq6:1", "seq7:0"), val, test)
    assert split_of("gs3d", gs3d_root, val_fraction=0.2, max_samples=4, max_val_samples=2) == (
        frames("seq4:1", "seq5:02", "seq6:1"), frames("seq2:0", "seq3:1"), test)


@pytest.mark.parametrize("test_fraction, val_fraction", [(0.1, 0.1), (0.0, 0.3), (0.25, 0.0), (0.5, 0.5)])
def test_native_splits_are_disjoint_and_cover_the_run(run_dir, test_fraction, val_fraction):
    members = split_members("native", run_dir, test_fraction, val_fraction)
    assert sorted(members["train"] + members["val"] + members["test"]) == list(range(30))
    record = native_split(run_dir, test_fraction, val_fraction)
    assert {name: record[name] for name in ("train", "val", "test")} == members
    # A larger test share only moves frames into test: a test frame stays a test frame.
    assert set(split_members("native", run_dir, test_fraction / 2, 0.0)["test"]) <= set(members["test"])


def test_gs3d_validation_takes_whole_sequences_and_never_all(gs3d_root):
    for fraction in (0.0, 0.1, 0.3, 0.6, 0.9):
        members = split_members("gs3d", gs3d_root, 0.0, fraction)
        train_sequences = {gs3d.sequence_of(n) for n in members["train"]}
        val_sequences = {gs3d.sequence_of(n) for n in members["val"]}
        assert not train_sequences & val_sequences and train_sequences
        assert len(train_sequences | val_sequences) == 8
        assert bool(val_sequences) == (fraction > 0)
        assert members["test"] == ["test/other/f0"]
    assert gs3d_split(gs3d_root, 0.3)["rule"]["val_sequences"] == ["seq2", "seq3"]
    assert validation_sequences(["a"], 0.5) == [] and validation_sequences(["a", "b"], 0.01) != []
    with pytest.raises(ValueError, match="val_fraction"):
        validation_sequences(["a", "b"], 1.0)


def test_subsets_are_nested_and_keep_the_order():
    members = list(range(40))
    previous: set = set()
    for limit in range(1, 41):
        kept = capped(members, limit)
        assert len(kept) == limit and kept == sorted(kept) and previous <= set(kept)
        previous = set(kept)
    assert capped(members, None) == members
    names = [f"train/s{s}/f{f}" for s in range(6) for f in range(4)]
    previous = set()
    for fraction in (0.1, 0.3, 0.5, 0.8, 1.0):
        kept = real_fraction_subset(names, fraction)
        sequences = {gs3d.sequence_of(n) for n in kept}
        assert len(kept) == 4 * len(sequences) and previous <= set(kept)  # whole sequences, nested
        previous = set(kept)
    assert len(real_fraction_subset(names, 0.5, "frame")) == 12


def test_bad_fractions_and_kinds_are_refused(run_dir):
    with pytest.raises(ValueError, match="test \\+ val <= 1"):
        index_split(0, 0.6, 0.5)
    with pytest.raises(ValueError, match="'native' or 'gs3d'"):
        split_members("webdataset", run_dir, 0.1, 0.1)
    with pytest.raises(ValueError, match="unit"):
        real_fraction_subset(["train/a/f0"], 0.5, "pixel")


def test_the_saved_split_record_holds_what_the_rule_gives(run_dir, gs3d_root, tmp_path):
    sources = [SourceSection(kind="native", root=str(run_dir), name="renders"),
               SourceSection(kind="gs3d", root=str(gs3d_root), name="real")]
    data = DataSection(sources=sources, width=28, height=28, val_fraction=0.2, max_samples=10,
                       real_fraction=0.5)
    save_split_records(tmp_path / "splits.json", build_splits(data, "test"))
    saved = jsonio.read_json(tmp_path / "splits.json")["sources"]
    for record, source in zip(saved, sources):
        expected = split_members(source.kind, source.root, data.native_test_fraction, data.val_fraction,
                                 data.real_fraction, data.real_fraction_unit, data.max_samples,
                                 data.max_val_samples)
        assert {name: record[name] for name in ("train", "val", "test")} == expected
        assert (record["source"], record["kind"]) == (source.label, source.kind)
