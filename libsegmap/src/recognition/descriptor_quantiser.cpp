#include "segmap/recognition/descriptor_quantiser.hpp"

#include <algorithm>
#include <cmath>

#include "segmap/common/error.hpp"

namespace segmap::recognition {

DescriptorQuantiser DescriptorQuantiser::fit(const Eigen::Ref<const Eigen::MatrixXf>& d) {
  if (d.cols() == 0 || d.rows() == 0) throw InputError("DescriptorQuantiser::fit: no descriptors to fit to");
  if (!d.allFinite()) {
    for (Eigen::Index j = 0; j < d.cols(); ++j)
      if (!d.col(j).allFinite())
        throw InputError("DescriptorQuantiser::fit: descriptor " + std::to_string(j) + " has a non-finite value");
  }
  return from_range(d.rowwise().minCoeff(), d.rowwise().maxCoeff());
}

DescriptorQuantiser DescriptorQuantiser::from_range(const Eigen::VectorXf& lo, const Eigen::VectorXf& hi) {
  if (lo.size() != hi.size() || lo.size() == 0)
    throw InputError("DescriptorQuantiser: ranges of " + std::to_string(lo.size()) + " and " +
                     std::to_string(hi.size()) + " dimensions");
  DescriptorQuantiser q;
  q.scale.resize(lo.size());
  q.zero.resize(lo.size());
  for (Eigen::Index i = 0; i < lo.size(); ++i) {
    if (!std::isfinite(lo[i]) || !std::isfinite(hi[i]) || lo[i] > hi[i])
      throw InputError("DescriptorQuantiser: dimension " + std::to_string(i) + " has the range [" +
                       std::to_string(lo[i]) + ", " + std::to_string(hi[i]) + "]");
    q.scale[i] = (hi[i] - lo[i]) / 255.f;
    q.zero[i] = lo[i] + 128.f * q.scale[i];
  }
  return q;
}

std::size_t DescriptorQuantiser::encode(const Eigen::Ref<const Eigen::VectorXf>& x, std::int8_t* codes) const {
  if (x.size() != scale.size())
    throw InputError("DescriptorQuantiser: a descriptor of " + std::to_string(x.size()) +
                     " values for a quantiser of " + std::to_string(scale.size()));
  std::size_t clamped = 0;
  for (Eigen::Index d = 0; d < x.size(); ++d) {
    const float v = x[d];
    if (!std::isfinite(v))
      throw InputError("DescriptorQuantiser: non-finite value in dimension " + std::to_string(d));
    if (scale[d] == 0.f) {
      codes[d] = 0;
      clamped += v != zero[d] ? 1 : 0;
      continue;
    }
    const float r = (v - zero[d]) / scale[d];
    if (r < -128.5f || r > 127.5f) ++clamped;
    const float c = std::nearbyint(std::min(127.f, std::max(-128.f, r)));
    codes[d] = static_cast<std::int8_t>(c);
  }
  return clamped;
}

std::string DescriptorQuantiser::problem() const {
  if (scale.size() != zero.size())
    return std::to_string(scale.size()) + " scales for " + std::to_string(zero.size()) + " zero points";
  for (Eigen::Index d = 0; d < scale.size(); ++d) {
    if (!std::isfinite(scale[d]) || !std::isfinite(zero[d]))
      return "dimension " + std::to_string(d) + " has a non-finite scale or zero point";
    if (scale[d] < 0.f) return "dimension " + std::to_string(d) + " has a negative scale";
    if (!std::isfinite(zero[d] - 128.f * scale[d]) || !std::isfinite(zero[d] + 127.f * scale[d]))
      return "dimension " + std::to_string(d) + " has a range beyond float";
  }
  return "";
}

}  // namespace segmap::recognition
