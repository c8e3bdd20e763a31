// The training loop on in-memory data: overfitting, exact resume, the semantic head, the samplers.

#include "torch_catch.hpp"  // first: see there

#include <chrono>
#include <limits>
#include <map>
#include <set>


#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/trainer/augmentation.hpp"
#include "segmap/trainer/batches.hpp"
#include "segmap/trainer/model.hpp"
#include "segmap/trainer/training.hpp"
#include "synthetic.hpp"
#include "test_support.hpp"
#include "tiny_config.hpp"

using namespace segmap;
using namespace segmap::trainer;

TEST_CASE("a tiny model overfits a tiny dataset within seconds", "[trainer]") {
  const auto data = test::synthetic_dataset(6, 8, 2);
  auto cfg = test::tiny_config();
  cfg.epochs = 25;
  cfg.augmentation.enabled = false;
  cfg.model.dropout = 0.0;
  test::TempDir dir("segmap-overfit");
  const auto t0 = std::chrono::steady_clock::now();
  const auto s = train(cfg, data, nullptr, dir.path(), false);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  REQUIRE(s.epochs.size() == 25);
  const auto& first = s.epochs.front();
  const auto& last = s.epochs.back();
  INFO("train accuracy " << last.train_accuracy << ", val accuracy " << last.val_accuracy << ", rec "
                         << first.train_reconstruction << " -> " << last.train_reconstruction << ", " << secs << " s");
  CHECK(last.train_accuracy > 0.9);
  CHECK(last.train_reconstruction < 0.8 * first.train_reconstruction);
  CHECK(last.val_accuracy > 1.0 / 6.0);
  CHECK(secs < 30.0);
  CHECK(std::filesystem::exists(dir / "model.pt"));
  CHECK(std::filesystem::exists(dir / "metrics.csv"));
  const auto rows = parse_metrics_csv(io::read_file(dir / "metrics.csv"));
  REQUIRE(rows.size() == 25);
  CHECK(rows.back().train_accuracy == Approx(last.train_accuracy));
  CHECK(rows.back().data_wait_fraction >= 0.0);
  CHECK(rows.back().data_wait_fraction <= 1.0);
}

TEST_CASE("resuming after epoch k gives the same weights as an uninterrupted run", "[trainer]") {
  const auto data = test::synthetic_dataset(4, 6, 1);
  auto cfg = test::tiny_config();
  cfg.epochs = 4;
  test::TempDir straight("segmap-straight"), resumed("segmap-resumed");
  const auto a = train(cfg, data, nullptr, straight.path(), false);

  auto first = cfg;
  first.epochs = 2;
  train(first, data, nullptr, resumed.path(), false);
  // A kill leaves a temporary checkpoint folder behind at worst: it must not matter.
  std::filesystem::create_directories(resumed / "checkpoints" / "epoch-0003.tmp-1");
  const auto b = train(cfg, data, nullptr, resumed.path(), true);
  CHECK(b.resumed_after_epoch == 2);
  REQUIRE(b.epochs.size() == 4);
  for (int e = 0; e < 4; ++e) {
    CHECK(a.epochs[e].train_loss == b.epochs[e].train_loss);
    CHECK(a.epochs[e].val_loss == b.epochs[e].val_loss);
  }
  // The exported weights and buffers are bit-identical.
  const auto ma_model = load_module(straight / "model.pt"), mb_model = load_module(resumed / "model.pt");
  std::map<std::string, at::Tensor> pa;
  for (const auto& p : ma_model.named_parameters(false)) pa[p.name] = p.value;
  for (const auto& p : ma_model.named_buffers(false)) pa[p.name] = p.value;
  std::size_t compared = 0;
  for (const auto& p : mb_model.named_parameters(false)) compared += at::equal(pa.at(p.name), p.value);
  for (const auto& p : mb_model.named_buffers(false)) compared += at::equal(pa.at(p.name), p.value);
  CHECK(compared == pa.size());
  const std::string ma = io::read_file(straight / "checkpoints" / "epoch-0004" / "metrics.csv");
  const std::string mb = io::read_file(resumed / "checkpoints" / "epoch-0004" / "metrics.csv");
  // Only the timing columns may differ.
  auto strip = [](const std::vector<EpochMetrics>& rows) {
    std::vector<double> v;
    for (const auto& r : rows)
      for (double x : {r.train_loss, r.train_classification, r.train_reconstruction, r.train_accuracy, r.val_loss,
                       r.val_accuracy})
        v.push_back(x);
    return v;
  };
  CHECK(strip(parse_metrics_csv(ma)) == strip(parse_metrics_csv(mb)));
}

