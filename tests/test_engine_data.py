"""The run's data: splits and subsets (real_fraction, max_samples), batch sharding, the exact
per-batch mix (every batch of every process), CSV logs."""

from __future__ import annotations

import numpy as np
import pytest

from torch.utils.data import DataLoader

from synthglass.data.mixture import MixtureDataset
from synthglass.engine.train_config import DataSection, SourceSection
from synthglass.engine.loaders import (EpochBatches, ShardBatches, build_splits, collate, epoch_batches, source_split,
                                    training_mixture)
from synthglass.engine.logging import CsvLog, read_csv
from synthglass.errors import UserError
from synthglass.formats import gs3d, native
from synthglass.formats.splits import index_split
from tests import examples


@pytest.fixture(scope="module")
def real_root(tmp_path_factory):
    """GS3D root: 6 training sequences of 3 frames, 1 test sequence (tiny hand-made frames)."""
    root = tmp_path_factory.mktemp("gs3d")
    rng = np.random.default_rng(0)
    layout = {"train": [f"seq{i}" for i in range(6)], "test": ["other"]}
    for split, sequences in layout.items():
        for sequence in sequences:
            for number in range(3):
                sample = examples.example_sample(rng, width=28, height=28, n_panes=1)
                folder = root / split / sequence / f"f{number}"
                folder.mkdir(parents=True)
                plane = sample["planes"][0]
                gs3d.write_frame(folder, image=sample["rgb"], plane_ids=(sample["instances"] > 0).astype(int),
                                 planes={1: (np.array(plane["normal"]), plane["d"])},
                                 glass_depth=sample["glass_depth"], centerness=sample["centerness"],
                                 K=sample["camera"]["K"])
    return root


def split_of(root, **settings):
    source = SourceSection(kind="gs3d", root=str(root))
    return source_split(source, DataSection(sources=[source], width=28, height=28, **settings))


def test_real_fraction_takes_nested_whole_sequences(real_root):
    full = split_of(real_root, val_fraction=0.2)
    sequences = lambda names: {gs3d.sequence_of(n) for n in names}  # noqa: E731
    assert len(sequences(full.val)) == 1 and len(sequences(full.train)) == 5
    assert not sequences(full.val) & sequences(full.train)
    assert all(name.startswith("test/") for name in full.test) and len(full.test) == 3
    kept = {}
    for fraction, count in ((0.2, 1), (0.4, 2), (0.5, 3), (0.6, 3), (1.0, 5)):
        part = split_of(real_root, val_fraction=0.2, real_fraction=fraction)
        assert part.val == full.val and part.test == full.test  # validation is never subsampled
        kept[fraction] = sequences(part.train)
        assert len(kept[fraction]) == count  # ceil(fraction x 5 sequences)
        assert all(len([n for n in part.train if gs3d.sequence_of(n) == s]) == 3 for s in kept[fraction])
    assert kept[0.2] <= kept[0.4] <= kept[0.5] <= kept[0.6] <= kept[1.0]
    assert split_of(real_root, val_fraction=0.2, real_fraction=0.4).train == \
        split_of(real_root, val_fraction=0.2, real_fraction=0.4).train


def test_real_fraction_of_frames_and_max_samples(real_root):
    frames = split_of(real_root, val_fraction=0.2, real_fraction=0.5, real_fraction_unit="frame")
    assert len(frames.train) == 8  # ceil(0.5 x 15)
    limited = split_of(real_root, val_fraction=0.2, max_samples=4, max_val_samples=2)
    assert len(limited.train) == 4 and len(limited.val) == 2
    assert set(split_of(real_root, val_fraction=0.2, max_samples=2).train) <= set(limited.train)


def test_native_split_follows_the_index_key(tmp_path):
    rng = np.random.default_rng(1)
    for index in range(12):
        folder = native.sample_folder(tmp_path, index)
        folder.mkdir()
        native.write_sample(folder, **examples.example_sample(rng, width=28, height=28, n_panes=1, index=index))
    source = SourceSection(kind="native", root=str(tmp_path))
    split = source_split(source, DataSection(sources=[source], width=28, height=28, native_test_fraction=0.2,
                                             val_fraction=0.2))
    for name, members in (("train", split.train), ("val", split.val), ("test", split.test)):
        assert members == [i for i in range(12) if index_split(i, 0.2, 0.2) == name]
    assert sorted(split.train + split.val + split.test) == list(range(12))


