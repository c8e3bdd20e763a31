#include "segmap/description/segment_describer.hpp"

#include <cstdio>

namespace segmap::description {

std::string DescriptorSignature::describe() const {
  std::string s = kind + " (" + parameters + "), " + std::to_string(dim) + " values";
  if (has_preprocessing) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), ", grid %dx%dx%d, min voxel %g m, align %d", preprocessing.grid_x,
                  preprocessing.grid_y, preprocessing.grid_z, preprocessing.min_voxel_m, preprocessing.align ? 1 : 0);
    s += buf;
  }
  if (model_hash != 0) {
    char buf[40];
    std::snprintf(buf, sizeof(buf), ", model %016llx", static_cast<unsigned long long>(model_hash));
    s += buf;
  }
  return s;
}

std::string DescriptorSignature::difference(const DescriptorSignature& o) const {
  if (kind != o.kind) return "descriptor kind (" + kind + " vs " + o.kind + ")";
  if (dim != o.dim) return "descriptor size (" + std::to_string(dim) + " vs " + std::to_string(o.dim) + " values)";
  if (parameters != o.parameters) return "descriptor parameters ('" + parameters + "' vs '" + o.parameters + "')";
  if (has_preprocessing != o.has_preprocessing) return "CNN preprocessing (recorded in one only)";
  if (has_preprocessing) {
    const auto& a = preprocessing;
    const auto& b = o.preprocessing;
    if (a.grid_x != b.grid_x || a.grid_y != b.grid_y || a.grid_z != b.grid_z || a.min_voxel_m != b.min_voxel_m ||
        a.align != b.align)
      return "CNN preprocessing";  // both are in describe()
  }
  if (model_hash != o.model_hash) return "model weights (file fingerprints)";
  return "";
}

namespace {
class EigenDescriber final : public SegmentDescriber {
 public:
  explicit EigenDescriber(const EigenDescriberConfig& c) : config_(c) {}
  int dim() const override { return config_.features.vertical_extent ? 8 : 7; }
  std::string name() const override { return "eigen"; }
  DescriptorSignature signature() const override {
    DescriptorSignature sig;
    sig.kind = "eigen";
    sig.dim = dim();
    char buf[128];
    std::snprintf(buf, sizeof(buf), "vertical_extent=%d vertical_extent_scale=%.12g", config_.features.vertical_extent ? 1 : 0,
                  config_.vertical_extent_scale);
    sig.parameters = buf;
    return sig;
  }
  DescriptorMatrix describe(const std::vector<const std::vector<Eigen::Vector3f>*>& segments) override {
    DescriptorMatrix out(dim(), static_cast<Eigen::Index>(segments.size()));
    for (std::size_t i = 0; i < segments.size(); ++i) {
      std::vector<float> d = description::eigenvalue_descriptor(*segments[i], config_.features);
      if (config_.features.vertical_extent) d[7] *= static_cast<float>(config_.vertical_extent_scale);
      for (int k = 0; k < dim(); ++k) out(k, static_cast<Eigen::Index>(i)) = d[static_cast<std::size_t>(k)];
    }
    return out;
  }

 private:
  EigenDescriberConfig config_;
};
}  // namespace

std::unique_ptr<SegmentDescriber> make_eigen_describer(const EigenDescriberConfig& config) {
  return std::make_unique<EigenDescriber>(config);
}

}  // namespace segmap::description