TEST_CASE("validation does not depend on the forward-pass size; max_val_samples is a fixed subset", "[trainer]") {
  const auto data = test::synthetic_dataset(4, 6, 2);
  auto cfg = test::tiny_config();
  cfg.epochs = 1;
  test::TempDir d1("segmap-evalbs1"), d2("segmap-evalbs64"), d3("segmap-valcap"), d4("segmap-valcap2");
  cfg.eval_batch_size = 1;
  const auto a = train(cfg, data, nullptr, d1.path(), false);
  cfg.eval_batch_size = 64;
  const auto b = train(cfg, data, nullptr, d2.path(), false);
  REQUIRE(a.val_samples > 3);
  CHECK(a.val_samples == b.val_samples);
  // Same weights after the same training steps; eval-mode BN is per sample, so only rounding differs.
  CHECK(a.epochs[0].train_loss == b.epochs[0].train_loss);
  CHECK(a.epochs[0].val_loss == Approx(b.epochs[0].val_loss).epsilon(1e-5));
  CHECK(a.epochs[0].val_accuracy == b.epochs[0].val_accuracy);

  cfg.max_val_samples = 3;
  const auto c = train(cfg, data, nullptr, d3.path(), false);
  const auto c2 = train(cfg, data, nullptr, d4.path(), false);
  CHECK(c.val_samples == 3);
  CHECK(c.epochs[0].val_loss == c2.epochs[0].val_loss);  // the same subset from the same seed
  CHECK(c.epochs[0].val_loss != Approx(a.epochs[0].val_loss).epsilon(1e-6));
}

TEST_CASE("non-finite points and a non-finite loss stop the training with a clear error", "[trainer]") {
  auto cfg = test::tiny_config();
  cfg.epochs = 1;
  test::TempDir dir("segmap-nan");
  auto data = test::synthetic_dataset(2, 3, 0);
  std::uint32_t victim = 0;
  while (data.observations[victim].class_id < 0) ++victim;
  auto broken = data;
  broken.observations[victim].points[0].x() = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(train(cfg, broken, nullptr, dir / "points", false), InputError);
  CHECK_THROWS_WITH(train(cfg, broken, nullptr, dir / "points", false),
                    Catch::Contains("observation " + std::to_string(victim)) && Catch::Contains("NaN or infinite"));
  CHECK_FALSE(std::filesystem::exists(dir / "points" / "model.pt"));
  // A start from NaN weights: the first step's loss is NaN, the run stops before exporting anything.
  auto m = build_model(cfg, data.num_classes);
  {
    at::NoGradGuard ng;
    for (auto p : m.parameters()) p.fill_(std::numeric_limits<float>::quiet_NaN());
  }
  save_module(m, dir / "nan.pt");
  cfg.init_model = (dir / "nan.pt").string();
  CHECK_THROWS_WITH(train(cfg, data, nullptr, dir / "loss", false),
                    Catch::Contains("epoch 1, step 1") && Catch::Contains("training loss is"));
  CHECK_FALSE(std::filesystem::exists(dir / "loss" / "model.pt"));
}

TEST_CASE("resume without a checkpoint is a clear error", "[trainer]") {
  const auto data = test::synthetic_dataset(2, 3, 0);
  test::TempDir dir("segmap-noresume");
  CHECK_THROWS_WITH(train(test::tiny_config(), data, nullptr, dir.path(), true),
                    Catch::Contains("nothing to resume"));
}

TEST_CASE("batches are the same whatever the number of loader threads", "[trainer]") {
  const auto data = test::synthetic_dataset(3, 5, 0);
  auto cfg = test::tiny_config();
  const auto obs = labelled_observations(data, dataset::Split::kTrain);
  const auto plan = plan_epoch(data, obs, cfg, 1);
  CHECK(plan == plan_epoch(data, obs, cfg, 1));
  CHECK(plan != plan_epoch(data, obs, cfg, 2));
  std::vector<std::vector<float>> one, three;
  for (int threads : {1, 3}) {
    BatchLoader l(data, plan, cfg.preprocessing, &cfg.augmentation, 42, threads, 2);
    Batch b;
    while (l.next(b)) (threads == 1 ? one : three).push_back(b.voxels);
  }
  CHECK(one == three);
}

