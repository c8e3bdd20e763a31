# SegMini: SegMap with half the filters and half the dense sizes (same losses, same 64-d descriptor).
preprocessing:
  grid_x: 32
  grid_y: 32
  grid_z: 16
  min_voxel_m: 0.1
model:
  architecture: segmini
  conv1_filters: 16
  conv2_filters: 32
  conv3_filters: 32
  fc_size: 256
  descriptor_size: 64
  decoder_channels: 16
loss:
  classification_weight: 1.0
  reconstruction_weight: 200.0
  bce_gamma: 0.9
epochs: 30
batch_size: 64
learning_rate: 1.0e-4
threads: 2
seed: 1
