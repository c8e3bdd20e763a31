# Autoencoder only: the descriptor is trained by the reconstruction loss alone (no class labels used).
model:
  architecture: segmap
loss:
  classification_weight: 0.0
  reconstruction_weight: 200.0
  bce_gamma: 0.9
epochs: 30
batch_size: 64
learning_rate: 1.0e-4
threads: 2
seed: 1
