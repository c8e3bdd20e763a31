#include "segmap/sim/scan_stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <unordered_map>
#include <unordered_set>

#include <Eigen/Eigenvalues>

#include "segmap/common/error.hpp"
#include "segmap/common/statistics.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/segmentation/pipeline.hpp"

namespace segmap::sim {

StatClass stat_class_of(std::uint16_t semantic) {
  namespace id = semantic_id;
  if (semantic == id::kUnlabeled || semantic == id::kOutlier) return StatClass::kUnlabelled;
  if (is_ground(semantic)) return StatClass::kGround;
  if (semantic == id::kBuilding) return StatClass::kBuilding;
  if (semantic == id::kVegetation || semantic == id::kTrunk) return StatClass::kVegetation;
  if (segment_class_of(semantic) == SegmentClass::kVehicle) return StatClass::kVehicle;
  if (semantic == id::kFence) return StatClass::kFence;
  if (semantic == id::kPole || semantic == id::kTrafficSign) return StatClass::kPoleSign;
  return StatClass::kOther;
}

const char* stat_class_name(StatClass c) {
  static const char* names[kStatClasses] = {"ground", "building", "vegetation", "vehicle",
                                            "fence", "pole+sign", "other", "unlabelled"};
  return names[static_cast<std::size_t>(c)];
}

namespace {

void add_segments(const io::Scan& scan, const segmentation::SegmentationPipelineConfig& cfg, ScanStats& s) {
  segmentation::SegmentationPipeline pipe(cfg);
  pipe.process(scan.points, scan.labels, Pose::Identity(), 0.0, scan.frame);
  const auto segs = pipe.segments();
  s.segmented = true;
  s.segments = segs.size();
  if (!s.labelled) return;
  for (const auto& seg : segs) {
    std::array<std::size_t, kStatClasses> votes{};
    for (const auto& l : seg.labels) ++votes[static_cast<std::size_t>(stat_class_of(l.semantic))];
    const auto best = std::max_element(votes.begin(), votes.end()) - votes.begin();
    ++s.segment_classes[static_cast<std::size_t>(best)];
  }
}

}  // namespace

ScanStats scan_stats(const io::Scan& scan, const segmentation::SegmentationPipelineConfig* segmentation) {
  ScanStats s;
  s.points = scan.points.size();
  s.labelled = !scan.labels.empty();
  s.ring_points.push_back(0);
  double prev_az = 0;
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const auto& p = scan.points[i];
    const double r = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    std::size_t bin = kRangeEdges.size() - 1;
    while (bin > 0 && r < kRangeEdges[bin]) --bin;
    ++s.range_hist[bin];
    s.range_sum += r;
    if (p.z < -1.73f + 0.25f) ++s.ground_geometric;
    if (s.labelled) {
      if (is_ground(scan.labels[i].semantic)) ++s.ground_labelled;
      ++s.class_points[static_cast<std::size_t>(stat_class_of(scan.labels[i].semantic))];
    }
    s.intensity.push_back(p.intensity);
    const double az = std::atan2(p.y, p.x);
    // A new beam starts where the azimuth crosses the front from the right to the left.
    if (i > 0 && prev_az < 0 && prev_az > -M_PI / 2 && az >= 0) s.ring_points.push_back(0);
    ++s.ring_points.back();
    prev_az = az;
  }
  if (segmentation) add_segments(scan, *segmentation, s);
  return s;
}

namespace {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(static_cast<double>(v.size() - 1), q * static_cast<double>(v.size() - 1) + 0.5))];
}

}  // namespace

