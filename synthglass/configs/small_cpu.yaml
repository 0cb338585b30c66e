# Training from scratch on a 2-core CPU: the `small-cnn` variant at 112x84, the base of the CPU-scale
# domain-gap study (domain_gap_cpu.yaml), which fills in its data source. To use it on its own,
# render first and pass the folder:
#   synthglass render --n 1000 --width 224 --height 182 --workers 2 --out renders/small_cpu
#   synthglass train --config small_cpu --out runs/small_cpu
#
# Measured choices (docs/study/cpu/README.md, "Recipe"): the convolutional encoder (a ViT of this
# size learns less from scratch at this budget), learning rate 1e-3 for every layer (the paper's
# 5e-6 assumes a pretrained encoder), gradient clipping at 10 (at 1.0 the plane terms' gradients,
# norm 5-20 from scratch, shrink every step 5-20x), plane terms weighted 0.3, 112x84 (renders at
# 224x182 are resized on loading; about 2.3x the images per second of 224x182), the encoder's levels
# on a fusion grid of 7-pixel cells (16x12 at 112x84, where the ViT's 14 gives 8x6). Every "epoch" is
# 800 images, validated after each; the plateau rule stops a run after 4 validations without a
# better validation loss (best.pt is the best), 30 epochs at most.
description: small-cnn model from scratch at 112x84 on a CPU
model:
  variant: small-cnn
  backbone_weights: null          # from scratch: the convolutional encoder has no pretrained weights here
  overrides:
    cnn_grid: 7
data:
  sources:
    - kind: native
      root: renders/small_cpu
      name: renders
      make: synthglass render --n 1000 --width 224 --height 182 --workers 2 --out renders/small_cpu
  width: 112
  height: 84
  batch_size: 8
  num_workers: 0                  # loading in the training process: workers would share its 2 cores
  val_fraction: 0.1
  samples_per_epoch: 800
loss:
  plane_param_weight: 0.3
  plane_geometry_weight: 0.3
  stage_label_stride: 2
optim:
  backbone_lr: 1.0e-3
  lr: 1.0e-3
  weight_decay: 0.05
  grad_clip: 10.0
scheduler:
  factor: 0.5
  patience: 2
  monitor: val/loss
  mode: min
train:
  epochs: 30
  stop_patience: 4
  select_metric: val/loss
  select_mode: min
  seed: 0
