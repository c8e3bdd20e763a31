# SegMini at the CPU recipe (segmini-recipe.yaml, every other key the same) with the sensor-effect
# augmentations on: simulated segments made to look more like real LiDAR segments (KITTI) for sim-to-real
# transfer. Suggested settings, not yet tuned by a training run (docs/trainer.md, "Sensor effects"):
# 2 cm jitter on every sample; a quarter of the samples re-voxelized at up to 0.25 m; a quarter reduced to
# the rings of a virtual HDL-64E 15-40 m away; up to 2 holes of up to 0.4 m radius; a ground remnant on 30 %.
# Train: segmap-train --config configs/train/segmini-real.yaml --data train.h5 --out runs/segmini-real
preprocessing:
  grid_x: 32
  grid_y: 32
  grid_z: 16
  min_voxel_m: 0.1
  align: true
model:
  architecture: segmini
  conv1_filters: 16
  conv2_filters: 32
  conv3_filters: 32
  fc_size: 256
  descriptor_size: 64
  decoder_channels: 16
  dropout: 0.5
  classifier_dropout: 0.35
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
  jitter_sigma_m: 0.02
  resample_probability: 0.25
  max_resample_voxel_m: 0.25
  scanline_probability: 0.25
  min_scanline_spacing_deg: 0.33
  max_scanline_spacing_deg: 0.5
  min_scanline_range_m: 15.0
  max_scanline_range_m: 40.0
  max_holes: 2
  max_hole_radius_m: 0.4
  ground_remnant_probability: 0.3
semantic:
  epochs: 0
epochs: 30
batch_size: 64
learning_rate: 1.0e-3
lr_schedule:
  type: cosine
  warmup_steps: 50
  final_fraction: 0.01
sampler: classes
samples_per_class: 2
threads: 2
loader_threads: 1
prefetch_batches: 4
seed: 1