std::string format_stats(const std::string& title, const std::vector<ScanStats>& scans) {
  std::string out;
  char buf[512];
  auto line = [&](const char* fmt, auto... args) {
    std::snprintf(buf, sizeof buf, fmt, args...);
    out += buf;
  };
  line("== %s: %zu scans\n", title.c_str(), scans.size());
  if (scans.empty()) return out;
  double pts = 0, gl = 0, gg = 0, rsum = 0;
  std::size_t lab_scans = 0, lab_points = 0, seg_scans = 0, segs = 0, lab_segs = 0;
  std::array<double, kStatClasses> cls{}, seg_cls{};
  std::array<double, kRangeEdges.size()> hist{};
  std::vector<double> per_ring, rings, upper_share, inten;
  std::size_t pmin = scans[0].points, pmax = 0;
  for (const auto& s : scans) {
    pts += static_cast<double>(s.points);
    pmin = std::min(pmin, s.points);
    pmax = std::max(pmax, s.points);
    for (std::size_t b = 0; b < hist.size(); ++b) hist[b] += static_cast<double>(s.range_hist[b]);
    gg += static_cast<double>(s.ground_geometric);
    rsum += s.range_sum;
    if (s.labelled) {
      ++lab_scans;
      lab_points += s.points;
      gl += static_cast<double>(s.ground_labelled);
      for (std::size_t c = 0; c < kStatClasses; ++c) cls[c] += static_cast<double>(s.class_points[c]);
    }
    if (s.segmented) {
      ++seg_scans;
      segs += s.segments;
      if (s.labelled) {
        lab_segs += s.segments;
        for (std::size_t c = 0; c < kStatClasses; ++c) seg_cls[c] += static_cast<double>(s.segment_classes[c]);
      }
    }
    rings.push_back(static_cast<double>(s.ring_points.size()));
    double upper = 0;
    for (std::size_t r = 0; r < s.ring_points.size(); ++r) {
      per_ring.push_back(static_cast<double>(s.ring_points[r]));
      if (r < 32) upper += static_cast<double>(s.ring_points[r]);
    }
    upper_share.push_back(s.points ? upper / static_cast<double>(s.points) : 0);
    for (std::size_t i = 0; i < s.intensity.size(); i += 7) inten.push_back(s.intensity[i]);
  }
  const double n = static_cast<double>(scans.size());
  line("points per scan      mean %.0f  min %zu  max %zu\n", pts / n, pmin, pmax);
  line("mean range           %.1f m\n", rsum / pts);
  out += "range histogram [%]  ";
  for (std::size_t b = 0; b < hist.size(); ++b) {
    if (b + 1 < hist.size()) line("%g-%g: %.1f  ", kRangeEdges[b], kRangeEdges[b + 1], 100 * hist[b] / pts);
    else line(">%g: %.1f\n", kRangeEdges[b], 100 * hist[b] / pts);
  }
  if (lab_scans) line("ground (labels)      %.1f %% of points (%zu labelled scans)\n", 100 * gl / static_cast<double>(lab_points), lab_scans);
  else out += "ground (labels)      no labels\n";
  line("ground (z < -1.48 m) %.1f %% of points\n", 100 * gg / pts);
  line("beams found          %.1f per scan; points per beam p10 %.0f  median %.0f  p90 %.0f  max %.0f\n",
       percentile(rings, 0.5), percentile(per_ring, 0.1), percentile(per_ring, 0.5), percentile(per_ring, 0.9),
       percentile(per_ring, 1.0));
  line("upper 32 beams       %.1f %% of points\n", 100 * percentile(upper_share, 0.5));
  line("intensity            p10 %.2f  median %.2f  p90 %.2f\n", percentile(inten, 0.1), percentile(inten, 0.5),
       percentile(inten, 0.9));
  if (lab_scans) {
    out += "classes [% of points] ";
    for (std::size_t c = 0; c < kStatClasses; ++c)
      line(" %s %.1f", stat_class_name(static_cast<StatClass>(c)), 100 * cls[c] / static_cast<double>(lab_points));
    out += "\n";
  }
  if (seg_scans) {
    line("segments per scan    %.1f (the scan alone, %zu scans)\n", static_cast<double>(segs) / static_cast<double>(seg_scans),
         seg_scans);
    if (lab_segs) {
      out += "segments by class [%]";
      for (std::size_t c = 0; c < kStatClasses; ++c)
        line(" %s %.1f", stat_class_name(static_cast<StatClass>(c)), 100 * seg_cls[c] / static_cast<double>(lab_segs));
      out += "\n";
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Segment-level statistics

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::int64_t cell_key_2d(std::int64_t ix, std::int64_t iy) { return (ix << 32) ^ (iy & 0xFFFFFFFFLL); }

std::uint64_t cell_key_3d(const Eigen::Vector3d& p, double cell) {
  auto c = [&](double v) { return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v / cell)) + (1LL << 20)) & 0x1FFFFFu; };
  return (c(p.x()) << 42) | (c(p.y()) << 21) | c(p.z());
}

}  // namespace

