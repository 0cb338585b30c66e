"""The training loop: pretraining, fine-tuning (`init`), exact resume, DDP, mixed precision.

A run folder holds `config.yaml` (the resolved config), `model.yaml` (every architecture field),
`splits.json` (the members of every split used), `last.pt` (after every epoch, every
`train.checkpoint_every` steps, and when the run stops), `best.pt` (the best validation
`train.select_metric`, weights only), `train.csv` and `val.csv`, `tensorboard/`, and
`sample_cache/` (every sample read and resized once, `data.sample_cache`; safe to delete).

Resume restores the model, optimiser, scheduler, loss scaler, the torch RNG state of every
process, the step, the epoch and the position inside it; the data order and augmentation are
functions of (seed, epoch, position) (see `engine.loaders`), so a resumed run repeats the losses of
an uninterrupted one. The checkpoint also holds the training seconds so far (`progress["seconds"]`),
so a run's summary counts the time of every process that trained it: each earlier process up to
its last checkpoint, and this one (a checkpoint written before the field existed counts as 0 s). A NaN or Inf loss or gradient norm skips its step on every process; after
`train.max_nonfinite_steps` skipped steps the run stops with a `TrainingError`.
"""

from __future__ import annotations

import math
import time
import warnings
from pathlib import Path

import torch
import yaml
from torch.nn.parallel import DistributedDataParallel

from synthglass import identity
from synthglass.engine import checkpoint as checkpoints
from synthglass.engine import loaders
from synthglass.engine import distributed, evaluate
from synthglass.engine.logging import CsvLog, TensorBoardLog, progress_bar
from synthglass.engine.losses import monoglass3d_loss
from synthglass.engine.train_config import TrainConfig, config_from_dict, config_to_dict, dump_config
from synthglass.errors import UserError
from synthglass.model import network

# The run's resized samples (data.sample_cache), inside the run folder.
SAMPLE_CACHE = "sample_cache"
# Loss terms written to train.csv (every term, per stage, goes to TensorBoard).
CSV_TERMS = ("total", "seg", "seg_bce", "seg_iou", "centerness", "plane", "plane_param", "plane_dist", "plane_depth")


class TrainingError(UserError):
    """The run cannot go on (too many non-finite losses, too little data)."""


def config_changes(saved: dict, current: dict) -> list[str]:
    """Dotted keys whose values differ between two plain configs."""
    return [key for key, _, _ in identity.differences(saved, current)]


def _with_defaults(saved: dict, last: Path) -> dict:
    """A saved config with the fields added since at their defaults (a run made before a field
    existed resumes as if it had the default). UserError naming the checkpoint when the saved
    config does not load with this version."""
    return config_to_dict(config_from_dict(saved, f"--resume: the config saved in {last}"))


def _unwrap(model: torch.nn.Module) -> network.MonoGlass3D:
    return model.module if isinstance(model, DistributedDataParallel) else model


