"""Training end to end with configs/smoke.yaml on tiny renders and a tiny GS3D fixture: pretrain,
fine-tune with --init, eval, predict; exact resume; overfitting a fixed batch; robustness."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from synthglass import geometry
from synthglass.cli import main
from synthglass.engine import metrics
from synthglass.engine import checkpoint as checkpoints
from synthglass.engine import distributed
from synthglass.engine.logging import read_csv
from synthglass.engine.train import Trainer, TrainingError, train
from synthglass.engine.train_config import load_config
from synthglass.errors import UserError
from synthglass.formats import exr, gs3d, png
from tests import examples

SMOKE = Path(__file__).resolve().parents[1] / "synthglass" / "configs" / "smoke.yaml"
WIDTH, HEIGHT = 84, 70
QUIET = ["train.progress=false", "train.threads=2"]
pytestmark = pytest.mark.filterwarnings("ignore:no backbone weights given")


def write_gs3d_root(root: Path, sequences: dict[str, int], split: str, seed: int) -> None:
    """Hand-made GS3D frames: rectangles of glass on exact planes (tests/examples.py)."""
    rng = np.random.default_rng(seed)
    for sequence, count in sequences.items():
        for number in range(count):
            sample = examples.example_sample(rng, width=WIDTH, height=HEIGHT, n_panes=3)
            lookup = {plane["id"]: plane["plane_id"] for plane in sample["planes"]}
            plane_ids = np.vectorize(lambda pane: lookup.get(int(pane), 0))(sample["instances"])
            planes = {plane["plane_id"]: (np.array(plane["normal"]), plane["d"]) for plane in sample["planes"]}
            folder = root / split / sequence / f"{sequence}_{number:03d}"
            folder.mkdir(parents=True)
            gs3d.write_frame(folder, image=sample["rgb"], plane_ids=plane_ids, planes=planes,
                             glass_depth=sample["glass_depth"], centerness=sample["centerness"],
                             K=sample["camera"]["K"])


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> Path:
    """8 tiny renders (indices 1 test; 5, 6 validation; the rest training)."""
    out = tmp_path_factory.mktemp("data") / "smoke"
    result = subprocess.run([sys.executable, "-m", "synthglass", "render", "--n", "8", "--width", str(WIDTH),
                             "--height", str(HEIGHT), "--spp", "2", "--out", str(out), "--no-progress"],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture(scope="module")
def real_root(tmp_path_factory) -> Path:
    """A GS3D root: 3 training sequences (one becomes validation) and 2 test sequences."""
    root = tmp_path_factory.mktemp("data") / "gs3d"
    write_gs3d_root(root, {"hall": 2, "office": 2, "lobby": 2}, "train", seed=1)
    write_gs3d_root(root, {"atrium": 1, "stairs": 1}, "test", seed=2)
    return root


def smoke_config(data: Path, *overrides: str):
    return load_config(SMOKE, [f"data.sources.0.root={data}", *QUIET, *overrides])


@pytest.fixture(scope="module")
def pretrained(rendered, tmp_path_factory) -> Path:
    """The smoke pretraining run, with a non-default architecture (channels 16) so that eval and
    predict can only work by rebuilding the model from the checkpoint's saved config."""
    out = tmp_path_factory.mktemp("runs") / "pretrain"
    code = main(["train", "--config", str(SMOKE), "--out", str(out), "--set", f"data.sources.0.root={rendered}",
                 "--set", "model.overrides.channels=16", *sum((["--set", o] for o in QUIET), [])])
    assert code == 0
    return out


def losses_of(run: Path) -> list[tuple[str, str]]:
    return [(row["step"], row["loss_total"]) for row in read_csv(run / "train.csv")]


# ----------------------------------------------------------------------------- the run folder


