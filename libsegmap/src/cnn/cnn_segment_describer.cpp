// The TorchScript CNN as a SegmentDescriber (description/segment_describer.hpp; make_cnn_describer is
// declared in description/cnn_descriptor.hpp). Lives in segmap_cnn with the CnnDescriber, so that only
// programs using the CNN load LibTorch.

#include "segmap/io/binary.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/description/segment_describer.hpp"

namespace segmap::description {

namespace {
class CnnSegmentDescriber final : public SegmentDescriber {
 public:
  CnnSegmentDescriber(const std::string& path, const description::CnnDescriberConfig& c) : cnn_(path, c) {
    const std::string bytes = io::read_file(path);
    model_hash_ = io::fnv1a64(bytes.data(), bytes.size());
  }
  DescriptorSignature signature() const override {
    DescriptorSignature sig;
    sig.kind = "cnn";
    sig.dim = dim();
    sig.parameters = "architecture=" + cnn_.architecture();
    sig.has_preprocessing = true;
    sig.preprocessing = cnn_.preprocessing();
    sig.model_hash = model_hash_;
    return sig;
  }
  int dim() const override { return cnn_.descriptor_size(); }
  std::string name() const override { return "cnn (" + cnn_.architecture() + ")"; }
  DescriptorMatrix describe(const std::vector<const std::vector<Eigen::Vector3f>*>& segments) override {
    std::vector<std::vector<Eigen::Vector3f>> copies;
    copies.reserve(segments.size());
    for (const auto* s : segments) copies.push_back(*s);
    return cnn_.describe(copies);
  }
  bool can_reconstruct() const override { return cnn_.has_decoder(); }
  std::vector<std::vector<Eigen::Vector3f>> reconstruct(const std::vector<const std::vector<Eigen::Vector3f>*>& segments,
                                                        const DescriptorMatrix& d,
                                                        float threshold,
                                                        std::vector<description::Mesh>* meshes) override {
    if (!can_reconstruct()) return {};
    return cnn_.reconstruct_points(segments, d, threshold, meshes);
  }
  bool can_classify() const override { return cnn_.has_semantic_head(); }
  std::vector<int> classify(const DescriptorMatrix& d) override {
    std::vector<int> out(static_cast<std::size_t>(d.cols()), -1);
    if (!can_classify() || d.cols() == 0) return out;
    const DescriptorMatrix logits = cnn_.classify(d);
    for (Eigen::Index i = 0; i < logits.cols(); ++i) {
      Eigen::Index best = 0;
      logits.col(i).maxCoeff(&best);
      out[static_cast<std::size_t>(i)] = static_cast<int>(best);
    }
    return out;
  }

 private:
  description::CnnDescriber cnn_;
  std::uint64_t model_hash_ = 0;
};

}  // namespace

std::unique_ptr<SegmentDescriber> make_cnn_describer(const std::string& model_path,
                                                     const description::CnnDescriberConfig& config) {
  return std::make_unique<CnnSegmentDescriber>(model_path, config);
}

}  // namespace segmap::description
