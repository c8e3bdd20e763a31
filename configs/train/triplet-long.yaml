# The triplet variant, the long schedule: segmap-long.yaml's recipe and steps (batch-hard
# triplet on 32 x 2 batches, margin 0.5, 180-degree flips, Adam 1e-3 with warm-up and cosine decay, 6300
# steps of 64, one LibTorch thread) with neither the classification nor the reconstruction term (no
# decoder: about a quarter of SegMap's time per step). On the long run's merged train towns:
#   experiments/long_run.sh OUT --config configs/train/triplet-long.yaml --run triplet-long
preprocessing:
  grid_x: 32
  grid_y: 32
  grid_z: 16
  min_voxel_m: 0.1
  align: true
model:
  architecture: segmap
loss:
  classification_weight: 0.0
  reconstruction_weight: 0.0
  triplet_weight: 1.0
  triplet_margin: 0.5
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
