#include "segmap/localization/central_map_query.hpp"

#include <cstdint>
#include <exception>
#include <thread>

#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/common/timing.hpp"
#include "segmap/config/fields.hpp"

namespace segmap::localization {

namespace {
const CentralMapQueryConfig& validated(const CentralMapQueryConfig& config) {
  config::validate(config);
  return config;
}
}  // namespace

CentralMapQuery::CentralMapQuery(const CentralMapQueryConfig& config, description::SegmentDescriber& describer)
    : config_(validated(config)), describer_(&describer), map_(describer.dim(), config_.map) {
  const std::size_t n = static_cast<std::size_t>(config_.robots);
  for (std::size_t r = 0; r < n; ++r)
    robots_.push_back(std::make_unique<Localizer>(config_.localizer, config_.segmentation, describer,
                                                  static_cast<std::uint16_t>(r), false));
  counts_.robots = n;
  counts_.associations_per_robot.assign(n, 0);
}

CentralMapQuery::~CentralMapQuery() = default;

std::vector<CentralQueryRecord> CentralMapQuery::step(const ScanReader& read) {
  if (!read) throw InputError("CentralMapQuery::step: no scan reader");
  const std::size_t n = robots_.size();
  std::vector<CentralQueryScan> scans(n);
  std::vector<CentralQueryRecord> out(n);
  // The robots segment and describe their scans in parallel (one thread each) ...
  {
    std::vector<std::exception_ptr> errors(n);
    std::vector<std::thread> threads;
    for (std::size_t r = 0; r < n; ++r)
      threads.emplace_back([&, r] {
        try {
          read(r, scans[r]);
          const CentralQueryScan& s = scans[r];
          robots_[r]->process(s.points, s.labels, s.T_world_sensor, s.time, s.frame);
          out[r].timings = robots_[r]->timings();
        } catch (...) {
          errors[r] = std::current_exception();
        }
      });
    for (auto& t : threads) t.join();
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
  }
  // ... then the central side updates the map and localizes each robot against it.
  const std::size_t dim = static_cast<std::size_t>(describer_->dim());
  const std::size_t meta = static_cast<std::size_t>(config_.descriptor_metadata_bytes);
  for (std::size_t r = 0; r < n; ++r) {
    const CentralQueryScan& s = scans[r];
    CentralQueryRecord& rec = out[r];
    rec.step = counts_.steps;
    rec.robot = r;
    rec.frame = s.frame;
    rec.points = s.points.size();
    const auto t0 = Clock::now();
    for (auto& d : robots_[r]->take_completed()) map_.insert(std::move(d.segment), d.descriptor);
    rec.map_update_ms = ms_since(t0);
    const LocalizationResult res = robots_[r]->localize(map_, s.time, /*time_filter=*/true, /*own_source_only=*/true);
    const ScanTimings& lt = robots_[r]->timings();
    rec.timings.retrieval_ms = lt.retrieval_ms;
    rec.timings.verification_ms = lt.verification_ms;
    counts_.cloud_bytes += 12 * s.points.size();
    counts_.segment_bytes += 12 * rec.timings.described_points;
    counts_.descriptor_bytes += rec.timings.described_segments * (dim * 4 + meta);
    counts_.descriptor_int8_bytes += rec.timings.described_segments * (dim + meta);
    rec.accepted = res.accepted;
    rec.inliers = res.inliers;
    rec.clique_size = res.clique_size;
    if (res.accepted) {
      rec.T_world_sensor = res.T_map_local * s.T_world_sensor;
      ++counts_.associations;
      ++counts_.associations_per_robot[r];
      if (s.T_true) {
        rec.has_error = true;
        rec.error_m = (rec.T_world_sensor.translation() - s.T_true->translation()).norm();
        rec.rotation_error_deg = rotation_angle_deg(rec.T_world_sensor, *s.T_true);
      }
    }
  }
  if (counts_.steps == 0) first_time_ = scans[0].time;
  counts_.playback_s = scans[0].time - first_time_;
  ++counts_.steps;
  return out;
}

CentralMapQueryCounts CentralMapQuery::counts() const {
  CentralMapQueryCounts c = counts_;
  c.map_segments = map_.size();
  c.verification = {};
  for (const auto& l : robots_) c.verification += l->verification_stats();
  return c;
}

}  // namespace segmap::localization
