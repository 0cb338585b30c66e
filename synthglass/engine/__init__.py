"""Training, fine-tuning, evaluation and prediction: composes `synthglass.data` and
`synthglass.model` with the losses and metrics here; owns checkpoints, run folders and logs.

- `train_config`: the typed training configuration (`configs/*.yaml`, `--set` overrides);
- `train`: the loop (DDP under torchrun, mixed precision on GPU, exact resume);
- `losses`: the paper's loss terms, named and weighted in one place;
- `metrics`: segmentation and depth metrics, pure functions (CONVENTIONS "Metrics");
- `evaluate`: per-image metrics, validation, the eval report;
- `predict` and `instances`: per-image outputs and plane instances from predicted maps;
- `checkpoint`, `data`, `distributed`, `logging`: the plumbing.
"""
