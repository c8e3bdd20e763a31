# SegMap, the long schedule on 2 CPU cores (issue #14): the recipe of segmap.yaml over about two hours
# with one LibTorch thread, on the merged train towns (never the test town), then the semantic head.
#   experiments/long_run.sh OUT      (simulates and extracts the towns, trains, evaluates; see docs/trainer.md)
# or, with the datasets at hand:
#   segmap-train --config configs/train/segmap-long.yaml --data train-towns.h5 --out runs/segmap-long
preprocessing:
  grid_x: 32
  grid_y: 32
  grid_z: 16
  min_voxel_m: 0.1
  align: true
model:
  architecture: segmap
loss:
  classification_weight: 1.0
  reconstruction_weight: 200.0
  bce_gamma: 0.9
  reconstruction_fraction: 0.25
augmentation:
  enabled: true
semantic:
  epochs: 100
epochs: 27
max_batches_per_epoch: 300
max_val_samples: 1000
batch_size: 64
learning_rate: 1.0e-3
lr_schedule:
  type: cosine
  warmup_steps: 200
  final_fraction: 0.01
sampler: shuffle
threads: 1
loader_threads: 1
seed: 1