def test_smoke_run_folder(pretrained, rendered):
    names = {path.name for path in pretrained.iterdir()}
    assert {"config.yaml", "model.yaml", "splits.json", "last.pt", "best.pt", "train.csv", "val.csv",
            "tensorboard"} <= names
    assert not [name for name in names if name.endswith(".tmp")]
    last = torch.load(pretrained / "last.pt", map_location="cpu", weights_only=True)
    assert last["model_variant"] == "tiny" and last["model_config"]["channels"] == 16
    assert last["progress"]["step"] == 3
    assert {"optimizer", "scheduler", "rng"} <= set(last)
    assert [group["lr"] for group in last["optimizer"]["param_groups"]] == [5e-6, 5e-4]
    best = torch.load(pretrained / "best.pt", map_location="cpu", weights_only=True)
    assert "optimizer" not in best and best["progress"]["best_value"] is not None
    # The saved config is the resolved one and loads again.
    saved = load_config(pretrained / "config.yaml")
    assert saved.model.overrides == {"channels": 16} and saved.data.sources[0].root == str(rendered)
    rows = read_csv(pretrained / "train.csv")
    assert [row["step"] for row in rows] == ["1", "2", "3"]
    assert all(math.isfinite(float(row["loss_total"])) and float(row["images_per_s"]) > 0 for row in rows)
    val = read_csv(pretrained / "val.csv")
    assert val and all(key in val[0] for key in ("val/loss", "val/smoke/iou", "val/smoke/abs_rel"))
    # Validation and training never see a test index (index 1 is test at fraction 0.1).
    split = json.loads((pretrained / "splits.json").read_text())["sources"][0]
    assert split["test"] == [1] and not set(split["test"]) & (set(split["train"]) | set(split["val"]))
    assert split["val"] == [5, 6]


def test_tensorboard_has_the_training_scalars(pretrained):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(pretrained / "tensorboard"))
    events.Reload()
    steps = [event.step for event in events.Scalars("train/total")]
    assert steps == [1, 2, 3]
    assert "val/loss" in events.Tags()["scalars"]


# ----------------------------------------------------------------------------- fine-tune, eval, predict


def test_finetune_from_init_starts_from_the_checkpoint(pretrained, real_root, tmp_path):
    real = f"data.sources=[{{kind: gs3d, root: {real_root}, name: real}}]"
    # With every learning rate and the weight decay at 0, the fine-tuned weights are the initial ones.
    frozen = tmp_path / "frozen"
    config = smoke_config(real_root, real, "model.overrides.channels=16", "optim.lr=0", "optim.backbone_lr=0",
                          "optim.weight_decay=0")
    train(config, frozen, init=pretrained / "best.pt", device="cpu", origin="test")
    start = torch.load(pretrained / "best.pt", weights_only=True)["model"]
    end = torch.load(frozen / "last.pt", weights_only=True)["model"]
    assert all(torch.equal(start[key], end[key]) for key in start)
    # A real fine-tune through the CLI: the GS3D validation split is a whole held-out sequence.
    out = tmp_path / "finetune"
    code = main(["train", "--config", str(SMOKE), "--init", str(pretrained / "best.pt"), "--out", str(out),
                 "--set", real, "--set", "model.overrides.channels=16", *sum((["--set", o] for o in QUIET), [])])
    assert code == 0
    split = json.loads((out / "splits.json").read_text())["sources"][0]
    val_sequences = {gs3d.sequence_of(name) for name in split["val"]}
    assert len(val_sequences) == 1 and not val_sequences & {gs3d.sequence_of(n) for n in split["train"]}
    assert not any(name.startswith("test/") for name in split["train"] + split["val"])
    moved = torch.load(out / "last.pt", weights_only=True)["model"]
    assert any(not torch.equal(start[key], moved[key]) for key in start)


def test_init_with_another_architecture_names_both_configs(pretrained, real_root, tmp_path, capsys):
    code = main(["train", "--config", str(SMOKE), "--init", str(pretrained / "best.pt"), "--out", str(tmp_path / "x"),
                 "--set", f"data.sources=[{{kind: gs3d, root: {real_root}}}]", *sum((["--set", o] for o in QUIET), [])])
    assert code == 2
    message = capsys.readouterr().err.strip().splitlines()[-1]
    assert "channels: 16 != 32" in message and str(SMOKE) in message and "'tiny'" in message
    assert not (tmp_path / "x").exists()


def test_missing_checkpoint_is_a_clear_error(real_root, tmp_path, capsys):
    code = main(["eval", "--ckpt", str(tmp_path / "nope.pt"), "--data", str(real_root)])
    assert code == 2 and "checkpoint not found" in capsys.readouterr().err


