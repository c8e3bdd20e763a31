# SegMap, the long schedule on 2 CPU cores: the recipe of segmap.yaml (0.3 x classification +
# 200 x weighted BCE reconstruction of a quarter of each batch + batch-hard triplet on 32 x 2 batches,
# 180-degree flips, Adam 1e-3 with warm-up and cosine decay) over about two hours with one LibTorch thread
# (6300 steps of 64 at about 1.2 s), on the merged train towns (never the test town), then the semantic head.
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
  classification_weight: 0.3
  reconstruction_weight: 200.0
  bce_gamma: 0.9
  triplet_weight: 1.0
  triplet_margin: 0.5
  reconstruction_fraction: 0.25
augmentation:
  enabled: true
  rotate: true
  max_removed_fraction: 0.1
  max_occluded_fraction: 0.5
  flip_probability: 0.5
semantic:
  epochs: 40
epochs: 21
max_batches_per_epoch: 300
max_val_samples: 1000
batch_size: 64
learning_rate: 1.0e-3
lr_schedule:
  type: cosine
  warmup_steps: 200
  final_fraction: 0.01
sampler: classes
samples_per_class: 2
threads: 1
loader_threads: 1
prefetch_batches: 4
seed: 1
