#include "segmap/evaluation/descriptor_evaluation.hpp"

#include <algorithm>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/description/preprocessing.hpp"
#include "segmap/evaluation/reconstruction_quality.hpp"
#include "segmap/evaluation/retrieval.hpp"

namespace segmap::evaluation {

DescriptorMatrix describe_observations(const dataset::SegmentDataset& data, description::SegmentDescriber& describer,
                                       std::size_t min_points, std::size_t chunk,
                                       const std::function<void(std::size_t)>& progress) {
  const std::size_t n = data.observations.size();
  DescriptorMatrix out = DescriptorMatrix::Zero(describer.dim(), Eigen::Index(n));
  chunk = std::max<std::size_t>(1, chunk);
  for (std::size_t b = 0; b < n; b += chunk) {
    std::vector<const std::vector<Eigen::Vector3f>*> segments;
    std::vector<Eigen::Index> columns;
    for (std::size_t i = b; i < std::min(n, b + chunk); ++i)
      if (data.observations[i].points.size() >= min_points) {
        segments.push_back(&data.observations[i].points);
        columns.push_back(Eigen::Index(i));
      }
    if (!segments.empty()) {
      const DescriptorMatrix d = describer.describe(segments);
      if (d.rows() != out.rows() || d.cols() != Eigen::Index(segments.size()))
        throw Error("describe_observations: " + describer.name() + " gave " + std::to_string(d.cols()) +
                    " descriptors of " + std::to_string(d.rows()) + " values for " + std::to_string(segments.size()) +
                    " segments of " + std::to_string(out.rows()));
      for (std::size_t k = 0; k < columns.size(); ++k) out.col(columns[k]) = d.col(Eigen::Index(k));
    }
    if (progress) progress(std::min(n, b + chunk));
  }
  return out;
}

std::size_t non_finite_columns(const DescriptorMatrix& desc) {
  std::size_t bad = 0;
  for (Eigen::Index i = 0; i < desc.cols(); ++i) bad += !desc.col(i).allFinite();
  return bad;
}

std::vector<std::size_t> pair_completeness_bins(const dataset::SegmentDataset& data,
                                                const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs,
                                                std::size_t bins) {
  if (bins == 0) throw Error("pair_completeness_bins: no bins");
  const std::vector<double> completeness = observation_completeness(data);
  std::vector<std::size_t> out;
  out.reserve(pairs.size());
  for (const auto& [a, b] : pairs) {
    const double c = std::clamp(std::min(completeness.at(a), completeness.at(b)), 0.0, 1.0);
    out.push_back(std::min(bins - 1, std::size_t(c * double(bins))));
  }
  return out;
}

double mean_reconstruction_ratio(const dataset::SegmentDataset& data, description::SegmentDescriber& describer,
                                 const DescriptorMatrix& desc, double threshold, std::size_t max_observations) {
  const description::DescriptorSignature sig = describer.signature();
  if (!describer.can_reconstruct() || !sig.has_preprocessing)
    throw Error("mean_reconstruction_ratio: " + describer.name() + " cannot reconstruct");
  if (desc.cols() != Eigen::Index(data.observations.size()))
    throw Error("mean_reconstruction_ratio: " + std::to_string(desc.cols()) + " descriptors for " +
                std::to_string(data.observations.size()) + " observations");
  const std::size_t n = std::min(data.observations.size(), max_observations);
  if (n == 0) return 0.0;
  const std::size_t stride = std::max<std::size_t>(1, data.observations.size() / n);
  std::vector<std::size_t> picked;
  for (std::size_t i = 0; i < data.observations.size() && picked.size() < n; i += stride) picked.push_back(i);
  std::vector<const std::vector<Eigen::Vector3f>*> points;
  DescriptorMatrix sub(desc.rows(), Eigen::Index(picked.size()));
  for (std::size_t k = 0; k < picked.size(); ++k) {
    points.push_back(&data.observations[picked[k]].points);
    sub.col(Eigen::Index(k)) = desc.col(Eigen::Index(picked[k]));
  }
  const auto decoded = describer.reconstruct(points, sub, static_cast<float>(threshold), nullptr);
  const description::PreprocessingConfig& p = sig.preprocessing;
  double sum = 0;
  for (std::size_t k = 0; k < picked.size(); ++k) {
    const auto aligned = description::apply_alignment(*points[k], description::compute_alignment(*points[k], p.align));
    const double voxel = double(description::voxel_scales(aligned, p).maxCoeff());
    sum += reconstruction_ratio(*points[k], decoded.at(k), voxel);
  }
  return sum / double(picked.size());
}

SemanticScore semantic_score(const dataset::SegmentDataset& data, const std::vector<int>& predicted) {
  if (predicted.size() != data.observations.size())
    throw Error("semantic_score: " + std::to_string(predicted.size()) + " predictions for " +
                std::to_string(data.observations.size()) + " observations");
  SemanticScore s;
  for (std::size_t i = 0; i < predicted.size(); ++i) {
    const auto& o = data.observations[i];
    if (o.semantic == 0 || o.split != dataset::Split::kValidation) continue;
    ++s.confusion[{int(o.segment_class), predicted[i]}];
    ++s.observations;
    s.correct += predicted[i] == int(o.segment_class);
  }
  return s;
}

}  // namespace segmap::evaluation