def test_eval_writes_every_metric_overall_and_per_sequence(pretrained, real_root, tmp_path):
    report_path = tmp_path / "eval.json"
    assert main(["eval", "--ckpt", str(pretrained / "best.pt"), "--data", str(real_root), "--out", str(report_path),
                 "--threads", "2"]) == 0
    report = json.loads(report_path.read_text())
    assert report["split"] == "test" and report["kind"] == "gs3d" and report["size"] == [WIDTH, HEIGHT]
    assert set(report["groups"]) == {"atrium", "stairs"}
    for summary in [report["overall"], *report["groups"].values()]:
        assert set(summary["segmentation"]) == set(metrics.SEGMENTATION_KEYS)
        assert set(summary["depth"]) == set(metrics.DEPTH_KEYS)
        assert all(isinstance(value, float) for value in summary["segmentation"].values())
        assert all(isinstance(value, float) for value in summary["depth"].values())
    assert report["overall"]["images"] == 2 and report["groups"]["atrium"]["images"] == 1
    # The overall mean is the mean over images (one per sequence here).
    iou = [report["groups"][g]["segmentation"]["iou"] for g in ("atrium", "stairs")]
    assert report["overall"]["segmentation"]["iou"] == pytest.approx(sum(iou) / 2)
    per_image = {record["group"]: record for record in report["per_image"]}
    assert len(report["per_image"]) == 2 and set(per_image) == {"atrium", "stairs"}
    for group in ("atrium", "stairs"):
        assert per_image[group]["iou"] == pytest.approx(report["groups"][group]["segmentation"]["iou"])
        assert per_image[group]["abs_rel"] == pytest.approx(report["groups"][group]["depth"]["abs_rel"])
        assert per_image[group]["name"].startswith(f"test/{group}/")


def test_depth_ratio_benchmark_splits_frames_by_distance(pretrained, real_root, tmp_path):
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "depth_ratio.py"
    table = tmp_path / "ratio.md"
    command = [sys.executable, str(script), f"{pretrained / 'best.pt'}=pretrained", "--data", str(real_root),
               "--near", "1000", "--md", str(table)]
    assert subprocess.run(command, capture_output=True, timeout=300).returncode == 0
    row = [cell.strip() for cell in table.read_text().splitlines()[2].strip("|").split("|")]
    counts = [int(cell.rsplit("(", 1)[1].rstrip(")")) for cell in row[1:]]
    # Both test frames have glass depth (a frame counts where some predicted depth is positive),
    # and every pane is nearer than 1 km.
    assert row[0] == "pretrained" and counts[0] <= 2 and counts == [counts[0], counts[0], 0]
    assert row[3] == "– (0)" and (counts[0] == 0 or float(row[1].split()[0]) > 0)
    missing = subprocess.run([sys.executable, str(script), str(tmp_path / "nope.pt"), "--data",
                              str(real_root)], capture_output=True, text=True, timeout=300)
    assert missing.returncode == 2 and "checkpoint not found" in missing.stderr


def test_eval_on_renders_groups_by_scene_family(pretrained, rendered, tmp_path):
    report_path = tmp_path / "eval.json"
    assert main(["eval", "--ckpt", str(pretrained / "best.pt"), "--data", str(rendered), "--split", "all",
                 "--out", str(report_path), "--threads", "2"]) == 0
    report = json.loads(report_path.read_text())
    families = sorted({json.loads(meta.read_text())["scene"] for meta in rendered.glob("0*/meta.json")})
    assert report["group_by"] == "scene family" and sorted(report["groups"]) == families
    assert report["overall"]["images"] == 8
    assert sum(group["images"] for group in report["groups"].values()) == 8


def test_predict_writes_mask_depth_planes_overlay_and_points(pretrained, real_root, tmp_path):
    frame = real_root / "test" / "atrium" / "atrium_000"
    image = frame / "atrium_000_image.png"
    camera = frame / "atrium_000_camera_config.json"
    out = tmp_path / "predictions"
    assert main(["predict", "--ckpt", str(pretrained / "best.pt"), str(image), "--camera", str(camera),
                 "--out", str(out), "--threads", "2"]) == 0
    stem = image.stem
    mask = png.read_gray8(out / f"{stem}_mask.png")
    assert mask.shape == (HEIGHT, WIDTH) and set(np.unique(mask)) <= {0, 255}
    assert png.read_rgb(out / f"{stem}_overlay.png").shape == (HEIGHT, WIDTH, 3)
    depth = exr.read_exr(out / f"{stem}_depth.exr", required=("glass", "per_pixel"))["glass"]
    assert np.all(depth[mask == 0] == 0)
    report = json.loads((out / f"{stem}_planes.json").read_text())
    K = np.array(report["K"])
    assert np.allclose(K, gs3d.read_intrinsics(camera))
    assert report["glass_pixels"] == int((mask == 255).sum()) and "RANSAC" in report["method"]
    for plane in report["planes"]:
        assert np.isclose(np.linalg.norm(plane["normal"]), 1.0) and plane["normal"][2] <= 0
    # The point cloud: one vertex per pixel with a depth, lying on that pixel's ray at that depth.
    import trimesh

    cloud = trimesh.load(out / f"{stem}_glass.ply")
    points = np.asarray(cloud.vertices)
    v, u = np.nonzero(depth > 0)
    assert len(points) == len(v)
    if len(points):
        assert np.allclose(points[:, 2], depth[v, u], rtol=1e-5)
        assert np.allclose(geometry.project_points(K, points), np.stack([u, v], 1), atol=1e-3)


