// The learning-rate schedule against its definition, and the new recipe options in the training loop:
// resume continues the schedule, label smoothing and partial decoding against oracles.

#include "torch_catch.hpp"  // first: see there

#include <cmath>
#include <random>

#include "segmap/io/atomic_file.hpp"
#include "segmap/trainer/augmentation.hpp"
#include "segmap/trainer/batches.hpp"
#include "segmap/trainer/losses.hpp"
#include "segmap/trainer/model.hpp"
#include "segmap/trainer/schedule.hpp"
#include "segmap/trainer/training.hpp"
#include "synthetic.hpp"
#include "test_support.hpp"
#include "tiny_config.hpp"

using namespace segmap;
using namespace segmap::trainer;

TEST_CASE("the learning-rate schedule gives the documented values", "[trainer][recipe]") {
  TrainConfig c;
  c.learning_rate = 2e-3;
  SECTION("constant, no warm-up: the paper") {
    for (std::int64_t s : {0, 1, 500, 9999}) CHECK(learning_rate_at(c, s, 10000) == 2e-3);
  }
  SECTION("linear warm-up to the peak") {
    c.lr_schedule.warmup_steps = 4;
    CHECK(learning_rate_at(c, 0, 100) == Approx(0.5e-3));
    CHECK(learning_rate_at(c, 1, 100) == Approx(1.0e-3));
    CHECK(learning_rate_at(c, 3, 100) == Approx(2.0e-3));
    CHECK(learning_rate_at(c, 4, 100) == Approx(2.0e-3));
  }
  SECTION("cosine from the peak to final_fraction x peak at the last step") {
    c.lr_schedule.type = "cosine";
    c.lr_schedule.warmup_steps = 10;
    c.lr_schedule.final_fraction = 0.1;
    const std::int64_t total = 111;  // 10 warm-up steps, then steps 10 .. 110: 100 intervals
    CHECK(learning_rate_at(c, 9, total) == Approx(2e-3));
    CHECK(learning_rate_at(c, 10, total) == Approx(2e-3));
    // Half way (step 60): the mean of peak and floor.
    CHECK(learning_rate_at(c, 60, total) == Approx(0.5 * (2e-3 + 0.2e-3)));
    // A quarter (step 35): floor + (peak - floor) (1 + cos(pi/4)) / 2.
    CHECK(learning_rate_at(c, 35, total) == Approx(0.2e-3 + 1.8e-3 * 0.5 * (1 + std::cos(M_PI / 4))));
    CHECK(learning_rate_at(c, 110, total) == Approx(0.2e-3));
    double prev = 1;
    for (std::int64_t s = 10; s < total; ++s) {  // monotone after the warm-up
      const double lr = learning_rate_at(c, s, total);
      CHECK(lr <= prev);
      prev = lr;
    }
  }
  SECTION("step decay") {
    c.lr_schedule.type = "step";
    c.lr_schedule.decay_every_steps = 100;
    c.lr_schedule.decay_factor = 0.5;
    CHECK(learning_rate_at(c, 99, 1000) == Approx(2e-3));
    CHECK(learning_rate_at(c, 100, 1000) == Approx(1e-3));
    CHECK(learning_rate_at(c, 250, 1000) == Approx(0.5e-3));
  }
}

TEST_CASE("label smoothing is the cross entropy with a smoothed target", "[trainer][recipe]") {
  at::manual_seed(3);
  const at::Tensor logits = at::randn({5, 7}, at::kDouble);
  const at::Tensor labels = at::tensor(std::vector<int64_t>{0, 6, -1, 3, 3}, at::kLong);
  const double e = 0.2;
  // Oracle: an explicit loop over rows with a label and over classes.
  double sum = 0;
  int rows = 0;
  for (int i = 0; i < 5; ++i) {
    const int64_t y = labels[i].item<int64_t>();
    if (y < 0) continue;
    double z = 0;
    for (int k = 0; k < 7; ++k) z += std::exp(logits[i][k].item<double>());
    for (int k = 0; k < 7; ++k) {
      const double target = (k == y ? 1.0 - e : 0.0) + e / 7.0;
      sum -= target * (logits[i][k].item<double>() - std::log(z));
    }
    ++rows;
  }
  CHECK(classification_loss(logits, labels, e).item<double>() == Approx(sum / rows).epsilon(1e-12));
  CHECK(classification_loss(logits, labels, 0.0).item<double>() ==
        Approx(classification_loss(logits, labels).item<double>()));
}

