#pragma once
// What the localization pipeline needs from a descriptor: segment points in, one
// descriptor column per segment out. Implementations wrap the eigenvalue features (the
// paper's baseline, no model needed; make_eigen_describer, here, in libsegmap) and the
// TorchScript CNN (make_cnn_describer, declared in cnn_descriptor.hpp and defined in
// segmap_cnn: a program that does not link segmap_cnn cannot name it).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmap/description/eigenvalue_features.hpp"
#include "segmap/description/isosurface.hpp"
#include "segmap/description/preprocessing.hpp"
#include "segmap/common/descriptor_matrix.hpp"

namespace segmap::description {

/// What makes descriptors comparable: two describers whose signatures are equal give the same
/// descriptor for the same segment. Stored in a map file (map_file.hpp) and checked on loading.
struct DescriptorSignature {
  std::string kind;        ///< "eigen" or "cnn"
  int dim = 0;             ///< values per descriptor
  std::string parameters;  ///< canonical text of what changes the values (eigen: its config; cnn: architecture)
  bool has_preprocessing = false;  ///< cnn: the voxelization it was trained with
  PreprocessingConfig preprocessing;
  std::uint64_t model_hash = 0;  ///< cnn: FNV-1a 64 of the model file's bytes (its weights)
  /// One line for messages, e.g. "cnn (architecture=segmap), 64 values, grid 32x32x16, min voxel 0.1 m, align 1,
  /// model 0x1234abcd...".
  std::string describe() const;
  /// Empty when `other` gives comparable descriptors, else what differs.
  std::string difference(const DescriptorSignature& other) const;
};


class SegmentDescriber {
 public:
  virtual ~SegmentDescriber() = default;
  virtual int dim() const = 0;
  virtual std::string name() const = 0;
  /// What a map described by this describer must match (map_file.hpp); by default its name and size.
  virtual DescriptorSignature signature() const {
    DescriptorSignature s;
    s.kind = name();
    s.dim = dim();
    return s;
  }
  /// One column per segment (points in the world frame, z up).
  virtual DescriptorMatrix describe(const std::vector<const std::vector<Eigen::Vector3f>*>& segments) = 0;
  /// True when classify() works (a CNN with a semantic head).
  virtual bool can_classify() const { return false; }
  /// True when reconstruct() works (a CNN with a decoder).
  virtual bool can_reconstruct() const { return false; }
  /// Points decoded from descriptor column i where segment i was (CnnDescriber::reconstruct_points),
  /// with `meshes` also their isosurfaces; empty when the describer cannot reconstruct.
  virtual std::vector<std::vector<Eigen::Vector3f>> reconstruct(
      const std::vector<const std::vector<Eigen::Vector3f>*>& /*segments*/,
      const DescriptorMatrix& /*descriptors*/, float /*threshold*/ = 0.5f,
      std::vector<Mesh>* /*meshes*/ = nullptr) {
    return {};
  }
  /// Semantic class of each descriptor column, the value of a SegmentClass (segmap/io/semantic_classes.hpp:
  /// 0 other, 1 vehicle, 2 building), or -1 without a semantic head.
  virtual std::vector<int> classify(const DescriptorMatrix& descriptors) {
    return std::vector<int>(static_cast<std::size_t>(descriptors.cols()), -1);
  }
};

struct EigenDescriberConfig {
  EigenvalueFeatureConfig features{true};
  double vertical_extent_scale = 0.1;

  template <class V>
  void visit(V& v) {
    v.section("features", features, "Eigenvalue features (Weinmann et al.).");
    v.field("vertical_extent_scale", vertical_extent_scale,
            "The vertical extent [m] is multiplied by this so that it weighs like the unitless features "
            "in L2 retrieval.",
            {0.0, 100.0});
  }
};

/// The eigenvalue-feature baseline descriptor.
std::unique_ptr<SegmentDescriber> make_eigen_describer(const EigenDescriberConfig& config = {});

}  // namespace segmap::description