TEST_CASE("the classes sampler builds P x K batches", "[trainer]") {
  const auto data = test::synthetic_dataset(6, 5, 0);
  auto cfg = test::tiny_config();
  cfg.sampler = "classes";
  cfg.samples_per_class = 4;
  cfg.batch_size = 12;
  const auto plan = plan_epoch(data, labelled_observations(data, dataset::Split::kTrain), cfg, 1);
  REQUIRE(!plan.empty());
  for (const auto& b : plan) {
    CHECK(b.size() == 12);
    std::map<int, int> per_class;
    for (auto i : b) ++per_class[data.observations[i].class_id];
    CHECK(per_class.size() == 3);
    for (const auto& kv : per_class) CHECK(kv.second == 4);
  }
}

TEST_CASE("class_pairing across_tracks takes a class's observations from different visits", "[trainer]") {
  // 6 classes of 6 observations; class c's observations lie on tracks 10c, 10c+1, 10c+2 except class 0,
  // which keeps one track (pairs then come from that track, as with random pairing).
  auto data = test::synthetic_dataset(6, 6, 0);
  for (std::size_t i = 0; i < data.observations.size(); ++i) {
    auto& o = data.observations[i];
    if (o.class_id != 0) o.track = static_cast<std::uint32_t>(10 * o.class_id + int(o.scan % 3));
  }
  auto cfg = test::tiny_config();
  cfg.sampler = "classes";
  cfg.batch_size = 12;
  const auto obs = labelled_observations(data, dataset::Split::kTrain);
  // The oracle: for each class in a batch, how many of its distinct tracks the batch covers.
  auto worst_coverage = [&](const std::vector<std::vector<std::uint32_t>>& plan, int k) {
    std::size_t worst = 99;
    int same_track_pairs = 0;
    for (const auto& b : plan) {
      std::map<int, std::vector<std::uint32_t>> per_class;
      for (auto i : b) per_class[data.observations[i].class_id].push_back(i);
      for (const auto& [c, members] : per_class) {
        REQUIRE(int(members.size()) == k);
        std::set<std::uint32_t> tracks;
        for (auto i : members) tracks.insert(data.observations[i].track);
        if (c != 0) worst = std::min(worst, tracks.size());
        if (c != 0) same_track_pairs += int(members.size() - tracks.size());
      }
    }
    return std::make_pair(worst, same_track_pairs);
  };
  for (int k : {2, 3, 6}) {
    cfg.samples_per_class = k;
    cfg.batch_size = 2 * k;
    cfg.class_pairing = "across_tracks";
    const auto plan = plan_epoch(data, obs, cfg, 1);
    REQUIRE(!plan.empty());
    CHECK(plan == plan_epoch(data, obs, cfg, 1));  // seeded
    const auto [worst, same] = worst_coverage(plan, k);
    CHECK(worst == std::size_t(std::min(k, 3)));  // every class spans min(k, its 3 tracks)
    if (k <= 3) CHECK(same == 0);
    // Every observation of a batch is distinct (6 observations, 2 per track: k = 6 takes them all).
    for (const auto& b : plan) CHECK(std::set<std::uint32_t>(b.begin(), b.end()).size() == b.size());
  }
  // Random pairing over many epochs puts two observations of one track together sometimes.
  cfg.samples_per_class = 2;
  cfg.batch_size = 4;
  cfg.class_pairing = "random";
  int same = 0;
  for (std::uint64_t e = 1; e <= 5; ++e) same += worst_coverage(plan_epoch(data, obs, cfg, e), 2).second;
  CHECK(same > 0);
}

TEST_CASE("augmentation is seeded and never removes more than half plus a tenth", "[trainer]") {
  const auto data = test::synthetic_dataset(1, 1, 0, 3, 1000);
  const auto& pts = data.observations[0].points;
  AugmentationConfig cfg;
  for (int s = 0; s < 20; ++s) {
    std::mt19937_64 a(static_cast<std::uint64_t>(s)), b(static_cast<std::uint64_t>(s));
    const auto pa = augment_points(pts, cfg, a), pb = augment_points(pts, cfg, b);
    CHECK(pa == pb);
    CHECK(pa.size() >= static_cast<std::size_t>(0.9 * 0.5 * 1000) - 1);
    CHECK(pa.size() <= 1000u);
  }
}

