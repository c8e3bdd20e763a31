#include "segmap/sim/scan_stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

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

}  // namespace segmap::sim