# ----------------------------------------------------------------------------- resume


class Interrupt(Exception):
    """Stands for a killed process: raised between two steps, nothing is saved at that point."""


def test_resume_repeats_the_uninterrupted_losses(rendered, tmp_path):
    # 5 training samples, batch 2: 2 steps per epoch, 4 in all; flips, jitter and dropout are on.
    settings = ("train.max_steps=null", "train.epochs=2", "data.photometric=true", "train.checkpoint_every=3")
    whole = tmp_path / "whole"
    train(smoke_config(rendered, *settings), whole, device="cpu", origin="test")

    broken = tmp_path / "broken"

    def kill_at_step_4(step: int) -> None:
        if step == 4:
            raise Interrupt

    with pytest.raises(Interrupt):
        train(smoke_config(rendered, *settings), broken, device="cpu", origin="test", on_step=kill_at_step_4)
    # last.pt is from step 3, inside the second epoch; step 4 was logged but not saved.
    assert torch.load(broken / "last.pt", weights_only=True)["progress"]["step"] == 3
    assert [step for step, _ in losses_of(broken)] == ["1", "2", "3", "4"]
    train(smoke_config(rendered, *settings), broken, resume=True, device="cpu", origin="test")

    assert losses_of(broken) == losses_of(whole) and len(losses_of(whole)) == 4
    assert read_csv(broken / "val.csv") == read_csv(whole / "val.csv")
    state_whole = torch.load(whole / "last.pt", weights_only=True)
    state_broken = torch.load(broken / "last.pt", weights_only=True)
    assert all(torch.equal(state_whole["model"][k], state_broken["model"][k]) for k in state_whole["model"])
    assert state_broken["progress"]["finished"] is True


def test_a_resumed_run_reports_the_seconds_of_every_process_that_trained_it(rendered, tmp_path):
    settings = ("train.max_steps=null", "train.epochs=2", "train.checkpoint_every=3")
    run = tmp_path / "run"

    def kill_at_step_4(step: int) -> None:
        if step == 4:
            raise Interrupt

    with pytest.raises(Interrupt):
        train(smoke_config(rendered, *settings), run, device="cpu", origin="test", on_step=kill_at_step_4)
    payload = torch.load(run / "last.pt", weights_only=True)
    first = payload["progress"]["seconds"]
    assert payload["progress"]["step"] == 3 and first > 0  # the first process, up to its checkpoint
    # The first process stands for a long one (an hour), so that its share cannot hide in this one's.
    payload["progress"]["seconds"] = 3600.0
    checkpoints.save(run / "last.pt", {key: value for key, value in payload.items() if key != "format"})
    started = time.perf_counter()
    summary = train(smoke_config(rendered, *settings), run, resume=True, device="cpu", origin="test")
    second = time.perf_counter() - started
    assert summary["steps"] == 4 and summary["finished"]
    assert 3600.0 < summary["seconds"] < 3600.0 + second
    assert torch.load(run / "last.pt", weights_only=True)["progress"]["seconds"] == pytest.approx(summary["seconds"],
                                                                                                  abs=1.0)
    # A finished run resumed again trains nothing and reports the same total.
    again = train(smoke_config(rendered, *settings), run, resume=True, device="cpu", origin="test")
    assert again["steps"] == 4
    assert again["seconds"] == pytest.approx(torch.load(run / "last.pt", weights_only=True)["progress"]["seconds"],
                                             abs=0.1)