const char* ground_source_name(GroundSource s) {
  switch (s) {
    case GroundSource::kGroundPoints: return "ground";
    case GroundSource::kLowestPoints: return "lowest";
    case GroundSource::kNone: return "none";
  }
  return "none";
}

const char* patch_kind_name(PatchKind k) {
  switch (k) {
    case PatchKind::kHorizontal: return "horizontal";
    case PatchKind::kVertical: return "vertical";
    case PatchKind::kInclined: return "inclined";
  }
  return "inclined";
}

struct GroundHeightGrid::Cells {
  double cell = 1.0;
  int reach = 3;      // cells searched around
  double search = 3;  // [m]
  std::unordered_map<std::int64_t, double> ground;  // median ground height
  std::unordered_map<std::int64_t, double> lowest;  // lowest z of any point
  std::int64_t index(double v) const { return static_cast<std::int64_t>(std::floor(v / cell)); }
};

GroundHeightGrid::GroundHeightGrid(const std::vector<Eigen::Vector3f>& ground_points,
                                   const std::vector<Eigen::Vector3f>& all_points, double cell_m, double search_m) {
  if (!(cell_m > 0)) throw ConfigError("ground grid: the cell side must be positive");
  auto c = std::make_shared<Cells>();
  c->cell = cell_m;
  c->search = std::max(0.0, search_m);
  c->reach = static_cast<int>(std::ceil(c->search / cell_m));
  std::unordered_map<std::int64_t, std::vector<double>> heights;
  for (const auto& p : ground_points) heights[cell_key_2d(c->index(p.x()), c->index(p.y()))].push_back(p.z());
  for (auto& [k, v] : heights) c->ground[k] = median(std::move(v));
  for (const auto& p : all_points) {
    const auto k = cell_key_2d(c->index(p.x()), c->index(p.y()));
    auto it = c->lowest.find(k);
    if (it == c->lowest.end()) c->lowest.emplace(k, p.z());
    else it->second = std::min<double>(it->second, p.z());
  }
  cells_ = std::move(c);
}

std::pair<double, GroundSource> GroundHeightGrid::height_at(double x, double y) const {
  const Cells& c = *cells_;
  const std::int64_t ix = c.index(x), iy = c.index(y);
  if (const auto it = c.ground.find(cell_key_2d(ix, iy)); it != c.ground.end()) return {it->second, GroundSource::kGroundPoints};
  // The nearest cell with ground points within the search distance (cell centre to the query).
  double best_d2 = std::numeric_limits<double>::infinity(), best = kNaN, lowest = std::numeric_limits<double>::infinity();
  const double s2 = c.search * c.search;
  for (std::int64_t dx = -c.reach; dx <= c.reach; ++dx)
    for (std::int64_t dy = -c.reach; dy <= c.reach; ++dy) {
      const double cx = (static_cast<double>(ix + dx) + 0.5) * c.cell - x, cy = (static_cast<double>(iy + dy) + 0.5) * c.cell - y;
      const double d2 = cx * cx + cy * cy;
      if (d2 > s2 && (dx != 0 || dy != 0)) continue;
      const auto k = cell_key_2d(ix + dx, iy + dy);
      if (const auto it = c.ground.find(k); it != c.ground.end() && d2 < best_d2) {
        best_d2 = d2;
        best = it->second;
      }
      if (const auto it = c.lowest.find(k); it != c.lowest.end()) lowest = std::min(lowest, it->second);
    }
  if (!std::isnan(best)) return {best, GroundSource::kGroundPoints};
  if (std::isfinite(lowest)) return {lowest, GroundSource::kLowestPoints};
  return {kNaN, GroundSource::kNone};
}

