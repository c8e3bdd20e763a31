// evaluation/descriptor_evaluation.hpp: segmap-eval's describing, completeness bins, reconstruction
// ratio and semantic score, each against a direct computation.

#include <random>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/description/preprocessing.hpp"
#include "segmap/evaluation/descriptor_evaluation.hpp"
#include "segmap/evaluation/reconstruction_quality.hpp"
#include "segmap/evaluation/retrieval.hpp"

using namespace segmap;
using namespace segmap::evaluation;
using dataset::SegmentDataset;

namespace {

// Tracks of growing observations with random points; track k has 1 + k % 4 observations, the
// i-th of them 2 + 3 i points (so some have fewer than 3).
SegmentDataset random_dataset(std::uint32_t tracks, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  SegmentDataset d;
  d.sequences = {{"00", "sim"}};
  for (std::uint32_t k = 0; k < tracks; ++k)
    for (std::uint32_t i = 0; i <= k % 4; ++i) {
      dataset::SegmentObservation o;
      o.track = k;
      o.scan = 10 * k + i;
      o.time = double(o.scan);
      o.centroid = Eigen::Vector3d(5.0 * k, 0, 0);
      for (std::uint32_t p = 0; p < 2 + 3 * i; ++p)
        o.points.emplace_back(5.f * float(k) + u(rng), 2.f * u(rng), 1.f + u(rng));
      o.semantic = (k % 3 == 0) ? 0 : 10;
      o.segment_class = SegmentClass(k % 3);
      o.split = (k % 2) ? dataset::Split::kValidation : dataset::Split::kTrain;
      d.observations.push_back(o);
    }
  return d;
}

// Reconstructs each segment as its own points moved by `shift`.
class EchoDescriber : public description::SegmentDescriber {
 public:
  explicit EchoDescriber(float shift) : shift_(shift) {}
  int dim() const override { return 2; }
  std::string name() const override { return "echo"; }
  description::DescriptorSignature signature() const override {
    description::DescriptorSignature s;
    s.kind = "echo";
    s.dim = 2;
    s.has_preprocessing = true;
    s.preprocessing.grid_x = s.preprocessing.grid_y = s.preprocessing.grid_z = 8;
    s.preprocessing.min_voxel_m = 0.1;
    return s;
  }
  DescriptorMatrix describe(const std::vector<const std::vector<Eigen::Vector3f>*>& segments) override {
    DescriptorMatrix d(2, Eigen::Index(segments.size()));
    for (std::size_t i = 0; i < segments.size(); ++i) d.col(Eigen::Index(i)) << float(segments[i]->size()), 1.f;
    return d;
  }
  bool can_reconstruct() const override { return true; }
  std::vector<std::vector<Eigen::Vector3f>> reconstruct(const std::vector<const std::vector<Eigen::Vector3f>*>& segments,
                                                        const DescriptorMatrix& d, float, std::vector<description::Mesh>*) override {
    REQUIRE(d.cols() == Eigen::Index(segments.size()));
    std::vector<std::vector<Eigen::Vector3f>> out;
    for (std::size_t i = 0; i < segments.size(); ++i) {
      REQUIRE(d(0, Eigen::Index(i)) == float(segments[i]->size()));  // the descriptor of this very segment
      out.emplace_back();
      for (const auto& p : *segments[i]) out.back().push_back(p + Eigen::Vector3f(shift_, 0, 0));
    }
    return out;
  }

 private:
  float shift_;
};

}  // namespace

TEST_CASE("describe_observations: a column per observation, zeros below min_points, chunks do not matter",
          "[evaluation]") {
  const SegmentDataset d = random_dataset(20, 1);
  const auto eigen = description::make_eigen_describer();
  std::size_t calls = 0;
  const DescriptorMatrix got = describe_observations(d, *eigen, 3, 7, [&](std::size_t done) {
    ++calls;
    CHECK(done <= d.observations.size());
  });
  CHECK(calls == (d.observations.size() + 6) / 7);
  REQUIRE(got.cols() == Eigen::Index(d.observations.size()));
  REQUIRE(got.rows() == eigen->dim());
  std::size_t zero = 0;
  for (std::size_t i = 0; i < d.observations.size(); ++i) {
    const auto& pts = d.observations[i].points;
    if (pts.size() < 3) {
      CHECK(got.col(Eigen::Index(i)).isZero());
      ++zero;
      continue;
    }
    const DescriptorMatrix one = eigen->describe({&pts});  // the oracle: one segment at a time
    CHECK(got.col(Eigen::Index(i)) == one.col(0));
  }
  CHECK(zero > 0);
  CHECK(describe_observations(d, *eigen, 3, 1000) == got);
  CHECK(non_finite_columns(got) == 0);
  DescriptorMatrix broken = got;
  broken(1, 4) = std::numeric_limits<float>::quiet_NaN();
  broken(0, 9) = std::numeric_limits<float>::infinity();
  broken(2, 9) = std::numeric_limits<float>::quiet_NaN();
  CHECK(non_finite_columns(broken) == 2);
}

