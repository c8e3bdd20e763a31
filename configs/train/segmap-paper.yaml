# SegMap descriptor, the paper's exact recipe (Dube et al., IJRR 2019): classification + 200 x weighted BCE
# reconstruction, Adam at a constant 1e-4, batch 64, 30 epochs. Kept for comparison (docs/trainer.md, ablation).
# Train: segmap-train --config configs/train/segmap-paper.yaml --data train.h5 --out runs/segmap-paper
preprocessing:
  grid_x: 32
  grid_y: 32
  grid_z: 16
  min_voxel_m: 0.1
  align: true
model:
  architecture: segmap
  conv1_filters: 32
  conv2_filters: 64
  conv3_filters: 64
  fc_size: 512
  descriptor_size: 64
  decoder_channels: 32
  dropout: 0.5
  classifier_dropout: 0.35
  descriptor_relu: true
loss:
  classification_weight: 1.0
  reconstruction_weight: 200.0
  bce_gamma: 0.9
  triplet_weight: 0.0
augmentation:
  enabled: true
  rotate: true
  max_removed_fraction: 0.1
  max_occluded_fraction: 0.5
semantic:
  epochs: 0
epochs: 30
batch_size: 64
learning_rate: 1.0e-4
sampler: shuffle
threads: 2
loader_threads: 1
prefetch_batches: 4
seed: 1
