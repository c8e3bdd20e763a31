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
class CnnSegmentDescriber final : public SegmentDescriber {
 public:
  CnnSegmentDescriber(const std::string& path, const description::CnnDescriberConfig& c) : cnn_(path, c) {}
  int dim() const override { return cnn_.descriptor_size(); }
  std::string name() const override { return "cnn (" + cnn_.architecture() + ")"; }
  recognition::DescriptorMatrix describe(const std::vector<const std::vector<Eigen::Vector3f>*>& segments) override {
    std::vector<std::vector<Eigen::Vector3f>> copies;
    copies.reserve(segments.size());
    for (const auto* s : segments) copies.push_back(*s);
    // Row per segment from the CNN; the index wants a column per segment.
    return cnn_.describe(copies).transpose();
  }
  bool can_classify() const override { return cnn_.has_semantic_head(); }
  std::vector<int> classify(const recognition::DescriptorMatrix& d) override {
    std::vector<int> out(static_cast<std::size_t>(d.cols()), -1);
    if (!can_classify() || d.cols() == 0) return out;
    const description::DescriptorMatrix logits = cnn_.classify(d.transpose());
    for (Eigen::Index i = 0; i < logits.rows(); ++i) {
      Eigen::Index best = 0;
      logits.row(i).maxCoeff(&best);
      out[static_cast<std::size_t>(i)] = static_cast<int>(best);
    }
    return out;
  }

 private:
  description::CnnDescriber cnn_;
};

}  // namespace

std::unique_ptr<SegmentDescriber> make_cnn_describer(const std::string& model_path,
                                                     const description::CnnDescriberConfig& config) {
  return std::make_unique<CnnSegmentDescriber>(model_path, config);
}

std::unique_ptr<SegmentDescriber> make_eigen_describer(const EigenDescriberConfig& config) {
  return std::make_unique<EigenDescriber>(config);
}

}  // namespace segmap::localization