class Trainer:
    """One run; `run()` trains to the end (or `max_steps`) and returns a summary dict."""

    def __init__(self, config: TrainConfig, out: Path, context: distributed.Context, init: Path | None,
                 resume: bool, origin: str, on_step=None):
        self.config, self.out, self.context, self.origin = config, Path(out), context, origin
        self.on_step = on_step
        self.model_config = config.model.resolved()
        self.amp = "off" if context.device.type != "cuda" else config.train.amp
        torch.set_num_threads(config.train.threads or distributed.default_threads(context))
        # Everything that can fail on bad input is checked before the run folder is touched.
        payload = self._check_folder(init, resume)
        self.splits = loaders.build_splits(config.data, origin)
        samples = Path(config.data.sample_cache_dir) if config.data.sample_cache_dir else self.out / SAMPLE_CACHE
        self.mixture = loaders.training_mixture(config.data, self.splits, config.train.seed, origin, samples)
        self.val_sets = loaders.validation_datasets(config.data, self.splits, samples)
        self._check_validation_keys()
        torch.manual_seed(config.train.seed)  # the same initial weights on every process
        model = network.MonoGlass3D(self.model_config)
        if payload is None and init is None:
            network.init_encoder(model, config.model.backbone_weights)
        self.model = model.to(context.device)
        self.optimizer = self._optimizer(self.model)
        self.scheduler = torch.optim.lr_scheduler.ReduceLROnPlateau(
            self.optimizer, mode=config.scheduler.mode, factor=config.scheduler.factor,
            patience=config.scheduler.patience)
        self.scaler = torch.amp.GradScaler("cuda", enabled=self.amp != "off"
                                           and evaluate.amp_dtype(self.amp) == torch.float16)
        self.progress = {"epoch": 0, "batch": 0, "step": 0, "nonfinite_steps": 0, "skipped_samples": 0,
                         "best_value": None, "best_epoch": None, "finished": False, "seconds": 0.0}
        self._clock: tuple[float, float] | None = None  # (perf_counter at the loop's start, seconds before it)
        if init is not None:
            self._load_init(init)
        if payload is not None:
            self._restore(payload)
        if context.distributed:
            ids = [context.device.index] if context.device.type == "cuda" else None
            self.model = DistributedDataParallel(self.model, device_ids=ids)
        self.train_log = self.val_log = self.tensorboard = None
        if context.is_main:
            self._write_folder()
            if not self.val_sets:
                warnings.warn("no source has a validation split: no validation, no best.pt, no scheduler steps",
                              stacklevel=2)
            self.train_log, self.val_log = CsvLog(self.out / "train.csv"), CsvLog(self.out / "val.csv")
            if payload is not None:
                self.train_log.truncate_after(self.progress["step"])
                self.val_log.truncate_after(self.progress["step"])
            self.tensorboard = TensorBoardLog(self.out / "tensorboard",
                                              purge_step=self.progress["step"] + 1 if payload is not None else None)
        distributed.barrier(context)

    # ------------------------------------------------------------------ setup

    def _check_folder(self, init: Path | None, resume: bool) -> dict | None:
        """Check the run folder; the contents of last.pt when resuming, else None."""
        last = self.out / "last.pt"
        if resume and init is not None:
            raise UserError("--init and --resume exclude each other (a resumed run's checkpoint holds every weight)")
        if not resume:
            if last.is_file():
                raise UserError(f"{self.out} already holds a run (last.pt): pass --resume to continue it or "
                                "another --out")
            return None
        if not last.is_file():
            raise checkpoints.CheckpointError(f"nothing to resume: {last} does not exist")
        payload = checkpoints.load(last)
        checkpoints.check_compatible(payload, last, self.config.model.variant, self.model_config, self.origin)
        saved = _with_defaults(payload["train_config"], last)
        changed = [key for key in config_changes(saved, config_to_dict(self.config))
                   if not identity.may_change_on_resume(TrainConfig, key)]
        if changed:
            allowed = ", ".join(identity.resumable_keys(TrainConfig))
            raise UserError(f"--resume: {self.origin} differs from the run's saved config in {', '.join(changed)} "
                            f"(only {allowed} may change)")
        return payload

    def _check_validation_keys(self) -> None:
        if not self.val_sets:
            return
        known = evaluate.validation_keys(list(self.val_sets), self.model_config.predict_plane)
        for name, key in (("scheduler.monitor", self.config.scheduler.monitor),
                          ("train.select_metric", self.config.train.select_metric)):
            if key not in known:
                raise UserError(f"{self.origin}: {name} = {key!r} is not a validation quantity of this run; "
                                f"known: {', '.join(known)}")

    def _write_folder(self) -> None:
        """config.yaml (resolved), model.yaml (every architecture field), splits.json."""
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "config.yaml").write_text(dump_config(self.config), encoding="utf-8")
        (self.out / "model.yaml").write_text(
            yaml.safe_dump(checkpoints.model_config_to_dict(self.model_config), sort_keys=False,
                           default_flow_style=None), encoding="utf-8")
        loaders.save_split_records(self.out / "splits.json", self.splits)

    def _optimizer(self, model: network.MonoGlass3D) -> torch.optim.Optimizer:
        optim = self.config.optim
        groups = [
            {"params": list(model.backbone.parameters()), "lr": optim.backbone_lr, "name": "backbone"},
            {"params": list(model.decoder_parameters()), "lr": optim.lr, "name": "rest"},
        ]
        # One fused kernel per group instead of a few small ops per parameter (the same update).
        return torch.optim.AdamW(groups, lr=optim.lr, betas=optim.betas, weight_decay=optim.weight_decay,
                                 fused=self.context.device.type in ("cpu", "cuda"))

    def _load_init(self, path: Path) -> None:
        payload = checkpoints.load(path)
        checkpoints.check_compatible(payload, path, self.config.model.variant, self.model_config, self.origin)
        self.model.load_state_dict(payload["model"], strict=True)

    def _restore(self, payload: dict) -> None:
        self.model.load_state_dict(payload["model"], strict=True)
        self.optimizer.load_state_dict(payload["optimizer"])
        self.scheduler.load_state_dict(payload["scheduler"])
        if payload.get("scaler"):
            self.scaler.load_state_dict(payload["scaler"])
        self.progress.update(payload["progress"])
        states = payload.get("rng", [])
        if len(states) == self.context.world_size:
            checkpoints.set_rng_state(states[self.context.rank])
        else:
            warnings.warn(f"the checkpoint holds RNG states of {len(states)} processes, this run has "
                          f"{self.context.world_size}: dropout will not repeat the original run", stacklevel=2)

    # ------------------------------------------------------------------ checkpoints

    def _payload(self, full: bool) -> dict:
        model = _unwrap(self.model)
        payload = {
            "model_variant": self.config.model.variant,
            "model_config": checkpoints.model_config_to_dict(self.model_config),
            "train_config": config_to_dict(self.config),
            "config_origin": self.origin,
            "model": model.state_dict(),
            "progress": {**self.progress, "seconds": self.seconds()},
        }
        if full:
            payload["optimizer"] = self.optimizer.state_dict()
            payload["scheduler"] = self.scheduler.state_dict()
            payload["scaler"] = self.scaler.state_dict() if self.scaler.is_enabled() else {}
        return payload

    def _save_last(self) -> None:
        states = distributed.gather_objects(checkpoints.rng_state(), self.context)
        if self.context.is_main:
            checkpoints.save(self.out / "last.pt", {**self._payload(full=True), "rng": states})
        distributed.barrier(self.context)

    def seconds(self) -> float:
        """Training seconds of the run: those of the processes before this one (from the
        checkpoint resumed) plus this process's time in the loop so far."""
        if self._clock is None:
            return float(self.progress["seconds"])
        started, before = self._clock
        return before + time.perf_counter() - started

    # ------------------------------------------------------------------ steps

    def _step(self, batch: dict) -> dict | None:
        """One optimiser step; the loss terms, or None when the step was skipped (non-finite)."""
        batch = evaluate.to_device(batch, self.context.device)
        with evaluate.autocast(self.context.device, self.amp):
            output = self.model(batch["image"])
        losses = monoglass3d_loss(evaluate.float_outputs(output), batch, self.config.loss)
        finite = distributed.all_min(torch.isfinite(losses["total"].detach()).to(torch.float32), self.context)
        if finite.item() < 1:
            self.optimizer.zero_grad(set_to_none=True)
            return self._skip("loss", losses)
        self.scaler.scale(losses["total"]).backward()
        self.scaler.unscale_(self.optimizer)
        clip = self.config.optim.grad_clip if self.config.optim.grad_clip is not None else math.inf
        grad_norm = torch.nn.utils.clip_grad_norm_(self.model.parameters(), clip)
        if not torch.isfinite(grad_norm) and not self.scaler.is_enabled():
            self.optimizer.zero_grad(set_to_none=True)
            return self._skip("gradient norm", losses)
        self.scaler.step(self.optimizer)  # with fp16 loss scaling this skips an overflowing step itself
        self.scaler.update()
        self.optimizer.zero_grad(set_to_none=True)
        return {**{key: value.detach() for key, value in losses.items()}, "grad_norm": grad_norm.detach()}

    def _skip(self, what: str, losses: dict) -> None:
        self.progress["nonfinite_steps"] += 1
        count, limit = self.progress["nonfinite_steps"], self.config.train.max_nonfinite_steps
        terms = ", ".join(f"{k}={float(v.detach()):.4g}" for k, v in losses.items() if "@" not in k)
        if self.context.is_main:
            warnings.warn(f"epoch {self.progress['epoch'] + 1}, batch {self.progress['batch'] + 1}: non-finite "
                          f"{what} ({terms}): step skipped "
                          f"({count} of at most {limit})", stacklevel=2)
        if count > limit:
            raise TrainingError(
                f"stopped: {count} steps had a non-finite {what} (limit train.max_nonfinite_steps = {limit}); "
                f"last terms: {terms}. Lower optim.lr / optim.backbone_lr, keep optim.grad_clip, or check the data")
        return None

    def _log_step(self, epoch: int, losses: dict, images_per_s: float) -> None:
        keys = sorted(key for key in losses if key != "grad_norm")
        values = distributed.all_sum(torch.stack([losses[k].float() for k in keys]), self.context) / self.context.world_size
        terms = {key: float(value) for key, value in zip(keys, values.cpu())}
        if not self.context.is_main:
            return
        row = {"epoch": epoch, "step": self.progress["step"],
               "lr_backbone": self.optimizer.param_groups[0]["lr"], "lr": self.optimizer.param_groups[1]["lr"]}
        row.update({f"loss_{key}": terms[key] for key in CSV_TERMS if key in terms})
        row.update({"grad_norm": float(losses["grad_norm"]), "images_per_s": images_per_s,
                    "nonfinite_steps": self.progress["nonfinite_steps"],
                    "skipped_samples": self.progress["skipped_samples"]})
        self.train_log.write(row)
        scalars = {f"train/{key}": value for key, value in terms.items()}
        scalars.update({"train/lr_backbone": row["lr_backbone"], "train/lr": row["lr"],
                        "train/images_per_s": images_per_s, "train/grad_norm": row["grad_norm"]})
        self.tensorboard.scalars(scalars, self.progress["step"])

    # ------------------------------------------------------------------ validation

    def _validate(self, epoch: int, scheduler_step: bool) -> dict:
        if not self.val_sets:
            return {}
        data = self.config.data
        # The bare module: DDP's forward would broadcast buffers, a collective that processes with
        # unequal numbers of validation batches would wait on forever.
        results = evaluate.validate(_unwrap(self.model), self.val_sets, data.val_batch_size or data.batch_size,
                                    data.num_workers, self.context, self.amp, self.config.loss)
        monitor = results[self.config.scheduler.monitor]  # both keys checked at start-up
        if scheduler_step and not math.isnan(monitor):
            self.scheduler.step(monitor)
        selected = results[self.config.train.select_metric]
        best = self.progress["best_value"]
        better = not math.isnan(selected) and (
            best is None or (selected < best if self.config.train.select_mode == "min" else selected > best))
        if scheduler_step:  # a regular validation: counts for the plateau rule
            self.progress["validations_since_best"] = 0 if better else self.progress.get("validations_since_best", 0) + 1
        if better:
            self.progress["best_value"], self.progress["best_epoch"] = float(selected), epoch
            if self.context.is_main:
                checkpoints.save(self.out / "best.pt", self._payload(full=False))
        if self.context.is_main:
            self.val_log.write({"epoch": epoch, "step": self.progress["step"], **results})
            self.tensorboard.scalars(results, self.progress["step"])
            self.tensorboard.flush()
        return results

    # ------------------------------------------------------------------ the loop

    def epoch_batches(self, epoch: int, start: int = 0) -> loaders.EpochBatches:
        """This process's batches of mixture positions in `epoch` (sets the mixture's epoch)."""
        self.mixture.set_epoch(epoch)
        return loaders.epoch_batches(self.mixture, self.config.data, self.context.rank, self.context.world_size,
                                         start)

    def run(self) -> dict:
        try:
            return self._loop()
        finally:
            if self.tensorboard is not None:
                self.tensorboard.close()

    def _loop(self) -> dict:
        train = self.config.train
        data = self.config.data
        world = self.context.world_size
        results: dict = {}
        stopped = False
        self._clock = (time.perf_counter(), float(self.progress["seconds"]))
        while self.progress["epoch"] < train.epochs and not stopped and not self.progress.get("plateau"):
            epoch = self.progress["epoch"]
            batches = self.epoch_batches(epoch, start=self.progress["batch"])
            if batches.batches == 0:
                raise TrainingError(f"{self.origin}: {len(self.mixture)} training samples per epoch are fewer than "
                                    f"batch_size {data.batch_size} x {world} processes")
            generator = torch.Generator().manual_seed(train.seed)  # keeps the global RNG out of the loader
            loader = torch.utils.data.DataLoader(
                self.mixture, batch_sampler=batches, num_workers=data.num_workers, collate_fn=loaders.collate,
                pin_memory=self.context.device.type == "cuda", generator=generator)
            bar = progress_bar(batches.batches, f"epoch {epoch + 1}/{train.epochs}",
                               train.progress and self.context.is_main)
            bar.update(self.progress["batch"])
            self.model.train()
            tick = time.perf_counter()
            for batch in loaders.batches_of(loader):
                self.progress["skipped_samples"] += int(sum(batch["skipped"]))
                losses = self._step(batch)
                self.progress["batch"] += 1
                now = time.perf_counter()
                images_per_s = data.batch_size * world / max(now - tick, 1e-9)
                tick = now
                if losses is not None:
                    self.progress["step"] += 1
                    if self.progress["step"] % train.log_every == 0:
                        self._log_step(epoch, losses, images_per_s)
                    bar.set_postfix_str(f"loss {float(losses['total']):.4f}, {images_per_s:.1f} img/s")
                bar.update(1)
                if self.on_step is not None:
                    self.on_step(self.progress["step"])
                if train.max_steps is not None and self.progress["step"] >= train.max_steps:
                    stopped = True
                    break
                if train.checkpoint_every and self.progress["step"] % train.checkpoint_every == 0:
                    self._save_last()
            bar.close()
            epoch_done = self.progress["batch"] >= batches.batches
            if epoch_done:
                self.progress["epoch"], self.progress["batch"] = epoch + 1, 0
            last_epoch = self.progress["epoch"] >= train.epochs
            if epoch_done and ((epoch + 1) % train.val_every == 0 or last_epoch):
                results = self._validate(epoch, scheduler_step=True)
            elif stopped:
                results = self._validate(epoch, scheduler_step=False)  # a final look; the schedule is untouched
            if (train.stop_patience is not None and epoch_done
                    and self.progress.get("validations_since_best", 0) >= train.stop_patience):
                # The plateau rule (train.stop_patience): the validation curve has flattened.
                self.progress["plateau"] = True
            self.progress["finished"] = last_epoch or bool(self.progress.get("plateau"))
            self._save_last()
            if self.context.is_main:
                self._print_epoch(epoch, results)
        return {"steps": self.progress["step"], "epochs": self.progress["epoch"],
                "finished": self.progress["finished"], "nonfinite_steps": self.progress["nonfinite_steps"],
                "skipped_samples": self.progress["skipped_samples"], "best_value": self.progress["best_value"],
                "best_epoch": self.progress["best_epoch"], "plateau": bool(self.progress.get("plateau")),
                "validation": results,
                "seconds": self.seconds(), "out": str(self.out),
                "is_main": self.context.is_main}

    def _print_epoch(self, epoch: int, results: dict) -> None:
        shown = ", ".join(f"{key} {results[key]:.4f}" for key in ("val/loss", "val/iou", "val/abs_rel")
                          if key in results and not math.isnan(results[key]))
        print(f"epoch {epoch + 1}/{self.config.train.epochs}: step {self.progress['step']}"
              + (f", {shown}" if shown else ""), flush=True)


def train(config: TrainConfig, out: Path | str, init: Path | str | None = None, resume: bool = False,
          device: str = "auto", origin: str = "<config>", on_step=None) -> dict:
    """Train one run into `out` (see the module docstring); returns the Trainer's summary.

    `on_step(step)` is called after every batch (tests use it to interrupt a run)."""
    context = distributed.setup(device)
    try:
        trainer = Trainer(config, Path(out), context, Path(init) if init is not None else None, resume, origin, on_step)
        return trainer.run()
    finally:
        distributed.cleanup(context)



__all__ = ["Trainer", "TrainingError", "config_changes", "train"]
