"""DistributedDataParallel with 2 gloo processes on CPU (torchrun): the same losses and validation
metrics as one process with the same global batch."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synthglass.engine.train_config import load_config
from synthglass.engine.logging import read_csv
from synthglass.engine.train import train
from synthglass.formats import native
from tests import examples

SMOKE = Path(__file__).resolve().parents[1] / "synthglass" / "configs" / "smoke.yaml"
pytestmark = pytest.mark.filterwarnings("ignore:no backbone weights given")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """8 hand-made native samples (exact planes; every image has glass), 84 x 70."""
    root = tmp_path_factory.mktemp("data") / "native"
    rng = np.random.default_rng(3)
    for index in range(8):
        folder = native.sample_folder(root, index)
        folder.mkdir(parents=True)
        native.write_sample(folder, **examples.example_sample(rng, width=84, height=70, index=index))
    return root


def test_two_gloo_processes_match_one_process(run_dir, tmp_path):
    # Same global batch (2): 2 processes x 1 image against 1 process x 2 images. Positions 0, 1 of
    # each epoch's schedule go to ranks 0, 1 and form the single process's batch.
    common = [f"data.sources.0.root={run_dir}", "train.progress=false", "data.photometric=true",
              "model.overrides.dropout=0.0"]
    single = tmp_path / "single"
    train(load_config(SMOKE, common + ["train.threads=2"]), single, device="cpu", origin="test")

    ddp = tmp_path / "ddp"
    command = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc-per-node", "2",
               "-m", "synthglass", "train", "--config", str(SMOKE), "--out", str(ddp), "--device", "cpu",
               "--threads", "1", *sum((["--set", o] for o in common + ["data.batch_size=1"]), [])]
    environment = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, env=environment)
    assert result.returncode == 0, result.stderr[-3000:]

    one, two = read_csv(single / "train.csv"), read_csv(ddp / "train.csv")
    assert [row["step"] for row in two] == ["1", "2", "3"]
    for a, b in zip(one, two):
        assert float(b["loss_total"]) == pytest.approx(float(a["loss_total"]), rel=1e-4)
        assert float(b["loss_plane"]) == pytest.approx(float(a["loss_plane"]), rel=1e-4)
    val_one, val_two = read_csv(single / "val.csv"), read_csv(ddp / "val.csv")
    assert len(val_one) == len(val_two) == 2
    for key in ("val/loss", "val/iou", "val/fbeta", "val/abs_rel", "val/delta1"):
        assert float(val_two[-1][key]) == pytest.approx(float(val_one[-1][key]), rel=1e-4, abs=1e-6)
    assert (ddp / "last.pt").is_file() and (ddp / "best.pt").is_file()
