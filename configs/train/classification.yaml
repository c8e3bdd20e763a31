# Classification only: the SegMap encoder trained with the softmax cross entropy alone (no decoder).
model:
  architecture: segmap
loss:
  classification_weight: 1.0
  reconstruction_weight: 0.0
epochs: 30
batch_size: 64
learning_rate: 1.0e-4
threads: 2
seed: 1
