# SegMap descriptor (Dube et al., IJRR 2019): 0.3 x classification + 200 x weighted BCE reconstruction, plus a
# batch-hard triplet loss on P x K batches (32 segments x 2 observations), with the CPU recipe of
# docs/trainer.md ("Training recipe"): Adam with a warm-up and a cosine decay from 1e-3, the decoder trained
# on a quarter of each batch (a step costs 0.54 s instead of 1.39 s on 2 cores), and random 180-degree
# flips of the aligned segment. The classification weight is 0.3, not the paper's 1: on the demo's data the
# cross entropy over single tracks of one town pulls against retrieval in another (median k 34 -> 17 at
# 240 steps; docs/trainer.md, "Ablation"). Two observations of 32 segments per batch rather than four of 16:
# ROC AUC 0.821 -> 0.844 on the demo's generator-1.9 data (third ablation). The paper's recipe: segmap-paper.yaml.
# Train: segmap-train --config configs/train/segmap.yaml --data train.h5 --out runs/segmap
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