@pytest.mark.parametrize("length, batch, world", [(11, 2, 2), (8, 1, 2), (9, 3, 1), (7, 2, 3)])
def test_epoch_batches_split_the_schedule_evenly(length, batch, world):
    shards = [EpochBatches(length, batch, rank, world) for rank in range(world)]
    counts = {len(shard) for shard in shards}
    assert counts == {length // world // batch}
    seen = [position for shard in shards for items in shard for position in items]
    assert len(seen) == len(set(seen)) and all(0 <= p < length for p in seen)
    for rank, shard in enumerate(shards):
        assert all(p % world == rank for items in shard for p in items)
        assert all(len(items) == batch for items in shard)
    resumed = EpochBatches(length, batch, 0, world, start=1)
    assert list(resumed) == list(shards[0])[1:]


def test_shard_batches_cover_everything_once():
    shards = [ShardBatches(7, 2, rank, 2) for rank in range(2)]
    seen = sorted(p for shard in shards for items in shard for p in items)
    assert seen == list(range(7))


class Tagged:
    """A dataset of (source, item) pairs."""

    def __init__(self, tag: str, size: int) -> None:
        self.tag, self.size = tag, size

    def __len__(self) -> int:
        return self.size

    def __getitem__(self, index: int) -> tuple[str, int]:
        return self.tag, index


def per_process_batches(mixture, batch, world, start=0):
    return [[[mixture[p] for p in items] for items in EpochBatches(len(mixture), batch, rank, world, start=start,
                                                                   blocks=True)]
            for rank in range(world)]


@pytest.mark.parametrize("weights, sizes, batch, world, length, expected", [
    ({"real": 0.3, "synthetic": 0.7}, {"real": 5, "synthetic": 13}, 4, 2, 42, {"real": 1, "synthetic": 3}),
    ({"real": 1.0, "synthetic": 3.0}, {"real": 3, "synthetic": 30}, 8, 3, 50, {"real": 2, "synthetic": 6}),
    ({"a": 0.2, "b": 0.3, "c": 0.5}, {"a": 2, "b": 3, "c": 4}, 10, 1, 37, {"a": 2, "b": 3, "c": 5}),
])
def test_mix_per_batch_every_batch_of_every_process_holds_the_exact_counts(weights, sizes, batch, world, length,
                                                                           expected):
    sources = {name: Tagged(name, size) for name, size in sizes.items()}
    mixture = MixtureDataset(sources, weights, length=length, seed=3, batch_size=batch)
    shards = per_process_batches(mixture, batch, world)
    assert {len(shard) for shard in shards} == {length // world // batch}
    for shard in shards:
        for drawn in shard:
            assert {name: sum(tag == name for tag, _ in drawn) for name in sizes} == expected
    positions = [p for rank in range(world) for items in EpochBatches(length, batch, rank, world, blocks=True)
                 for p in items]
    assert len(positions) == len(set(positions)) and all(0 <= p < length for p in positions)
    # Within a source, draws go without replacement until it runs out.
    for name, size in sizes.items():
        items = [item for position in range(length) for tag, item in [mixture[position]] if tag == name]
        assert sorted(items[:size]) == list(range(size))
    # Deterministic from the seed; another epoch or seed, another order; resume skips whole batches.
    again = MixtureDataset(sources, weights, length=length, seed=3, batch_size=batch)
    assert per_process_batches(again, batch, world) == shards
    assert per_process_batches(again, batch, world, start=2)[0] == shards[0][2:]
    again.set_epoch(1)
    assert per_process_batches(again, batch, world) != shards
    other_seed = MixtureDataset(sources, weights, length=length, seed=4, batch_size=batch)
    assert per_process_batches(other_seed, batch, world) != shards


def test_mix_per_batch_ties_alternate_and_the_default_order_is_unchanged():
    sources = {"a": Tagged("a", 7), "b": Tagged("b", 7)}
    mixture = MixtureDataset(sources, {"a": 1.0, "b": 1.0}, length=30, seed=0, batch_size=3)
    counts = [sum(tag == "a" for tag, _ in batch) for batch in per_process_batches(mixture, 3, 1)[0]]
    assert counts == [2, 1] * 5  # 1.5 of 3: the extra sample alternates, 15 of each over the epoch
    # Without batch_size the schedule is the per-epoch one of before: labels shuffled by [seed, epoch].
    default = MixtureDataset(sources, {"a": 2.0, "b": 1.0}, length=30, seed=5)
    default.set_epoch(2)
    labels = np.repeat([0, 1], [20, 10])
    np.random.default_rng([5, 2]).shuffle(labels)
    assert [default[p][0] for p in range(30)] == ["ab"[label] for label in labels]


def test_mix_per_batch_through_the_run_loader(real_root, tmp_path):
    for index in range(9):
        folder = native.sample_folder(tmp_path, index)
        folder.mkdir()
        native.write_sample(folder, **examples.example_sample(np.random.default_rng(index), width=28, height=28,
                                                              n_panes=1, index=index))
    sources = [SourceSection(kind="native", root=str(tmp_path), name="synthetic", weight=0.25),
               SourceSection(kind="gs3d", root=str(real_root), name="real", weight=0.75)]
    data = DataSection(sources=sources, width=28, height=28, batch_size=4, samples_per_epoch=24,
                       mix_per_batch=True, hflip=0, vflip=0, photometric=False, num_workers=0)
    mixture = training_mixture(data, build_splits(data, "test"), seed=0, origin="test")
    for rank in range(2):
        batches = epoch_batches(mixture, data, rank, 2)  # what each of 2 DDP processes trains on
        loader = DataLoader(mixture, batch_sampler=batches, collate_fn=collate, num_workers=1)
        drawn = [batch["source"] for batch in loader]
        assert len(drawn) == 3 and all(sorted(sources) == ["real"] * 3 + ["synthetic"] for sources in drawn)
    starved = DataSection(sources=sources, width=28, height=28, batch_size=1, mix_per_batch=True)
    with pytest.raises(UserError, match=r"test: data.mix_per_batch: source\(s\) 'synthetic' get 0 of"):
        training_mixture(starved, build_splits(starved, "test"), seed=0, origin="test")


def test_csv_log_truncates_and_widens(tmp_path):
    log = CsvLog(tmp_path / "train.csv")
    for step in range(1, 5):
        log.write({"step": step, "loss": step / 10})
    log.write({"step": 5, "loss": 0.5, "extra": 1.0})
    again = CsvLog(tmp_path / "train.csv")
    again.truncate_after(3)
    rows = read_csv(tmp_path / "train.csv")
    assert [row["step"] for row in rows] == ["1", "2", "3"] and rows[0]["extra"] == ""
    again.write({"step": 4, "loss": 0.25, "extra": 2.0})
    assert read_csv(tmp_path / "train.csv")[-1] == {"step": "4", "loss": "0.25", "extra": "2.0"}
