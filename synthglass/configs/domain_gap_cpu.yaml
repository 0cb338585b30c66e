# The domain-gap study at the scale of a 2-core CPU: does pretraining on renders help, how much
# labelled target data does it replace, which randomisation matters. Results: docs/study/cpu/.
#
# The target domain is a PROXY, not real data: renders of three scene families that no pool
# contains (office, shopfront, stair), with changed appearance (more night, brick and concrete,
# tinted glass, wider exposure) and strong sensor effects, exported to the GS3D layout in
# sequences of 4 frames. Every output says so.
#
# Run it in chunks (each call stops cleanly when interrupted; a rerun skips finished cells and
# resumes renders and trainings), with --out outside the clone:
#   synthglass ablate --config domain_gap_cpu --out ~/synthglass-study/domain_gap_cpu --prepare
#   synthglass ablate --config domain_gap_cpu --out ~/synthglass-study/domain_gap_cpu
# (--prepare only renders the proxy target and the pools; README "The CPU-scale study".)
# On machines that may be replaced without warning, run it row by row, committing each
# finished row's results (docs/ablations.md, "Rows as units"):
#   scripts/study_rows.sh domain_gap_cpu ~/synthglass-study/domain_gap_cpu docs/study/cpu
description: CPU-scale domain-gap study on a proxy target domain (small-cnn from scratch, renders 224x182, training 112x84)
real:
  root: null              # built in <out>/cache/proxy_target-<hash>/gs3d
  proxy: true
proxy_target:
  family: mix
  members: [office, shopfront, stair]
  changes:
    family: proxy-target
    lighting:
      mode: {day: 0.3, overcast: 0.2, night: 0.5}
      exposure_jitter_ev: [-1.0, 0.7]
    materials:
      walls: {paint: 0.4, brick: 0.6}
      floor: {carpet: 0.4, concrete: 0.6}
    panes: {tint_strength: [0.05, 0.2]}
    sensor:
      vignetting_strength: [0.2, 0.5]
      blur_probability: 0.7
      blur_sigma_px: [0.5, 1.5]
      shot_noise: [0.005, 0.02]
      jpeg_probability: 0.8
      jpeg_quality: [50, 85]
  n: 320                  # 240 training frames (60 sequences), 80 test frames
  # A proxy no recipe choice has seen: the recipe (resolution, encoder, clipping, cnn_grid, the
  # fine-tuning rate and patience) was chosen on frames of the seed-1000 proxy, 41 of them in its
  # test split; seed 2000 draws other scenes, so its test frames are read once, for the tables.
  seed: 2000
  test_fraction: 0.25
  frames_per_sequence: 4
  render: {width: 224, height: 182, workers: 2}
synthetic:
  family: mix
  members: [default, corridor, atrium, curtain_wall, meeting_room, layered, skylight]
  seed: 0
  size: 1000
  render: {width: 224, height: 182, workers: 2}
base_train: small_cpu.yaml
set: []
pretrain:
  set:                    # one image budget for every pretraining: 30 of small_cpu.yaml's 800-image epochs,
    - train.epochs=30     # without its plateau rule, so a knob-off pool and its all-on pool (and the scale
    - train.stop_patience=null   # row's sizes) are pretrained on as many images; best.pt is still the
                          # best validation on the pool's own held-out renders (docs/study/cpu/README.md,
                          # "One pretraining budget")
finetune:
  set:                    # the target's training split is 24 to 216 frames: shorter epochs, and the
    - data.samples_per_epoch=240   # patience that its noisy 24-frame validation needs: at patience 4
    - train.stop_patience=8        # runs stopped on noise after 1,200 images; the cap is only an
    - train.epochs=80              # upper bound (at 40 one 100 % cell still improved; docs/study/cpu/README.md)
from_pretraining:
  set:                    # pretrain_finetune only: at the from-scratch rate of 1e-3 fine-tuning lost
    - optim.lr=1.0e-4              # segmentation that the pretraining had; at 1e-4 it kept it and
    - optim.backbone_lr=1.0e-4     # gained depth (trial F1, docs/study/cpu/README.md)
matrix:
  sources: [real_only, synthetic_only, pretrain_finetune]
  real_fractions: [0.1, 0.25, 1.0]
  synthetic_sizes: [250, 500, 1000]
  scale_sources: [pretrain_finetune]
  scale_real_fraction: 0.1
  knobs: [lighting, materials, distractors, sensor]
  knob_sources: [pretrain_finetune]
  knob_real_fraction: 0.1
  knob_synthetic_size: 250
  seeds: [0, 1, 2]
  share_pretraining: false  # every seed of every row pretrains: a knob's effect and the scale row's
                           # rise carry the pretraining's variance, and every row's ± means the same
eval:
  batch_size: 8
  workers: 0
report:
  sheet_real_fraction: 0.25   # contact_sheet.png: real_only beside pretrain_finetune at 25 %
