# Semantic head (vehicle / building / other) on the frozen descriptor of a trained model,
# 70/30 split by segment. Give the model to start from:
#   segmap-train --config configs/train/semantics.yaml --set init_model=runs/segmap/model.pt \
#                --data train.h5 --out runs/segmap-semantics
# (with init_model empty and epochs > 0 the descriptor is trained first, then the head).
model:
  architecture: segmap
  semantic_hidden: 64
  semantic_dropout: 0.5
semantic:
  epochs: 100
  batch_size: 64
  learning_rate: 1.0e-3
  train_fraction: 0.7
epochs: 0
threads: 2
seed: 1
