# SegMini at the CPU recipe: segmap.yaml's losses, schedule, sampler and augmentation at SegMini's sizes (half
# the filters and dense sizes of SegMap, same 64-d descriptor). The demo's descriptor (scripts/demo.sh): a step
# costs 0.304 s against SegMap's 0.762 s (bench_trainer --recipe --steps 5 --threads 1), so the demo trains
# twice SegMap's 240 steps (4 x 120 batches of 64) in less CPU time, for ROC AUC 0.862 / 0.860 / 0.858 over three
# seeds against SegMap's 0.844 / 0.846 on the demo's data (docs/trainer.md, "Sixth ablation").
# Train: segmap-train --config configs/train/segmini-recipe.yaml --data train.h5 --out runs/segmini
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
