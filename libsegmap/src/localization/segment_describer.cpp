#include "segmap/localization/segment_describer.hpp"

namespace segmap::localization {

namespace {
class EigenDescriber final : public SegmentDescriber {
 public:
  explicit EigenDescriber(const EigenDescriberConfig& c) : config_(c) {}
  int dim() const override { return config_.features.vertical_extent ? 8 : 7; }
  std::string name() const override { return "eigen"; }
  recognition::DescriptorMatrix describe(const std::vector<const std::vector<Eigen::Vector3f>*>& segments) override {
    recognition::DescriptorMatrix out(dim(), static_cast<Eigen::Index>(segments.size()));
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

}  // namespace segmap::localization
