# Fine-tuning on the real dataset (GS3D layout) from a pretraining checkpoint, the paper's
# settings (section "Training Setup"): 630x504, AdamW (backbone 5e-6, the rest 5e-5),
# reduce-on-plateau (factor 0.95, patience 8 epochs), 230 epochs.
#
# Data:  the real dataset in data/gs3d/{train,test}/<sequence>/<frame>/ (CONVENTIONS.md "GS3D")
# Run:   synthglass train --config finetune_real --init runs/pretrain_synthetic/best.pt \
#            --out runs/finetune_real
#        (without --init: the paper's real-only training from Depth Anything V2 weights)
# Override any field with --set dotted.key=value, e.g. --set data.real_fraction=0.25.
#
# Project choices (not in the paper): batch size 4 per GPU, weight decay 0.01, gradient clipping
# at norm 1.0; validation = whole training sequences held out (10 %, formats.splits), which drive
# the scheduler and best.pt through the validation total loss (val/loss); test/ is never read
# by training (synthglass eval reads it).
description: MonoGlass3D fine-tuning on real GS3D data (paper settings)
model:
  variant: full
  backbone_weights: weights/depth_anything_v2_vits.pth   # used only without --init
data:
  sources:
    - kind: gs3d
      root: data/gs3d
      name: real
      make: put the real dataset (GS3D layout, docs/CONVENTIONS.md) at data/gs3d
  width: 630
  height: 504
  batch_size: 4
  num_workers: 4
  val_fraction: 0.1
  real_fraction: 1.0
  real_fraction_unit: sequence
optim:
  backbone_lr: 5.0e-6
  lr: 5.0e-5
  weight_decay: 0.01
  grad_clip: 1.0
scheduler:
  factor: 0.95
  patience: 8
  monitor: val/loss
  mode: min
train:
  epochs: 230
  val_every: 1
  select_metric: val/loss
  select_mode: min
  amp: auto
  seed: 0
