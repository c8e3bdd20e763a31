// Losses against slow, obviously correct loops.

#include "torch_catch.hpp"  // first: see there

#include <cmath>


#include "segmap/trainer/losses.hpp"

using namespace segmap::trainer;

TEST_CASE("batch-hard triplet loss equals a brute-force computation", "[trainer]") {
  at::manual_seed(3);
  for (int trial = 0; trial < 5; ++trial) {
    const int64_t n = 12;
    const at::Tensor x = at::randn({n, 5}, at::kDouble);
    const at::Tensor labels = at::tensor({0, 0, 0, 1, 1, 2, 2, 2, 2, 3, 4, 4}, at::kLong);
    const double margin = 0.3 + 0.2 * trial;
    const double fast = batch_hard_triplet_loss(x, labels, margin).item<double>();

    auto dist = [&](int64_t i, int64_t j) {
      double s = 0;
      for (int64_t k = 0; k < x.size(1); ++k) {
        const double d = x[i][k].item<double>() - x[j][k].item<double>();
        s += d * d;
      }
      return std::sqrt(s);
    };
    double sum = 0;
    int anchors = 0;
    for (int64_t a = 0; a < n; ++a) {
      double hp = -1, hn = 1e300;
      for (int64_t j = 0; j < n; ++j) {
        if (j == a) continue;
        if (labels[j].item<int64_t>() == labels[a].item<int64_t>()) hp = std::max(hp, dist(a, j));
        else hn = std::min(hn, dist(a, j));
      }
      if (hp < 0) continue;  // class 3 has no positive
      sum += std::max(0.0, margin + hp - hn);
      ++anchors;
    }
    CHECK(fast == Approx(sum / anchors).epsilon(1e-6));
  }
}

TEST_CASE("triplet loss gradients are finite, also for identical descriptors", "[trainer]") {
  at::Tensor x = at::zeros({4, 3}).set_requires_grad(true);
  const at::Tensor labels = at::tensor({0, 0, 1, 1}, at::kLong);
  const at::Tensor l = batch_hard_triplet_loss(x, labels, 0.5);
  CHECK(l.item<double>() == Approx(0.5));
  l.backward();
  CHECK(at::isfinite(x.grad()).all().item<bool>());
}

TEST_CASE("weighted BCE matches its definition", "[trainer]") {
  at::manual_seed(4);
  const at::Tensor z = at::randn({2, 1, 4, 4, 4}, at::kDouble) * 3;
  const at::Tensor t = (at::rand({2, 1, 4, 4, 4}, at::kDouble) < 0.3).to(at::kDouble);
  const double gamma = 0.9;
  const at::Tensor y = at::sigmoid(z);
  const double ref = (-(gamma * t * at::log(y) + (1 - gamma) * (1 - t) * at::log(1 - y))).mean().item<double>();
  CHECK(weighted_bce_with_logits(z, t, gamma).item<double>() == Approx(ref).epsilon(1e-9));
}

TEST_CASE("classification loss ignores unlabelled rows", "[trainer]") {
  const at::Tensor logits = at::tensor({2.0, 0.0, 0.0, 3.0, 1.0, 1.0}, at::kDouble).reshape({3, 2});
  const at::Tensor labels = at::tensor({0, -1, 1}, at::kLong);
  const double ref = 0.5 * (std::log(1 + std::exp(-2.0)) + std::log(2.0));
  CHECK(classification_loss(logits, labels).item<double>() == Approx(ref).epsilon(1e-9));
}