SegmentFeatures segment_features(const std::vector<Eigen::Vector3f>& points, const std::vector<std::uint32_t>& returns,
                                 const std::vector<PointLabel>& labels, const Pose& T_w_sensor,
                                 const GroundHeightGrid* ground, const SegmentStatsConfig& config) {
  if (points.size() < 3)
    throw InputError("segment features need at least 3 points, got " + std::to_string(points.size()));
  SegmentFeatures f;
  const std::size_t n = points.size();
  const double nd = static_cast<double>(n);
  f.points = n;
  for (auto r : returns) f.raw_returns += r;

  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p.cast<double>();
  mean /= nd;
  f.range_m = (mean - T_w_sensor.translation()).norm();
  f.centroid_z_sensor_m = (T_w_sensor.inverse() * mean).z();

  // Extents along the 3D principal axes and the vertical.
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double zmin = points[0].z(), zmax = zmin;
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
    zmin = std::min<double>(zmin, p.z());
    zmax = std::max<double>(zmax, p.z());
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov / nd);
  double ext[3];
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d axis = es.eigenvectors().col(2 - a);  // eigenvalues ascending: major last
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& p : points) {
      const double t = axis.dot(p.cast<double>() - mean);
      lo = std::min(lo, t);
      hi = std::max(hi, t);
    }
    ext[a] = hi - lo;
  }
  f.extent_pca1_m = ext[0];
  f.extent_pca2_m = ext[1];
  f.extent_pca3_m = ext[2];
  f.extent_z_m = zmax - zmin;
  f.eigen = description::eigenvalue_features(points);

  // The CNN's input grid, with the index rule of description::voxelize_aligned.
  const auto& pc = config.preprocessing;
  const auto aligned = description::apply_alignment(points, description::compute_alignment(points, pc.align));
  std::vector<float> occ(pc.cells());
  f.grid_scale = description::voxelize_aligned(aligned, pc, occ.data());
  for (float v : occ) f.grid_occupied += v > 0.5f ? 1 : 0;
  f.grid_fraction = static_cast<double>(f.grid_occupied) / static_cast<double>(pc.cells());
  const int cells[3] = {pc.grid_x, pc.grid_y, pc.grid_z};
  std::size_t outside = 0;
  for (const auto& p : aligned) {
    bool in = true;
    for (int k = 0; k < 3; ++k) {
      const float half = 0.5f * static_cast<float>(cells[k]);
      int idx = static_cast<int>(std::floor(p[k] / f.grid_scale[k] + half));
      if (idx == cells[k] && p[k] / f.grid_scale[k] <= half + 1e-4f) idx = cells[k] - 1;
      in = in && idx >= 0 && idx < cells[k];
    }
    outside += in ? 0 : 1;
  }
  f.grid_outside_fraction = static_cast<double>(outside) / nd;

  // Surface and densities.
  std::unordered_set<std::uint64_t> surface;
  for (const auto& p : points) surface.insert(cell_key_3d(p.cast<double>(), config.surface_cell_m));
  f.surface_m2 = static_cast<double>(surface.size()) * config.surface_cell_m * config.surface_cell_m;
  f.voxels_per_m2 = nd / f.surface_m2;
  f.returns_per_m2 = returns.empty() ? kNaN : static_cast<double>(f.raw_returns) / f.surface_m2;
  f.voxels_per_m = f.extent_pca1_m > 0 ? nd / f.extent_pca1_m : kNaN;

  // Ground remnants.
  f.ground_z_sensor_m = f.near_ground_fraction = f.bottom_above_ground_m = kNaN;
  if (ground) {
    const auto [h0, src0] = ground->height_at(mean.x(), mean.y());
    f.ground_source = src0;
    f.ground_z_sensor_m = (T_w_sensor.inverse() * Eigen::Vector3d(mean.x(), mean.y(), h0)).z();
    std::size_t with_ground = 0, near = 0;
    double bottom = std::numeric_limits<double>::infinity();
    for (const auto& p : points) {
      const auto [h, src] = ground->height_at(p.x(), p.y());
      f.ground_source = std::max(f.ground_source, src);
      if (std::isnan(h)) continue;
      ++with_ground;
      const double dz = p.z() - h;
      near += dz < config.near_ground_m ? 1 : 0;
      bottom = std::min(bottom, dz);
    }
    if (with_ground) {
      f.near_ground_fraction = static_cast<double>(near) / static_cast<double>(with_ground);
      f.bottom_above_ground_m = bottom;
    }
  }

  // Labels: the majority class of the realism table (as the segments-per-scan rows count them),
  // and the most frequent semantic id.
  f.label_purity = kNaN;
  if (!labels.empty()) {
    std::array<std::size_t, kStatClasses> votes{};
    for (const auto& l : labels) ++votes[static_cast<std::size_t>(stat_class_of(l.semantic))];
    const auto best = std::max_element(votes.begin(), votes.end());
    f.majority_class = stat_class_name(static_cast<StatClass>(best - votes.begin()));
    f.label_purity = static_cast<double>(*best) / static_cast<double>(labels.size());
    f.majority_semantic = majority_semantic_id(labels);
  }
  return f;
}

