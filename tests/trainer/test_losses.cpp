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

TEST_CASE("batch-hard triplet loss with a cross-batch memory equals a brute-force computation", "[trainer]") {
  at::manual_seed(5);
  for (int trial = 0; trial < 5; ++trial) {
    const int64_t n = 10, m = 7;
    const at::Tensor x = at::randn({n, 4}, at::kDouble), mem = at::randn({m, 4}, at::kDouble);
    // Class 3 has one sample in the batch and one in the memory (its only positive); class 5 none at all.
    const at::Tensor labels = at::tensor({0, 0, 1, 1, 1, 2, 2, 3, 5, 0}, at::kLong);
    const at::Tensor mem_labels = at::tensor({0, 4, 4, 3, 1, 6, 6}, at::kLong);
    const double margin = 0.2 + 0.3 * trial;
    const double fast = batch_hard_triplet_loss(x, labels, margin, mem, mem_labels).item<double>();
    auto dist = [](const at::Tensor& a, const at::Tensor& b) {
      double s = 0;
      for (int64_t k = 0; k < a.size(0); ++k) s += std::pow(a[k].item<double>() - b[k].item<double>(), 2);
      return std::sqrt(s);
    };
    double sum = 0;
    int anchors = 0;
    for (int64_t a = 0; a < n; ++a) {
      const int64_t la = labels[a].item<int64_t>();
      double hp = -1, hn = 1e300;
      for (int64_t j = 0; j < n; ++j) {
        if (j == a) continue;
        const double d = dist(x[a], x[j]);
        if (labels[j].item<int64_t>() == la) hp = std::max(hp, d);
        else hn = std::min(hn, d);
      }
      for (int64_t j = 0; j < m; ++j) {
        const double d = dist(x[a], mem[j]);
        if (mem_labels[j].item<int64_t>() == la) hp = std::max(hp, d);
        else hn = std::min(hn, d);
      }
      if (hp < 0) continue;  // class 5: no positive anywhere
      sum += std::max(0.0, margin + hp - hn);
      ++anchors;
    }
    CHECK(anchors == 9);
    CHECK(fast == Approx(sum / anchors).epsilon(1e-6));
  }
  // An empty memory is the plain loss; a memory of far-away negatives changes nothing.
  const at::Tensor x = at::randn({6, 3}, at::kDouble);
  const at::Tensor labels = at::tensor({0, 0, 1, 1, 2, 2}, at::kLong);
  const double plain = batch_hard_triplet_loss(x, labels, 0.5).item<double>();
  CHECK(batch_hard_triplet_loss(x, labels, 0.5, at::Tensor(), at::Tensor()).item<double>() == plain);
  CHECK(batch_hard_triplet_loss(x, labels, 0.5, at::full({3, 3}, 1e3, at::kDouble), at::tensor({7, 8, 9}, at::kLong))
            .item<double>() == Approx(plain).epsilon(1e-12));
}

TEST_CASE("the triplet memory keeps the latest labelled rows, detached", "[trainer]") {
  TripletMemory mem(5);
  CHECK(mem.size() == 0);
  const at::Tensor a = at::arange(12, at::kFloat).reshape({4, 3}).set_requires_grad(true);
  mem.push(a * 1.0, at::tensor({0, -1, 2, 3}, at::kLong));  // the unlabelled row is not kept
  CHECK(mem.size() == 3);
  CHECK(!mem.descriptors().requires_grad());
  mem.push(at::full({3, 3}, -1.0), at::tensor({7, 8, 9}, at::kLong));
  REQUIRE(mem.size() == 5);  // the oldest one dropped
  CHECK(mem.labels().equal(at::tensor({2, 3, 7, 8, 9}, at::kLong)));
  CHECK(mem.descriptors()[0][0].item<float>() == 6.0f);
  CHECK(mem.descriptors()[4][2].item<float>() == -1.0f);
  mem.clear();
  CHECK(mem.size() == 0);
  TripletMemory off(0);
  off.push(a, at::tensor({0, 1, 2, 3}, at::kLong));
  CHECK(off.size() == 0);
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
