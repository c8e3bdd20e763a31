#pragma once
// The learned segment descriptor at deployment: loads a TorchScript model exported by
// segmap-train and describes segments through the same preprocessing the trainer used
// (preprocessing.hpp), with the grid parameters read from the model file itself.
// LibTorch stays out of this header.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/descriptor_matrix.hpp"
#include "segmap/common/input_policy.hpp"
#include "segmap/description/isosurface.hpp"
#include "segmap/description/preprocessing.hpp"

namespace segmap::description {

/// What a descriptor model file must satisfy, checked by description::CnnDescriber when it loads the model (policy::Invariant).
inline constexpr policy::Invariant kModelInvariants[] = {
    {"model.torchscript", "it exists and is a readable TorchScript archive", policy::Treatment::Error, "no such file|not a readable TorchScript model|is not a regular file", "description::CnnDescriber"},
    {"model.segmap", "it is a segmap descriptor model: its attributes, methods and grid", policy::Treatment::Error, "not a segmap descriptor model|has no attribute|has no method|unusable grid|do not fit", "description::CnnDescriber"},
    {"model.finite", "it describes a probe segment with finite values", policy::Treatment::Error, "NaN or infinite values", "description::CnnDescriber"},
};

struct CnnDescriberConfig {
  int threads = 0;         ///< LibTorch intra-op threads; 0 leaves LibTorch's setting
  bool optimize = true;    ///< freeze the module and run optimize_for_inference (oneDNN)
  int batch_size = 64;     ///< segments per forward pass (docs/benchmarks.md, "Trainer")
  bool tune_allocator = true;  ///< keep large tensors off mmap (segmap/common/allocator.hpp)
  bool flip_average = false;   ///< average with the descriptor of the grid rotated 180 degrees about z

  template <class V>
  void visit(V& v) {
    v.field("threads", threads, "LibTorch threads for the CNN (0: LibTorch's default).", {0, 256});
    v.field("optimize", optimize, "Freeze and optimise the TorchScript model for inference (faster; "
                                  "results equal to float rounding).");
    v.field("batch_size", batch_size, "Segments per forward pass (64: near the fastest in "
                                          "bench_trainer --sweep and keeps latency low; "
                                          "docs/benchmarks.md, \"Trainer\").", {1, 65536});
    v.field("tune_allocator", tune_allocator,
            "Tune glibc's malloc for large tensors (no mmap per activation, so no page faults in "
            "every pass; docs/benchmarks.md, \"Trainer\"); process-wide, see segmap/common/allocator.hpp.");
    v.field("flip_average", flip_average,
            "Describe every segment twice, as aligned and rotated by 180 degrees about the vertical axis (the "
            "alignment's flip ambiguity), and average the two descriptors: twice the CNN time.");
  }
};

class CnnDescriber {
 public:
  /// Throws InputError naming the file when it is missing, corrupt, not a segmap model, or
  /// stores inconsistent preprocessing parameters.
  explicit CnnDescriber(const std::filesystem::path& model, const CnnDescriberConfig& cfg = {});
  ~CnnDescriber();
  CnnDescriber(CnnDescriber&&) noexcept;
  CnnDescriber& operator=(CnnDescriber&&) noexcept;

  /// The preprocessing the model was trained with (read from the model file).
  const PreprocessingConfig& preprocessing() const;
  /// Throws ConfigError when `expected` differs from the model's preprocessing.
  void check_preprocessing_matches(const PreprocessingConfig& expected) const;
  int descriptor_size() const;
  std::string architecture() const;
  bool has_decoder() const;
  bool has_semantic_head() const;

  /// One column per segment (points in any frame whose z is up).
  DescriptorMatrix describe(const std::vector<std::vector<Eigen::Vector3f>>& segments) const;
  /// Already voxelized input: n * cells occupancies and n * 3 scales.
  DescriptorMatrix describe_voxels(const float* voxels, const float* scales, std::size_t n) const;
  /// Occupancy probabilities of the n descriptor columns, n * cells floats in the layout of preprocessing.hpp.
  std::vector<float> reconstruct(const DescriptorMatrix& descriptors) const;
  /// The map reconstruction of the paper (Section 5.4): the points decoded from descriptor column i,
  /// where segment i was. The decoder's occupancy above `threshold` at cell centres is scaled by
  /// the segment's voxel sides and moved back by its alignment (preprocessing.hpp); `segments[i]`
  /// are the points column i was computed from (only their alignment and extent are used, which a
  /// deployed map would store next to the descriptor). `threshold` 0 keeps, per segment, as
  /// many of the most probable cells as the segment itself occupies (ties at the cut are all kept):
  /// robust to a decoder whose probabilities are not calibrated yet. Throws InputError without a decoder.
  /// With `meshes`, also the isosurface of each decoded grid at the same cut (isosurface.hpp:
  /// closed around exactly the kept cells), moved back like the points.
  std::vector<std::vector<Eigen::Vector3f>> reconstruct_points(
      const std::vector<const std::vector<Eigen::Vector3f>*>& segments, const DescriptorMatrix& descriptors,
      float threshold = 0.5f, std::vector<Mesh>* meshes = nullptr) const;
  /// Semantic logits, one column of 3 (other, vehicle, building) per descriptor column.
  DescriptorMatrix classify(const DescriptorMatrix& descriptors) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class SegmentDescriber;  // segment_describer.hpp

/// The CNN as the localization pipeline's SegmentDescriber (segment_describer.hpp). Defined in
/// segmap_cnn (link segmap::cnn). Throws InputError naming the file when the model cannot be used.
std::unique_ptr<SegmentDescriber> make_cnn_describer(const std::string& model_path,
                                                     const CnnDescriberConfig& config = {});

}  // namespace segmap::description