std::vector<PlanarPatch> planar_patches(const PointCloud& points, const SegmentStatsConfig& config,
                                        std::size_t* cells_tested) {
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;
  keyed.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    keyed.emplace_back(cell_key_3d(points[i].xyz().cast<double>(), config.patch_cell_m), static_cast<std::uint32_t>(i));
  std::sort(keyed.begin(), keyed.end());
  std::vector<PlanarPatch> out;
  std::size_t tested = 0;
  const double cos15 = std::cos(15.0 * M_PI / 180.0), sin15 = std::sin(15.0 * M_PI / 180.0);
  for (std::size_t a = 0; a < keyed.size();) {
    std::size_t b = a;
    while (b < keyed.size() && keyed[b].first == keyed[a].first) ++b;
    const std::size_t m = b - a;
    if (m >= static_cast<std::size_t>(std::max(3, config.patch_min_points))) {
      ++tested;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (std::size_t k = a; k < b; ++k) mean += points[keyed[k].second].xyz().cast<double>();
      mean /= static_cast<double>(m);
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (std::size_t k = a; k < b; ++k) {
        const Eigen::Vector3d d = points[keyed[k].second].xyz().cast<double>() - mean;
        cov += d * d.transpose();
      }
      cov /= static_cast<double>(m);
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
      const double l3 = std::max(0.0, es.eigenvalues()(0)), l2 = std::max(0.0, es.eigenvalues()(1));
      if (l2 > 0 && l3 < config.patch_max_ratio * l2 && std::sqrt(l2) >= config.patch_min_spread_m) {
        PlanarPatch p;
        const double nz = std::abs(es.eigenvectors().col(0).z());
        p.kind = nz >= cos15 ? PatchKind::kHorizontal : (nz <= sin15 ? PatchKind::kVertical : PatchKind::kInclined);
        p.range_m = mean.norm();
        p.points = m;
        p.rms_m = std::sqrt(l3);
        p.ratio = l3 / l2;
        out.push_back(p);
      }
    }
    a = b;
  }
  if (cells_tested) *cells_tested = tested;
  return out;
}

SegmentScanStats segment_scan_stats(const io::Scan& scan, const Pose& T_w_sensor,
                                    const segmentation::SegmentationPipelineConfig& segmentation,
                                    const SegmentStatsConfig& config, const std::string& sequence) {
  SegmentScanStats out;
  segmentation::SegmentationPipeline pipe(segmentation);
  const auto& r = pipe.process(scan.points, scan.labels, T_w_sensor, 0.0, scan.frame);
  out.ground_points = r.ground_points;
  std::vector<Eigen::Vector3f> ground_w, all_w;
  const Eigen::Matrix3f R = T_w_sensor.linear().cast<float>();
  const Eigen::Vector3f t = T_w_sensor.translation().cast<float>();
  const float min_r2 = static_cast<float>(segmentation.min_range_m * segmentation.min_range_m);
  for (std::size_t k = 0; k < scan.points.size(); ++k) {
    const Eigen::Vector3f ps = scan.points[k].xyz();
    if (ps.squaredNorm() < min_r2) continue;
    const Eigen::Vector3f pw = R * ps + t;
    all_w.push_back(pw);
    if (r.ground_mask[k]) ground_w.push_back(pw);
  }
  const GroundHeightGrid ground(ground_w, all_w, config.ground_cell_m, config.ground_search_m);
  const auto& map = pipe.local_map();
  for (const auto& snap : pipe.segments()) {
    std::vector<std::uint32_t> returns;
    if (const auto* seg = pipe.segment_set().find(snap.id)) {
      returns.reserve(seg->voxels.size());
      for (auto v : seg->voxels) returns.push_back(map.voxel(v).num_points);
    }
    // The snapshot lists the voxels in the segment's order; without that match the counts are unknown.
    if (returns.size() != snap.points.size()) returns.clear();
    SegmentFeatures f = segment_features(snap.points, returns, snap.labels, T_w_sensor, &ground, config);
    f.sequence = sequence;
    f.frame = scan.frame;
    f.id = snap.id;
    out.segments.push_back(std::move(f));
  }
  out.patches = planar_patches(scan.points, config, &out.patch_cells_tested);
  for (auto& p : out.patches) {
    p.sequence = sequence;
    p.frame = scan.frame;
  }
  return out;
}

