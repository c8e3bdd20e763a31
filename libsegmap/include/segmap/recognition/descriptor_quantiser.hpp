#pragma once
// Per-dimension int8 quantisation of descriptors.
//
//   value = zero[d] + scale[d] * code,   code in [-128, 127]
//
// fitted to the minimum and maximum of each dimension over a set of descriptors, so that code
// -128 is the minimum and 127 the maximum of that dimension: scale = (max - min) / 255,
// zero = min + 128 scale. Every value of the fitted set is then within half a step of its
// code, |x - x^| <= scale/2 in each dimension (the bound the tests check), and a descriptor's
// L2 error is at most ||scale/2||.
//
// Why min/max and not robust percentiles: percentiles would clamp the tails of the map's own
// descriptors, and those are the values that tell segments apart; with 256 levels the step of a
// min/max fit is already small against the spread of a dimension (the demo's CNN descriptors:
// docs/localization.md, "int8 descriptors"), so there is little resolution to win.
//
// A value outside the range (by more than half a step) is clamped to the nearest end and counted:
// encode() returns how many values of the descriptor it clamped. Non-finite values are an error.

#include <cstddef>
#include <cstdint>
#include <string>

#include <Eigen/Core>

namespace segmap::recognition {

struct DescriptorQuantiser {
  Eigen::VectorXf scale;  ///< per dimension, >= 0 (0: the dimension was constant in the fitted set)
  Eigen::VectorXf zero;   ///< per dimension: the value of code 0

  int dim() const { return static_cast<int>(scale.size()); }
  bool empty() const { return scale.size() == 0; }

  /// Fits to the columns of `descriptors` (min and max of each row). Throws InputError when there
  /// are no columns or a value is not finite.
  static DescriptorQuantiser fit(const Eigen::Ref<const Eigen::MatrixXf>& descriptors);
  /// The quantiser whose codes -128 and 127 are `lo` and `hi` (finite, lo <= hi; InputError otherwise).
  static DescriptorQuantiser from_range(const Eigen::VectorXf& lo, const Eigen::VectorXf& hi);
  /// The values of codes -128 and 127.
  Eigen::VectorXf lo() const { return zero - 128.f * scale; }
  Eigen::VectorXf hi() const { return zero + 127.f * scale; }

  /// Writes dim() codes of `x` to `codes`; returns how many values were clamped (farther than half
  /// a step outside [lo, hi]; of a constant dimension: any other value). Throws InputError on a
  /// non-finite value or a wrong size.
  std::size_t encode(const Eigen::Ref<const Eigen::VectorXf>& x, std::int8_t* codes) const;
  /// The dim() values of `codes`.
  void decode(const std::int8_t* codes, float* out) const {
    for (int d = 0; d < dim(); ++d) out[d] = zero[d] + scale[d] * float(codes[d]);
  }
  Eigen::VectorXf decode(const std::int8_t* codes) const {
    Eigen::VectorXf v(dim());
    decode(codes, v.data());
    return v;
  }
  /// Upper bound of ||x - decode(encode(x))|| for an x within the range: ||scale / 2||.
  float error_bound() const { return 0.5f * scale.norm(); }

  /// Empty when usable, else what is wrong (sizes differ, a non-finite value, a negative scale):
  /// for readers of stored quantisers.
  std::string problem() const;
};

}  // namespace segmap::recognition
