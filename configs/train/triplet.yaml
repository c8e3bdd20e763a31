# Triplet loss with batch-hard mining (Hermans et al. 2017): batches of 16 classes x 4 observations.
model:
  architecture: segmap
loss:
  classification_weight: 0.0
  reconstruction_weight: 0.0
  triplet_weight: 1.0
  triplet_margin: 0.5
sampler: classes
samples_per_class: 4
epochs: 30
batch_size: 64
learning_rate: 1.0e-4
threads: 2
seed: 1