void add_segment_counts(const SegmentScanStats& segments, ScanStats& stats) {
  stats.segmented = true;
  stats.segments = segments.segments.size();
  stats.segment_classes = {};
  if (!stats.labelled) return;
  for (const auto& f : segments.segments)
    for (std::size_t c = 0; c < kStatClasses; ++c)
      if (f.majority_class == stat_class_name(static_cast<StatClass>(c))) ++stats.segment_classes[c];
}

const std::vector<SegmentColumn>& segment_columns() {
  using F = SegmentFeatures;
  static const std::vector<SegmentColumn> cols = {
      {"points", [](const F& f) { return static_cast<double>(f.points); }},
      {"raw_returns", [](const F& f) { return f.raw_returns ? static_cast<double>(f.raw_returns) : kNaN; }},
      {"returns_per_voxel",
       [](const F& f) { return f.raw_returns ? static_cast<double>(f.raw_returns) / static_cast<double>(f.points) : kNaN; }},
      {"range_m", [](const F& f) { return f.range_m; }},
      {"centroid_z_sensor_m", [](const F& f) { return f.centroid_z_sensor_m; }},
      {"extent_pca1_m", [](const F& f) { return f.extent_pca1_m; }},
      {"extent_pca2_m", [](const F& f) { return f.extent_pca2_m; }},
      {"extent_pca3_m", [](const F& f) { return f.extent_pca3_m; }},
      {"extent_z_m", [](const F& f) { return f.extent_z_m; }},
      {"linearity", [](const F& f) { return f.eigen.linearity; }},
      {"planarity", [](const F& f) { return f.eigen.planarity; }},
      {"scattering", [](const F& f) { return f.eigen.scattering; }},
      {"omnivariance", [](const F& f) { return f.eigen.omnivariance; }},
      {"anisotropy", [](const F& f) { return f.eigen.anisotropy; }},
      {"eigenentropy", [](const F& f) { return f.eigen.eigenentropy; }},
      {"change_of_curvature", [](const F& f) { return f.eigen.change_of_curvature; }},
      {"grid_occupied", [](const F& f) { return static_cast<double>(f.grid_occupied); }},
      {"grid_fraction", [](const F& f) { return f.grid_fraction; }},
      {"grid_scale_x_m", [](const F& f) { return static_cast<double>(f.grid_scale.x()); }},
      {"grid_scale_y_m", [](const F& f) { return static_cast<double>(f.grid_scale.y()); }},
      {"grid_scale_z_m", [](const F& f) { return static_cast<double>(f.grid_scale.z()); }},
      {"grid_outside_fraction", [](const F& f) { return f.grid_outside_fraction; }},
      {"surface_m2", [](const F& f) { return f.surface_m2; }},
      {"voxels_per_m2", [](const F& f) { return f.voxels_per_m2; }},
      {"returns_per_m2", [](const F& f) { return f.returns_per_m2; }},
      {"voxels_per_m", [](const F& f) { return f.voxels_per_m; }},
      {"ground_z_sensor_m", [](const F& f) { return f.ground_z_sensor_m; }},
      {"near_ground_fraction", [](const F& f) { return f.near_ground_fraction; }},
      {"bottom_above_ground_m", [](const F& f) { return f.bottom_above_ground_m; }},
      {"label_purity", [](const F& f) { return f.label_purity; }},
  };
  return cols;
}