TEST_CASE("a resumed run continues the learning-rate schedule where it stopped", "[trainer][recipe]") {
  const auto data = test::synthetic_dataset(4, 6, 1);
  auto cfg = test::tiny_config();
  cfg.epochs = 4;
  cfg.lr_schedule.type = "cosine";
  cfg.lr_schedule.warmup_steps = 2;
  cfg.lr_schedule.final_fraction = 0.05;
  cfg.grad_clip_norm = 1.0;
  cfg.loss.label_smoothing = 0.1;
  cfg.loss.reconstruction_fraction = 0.5;
  test::TempDir straight("segmap-sched-straight"), resumed("segmap-sched-resumed"), again("segmap-sched-again");
  const auto a = train(cfg, data, nullptr, straight.path(), false);
  REQUIRE(a.epochs.size() == 4);
  // The schedule reaches its floor at the run's last step and decays on the way.
  CHECK(a.epochs.back().learning_rate == Approx(cfg.learning_rate * 0.05));
  CHECK(a.epochs[0].learning_rate > a.epochs[1].learning_rate);
  CHECK(a.epochs[1].learning_rate > a.epochs[2].learning_rate);

  // Killed after epoch 2 (its checkpoint is written before epoch_end runs), then resumed.
  TrainCallbacks kill;
  kill.epoch_end = [](const EpochMetrics& r) {
    if (r.epoch == 2) throw std::runtime_error("killed");
  };
  CHECK_THROWS_WITH(train(cfg, data, nullptr, resumed.path(), false, kill), "killed");
  const auto b = train(cfg, data, nullptr, resumed.path(), true);
  CHECK(b.resumed_after_epoch == 2);
  REQUIRE(b.epochs.size() == 4);
  for (int e = 0; e < 4; ++e) {
    CHECK(b.epochs[e].learning_rate == a.epochs[e].learning_rate);
    CHECK(b.epochs[e].train_loss == a.epochs[e].train_loss);
    CHECK(b.epochs[e].val_loss == a.epochs[e].val_loss);
  }
  const auto ma = load_module(straight / "model.pt"), mb = load_module(resumed / "model.pt");
  std::map<std::string, at::Tensor> pa;
  for (const auto& p : ma.named_parameters(false)) pa[p.name] = p.value;
  std::size_t same = 0;
  for (const auto& p : mb.named_parameters(false)) same += at::equal(pa.at(p.name), p.value);
  CHECK(same == pa.size());

  // Same seed, same result with every new option on.
  const auto c = train(cfg, data, nullptr, again.path(), false);
  for (int e = 0; e < 4; ++e) CHECK(c.epochs[e].train_loss == a.epochs[e].train_loss);
}

TEST_CASE("reconstruction_fraction decodes a part of each training batch only; decoder passes do not matter", "[trainer][recipe]") {
  const auto data = test::synthetic_dataset(4, 6, 1);
  auto cfg = test::tiny_config();
  cfg.epochs = 2;
  cfg.augmentation.enabled = false;
  test::TempDir full("segmap-recfull"), part("segmap-recpart");
  const auto a = train(cfg, data, nullptr, full.path(), false);
  cfg.loss.reconstruction_fraction = 0.25;
  const auto b = train(cfg, data, nullptr, part.path(), false);
  // The first step is the same forward pass; the losses differ because a quarter is decoded.
  CHECK(a.epochs[0].train_reconstruction != b.epochs[0].train_reconstruction);
  CHECK(std::isfinite(b.epochs[1].val_reconstruction));
  CHECK(b.epochs[1].val_reconstruction > 0);
  // Passes of 1 sample instead of all at once: the same loss up to float rounding.
  test::TempDir passes("segmap-recpasses");
  cfg.decoder_batch = 1;
  const auto c = train(cfg, data, nullptr, passes.path(), false);
  CHECK(c.epochs[0].train_reconstruction == Approx(b.epochs[0].train_reconstruction).epsilon(1e-4));
  CHECK(c.epochs[1].val_loss == Approx(b.epochs[1].val_loss).epsilon(1e-3));
}

