"""Which frames are train, validation and test: the assignments of existing inputs are pinned
(a change to the rule would silently move frames between splits of runs already trained on)."""

from __future__ import annotations

from pathlib import Path

import pytest

from synthglass.engine.data import source_split
from synthglass.engine.train_config import DataSection, SourceSection
from synthglass.formats.splits import index_split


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