namespace {

std::string fmt_num(double v) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

std::string segment_csv_header() {
  std::string h = "sequence,frame,segment_id";
  for (const auto& c : segment_columns()) h += std::string(",") + c.name;
  return h + ",ground_source,majority_class,majority_semantic\n";
}

std::string segment_csv_row(const SegmentFeatures& f) {
  std::string r = f.sequence + "," + std::to_string(f.frame) + "," + std::to_string(f.id);
  for (const auto& c : segment_columns()) r += "," + fmt_num(c.get(f));
  r += std::string(",") + ground_source_name(f.ground_source) + "," + f.majority_class + "," +
       (f.majority_semantic < 0 ? std::string() : std::to_string(f.majority_semantic));
  return r + "\n";
}

std::string patch_csv_header() { return "sequence,frame,kind,range_m,points,rms_m,ratio\n"; }

std::string patch_csv_row(const PlanarPatch& p) {
  return p.sequence + "," + std::to_string(p.frame) + "," + patch_kind_name(p.kind) + "," + fmt_num(p.range_m) + "," +
         std::to_string(p.points) + "," + fmt_num(p.rms_m) + "," + fmt_num(p.ratio) + "\n";
}

std::string format_segment_summary(const std::string& title, const std::vector<SegmentFeatures>& segments,
                                   const std::vector<PlanarPatch>& patches, double min_range_m, double max_range_m) {
  std::string out;
  char buf[512];
  auto in_range = [&](double r) { return r >= min_range_m && r <= max_range_m; };
  std::size_t near = 0;
  for (const auto& f : segments) near += in_range(f.range_m) ? 1 : 0;
  std::snprintf(buf, sizeof buf,
                "\n### Segments of %s: %zu segments (%zu with the centroid %g-%g m from the sensor)\n\n"
                "| feature | median | p10 | p90 | median %g-%g m | p10 | p90 |\n| --- | --- | --- | --- | --- | --- | --- |\n",
                title.c_str(), segments.size(), near, min_range_m, max_range_m, min_range_m, max_range_m);
  out += buf;
  auto stats3 = [](std::vector<double> v) {
    v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
    return std::array<double, 3>{percentile_interpolated(v, 0.5), percentile_interpolated(v, 0.1),
                                 percentile_interpolated(v, 0.9)};
  };
  auto row = [&](const std::string& name, const std::vector<double>& all, const std::vector<double>& sub) {
    const auto a = stats3(all), b = stats3(sub);
    std::snprintf(buf, sizeof buf, "| %s | %.4g | %.4g | %.4g | %.4g | %.4g | %.4g |\n", name.c_str(), a[0], a[1], a[2],
                  b[0], b[1], b[2]);
    out += buf;
  };
  for (const auto& c : segment_columns()) {
    std::vector<double> all, sub;
    for (const auto& f : segments) {
      all.push_back(c.get(f));
      if (in_range(f.range_m)) sub.push_back(c.get(f));
    }
    row(c.name, all, sub);
  }
  std::snprintf(buf, sizeof buf,
                "\n### Planar patches of the raw points: %zu\n\n"
                "| RMS to the plane [m] | patches | median | p10 | p90 | median %g-%g m | p10 | p90 |\n"
                "| --- | --- | --- | --- | --- | --- | --- | --- |\n",
                patches.size(), min_range_m, max_range_m);
  out += buf;
  for (PatchKind k : {PatchKind::kHorizontal, PatchKind::kVertical, PatchKind::kInclined}) {
    std::vector<double> all, sub;
    for (const auto& p : patches) {
      if (p.kind != k) continue;
      all.push_back(p.rms_m);
      if (in_range(p.range_m)) sub.push_back(p.rms_m);
    }
    const auto a = stats3(all), b = stats3(sub);
    std::snprintf(buf, sizeof buf, "| %s | %zu | %.4g | %.4g | %.4g | %.4g | %.4g | %.4g |\n", patch_kind_name(k),
                  all.size(), a[0], a[1], a[2], b[0], b[1], b[2]);
    out += buf;
  }
  return out;
}

}  // namespace segmap::sim