TEST_CASE("triplet, autoencoder and classification-only variants train", "[trainer]") {
  const auto data = test::synthetic_dataset(6, 6, 1);
  // The triplet term alone on P x K batches.
  const auto triplet_only = [](int k, int batch, int epochs) {
    auto cfg = test::tiny_config();
    cfg.loss.classification_weight = 0;
    cfg.loss.reconstruction_weight = 0;
    cfg.loss.triplet_weight = 1;
    cfg.sampler = "classes";
    cfg.samples_per_class = k;
    cfg.batch_size = batch;
    cfg.epochs = epochs;
    return cfg;
  };
  SECTION("triplet") {
    const auto cfg = triplet_only(3, 12, 6);
    test::TempDir dir("segmap-triplet");
    const auto s = train(cfg, data, nullptr, dir.path(), false);
    CHECK(std::isnan(s.epochs.back().train_accuracy));
    CHECK(s.epochs.back().train_triplet < s.epochs.front().train_triplet);
  }
  SECTION("triplet with a cross-batch memory: it changes the loss; same seed and a resumed run, same losses") {
    auto cfg = triplet_only(2, 6, 4);
    cfg.threads = 1;
    auto with = cfg;
    with.loss.triplet_memory = 12;
    test::TempDir d0("segmap-xbm0"), d1("segmap-xbm1"), d2("segmap-xbm2"), d3("segmap-xbm3");
    const auto plain = train(cfg, data, nullptr, d0.path(), false);
    const auto a = train(with, data, nullptr, d1.path(), false);
    CHECK(a.epochs.back().train_triplet < a.epochs.front().train_triplet);
    CHECK(a.epochs.front().train_triplet != plain.epochs.front().train_triplet);
    const auto b = train(with, data, nullptr, d2.path(), false);
    auto half = with;
    half.epochs = 2;
    train(half, data, nullptr, d3.path(), false);
    const auto c = train(with, data, nullptr, d3.path(), true);
    REQUIRE(c.epochs.size() == 4);
    for (int e = 0; e < 4; ++e) {
      CHECK(b.epochs[e].train_loss == a.epochs[e].train_loss);
      CHECK(c.epochs[e].train_loss == a.epochs[e].train_loss);
      CHECK(c.epochs[e].val_loss == a.epochs[e].val_loss);
    }
  }
  SECTION("autoencoder") {
    auto cfg = test::tiny_config();
    cfg.loss.classification_weight = 0;
    cfg.epochs = 4;
    test::TempDir dir("segmap-ae");
    const auto s = train(cfg, data, nullptr, dir.path(), false);
    CHECK(std::isnan(s.epochs.back().train_classification));
    CHECK(s.epochs.back().train_reconstruction < s.epochs.front().train_reconstruction);
  }
  SECTION("classification only") {
    auto cfg = test::tiny_config();
    cfg.loss.reconstruction_weight = 0;
    cfg.epochs = 4;
    test::TempDir dir("segmap-cls");
    const auto s = train(cfg, data, nullptr, dir.path(), false);
    CHECK(std::isnan(s.epochs.back().train_reconstruction));
    CHECK(s.epochs.back().train_classification < s.epochs.front().train_classification);
  }
  SECTION("no loss at all is a config error") {
    auto cfg = test::tiny_config();
    cfg.loss.classification_weight = 0;
    cfg.loss.reconstruction_weight = 0;
    CHECK_THROWS_AS(check_train_config(cfg), ConfigError);
  }
}