TEST_CASE("pair_completeness_bins: the less complete observation's bin", "[evaluation]") {
  const SegmentDataset d = random_dataset(12, 2);
  const std::vector<double> c = observation_completeness(d);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for (std::uint32_t a = 0; a < d.observations.size(); ++a)
    for (std::uint32_t b = a; b < d.observations.size(); b += 3) pairs.emplace_back(a, b);
  const auto bins = pair_completeness_bins(d, pairs, 4);
  REQUIRE(bins.size() == pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const double m = std::min(c[pairs[k].first], c[pairs[k].second]);
    const std::size_t want = m >= 1.0 ? 3 : std::size_t(m * 4);  // [0, .25) [.25, .5) [.5, .75) [.75, 1]
    CHECK(bins[k] == want);
  }
  CHECK_THROWS_AS(pair_completeness_bins(d, pairs, 0), Error);
}

TEST_CASE("mean_reconstruction_ratio: 1 for a perfect decoder, 0 for one a metre off, over the sample",
          "[evaluation]") {
  const SegmentDataset d = random_dataset(16, 3);
  EchoDescriber perfect(0.f), off(1000.f);
  const DescriptorMatrix desc = describe_observations(d, perfect);
  CHECK(mean_reconstruction_ratio(d, perfect, desc, 0.0, 1000) == Approx(1.0));
  CHECK(mean_reconstruction_ratio(d, off, desc, 0.0, 5) == Approx(0.0));
  // Half a voxel off along x: the oracle is reconstruction_ratio on every sampled observation.
  EchoDescriber half(0.05f);
  const std::size_t n = 5, stride = d.observations.size() / n;
  double sum = 0;
  const description::PreprocessingConfig p = half.signature().preprocessing;
  for (std::size_t k = 0; k < n; ++k) {
    const auto& pts = d.observations[k * stride].points;
    const auto aligned = description::apply_alignment(pts, description::compute_alignment(pts, p.align));
    std::vector<Eigen::Vector3f> moved;
    for (const auto& q : pts) moved.push_back(q + Eigen::Vector3f(0.05f, 0, 0));
    sum += reconstruction_ratio(pts, moved, double(description::voxel_scales(aligned, p).maxCoeff()));
  }
  CHECK(mean_reconstruction_ratio(d, half, desc, 0.0, n) == Approx(sum / double(n)));
  const auto eigen = description::make_eigen_describer();
  CHECK_THROWS_AS(mean_reconstruction_ratio(d, *eigen, desc, 0.0, 5), Error);  // cannot reconstruct
  CHECK_THROWS_AS(mean_reconstruction_ratio(d, perfect, desc.leftCols(3), 0.0, 5), Error);
}

TEST_CASE("semantic_score: labelled validation observations only, confusion by (true, predicted)", "[evaluation]") {
  const SegmentDataset d = random_dataset(30, 4);
  std::vector<int> predicted;
  for (std::size_t i = 0; i < d.observations.size(); ++i) predicted.push_back(int(i % 3));
  const SemanticScore s = semantic_score(d, predicted);
  std::size_t n = 0, correct = 0;
  std::map<std::pair<int, int>, std::size_t> confusion;
  for (std::size_t i = 0; i < d.observations.size(); ++i) {
    const auto& o = d.observations[i];
    if (o.semantic == 0 || o.split != dataset::Split::kValidation) continue;
    ++n;
    correct += predicted[i] == int(o.segment_class);
    ++confusion[{int(o.segment_class), predicted[i]}];
  }
  REQUIRE(n > 0);
  CHECK(s.observations == n);
  CHECK(s.correct == correct);
  CHECK(s.confusion == confusion);
  CHECK(s.accuracy() == Approx(double(correct) / double(n)));
  CHECK(semantic_score(SegmentDataset{}, {}).accuracy() == 0.0);
  CHECK_THROWS_AS(semantic_score(d, {1, 2}), Error);
}
