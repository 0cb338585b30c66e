"""Torch datasets: the schema from both sources, deterministic recorded splits, mixtures in the
requested ratio, and bad samples named or skipped and counted."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader, Dataset

from synthglass.formats import splits
from synthglass.data.datasets import GS3DDataset, NativeDataset
from synthglass.data.mixture import MixtureDataset
from synthglass.data.transforms import evaluation_transform, training_transform
from synthglass.errors import DataError
from synthglass.formats import exr, gs3d, native
from tests.examples import example_sample
from synthglass.formats.export_gs3d import export_run

SCHEMA = {
    "image": ((3, 32, 40), torch.float32),
    "glass_mask": ((32, 40), torch.float32),
    "plane_id": ((32, 40), torch.int64),
    "plane_map": ((3, 32, 40), torch.float32),
    "glass_depth": ((32, 40), torch.float32),
    "centerness": ((32, 40), torch.float32),
    "K": ((3, 3), torch.float32),
    "valid": ((32, 40), torch.bool),
    "depth_valid": ((32, 40), torch.bool),
}


def _native_run(run: Path, count: int, families=("example",)) -> Path:
    run.mkdir(parents=True)
    for index in range(count):
        folder = native.sample_folder(run, index)
        folder.mkdir()
        family = families[index % len(families)]
        native.write_sample(folder, **example_sample(np.random.default_rng(index), index=index, scene=family))
    return run


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return _native_run(tmp_path_factory.mktemp("data") / "run", 12, families=("hall", "office", "shop", "cafe"))


@pytest.fixture(scope="module")
def gs3d_root(run_dir, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("gs3d") / "root"
    export_run(run_dir, root, test_fraction=0.25)
    return root


def _check_schema(sample: dict, batch: int | None = None) -> None:
    for key, (shape, dtype) in SCHEMA.items():
        expected = shape if batch is None else (batch, *shape)
        assert tuple(sample[key].shape) == expected and sample[key].dtype == dtype, key


def test_native_dataset_gives_the_schema(run_dir):
    dataset = NativeDataset(run_dir, transform=evaluation_transform(40, 32))
    assert len(dataset) == 12
    sample = dataset[3]
    _check_schema(sample)
    assert sample["source"] == "native" and sample["name"] == "native/000003" and sample["skipped"] == 0
    glass = sample["plane_id"] > 0
    assert torch.equal(sample["glass_mask"] > 0, glass)
    assert torch.all(sample["plane_map"][:, ~glass] == 0) and torch.all(sample["plane_map"][2, glass] > 0)
    assert torch.equal(sample["depth_valid"], glass & (sample["glass_depth"] > 0))
    # ImageNet-normalised: the raw image in [0, 1] maps into [-mean/std, (1-mean)/std].
    assert float(sample["image"].min()) >= -0.485 / 0.229 - 1e-5 and float(sample["image"].max()) <= (1 - 0.406) / 0.225 + 1e-5


def test_glass_without_a_depth_label_is_glass_without_valid_depth(tmp_path):
    """Depth 0 on glass (no label: a slab's edge seen grazing, gaps in the real data) loads from
    both formats as glass whose depth_valid is False, and is kept through the resize."""
    run = _native_run(tmp_path / "run", 1)
    channels = exr.read_exr(run / "000000" / "depth.exr")
    glass_depth = channels["glass"].copy()
    rows, columns = np.nonzero(glass_depth)
    glass_depth[rows[::3], columns[::3]] = 0.0
    exr.write_exr(run / "000000" / "depth.exr", {"glass": glass_depth, "scene": channels["scene"]})
    export_run(run, tmp_path / "gs3d", test_fraction=0.0)
    (name,) = [name for name, _ in gs3d.list_frames(tmp_path / "gs3d", "train")]
    unlabelled = torch.from_numpy((glass_depth == 0) & (native.read_sample(run / "000000").instances > 0))
    for transform in (None, evaluation_transform(80, 64)):
        for sample in (NativeDataset(run, transform=transform)[0],
                       GS3DDataset(tmp_path / "gs3d", names=[name], transform=transform)[0]):
            assert sample["skipped"] == 0 and int(unlabelled.sum()) > 10
            assert torch.all(sample["glass_mask"][unlabelled] == 1)
            assert not sample["depth_valid"][unlabelled].any()
            assert torch.all(sample["glass_depth"][unlabelled] == 0)
            assert torch.equal(sample["depth_valid"], (sample["plane_id"] > 0) & ~unlabelled)


def test_gs3d_dataset_gives_the_same_sample_as_native(run_dir, gs3d_root):
    frames = {name.split("/")[-1]: name for split in ("train", "val", "test") for name in splits.gs3d_split(gs3d_root, 0.3)[split]}
    real = GS3DDataset(gs3d_root, names=sorted(frames.values()), transform=evaluation_transform(40, 32))
    synthetic = NativeDataset(run_dir, transform=evaluation_transform(40, 32))
    for position, name in enumerate(sorted(frames.values())):
        index = int(name.split("/")[-1])
        a, b = synthetic[index], real[position]
        _check_schema(b)
        assert b["source"] == "gs3d" and b["name"] == name
        for key in SCHEMA:
            torch.testing.assert_close(a[key], b[key], rtol=1e-6, atol=1e-6, msg=key)


def test_loader_batches_and_is_worker_count_independent(run_dir):
    dataset = NativeDataset(run_dir, transform=training_transform(40, 32), seed=7)
    dataset.set_epoch(2)
    single = list(DataLoader(dataset, batch_size=4, num_workers=0))
    double = list(DataLoader(dataset, batch_size=4, num_workers=2))
    assert len(single) == 3
    _check_schema(single[0], batch=4)
    for a, b in zip(single, double):
        assert torch.equal(a["image"], b["image"]) and a["name"] == b["name"]
    dataset.set_epoch(3)
    assert not torch.equal(next(iter(DataLoader(dataset, batch_size=4)))["image"], single[0]["image"])


# ----------------------------------------------------------------------------- splits


def test_native_split_is_deterministic_disjoint_and_matches_the_export(run_dir, gs3d_root):
    record = splits.native_split(run_dir, test_fraction=0.25, val_fraction=0.25)
    assert record == splits.native_split(run_dir, test_fraction=0.25, val_fraction=0.25)
    members = [set(record[name]) for name in ("train", "val", "test")]
    assert sorted(set().union(*members)) == list(range(12)) and sum(map(len, members)) == 12
    assert all(members), "each split is non-empty for this run"
    exported_test = {int(name.split("/")[-1]) for name, _ in gs3d.list_frames(gs3d_root, "test")}
    assert set(record["test"]) == exported_test


def test_gs3d_validation_is_whole_training_sequences(gs3d_root):
    record = splits.gs3d_split(gs3d_root, val_fraction=0.3)
    train_sequences = {gs3d.sequence_of(name) for name in record["train"]}
    val_sequences = {gs3d.sequence_of(name) for name in record["val"]}
    assert val_sequences and train_sequences and not (train_sequences & val_sequences)
    assert val_sequences == set(record["rule"]["val_sequences"])
    assert all(name.startswith("train/") for name in record["train"] + record["val"])
    assert record["test"] and all(name.startswith("test/") for name in record["test"])
    on_disk = {name for name, _ in gs3d.list_frames(gs3d_root, "train")}
    assert set(record["train"]) | set(record["val"]) == on_disk
    assert splits.gs3d_split(gs3d_root, val_fraction=0.3) == record
    assert len(GS3DDataset(gs3d_root, split="val", val_fraction=0.3)) == len(record["val"])
    assert splits.validation_sequences(["a"], 0.5) == []  # one sequence cannot be split


# ----------------------------------------------------------------------------- mixture


class _Tagged(Dataset):
    def __init__(self, tag: str, size: int) -> None:
        self.tag, self.size = tag, size

    def __len__(self) -> int:
        return self.size

    def __getitem__(self, index: int) -> dict:
        return {"source": self.tag, "item": index}


def source_counts(mixture: MixtureDataset) -> dict[str, int]:
    """Items per source in the mixture's schedule of this epoch."""
    counts = np.bincount(mixture.source_of, minlength=len(mixture.sources))
    return {name: int(count) for name, count in zip(mixture.names, counts)}


def test_mixture_draws_sources_in_the_requested_ratio():
    mixture = MixtureDataset({"synthetic": _Tagged("synthetic", 40), "real": _Tagged("real", 7)},
                             {"synthetic": 3.0, "real": 1.0}, length=200, seed=1)
    drawn = [mixture[i] for i in range(len(mixture))]
    assert sum(d["source"] == "synthetic" for d in drawn) == 150
    assert sum(d["source"] == "real" for d in drawn) == 50
    # Without replacement within a pass over a source: 50 real draws cover its 7 items 7 or 8 times.
    real_counts = np.bincount([d["item"] for d in drawn if d["source"] == "real"], minlength=7)
    assert real_counts.min() >= 7 and real_counts.max() <= 8
    first_order = [d["source"] for d in drawn]
    mixture.set_epoch(1)
    assert [mixture[i]["source"] for i in range(200)] != first_order
    assert source_counts(mixture) == {"real": 50, "synthetic": 150}
    # Uneven ratios round by largest remainder: 1:1:1 of 10 is 4, 3, 3.
    three = MixtureDataset({k: _Tagged(k, 5) for k in "abc"}, {k: 1.0 for k in "abc"}, length=10)
    assert source_counts(three) == {"a": 4, "b": 3, "c": 3}
    with pytest.raises(ValueError, match="weights must be finite"):
        MixtureDataset({"a": _Tagged("a", 1)}, {"a": 0.0})


def test_mixture_of_native_and_gs3d_through_a_loader(run_dir, gs3d_root):
    mixture = MixtureDataset(
        {"native": NativeDataset(run_dir, transform=evaluation_transform(40, 32)),
         "gs3d": GS3DDataset(gs3d_root, split="train", val_fraction=0.3, transform=evaluation_transform(40, 32))},
        {"native": 1.0, "gs3d": 1.0}, length=8, seed=0,
    )
    sources = [s for batch in DataLoader(mixture, batch_size=4, shuffle=True) for s in batch["source"]]
    assert sorted(sources) == ["gs3d"] * 4 + ["native"] * 4


# ----------------------------------------------------------------------------- bad data


def _damage(root: Path, case: str) -> tuple[Path, str]:
    """Damage one sample; returns the folder of the damaged sample and the expected message."""
    if case == "truncated_png":
        path = root / "000001" / "rgb.png"
        path.write_bytes(path.read_bytes()[:200])
        return root, r"000001/rgb\.png: unreadable or truncated PNG"
    if case == "exr_missing_channel":
        exr.write_exr(root / "000001" / "centerness.exr", {"Y": np.zeros((64, 80), np.float32)})
        return root, r"000001/centerness\.exr: missing EXR channel\(s\) C"
    if case == "zero_normal":
        path = root / "000001" / "planes.json"
        content = json.loads(path.read_text())
        content["planes"][0]["normal"] = [0, 0, 0]
        path.write_text(json.dumps(content))
        return root, r"000001/planes\.json: plane id 1 has a zero normal"
    raise AssertionError(case)


@pytest.mark.parametrize("case", ["truncated_png", "exr_missing_channel", "zero_normal"])
def test_bad_native_sample_is_named_or_skipped_and_counted(tmp_path, case):
    run = _native_run(tmp_path / "run", 4)
    run, message = _damage(run, case)
    with pytest.raises(DataError, match=message):
        NativeDataset(run)[1]
    dataset = NativeDataset(run, skip_bad=True, transform=evaluation_transform(40, 32))
    batches = list(DataLoader(dataset, batch_size=2, num_workers=0))
    assert int(sum(batch["skipped"].sum() for batch in batches)) == 1
    assert [name for batch in batches for name in batch["name"]] == [f"native/{i:06d}" for i in (0, 2, 2, 3)]
    assert list(dataset.bad) == [1] and "000001" in dataset.bad[1]


def test_gs3d_mask_id_without_plane_is_named_or_skipped(gs3d_root, tmp_path):
    names = [name for name, _ in gs3d.list_frames(gs3d_root, "train")][:3]
    copy = tmp_path / "copy"
    for name in names:
        target = copy / name
        target.mkdir(parents=True)
        for path in (gs3d_root / name).iterdir():
            (target / path.name).write_bytes(path.read_bytes())
    plane_file = gs3d.frame_files(copy / names[0])["plane"]
    content = json.loads(plane_file.read_text())
    del content[max(content, key=int)]
    plane_file.write_text(json.dumps(content))
    with pytest.raises(DataError, match=r"_mask\.png: plane id\(s\) \[\d+\] have no plane in \d+_plane\.json"):
        GS3DDataset(copy, names=names)[0]
    dataset = GS3DDataset(copy, names=names, skip_bad=True)
    assert dataset[0]["name"] == names[1] and dataset[0]["skipped"] == 1 and dataset[1]["skipped"] == 0
    with pytest.raises(DataError, match=re.escape("is not 'train|test/<sequence>/<frame>'")):
        GS3DDataset(copy, names=["train/../../etc"])


def test_frame_cache_returns_the_same_frame_and_notices_changes(gs3d_root, tmp_path):
    name, folder = gs3d.list_frames(gs3d_root, "train")[0]
    copy = tmp_path / "root" / name
    copy.mkdir(parents=True)
    for path in folder.iterdir():
        (copy / path.name).write_bytes(path.read_bytes())
    root = tmp_path / "root"
    plain = GS3DDataset(root, names=[name])
    cached = GS3DDataset(root, names=[name], cache_dir=tmp_path / "cache")
    first, again = cached[0], cached[0]
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 1
    for key in SCHEMA:
        assert torch.equal(plain[0][key], first[key]) and torch.equal(first[key], again[key]), key
    # A changed depth table (new size and mtime) is read again, not served from the cache.
    depth_file = gs3d.frame_files(copy)["depth"]
    depth = np.loadtxt(depth_file)
    np.savetxt(depth_file, depth * 2, fmt="%.9g")
    torch.testing.assert_close(cached[0]["glass_depth"], plain[0]["glass_depth"])
    torch.testing.assert_close(cached[0]["glass_depth"], first["glass_depth"] * 2)


# ----------------------------------------------------------------------------- validate: false


def test_unchecked_reads_equal_checked_ones_and_skip_only_the_checks(tmp_path):
    run = _native_run(tmp_path / "run", 4)
    transform = evaluation_transform(40, 32)
    checked, unchecked = NativeDataset(run, transform=transform), NativeDataset(run, transform=transform, validate=False)
    for position in (0, 2):
        a, b = checked[position], unchecked[position]
        for key in SCHEMA:
            assert torch.equal(a[key], b[key]), key
    # A consistency problem only the checks see: named when checking, read as it is without.
    _damage(run, "zero_normal")
    with pytest.raises(DataError, match="zero normal"):
        checked[1]
    assert unchecked[1]["name"] == "native/000001"
    # A file that cannot be parsed is still an error, and skip_bad still skips it.
    _damage(run, "truncated_png")
    with pytest.raises(DataError, match=r"000001/rgb\.png: unreadable"):
        unchecked[1]
    skipping = NativeDataset(run, transform=transform, validate=False, skip_bad=True)
    assert skipping[1]["name"] == "native/000002" and skipping[1]["skipped"] == 1


def test_unchecked_gs3d_frames_and_their_cache_entries(gs3d_root, tmp_path):
    names = [name for name, _ in gs3d.list_frames(gs3d_root, "train")][:2]
    copy = tmp_path / "copy"
    for name in names:
        (copy / name).mkdir(parents=True)
        for path in (gs3d_root / name).iterdir():
            (copy / name / path.name).write_bytes(path.read_bytes())
    good = GS3DDataset(copy, names=names[1:])[0]
    assert all(torch.equal(good[key], GS3DDataset(copy, names=names[1:], validate=False)[0][key]) for key in SCHEMA)
    plane_file = gs3d.frame_files(copy / names[0])["plane"]
    content = json.loads(plane_file.read_text())
    del content[max(content, key=int)]
    plane_file.write_text(json.dumps(content))
    unchecked = GS3DDataset(copy, names=names, validate=False, cache_dir=tmp_path / "cache")
    assert unchecked[0]["name"] == names[0]
    # The entry parsed without checks does not stand in for a checked read of the same frame.
    with pytest.raises(DataError, match="have no plane"):
        GS3DDataset(copy, names=names, cache_dir=tmp_path / "cache")[0]
