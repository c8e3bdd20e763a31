// CentralMapQuery on the synthetic town: two robots placed by their true poses on the same road
// loop, robot 1 starting half a lap further on. Each reaches the other's start late in the run and
// localizes against the other's segments in the central map; its own segments never qualify (a
// time filter longer than the run). The records, the counts and the bandwidth are checked against
// what the robots' scans and the map hold.
#include <set>
#include <stdexcept>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/localization/central_map_query.hpp"
#include "segmap/localization/multi_robot_system.hpp"
#include "synthetic_drive.hpp"

using namespace segmap;
using namespace segmap::localization;

namespace {

CentralMapQueryConfig town_config() {
  CentralMapQueryConfig c;
  c.robots = 2;
  c.segmentation = test::synthetic_town_segmentation();
  c.localizer.time_filter_s = 1e6;  // a robot's own segments are never candidates
  return c;
}

double time_of(std::size_t i) { return 0.2 * double(i); }

}  // namespace

TEST_CASE("central map query: two robots localize against each other's segments in one map",
          "[localization][central_map_query]") {
  const test::SyntheticTown town(5, 0.2);
  PoseList gt[2];
  for (int r = 0; r < 2; ++r) {
    const double s0 = r == 0 ? 0.0 : 0.5 * town.perimeter();
    for (double s = 0; s < 0.55 * town.perimeter(); s += 2.0) gt[r].push_back(town.road_pose(s0 + s));
  }
  const std::size_t steps = gt[0].size();
  auto describer = description::make_eigen_describer();
  CentralMapQuery query(town_config(), *describer);

  std::size_t accepted[2] = {0, 0}, points = 0, described_points = 0, described_segments = 0;
  std::size_t first_accepted_step = steps;
  double worst = 0;
  for (std::size_t i = 0; i < steps; ++i) {
    const auto records = query.step([&](std::size_t r, CentralQueryScan& s) {
      s.points = town.scan(gt[r][i]);
      s.T_world_sensor = gt[r][i];
      s.T_true = gt[r][i];
      s.time = time_of(i);
      s.frame = 1000 * r + i;
    });
    REQUIRE(records.size() == 2);
    for (std::size_t r = 0; r < 2; ++r) {
      const CentralQueryRecord& rec = records[r];
      CHECK(rec.robot == r);
      CHECK(rec.step == i);
      CHECK(rec.frame == 1000 * r + i);
      points += rec.points;
      described_points += rec.timings.described_points;
      described_segments += rec.timings.described_segments;
      if (!rec.accepted) continue;
      ++accepted[r];
      first_accepted_step = std::min(first_accepted_step, i);
      REQUIRE(rec.has_error);
      CHECK(rec.inliers >= 3);
      CHECK(rec.error_m == Approx((rec.T_world_sensor.translation() - gt[r][i].translation()).norm()));
      worst = std::max(worst, rec.error_m);
    }
  }
  INFO("associations: robot 0 " << accepted[0] << ", robot 1 " << accepted[1] << ", first at step "
                                << first_accepted_step << " of " << steps << ", worst error " << worst << " m");
  // The robots see each other's start only once they have driven most of half a lap (45 m range).
  CHECK(first_accepted_step > steps / 2);
  CHECK(accepted[0] >= 5);
  CHECK(accepted[1] >= 5);
  CHECK(worst < 0.3);  // placed by the truth: what remains is the segments' centroid alignment

  const CentralMapQueryCounts n = query.counts();
  CHECK(n.robots == 2);
  CHECK(n.steps == steps);
  CHECK(n.associations == accepted[0] + accepted[1]);
  CHECK(n.associations_per_robot == std::vector<std::size_t>{accepted[0], accepted[1]});
  CHECK(n.playback_s == Approx(time_of(steps - 1)));
  // Bandwidth: 12 bytes a point, descriptors with the paper's 36 bytes of metadata.
  const std::size_t dim = static_cast<std::size_t>(describer->dim());
  CHECK(n.cloud_bytes == 12 * points);
  CHECK(n.segment_bytes == 12 * described_points);
  CHECK(described_segments > 0);
  CHECK(n.descriptor_bytes == described_segments * (4 * dim + 36));
  CHECK(n.descriptor_int8_bytes == described_segments * (dim + 36));
  CHECK(n.verification.searches > 0);
  // One map of both robots' segments, each tagged with its robot.
  CHECK(n.map_segments == query.map().size());
  std::set<std::uint16_t> sources;
  for (std::uint32_t k = 0; k < query.map().slots(); ++k)
    if (query.map().alive(k)) sources.insert(query.map().entry(k).source);
  CHECK(sources == std::set<std::uint16_t>{0, 1});
}

TEST_CASE("central map query: the drive split, bad configs and a failing reader are errors",
          "[localization][central_map_query]") {
  std::vector<std::size_t> frames(25);
  for (std::size_t i = 0; i < frames.size(); ++i) frames[i] = 100 + i;
  const auto drives = split_drive(frames, 2);  // 12 each, the 25th dropped
  REQUIRE(drives.size() == 2);
  CHECK(drives[0] == std::vector<std::size_t>(frames.begin(), frames.begin() + 12));
  CHECK(drives[1] == std::vector<std::size_t>(frames.begin() + 12, frames.begin() + 24));
  CHECK_THROWS_AS(split_drive(frames, 3), ConfigError);  // 8 scans per robot
  CHECK(split_drive(frames, 3, 8).size() == 3);
  CHECK_THROWS_AS(split_drive(frames, 0), ConfigError);

  auto describer = description::make_eigen_describer();
  CentralMapQueryConfig bad = town_config();
  bad.robots = 0;
  CHECK_THROWS_AS(CentralMapQuery(bad, *describer), ConfigError);
  bad = town_config();
  bad.localizer.knn = 0;
  CHECK_THROWS_WITH(CentralMapQuery(bad, *describer), Catch::Contains("localizer.knn"));

  CentralMapQuery query(town_config(), *describer);
  CHECK_THROWS_AS(query.step({}), InputError);
  CHECK_THROWS_WITH(query.step([](std::size_t r, CentralQueryScan&) {
                      if (r == 1) throw InputError("robot 1 has no scan");
                    }),
                    Catch::Contains("robot 1 has no scan"));
}