TEST_CASE("bf16 autocast trains close to float32 and exports a float32 model", "[trainer][recipe]") {
  const auto data = test::synthetic_dataset(4, 6, 1);
  auto cfg = test::tiny_config();
  cfg.epochs = 2;
  cfg.augmentation.enabled = false;
  test::TempDir f32("segmap-f32"), b16("segmap-bf16");
  const auto a = train(cfg, data, nullptr, f32.path(), false);
  cfg.bf16_autocast = true;
  const auto b = train(cfg, data, nullptr, b16.path(), false);
  INFO("fp32 " << a.epochs[0].train_loss << " bf16 " << b.epochs[0].train_loss);
  CHECK(a.epochs[0].train_loss != b.epochs[0].train_loss);  // autocast did change the arithmetic
  CHECK(b.epochs[0].train_loss == Approx(a.epochs[0].train_loss).epsilon(0.05));
  CHECK(std::isfinite(b.epochs[1].val_loss));
  const auto m = load_module(b16 / "model.pt");
  for (const auto& p : m.named_parameters(false)) CHECK(p.value.scalar_type() == at::kFloat);
}

TEST_CASE("rotate_grid_180 is the segment rotated by 180 degrees about its centroid", "[trainer][recipe]") {
  description::PreprocessingConfig pre;
  pre.grid_x = 8;
  pre.grid_y = 6;
  pre.grid_z = 4;
  pre.align = false;  // so that the rotation of the points is not undone
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Eigen::Vector3f> pts(50);
    for (auto& p : pts) p = Eigen::Vector3f(3 * u(rng) + 10, 2 * u(rng) - 4, u(rng));
    Eigen::Vector3f c = Eigen::Vector3f::Zero();
    for (const auto& p : pts) c += p;
    c /= static_cast<float>(pts.size());
    std::vector<Eigen::Vector3f> rotated;
    for (const auto& p : pts) rotated.emplace_back(2 * c.x() - p.x(), 2 * c.y() - p.y(), p.z());
    std::vector<float> a(pre.cells()), b(pre.cells()), oracle(pre.cells());
    description::voxelize_segment(pts, pre, a.data());
    description::voxelize_segment(rotated, pre, b.data());
    // Oracle: the index map written out.
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 6; ++j)
        for (int k = 0; k < 4; ++k) oracle[((7 - i) * 6 + (5 - j)) * 4 + k] = a[(i * 6 + j) * 4 + k];
    rotate_grid_180(a.data(), pre);
    CHECK(a == oracle);
    // Points on a cell boundary may fall either way after rotating in float: allow a few cells.
    std::size_t differ = 0;
    for (std::size_t q = 0; q < a.size(); ++q) differ += a[q] != b[q];
    CHECK(differ <= 2);
  }
}

TEST_CASE("flip_probability flips about that share of the samples, seeded, and nothing else", "[trainer][recipe]") {
  const auto data = test::synthetic_dataset(3, 20, 0);
  auto cfg = test::tiny_config();
  std::vector<std::uint32_t> obs;
  for (std::uint32_t i = 0; i < data.observations.size(); ++i) obs.push_back(i);
  Batch plain, flipped, again;
  build_batch(data, obs, cfg.preprocessing, &cfg.augmentation, 11, plain);
  auto aug = cfg.augmentation;
  aug.flip_probability = 0.5;
  build_batch(data, obs, cfg.preprocessing, &aug, 11, flipped);
  build_batch(data, obs, cfg.preprocessing, &aug, 11, again);
  CHECK(flipped.voxels == again.voxels);
  const std::size_t cells = cfg.preprocessing.cells();
  std::size_t n_flipped = 0;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    std::vector<float> p(plain.voxels.begin() + i * cells, plain.voxels.begin() + (i + 1) * cells);
    const std::vector<float> f(flipped.voxels.begin() + i * cells, flipped.voxels.begin() + (i + 1) * cells);
    if (p == f) continue;
    rotate_grid_180(p.data(), cfg.preprocessing);
    CHECK(p == f);  // a sample differs only by the flip
    ++n_flipped;
  }
  INFO(n_flipped << " of " << obs.size() << " flipped");
  CHECK(n_flipped > obs.size() / 4);
  CHECK(n_flipped < 3 * obs.size() / 4);
}