def test_a_run_that_hit_its_epoch_cap_resumes_under_a_higher_cap_as_if_it_had_had_it(rendered, tmp_path):
    # Nothing in the loop depends on the cap (the schedule steps on plateaus), so a run that ended at
    # its cap is a prefix of a longer one: raising `epochs` and resuming costs only the new epochs.
    # The schedule must act inside these 3 epochs, so that its state crosses the resume too: in mode
    # max with patience 0 any validation loss that is not higher halves the rate.
    settings = ("train.max_steps=null", "scheduler.mode=max", "scheduler.patience=0", "scheduler.factor=0.5")
    whole = tmp_path / "whole"
    train(smoke_config(rendered, *settings, "train.epochs=3"), whole, device="cpu", origin="test")
    extended = tmp_path / "extended"
    train(smoke_config(rendered, *settings, "train.epochs=2"), extended, device="cpu", origin="test")
    assert torch.load(extended / "last.pt", weights_only=True)["progress"]["finished"] is True
    train(smoke_config(rendered, *settings, "train.epochs=3"), extended, resume=True, device="cpu", origin="test")

    assert losses_of(extended) == losses_of(whole) and len(losses_of(whole)) == 6
    assert read_csv(extended / "val.csv") == read_csv(whole / "val.csv")
    state_whole = torch.load(whole / "last.pt", weights_only=True)
    state_extended = torch.load(extended / "last.pt", weights_only=True)
    assert all(torch.equal(state_whole["model"][k], state_extended["model"][k]) for k in state_whole["model"])
    assert state_extended["scheduler"] == state_whole["scheduler"]
    rates = {group["lr"] for group in state_whole["optimizer"]["param_groups"]}
    assert rates and rates.isdisjoint({5.0e-4, 5.0e-6})  # smoke.yaml's rates were lowered
    assert state_extended["progress"]["epoch"] == 3


def test_resume_with_an_exact_per_batch_mix_repeats_the_losses(rendered, real_root, tmp_path):
    # Renders and real frames 1:1, one of each per batch of 2; 3 steps per epoch, 6 in all.
    settings = ("train.max_steps=null", "train.epochs=2", "data.samples_per_epoch=6", "train.checkpoint_every=2",
                "data.mix_per_batch=true",
                f"data.sources=[{{kind: native, root: {rendered}, name: smoke}}, {{kind: gs3d, root: {real_root}, "
                "name: real}]")
    whole = tmp_path / "whole"
    train(smoke_config(rendered, *settings), whole, device="cpu", origin="test")

    def kill_at_step_5(step: int) -> None:
        if step == 5:
            raise Interrupt

    broken = tmp_path / "broken"
    with pytest.raises(Interrupt):
        train(smoke_config(rendered, *settings), broken, device="cpu", origin="test", on_step=kill_at_step_5)
    assert torch.load(broken / "last.pt", weights_only=True)["progress"]["step"] == 4
    train(smoke_config(rendered, *settings), broken, resume=True, device="cpu", origin="test")
    assert losses_of(broken) == losses_of(whole) and len(losses_of(whole)) == 6
    # The trainer's own batches hold one render and one real frame each.
    context = distributed.setup("cpu")
    try:
        trainer = Trainer(smoke_config(rendered, *settings), tmp_path / "look", context, None, False, "test")
        for epoch in range(2):
            for items in trainer.epoch_batches(epoch):
                assert sorted(trainer.mixture[p]["source"] for p in items) == ["real", "smoke"]
    finally:
        distributed.cleanup(context)
    # The per-batch mix decides the data order: a run does not resume under the other setting.
    with pytest.raises(UserError, match="data.mix_per_batch"):
        train(smoke_config(rendered, *settings, "data.mix_per_batch=false"), broken, resume=True, device="cpu",
              origin="test")


