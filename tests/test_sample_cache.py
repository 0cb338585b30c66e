"""The run's cache of read and resized samples (synthglass.data.sample_cache)."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from synthglass.data.datasets import GS3DDataset, NativeDataset  # noqa: E402
from synthglass.data.transforms import Compose, Normalize, PhotometricJitter, RandomFlip, Resize  # noqa: E402
from synthglass.formats import native  # noqa: E402
from synthglass.formats.export_gs3d import export_run  # noqa: E402
from tests import examples  # noqa: E402


def _write(run, index, seed):
    folder = native.sample_folder(run, index)
    folder.mkdir(parents=True, exist_ok=True)
    native.write_sample(folder, **examples.example_sample(np.random.default_rng(seed), width=80, height=64,
                                                          index=index))


@pytest.fixture
def run(tmp_path):
    for index in range(3):
        _write(tmp_path / "run", index, seed=index)
    return tmp_path / "run"


def _transform():
    return Compose([Resize(56, 42), RandomFlip(), PhotometricJitter(), Normalize()])


def _assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], torch.Tensor):
            assert a[key].dtype == b[key].dtype and torch.equal(a[key], b[key]), key
        else:
            assert a[key] == b[key], key


def test_cached_samples_equal_the_uncached_ones_in_every_epoch(run, tmp_path):
    plain = NativeDataset(run, transform=_transform(), seed=5)
    cached = NativeDataset(run, transform=_transform(), seed=5)
    cached.use_sample_cache(tmp_path / "cache")
    for epoch in range(2):  # the first reads make the entries, the second reads them
        plain.set_epoch(epoch)
        cached.set_epoch(epoch)
        for position in range(len(plain)):
            _assert_same(plain[position], cached[position])
    assert len(list((tmp_path / "cache").glob("*.npy"))) == 3
    assert not list((tmp_path / "cache").glob(".*"))  # no temporary file left


def test_gs3d_frames_are_cached_like_native_samples(run, tmp_path):
    export_run(run, tmp_path / "gs3d", test_fraction=0.0)
    names = GS3DDataset(tmp_path / "gs3d", split="train", val_fraction=0.0).names
    plain = GS3DDataset(tmp_path / "gs3d", names=names, transform=_transform(), seed=1)
    cached = GS3DDataset(tmp_path / "gs3d", names=names, transform=_transform(), seed=1)
    cached.use_sample_cache(tmp_path / "cache")
    for _ in range(2):
        for position in range(len(plain)):
            _assert_same(plain[position], cached[position])


def test_a_changed_source_is_read_again(run, tmp_path):
    dataset = NativeDataset(run, transform=_transform())
    dataset.use_sample_cache(tmp_path / "cache")
    before = dataset[1]["image"]
    _write(run, 1, seed=99)  # new content in the same files
    rgb = native.sample_folder(run, 1) / native.RGB_FILE
    stat = rgb.stat()
    os.utime(rgb, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))  # even within one mtime tick
    after = dataset[1]
    _assert_same(after, NativeDataset(run, transform=_transform())[1])
    assert not torch.equal(after["image"], before)
    assert len(list((tmp_path / "cache").glob("*.npy"))) == 2  # the stale entry is never used


def test_an_unreadable_or_pickled_entry_is_made_again(run, tmp_path):
    dataset = NativeDataset(run, transform=_transform())
    dataset.use_sample_cache(tmp_path / "cache")
    expected = dataset[0]
    (entry,) = (tmp_path / "cache").glob("*.npy")
    entry.write_bytes(entry.read_bytes()[:100])  # truncated
    _assert_same(dataset[0], expected)
    np.save(entry, np.array([{"not": "data"}], dtype=object), allow_pickle=True)  # never unpickled
    _assert_same(dataset[0], expected)
    assert entry.stat().st_size > 1000  # rewritten as data


def test_the_settings_of_the_resize_name_the_entry(run, tmp_path):
    small = NativeDataset(run, transform=Compose([Resize(28, 28), Normalize()]))
    small.use_sample_cache(tmp_path / "cache")
    large = NativeDataset(run, transform=Compose([Resize(56, 42), Normalize()]))
    large.use_sample_cache(tmp_path / "cache")
    assert small[0]["image"].shape[-2:] == (28, 28) and large[0]["image"].shape[-2:] == (42, 56)
    assert len(list((tmp_path / "cache").glob("*.npy"))) == 2


def test_a_run_with_the_cache_learns_as_one_without(run, tmp_path):
    from synthglass.engine.logging import read_csv
    from synthglass.engine.train import train
    from synthglass.engine.train_config import load_config
    from synthglass.resources import config_file

    for index in range(3, 6):
        _write(run, index, seed=index)

    def config(cache: bool):
        return load_config(config_file("smoke"), [
            f"data.sources.0.root={run}", "data.width=56", "data.height=42", "data.photometric=true",
            "train.max_steps=3", "train.progress=false", "data.val_fraction=0.2", "data.native_test_fraction=0.0",
            f"data.sample_cache={str(cache).lower()}", "train.threads=1"])

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the tiny model's random encoder
        train(config(False), tmp_path / "plain", device="cpu", origin="test")
        train(config(True), tmp_path / "cached", device="cpu", origin="test")
    columns = ("step", "loss_total", "loss_seg", "loss_plane", "grad_norm")
    plain, cached = read_csv(tmp_path / "plain" / "train.csv"), read_csv(tmp_path / "cached" / "train.csv")
    assert [[row[c] for c in columns] for row in plain] == [[row[c] for c in columns] for row in cached]
    assert len(plain) == 3
    assert read_csv(tmp_path / "plain" / "val.csv")[0]["val/loss"] == read_csv(tmp_path / "cached" / "val.csv")[0]["val/loss"]
    assert list((tmp_path / "cached" / "sample_cache").rglob("*.npy"))
    assert not (tmp_path / "plain" / "sample_cache").exists()
