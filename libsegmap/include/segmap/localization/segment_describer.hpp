#pragma once
// What the localization pipeline needs from a descriptor: segment points in, one
// descriptor column per segment out. Implementations wrap the eigenvalue features (the
// paper's baseline, no model needed) and the TorchScript CNN.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/description/eigenvalue_features.hpp"
#include "segmap/recognition/descriptor_index.hpp"

namespace segmap::localization {

class SegmentDescriber {
 public:
  virtual ~SegmentDescriber() = default;
  virtual int dim() const = 0;
  virtual std::string name() const = 0;
  /// One column per segment (points in the world frame, z up).
  virtual recognition::DescriptorMatrix describe(const std::vector<const std::vector<Eigen::Vector3f>*>& segments) = 0;
  /// True when classify() works (a CNN with a semantic head).
  virtual bool can_classify() const { return false; }
  /// True when reconstruct() works (a CNN with a decoder).
  virtual bool can_reconstruct() const { return false; }
  /// Points decoded from descriptor column i where segment i was (CnnDescriber::reconstruct_points),
  /// with `meshes` also their isosurfaces; empty when the describer cannot reconstruct.
  virtual std::vector<std::vector<Eigen::Vector3f>> reconstruct(
      const std::vector<const std::vector<Eigen::Vector3f>*>& /*segments*/,
      const recognition::DescriptorMatrix& /*descriptors*/, float /*threshold*/ = 0.5f,
      std::vector<description::Mesh>* /*meshes*/ = nullptr) {
    return {};
  }
  /// Semantic class of each descriptor column: 0 other, 1 vehicle, 2 building.
  virtual std::vector<int> classify(const recognition::DescriptorMatrix& descriptors) {
    return std::vector<int>(static_cast<std::size_t>(descriptors.cols()), -1);
  }
};

/// Semantic classes of the CNN's semantic head.
enum SemanticHeadClass : int { kOther = 0, kVehicle = 1, kBuilding = 2 };

struct EigenDescriberConfig {
  description::EigenvalueFeatureConfig features{true};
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

/// The TorchScript CNN exported by segmap-train (description/cnn_descriptor.hpp).
/// Throws InputError naming the file when the model cannot be used.
std::unique_ptr<SegmentDescriber> make_cnn_describer(const std::string& model_path,
                                                     const description::CnnDescriberConfig& config = {});

}  // namespace segmap::localization