def test_a_run_saved_before_new_fields_resumes_and_may_stop_validating(pretrained, rendered, tmp_path):
    run = tmp_path / "old"
    shutil.copytree(pretrained, run)
    payload = torch.load(run / "last.pt", weights_only=True)
    del payload["train_config"]["data"]["mix_per_batch"]
    for source in payload["train_config"]["data"]["sources"]:
        del source["validate"]
    checkpoints.save(run / "last.pt", {key: value for key, value in payload.items() if key != "format"})
    # The missing fields resume at their defaults: a run saved before mix_per_batch mixed by epoch.
    with pytest.raises(UserError, match="data.mix_per_batch"):
        train(smoke_config(rendered, "model.overrides.channels=16", "data.mix_per_batch=true"), run,
              resume=True, device="cpu", origin="test")
    step = payload["progress"]["step"]
    # The saved run stopped at max_steps one batch before the end of its last epoch.
    summary = train(smoke_config(rendered, "model.overrides.channels=16"), run, resume=True, device="cpu",
                    origin="test")
    assert summary["steps"] == step + 1 and summary["finished"]
    saved = torch.load(run / "last.pt", weights_only=True)
    assert saved["progress"]["step"] == step + 1
    assert saved["train_config"]["data"]["mix_per_batch"] is False
    assert saved["train_config"]["data"]["sources"][0]["validate"] is True
    # `validate` changes no result: the finished run resumes under the other value too.
    summary = train(smoke_config(rendered, "model.overrides.channels=16", "data.sources.0.validate=false"), run,
                    resume=True, device="cpu", origin="test")
    assert summary["steps"] == step + 1 and summary["finished"]
    assert [row["step"] for row in read_csv(run / "train.csv")] == [str(n) for n in range(1, step + 2)]


def test_resume_refuses_a_changed_config_and_a_missing_run(rendered, pretrained, tmp_path):
    with pytest.raises(UserError, match="optim.lr"):
        train(smoke_config(rendered, "model.overrides.channels=16", "optim.lr=1e-2"), pretrained,
              resume=True, device="cpu", origin="test")
    with pytest.raises(UserError, match="nothing to resume"):
        train(smoke_config(rendered), tmp_path / "empty", resume=True, device="cpu", origin="test")
    with pytest.raises(UserError, match="already holds a run"):
        train(smoke_config(rendered, "model.overrides.channels=16"), pretrained, device="cpu", origin="test")


def test_the_plateau_rule_stops_a_run_whose_validation_stops_improving(rendered, tmp_path):
    # Learning rates 0: every validation equals the first, so none improves on it.
    frozen = ["optim.lr=0", "optim.backbone_lr=0", "train.max_steps=null", "train.epochs=20",
              "train.stop_patience=2"]
    summary = train(smoke_config(rendered, *frozen), tmp_path / "run", device="cpu", origin="test")
    assert summary["plateau"] and summary["finished"]
    assert summary["epochs"] == 3 and summary["best_epoch"] == 0  # the first, then 2 without improvement
    assert len(read_csv(tmp_path / "run" / "val.csv")) == 3
    again = train(smoke_config(rendered, *frozen[:-2], "train.epochs=30", "train.stop_patience=2"),
                  tmp_path / "run", resume=True, device="cpu", origin="test")
    assert again["epochs"] == 3 and again["steps"] == summary["steps"]  # a stopped run stays stopped
    with pytest.raises(UserError, match="stop_patience"):
        smoke_config(rendered, "train.stop_patience=0")


def test_unknown_monitor_is_refused_before_anything_is_written(rendered, tmp_path):
    with pytest.raises(UserError, match="scheduler.monitor = 'val/accuracy'.*val/smoke/iou"):
        train(smoke_config(rendered, "scheduler.monitor=val/accuracy"), tmp_path / "run", device="cpu", origin="test")
    assert not (tmp_path / "run").exists()


# ----------------------------------------------------------------------------- learning and robustness


FIT_STEPS = 150


def fit_few_renders(data: Path, out: Path, steps: int = FIT_STEPS) -> dict[str, float]:
    """Train the tiny model from scratch on the training split of a render run (5 of its 8
    samples), without augmentation, for `steps` steps; returns its mean IoU, glass-depth δ1 and
    Abs. Rel. on those images, and the mean plane loss of the last 10 steps over the first 10."""
    from synthglass.engine.evaluate import evaluate_checkpoint

    config = load_config(SMOKE, [f"data.sources.0.root={data}", *QUIET, "data.hflip=0", "data.vflip=0",
                                 "data.batch_size=5", "train.epochs=100000", f"train.max_steps={steps}",
                                 "train.val_every=100000", "optim.lr=2e-3", "optim.backbone_lr=2e-3"])
    train(config, out, device="cpu", origin="test")
    report = evaluate_checkpoint(out / "last.pt", data, split="train", batch_size=5)["overall"]
    plane = [float(row["loss_plane"]) for row in read_csv(out / "train.csv")]
    return {"iou": float(report["segmentation"]["iou"]), "delta1": float(report["depth"]["delta1"]),
            "abs_rel": float(report["depth"]["abs_rel"]),
            "plane_loss_ratio": float(np.mean(plane[-10:]) / np.mean(plane[:10]))}


