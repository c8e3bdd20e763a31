// Description on the worker thread: the same map segments as describing in process()
// (one scan later), identical results on every run, and the worker's errors reach the caller.
#include <map>
#include <stdexcept>

#include <catch2/catch.hpp>

#include "segmap/localization/localizer.hpp"
#include "synthetic_drive.hpp"

using namespace segmap;
using namespace segmap::localization;

namespace {
segmentation::SegmentationPipelineConfig seg_config() {
  segmentation::SegmentationPipelineConfig c = test::synthetic_town_segmentation();
  c.tracks.complete_after_scans = 8;
  return c;
}

struct Completed {
  std::size_t scan;  ///< the process() after which take_completed() handed it out
  Eigen::Vector3d centroid;
  Eigen::VectorXf descriptor;
};

struct Run {
  std::map<std::uint64_t, Completed> completed;
  std::vector<LocalizationResult> results;
  std::size_t described = 0;
};

// Drives 70 scans along the town, localizing every scan against a map of the first lap's
// complete segments (built by the run itself, no time filter: enough to exercise retrieval).
Run drive(bool worker, description::SegmentDescriber& describer) {
  const test::SyntheticTown town(3, 0.2);
  LocalizerConfig lc;
  lc.describe_on_worker = worker;
  lc.min_local_segments = 3;
  lc.verification.min_consistent = 3;
  Localizer loc(lc, seg_config(), describer);
  recognition::SegmentMap map(describer.dim(), {});
  Run run;
  for (std::size_t i = 0; i < 70; ++i) {
    const Pose p = town.road_pose(4.0 * double(i));
    loc.process(town.scan(p), {}, p, 0.1 * double(i), i);
    run.described += loc.timings().described_segments;
    for (auto& s : loc.take_completed()) {
      run.completed[s.segment.id] = {i, s.segment.centroid, s.descriptor};
      map.insert(std::move(s.segment), s.descriptor);
    }
    run.results.push_back(loc.localize(map, 0.1 * double(i), false));
  }
  const std::size_t last_scan = loc.timings().described_segments;
  loc.flush();  // adds to the last scan's timings (with the worker: the last scan's batch too)
  run.described += loc.timings().described_segments - last_scan;
  for (auto& s : loc.take_completed()) run.completed[s.segment.id] = {70, s.segment.centroid, s.descriptor};
  return run;
}

class ThrowingDescriber : public description::SegmentDescriber {
 public:
  explicit ThrowingDescriber(int fail_at) : inner_(description::make_eigen_describer()), fail_at_(fail_at) {}
  int dim() const override { return inner_->dim(); }
  std::string name() const override { return "throwing"; }
  DescriptorMatrix describe(const std::vector<const std::vector<Eigen::Vector3f>*>& s) override {
    if (++calls_ == fail_at_) throw std::runtime_error("describer failed on purpose");
    return inner_->describe(s);
  }

 private:
  std::unique_ptr<description::SegmentDescriber> inner_;
  int fail_at_, calls_ = 0;
};
}  // namespace

TEST_CASE("describing on the worker gives the same map segments, one scan later, and the same results every run",
          "[localization][worker]") {
  auto describer = description::make_eigen_describer();
  const Run sync = drive(false, *describer);
  const Run a = drive(true, *describer);
  const Run b = drive(true, *describer);
  REQUIRE(sync.completed.size() >= 10);
  // Completed segments: the same ids, centroids and descriptors (their final points are the
  // same in both modes); on the worker each is handed out one process() later.
  REQUIRE(a.completed.size() == sync.completed.size());
  for (const auto& [id, s] : sync.completed) {
    const auto it = a.completed.find(id);
    REQUIRE(it != a.completed.end());
    CHECK(it->second.centroid.isApprox(s.centroid));
    CHECK((it->second.descriptor - s.descriptor).norm() == 0.0f);
    CHECK(it->second.scan == std::min<std::size_t>(s.scan + 1, 70));
  }
  CHECK(a.described == sync.described);
  // Deterministic: the worker's timing does not change a single result.
  REQUIRE(a.results.size() == b.results.size());
  std::size_t accepted = 0;
  for (std::size_t i = 0; i < a.results.size(); ++i) {
    CHECK(a.results[i].attempted == b.results[i].attempted);
    CHECK(a.results[i].accepted == b.results[i].accepted);
    CHECK(a.results[i].inliers == b.results[i].inliers);
    CHECK(a.results[i].T_map_local.isApprox(b.results[i].T_map_local));
    accepted += a.results[i].accepted ? 1 : 0;
  }
  CHECK(accepted > 0);
}

TEST_CASE("an error on the description worker reaches the caller", "[localization][worker]") {
  for (const bool worker : {true, false}) {
    ThrowingDescriber describer(5);
    LocalizerConfig lc;
    lc.describe_on_worker = worker;
    Localizer loc(lc, seg_config(), describer);
    const test::SyntheticTown town(3, 0.2);
    auto run = [&] {
      for (std::size_t i = 0; i < 30; ++i) {
        const Pose p = town.road_pose(4.0 * double(i));
        loc.process(town.scan(p), {}, p, 0.1 * double(i), i);
      }
      loc.flush();
    };
    CHECK_THROWS_WITH(run(), Catch::Contains("describer failed on purpose"));
  }
}