TEST_CASE("the semantic head trains on the frozen descriptor with a split by segment", "[trainer]") {
  // 9 classes = 3 shapes x 3 sizes; the semantic class is the shape.
  const auto data = test::synthetic_dataset(9, 6, 0);
  auto cfg = test::tiny_config();
  cfg.epochs = 6;
  cfg.semantic.epochs = 40;
  cfg.semantic.learning_rate = 1e-2;
  test::TempDir dir("segmap-semantic");
  const auto s = train(cfg, data, nullptr, dir.path(), false);
  REQUIRE(s.semantic.size() == 40);
  INFO("semantic train " << s.semantic.back().train_accuracy << " val " << s.semantic.back().val_accuracy);
  CHECK(s.semantic.back().train_accuracy > 0.6);
  CHECK(std::filesystem::exists(dir / "semantic_metrics.csv"));
  const std::size_t all_val = s.semantic.back().val_observations;
  CHECK(all_val > 5);
  CHECK(s.semantic.back().train_observations + all_val == data.observations.size());

  // Semantic head only, from the exported model: the descriptor weights do not change.
  auto only = cfg;
  only.epochs = 0;
  only.init_model = (dir / "model.pt").string();
  only.semantic.epochs = 2;
  test::TempDir dir2("segmap-semantic2");
  const auto s2 = train(only, data, nullptr, dir2.path(), false);
  CHECK(s2.epochs.empty());
  CHECK(s2.semantic.size() == 2);

  // A cap on the validation observations: a seeded sample of that many, the training ones unchanged.
  only.semantic.max_validation_observations = 5;
  test::TempDir dir3("segmap-semantic3");
  const auto s3 = train(only, data, nullptr, dir3.path(), false);
  CHECK(s3.semantic.back().val_observations == 5);
  CHECK(s3.semantic.back().train_observations == s.semantic.back().train_observations);
  test::TempDir dir4("segmap-semantic4");
  const auto s4 = train(only, data, nullptr, dir4.path(), false);
  CHECK(s4.semantic.back().val_accuracy == s3.semantic.back().val_accuracy);
  CHECK(s4.semantic.back().val_loss == s3.semantic.back().val_loss);
}

TEST_CASE("the semantic head's observations: at most k per segment, evenly spaced, always the last", "[trainer]") {
  // Segments of 1..9 observations, interleaved as the extraction writes them (scan by scan), plus
  // observations without points (never used).
  dataset::SegmentDataset d;
  d.sequences.push_back({"synthetic", "memory"});
  for (std::uint32_t scan = 0; scan < 9; ++scan)
    for (std::uint32_t track = 0; track < 9; ++track) {
      if (scan > track) continue;  // track t has t + 1 observations
      dataset::SegmentObservation o;
      o.track = track;
      o.scan = scan;
      if (!(track == 4 && scan == 2)) o.points.push_back({0.f, 0.f, 0.f});
      d.observations.push_back(o);
    }
  // The slow oracle: each segment's observations with points in order; keep all when k is 0 or >= n,
  // else k of them whose gaps differ by at most one and whose last is the segment's last.
  for (int k : {0, 1, 2, 3, 5, 100}) {
    INFO("k = " << k);
    const std::vector<std::uint32_t> got = semantic_observations(d, k);
    CHECK(std::is_sorted(got.begin(), got.end()));
    for (std::uint32_t track = 0; track < 9; ++track) {
      std::vector<std::size_t> all, kept;
      for (std::size_t i = 0; i < d.observations.size(); ++i)
        if (d.observations[i].track == track && !d.observations[i].points.empty()) all.push_back(i);
      for (std::uint32_t i : got)
        if (d.observations[i].track == track) kept.push_back(i);
      INFO("track " << track << " with " << all.size() << " observations");
      const std::size_t want = k == 0 ? all.size() : std::min<std::size_t>(all.size(), static_cast<std::size_t>(k));
      REQUIRE(kept.size() == want);
      CHECK(kept.back() == all.back());
      std::vector<std::size_t> pos;  // positions of the kept ones in the segment's order
      for (std::size_t i : kept) pos.push_back(static_cast<std::size_t>(std::find(all.begin(), all.end(), i) - all.begin()));
      for (std::size_t j = 0; j < pos.size(); ++j) REQUIRE(pos[j] < all.size());
      std::size_t lo = all.size(), hi = 0;
      for (std::size_t j = 1; j < pos.size(); ++j) {
        CHECK(pos[j] > pos[j - 1]);
        lo = std::min(lo, pos[j] - pos[j - 1]);
        hi = std::max(hi, pos[j] - pos[j - 1]);
      }
      if (pos.size() > 1) CHECK(hi - lo <= 1);
    }
  }
  // The observation without points is never used.
  for (std::uint32_t i : semantic_observations(d, 0)) CHECK(!d.observations[i].points.empty());
}