def test_the_tiny_model_fits_a_few_renders(rendered, tmp_path):
    """Fails when labels, losses or data break: the model must learn the glass it was shown.
    Over 6 render seeds and both Mitsuba variants (whose RGB differ the way two CPUs' do) the IoU
    measured 0.844-0.954 (`python benchmarks/test_margins.py learning`, BENCHMARKS.md, Test
    margins): 0.5 lies 3.1 spreads below the lowest, and above the 0.35 that predicting glass
    everywhere scores on these training images.

    Planes and depth are checked the same way (10 runs on 2026-12-22, 5 render seeds under each
    variant): the glass depth of the predicted planes measured δ1 0.80-0.99 and Abs. Rel.
    0.040-0.177, and the plane loss of the last 10 steps was 0.065-0.21 of the first 10's; the
    bounds 0.2, 0.6 and 0.65 lie 3.0-3.1 spreads beyond the worst value measured."""
    fit = fit_few_renders(rendered, tmp_path / "fit")
    rows = read_csv(tmp_path / "fit" / "train.csv")
    assert len(rows) == FIT_STEPS
    assert float(rows[-1]["loss_seg"]) < float(rows[0]["loss_seg"])
    assert fit["iou"] >= 0.5
    assert fit["plane_loss_ratio"] <= 0.65
    assert fit["delta1"] >= 0.2 and fit["abs_rel"] <= 0.6


@pytest.mark.filterwarnings("ignore:epoch")
def test_nonfinite_losses_skip_steps_then_stop(pretrained, rendered, tmp_path, capsys):
    payload = torch.load(pretrained / "best.pt", weights_only=True)
    name = next(key for key in payload["model"] if key.startswith("heads.seg.predict.bias"))
    payload["model"][name] = torch.full_like(payload["model"][name], float("nan"))
    poisoned = tmp_path / "poisoned.pt"
    checkpoints.save(poisoned, {key: value for key, value in payload.items() if key != "format"})
    config = smoke_config(rendered, "model.overrides.channels=16", "train.max_nonfinite_steps=2",
                          "train.max_steps=null", "train.epochs=5")
    with pytest.raises(TrainingError) as error:
        train(config, tmp_path / "nan", init=poisoned, device="cpu", origin="test")
    message = str(error.value)
    assert "3 steps had a non-finite loss" in message and "max_nonfinite_steps = 2" in message
    assert "\n" not in message
    assert not (tmp_path / "nan" / "train.csv").exists()  # no step was taken, so none was logged


def test_bad_samples_stop_the_run_or_are_skipped(rendered, tmp_path, capsys):
    damaged = tmp_path / "damaged"
    shutil.copytree(rendered, damaged)
    for index in (0, 2):  # two of the five training samples: the first epoch's four positions hit one
        (damaged / f"{index:06d}" / "rgb.png").write_bytes(b"not a png")
    # A worker process raises; the message still comes back as one line naming the file.
    code = main(["train", "--config", str(SMOKE), "--out", str(tmp_path / "stops"), "--set",
                 f"data.sources.0.root={damaged}", "--set", "data.num_workers=1", *sum((["--set", o] for o in QUIET), [])])
    assert code == 2
    message = capsys.readouterr().err.strip().splitlines()[-1]
    assert "rgb.png" in message and "synthglass train: error:" in message and "Traceback" not in message
    summary = train(smoke_config(damaged, "data.skip_bad=true"), tmp_path / "skips", device="cpu", origin="test")
    assert summary["skipped_samples"] >= 1 and summary["steps"] == 3
    assert int(read_csv(tmp_path / "skips" / "train.csv")[-1]["skipped_samples"]) == summary["skipped_samples"]


def test_checkpoint_write_is_atomic(tmp_path):
    path = tmp_path / "last.pt"
    checkpoints.save(path, {"model_variant": "tiny", "model_config": {}, "model": {"w": torch.ones(2)}})
    with pytest.raises(Exception):
        checkpoints.save(path, {"model_variant": "tiny", "model_config": {}, "model": {"w": lambda: 0}})
    assert torch.equal(checkpoints.load(path)["model"]["w"], torch.ones(2))
    assert [p.name for p in tmp_path.iterdir()] == ["last.pt"]
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(UserError, match="not a readable synthglass checkpoint"):
        checkpoints.load(tmp_path / "junk.pt")
