#pragma once
// The descriptor networks (SegMap, SegMini and any custom sizes) as ONE TorchScript module:
// its methods are defined once, in TorchScript source (model.cpp), and the very same module
// is trained (autograd runs through the script interpreter) and exported. There is no second
// C++ definition of the forward pass that could drift from the exported one.
//
// Methods:
//   encode(voxels [N,1,X,Y,Z], scales [N,3]) -> descriptors [N,D]   (honours self.training)
//   describe(voxels, scales) -> descriptors                          (= encode; deployment name)
//   forward(voxels, scales) -> descriptors                           (= encode)
//   class_logits(descriptors) -> [N, num_classes]                    (training head)
//   decode_logits(descriptors) -> [N,1,X,Y,Z]
//   reconstruct(descriptors) -> occupancy probabilities [N,1,X,Y,Z]
//   classify(descriptors) -> semantic logits [N,3] (other, vehicle, building)
// Attributes (checked by libsegmap's CnnDescriber): format, architecture, grid_x/y/z,
// min_voxel_m, align, descriptor_size, num_classes, decoder_trained, semantic_trained.

#include <filesystem>
#include <string>
#include <vector>

#include <torch/script.h>

#include "segmap/trainer/batches.hpp"
#include "segmap/trainer/config.hpp"

namespace segmap::trainer {

/// A fresh module with Xavier-uniform weights (zero biases) drawn from `cfg.seed`.
torch::jit::Module build_model(const TrainConfig& cfg, int num_classes);

/// Trainable tensors of the descriptor network (encoder, classifier, decoder) and of the semantic head.
std::vector<at::Tensor> descriptor_parameters(const torch::jit::Module& m);
std::vector<at::Tensor> semantic_parameters(const torch::jit::Module& m);

/// Copies every parameter and buffer of `from` into `to` (same names and shapes, else InputError).
void copy_weights(const torch::jit::Module& from, torch::jit::Module& to, const std::string& from_name);

/// Batch buffers as tensors (views, no copy: `b` must outlive them).
at::Tensor voxels_tensor(Batch& b, const description::PreprocessingConfig& pre);
at::Tensor scales_tensor(Batch& b);

at::Tensor encode(torch::jit::Module& m, const at::Tensor& voxels, const at::Tensor& scales);
at::Tensor call(torch::jit::Module& m, const char* method, const at::Tensor& x);

/// Saves atomically (temporary name, then rename).
void save_module(torch::jit::Module& m, const std::filesystem::path& path);
/// Throws InputError with the file name when it is missing or not a segmap model.
torch::jit::Module load_module(const std::filesystem::path& path);

}  // namespace segmap::trainer
