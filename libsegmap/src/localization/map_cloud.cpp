#include "segmap/localization/map_cloud.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/common/statistics.hpp"
#include "segmap/config/fields.hpp"

namespace segmap::localization {

namespace {

struct Grid {
  double x0 = 0, y0 = 0, size = 1;
  long nx = 1, ny = 1;
  long ix(double x) const { return std::clamp(static_cast<long>(std::floor((x - x0) / size)), 0L, nx - 1); }
  long iy(double y) const { return std::clamp(static_cast<long>(std::floor((y - y0) / size)), 0L, ny - 1); }
};


}  // namespace

recognition::SegmentMap segment_map_cloud(const std::vector<Eigen::Vector3f>& cloud, const MapCloudConfig& config,
                                          const segmentation::SegmentationPipelineConfig& segmentation,
                                          const LocalizerConfig& localizer, description::SegmentDescriber& describer,
                                          const recognition::SegmentMapConfig& map_config, MapCloudReport* report) {
  config::validate(config);
  if (cloud.empty()) throw InputError("map cloud: no points");
  const double S = config.tile_size_m, M = config.tile_margin_m;
  const double half_diagonal = (S / 2 + M) * std::sqrt(2.0);
  if (segmentation.ground_removal.enabled && half_diagonal > segmentation.ground_removal.max_range_m)
    throw ConfigError("map cloud: a tile with its margin reaches " + std::to_string(half_diagonal) +
                      " m from its centre, beyond segmentation.ground_removal.max_range_m (" +
                      std::to_string(segmentation.ground_removal.max_range_m) +
                      " m), where ground is not removed; lower tile_size_m or tile_margin_m");

  // The scans' pipeline, less what does not apply to a map (map_cloud.hpp).
  segmentation::SegmentationPipelineConfig seg = segmentation;
  seg.min_range_m = 0.0;
  seg.local_map.radius_m = std::max(seg.local_map.radius_m, half_diagonal + 1.0);
  LocalizerConfig loc_cfg = localizer;
  loc_cfg.describe_on_worker = false;  // one scan per tile: nothing to overlap with
  Localizer loc(loc_cfg, seg, describer, 0, map_config.keep_points);

  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
  for (const Eigen::Vector3f& p : cloud) {
    if (!p.allFinite()) throw InputError("map cloud: a point has a non-finite coordinate");
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  Grid g;
  g.x0 = lo.x();
  g.y0 = lo.y();
  g.size = S;
  g.nx = std::max(1L, static_cast<long>(std::ceil((double(hi.x()) - g.x0) / S)));
  g.ny = std::max(1L, static_cast<long>(std::ceil((double(hi.y()) - g.y0) / S)));
  // Points by tile (counting sort: same order every run).
  const std::size_t n_tiles = std::size_t(g.nx) * std::size_t(g.ny);
  std::vector<std::uint32_t> start(n_tiles + 1, 0), order(cloud.size());
  std::vector<std::uint32_t> tile_of(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    tile_of[i] = static_cast<std::uint32_t>(g.iy(cloud[i].y()) * g.nx + g.ix(cloud[i].x()));
    ++start[tile_of[i] + 1];
  }
  for (std::size_t t = 0; t < n_tiles; ++t) start[t + 1] += start[t];
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < cloud.size(); ++i) order[fill[tile_of[i]]++] = static_cast<std::uint32_t>(i);
  }
  std::vector<std::uint32_t>().swap(tile_of);

  MapCloudReport rep;
  rep.points = cloud.size();
  rep.tiles = n_tiles;
  recognition::SegmentMap map(describer.dim(), map_config);
  const long reach = static_cast<long>(std::ceil(M / S));
  PointCloud scan;
  std::vector<float> probe, heights;
  for (long ty = 0; ty < g.ny; ++ty)
    for (long tx = 0; tx < g.nx; ++tx) {
      const std::size_t tile = std::size_t(ty * g.nx + tx);
      if (start[tile] == start[tile + 1]) continue;
      const double cx = g.x0 + (double(tx) + 0.5) * S, cy = g.y0 + (double(ty) + 0.5) * S;
      const double half = S / 2 + M, r2 = config.ground_probe_radius_m * config.ground_probe_radius_m;
      scan.clear();
      probe.clear();
      heights.clear();
      for (long ny = std::max(0L, ty - reach); ny <= std::min(g.ny - 1, ty + reach); ++ny)
        for (long nx = std::max(0L, tx - reach); nx <= std::min(g.nx - 1, tx + reach); ++nx) {
          const std::size_t t = std::size_t(ny * g.nx + nx);
          for (std::uint32_t k = start[t]; k < start[t + 1]; ++k) {
            const Eigen::Vector3f& p = cloud[order[k]];
            const double dx = p.x() - cx, dy = p.y() - cy;
            if (std::abs(dx) > half || std::abs(dy) > half) continue;
            PointXYZI q;
            q.x = p.x();
            q.y = p.y();
            q.z = p.z();
            scan.push_back(q);
            heights.push_back(p.z());
            if (dx * dx + dy * dy <= r2) probe.push_back(p.z());
          }
        }
      const double ground = quantile_lower(probe.size() >= 10 ? probe : heights, config.ground_quantile);
      Pose T = Pose::Identity();
      T.translation() = Eigen::Vector3d(cx, cy, ground + segmentation.ground_removal.sensor_height_m);
      const Eigen::Vector3f t = T.translation().cast<float>();
      for (PointXYZI& q : scan) {
        q.x -= t.x();
        q.y -= t.y();
        q.z -= t.z();
      }
      loc.process(scan, {}, T, 0.0, tile);
      loc.flush();
      ++rep.tiles_segmented;
      rep.virtual_poses.push_back(T);
      for (DescribedSegment& d : loc.take_completed()) {
        ++rep.segments_completed;
        if (g.ix(d.segment.centroid.x()) != tx || g.iy(d.segment.centroid.y()) != ty) continue;
        ++rep.segments_owned;
        d.segment.frame = tile;
        d.segment.time = 0.0;
        rep.segments_inserted += map.insert(std::move(d.segment), d.descriptor).inserted ? 1 : 0;
      }
    }
  rep.rejected_vehicles = loc.rejected_vehicles();
  if (report) *report = std::move(rep);
  return map;
}

}  // namespace segmap::localization
