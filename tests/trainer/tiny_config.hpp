#pragma once
// A network small enough to train in seconds on 2 cores: 8 x 8 x 8 grid, a few filters.

#include "segmap/trainer/config.hpp"

namespace segmap::test {

inline trainer::TrainConfig tiny_config() {
  trainer::TrainConfig c;
  c.preprocessing.grid_x = 8;
  c.preprocessing.grid_y = 8;
  c.preprocessing.grid_z = 8;
  c.preprocessing.min_voxel_m = 0.1;
  c.model.architecture = "custom";
  c.model.conv1_filters = 4;
  c.model.conv2_filters = 8;
  c.model.conv3_filters = 8;
  c.model.fc_size = 32;
  c.model.descriptor_size = 16;
  c.model.decoder_channels = 4;
  c.model.semantic_hidden = 16;
  c.model.dropout = 0.1;
  c.model.classifier_dropout = 0.0;
  c.learning_rate = 3e-3;
  c.batch_size = 16;
  c.epochs = 3;
  c.threads = 1;
  c.loader_threads = 2;
  c.seed = 7;
  return c;
}

}  // namespace segmap::test
