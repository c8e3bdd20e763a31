#include "segmap/localization/scan_context.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include <Eigen/Geometry>

#include <unordered_map>

#include "segmap/common/error.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/binary.hpp"
#include "segmap/recognition/icp.hpp"

namespace segmap::localization {

ScanContextDescriptor make_scan_context(const PointCloud& points, const ScanContextConfig& c) {
  ScanContextDescriptor d;
  d.image = Eigen::MatrixXf::Zero(c.rings, c.sectors);
  const double ring_step = c.max_range_m / c.rings;
  const double sector_step = 2.0 * M_PI / c.sectors;
  for (const PointXYZI& p : points) {
    const double r = std::hypot(double(p.x), double(p.y));
    if (r >= c.max_range_m || r <= 0.0) continue;
    double a = std::atan2(double(p.y), double(p.x));
    if (a < 0) a += 2.0 * M_PI;
    const int ri = std::min(c.rings - 1, static_cast<int>(r / ring_step));
    const int si = std::min(c.sectors - 1, static_cast<int>(a / sector_step));
    const float h = static_cast<float>(p.z + c.height_offset_m);
    if (h > d.image(ri, si)) d.image(ri, si) = h;
  }
  d.ring_key = d.image.rowwise().mean();
  return d;
}

double scan_context_distance(const ScanContextDescriptor& a, const ScanContextDescriptor& b, int* best_shift) {
  const Eigen::Index sectors = a.image.cols();
  if (b.image.cols() != sectors || b.image.rows() != a.image.rows())
    throw InputError("scan_context_distance: descriptors of different sizes");
  const Eigen::RowVectorXf na = a.image.colwise().norm(), nb = b.image.colwise().norm();
  double best = 1.0;
  int best_s = 0;
  for (Eigen::Index s = 0; s < sectors; ++s) {
    double sum = 0;
    int used = 0;
    for (Eigen::Index j = 0; j < sectors; ++j) {
      const Eigen::Index jb = (j + s) % sectors;
      if (na[j] == 0.f || nb[jb] == 0.f) continue;
      sum += 1.0 - double(a.image.col(j).dot(b.image.col(jb))) / (double(na[j]) * double(nb[jb]));
      ++used;
    }
    const double dist = used ? sum / used : 1.0;
    if (dist < best) {
      best = dist;
      best_s = static_cast<int>(s);
    }
  }
  if (best_shift) *best_shift = best_s;
  return best;
}

std::vector<Eigen::Vector3f> voxel_downsample(const PointCloud& points, double voxel_m, double max_range_m) {
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::size_t n = 0;
  };
  std::unordered_map<std::uint64_t, std::size_t> index;
  std::vector<Cell> cells;
  const double inv = 1.0 / voxel_m;
  for (const PointXYZI& p : points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    if (std::hypot(double(p.x), double(p.y)) > max_range_m) continue;
    // 21 bits per axis: +-1 million voxels, far beyond any scan's range.
    const auto key = [&](float v) {
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(double(v) * inv)) + (1 << 20)) &
             0x1FFFFFu;
    };
    const std::uint64_t k = key(p.x) | (key(p.y) << 21) | (key(p.z) << 42);
    const auto [it, inserted] = index.emplace(k, cells.size());
    if (inserted) cells.emplace_back();
    Cell& c = cells[it->second];
    c.sum += Eigen::Vector3d(p.x, p.y, p.z);
    ++c.n;
  }
  std::vector<Eigen::Vector3f> out;
  out.reserve(cells.size());
  for (const Cell& c : cells) out.push_back((c.sum / double(c.n)).cast<float>());
  return out;
}

ScanContextRefinement refine_match_icp(const PointCloud& query, const PointCloud& map_scan, const Pose& T_w_map,
                                       double yaw_rad, const ScanContextIcpConfig& c) {
  ScanContextRefinement out;
  Pose init = Pose::Identity();
  init.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  out.T_w_query = T_w_map * init;
  recognition::IcpConfig icp;
  icp.enabled = true;
  Pose T = init;
  if (c.coarse_iterations > 0) {
    icp.max_iterations = c.coarse_iterations;
    icp.max_correspondence_m = c.coarse_correspondence_m;
    T = recognition::icp_point_to_point(voxel_downsample(query, c.voxel_m, c.max_range_m),
                                        voxel_downsample(map_scan, c.voxel_m, c.max_range_m), T, icp)
            .T;
  }
  // Fine stage on finer voxels: a voxel mean depends on which of its surfaces a scan sees.
  const std::vector<Eigen::Vector3f> src = voxel_downsample(query, c.fine_voxel_m, c.max_range_m);
  const std::vector<Eigen::Vector3f> dst = voxel_downsample(map_scan, c.fine_voxel_m, c.max_range_m);
  out.points = src.size();
  icp.max_iterations = c.fine_iterations;
  icp.max_correspondence_m = c.fine_correspondence_m;
  const recognition::IcpResult r = recognition::icp_point_to_point(src, dst, T, icp);
  out.inliers = r.inliers;
  if (!src.empty() && double(r.inliers) >= c.min_inlier_fraction * double(src.size()) && r.T.matrix().allFinite()) {
    out.T_w_query = T_w_map * r.T;
    out.refined = true;
  }
  return out;
}

ScanContextDatabase::ScanContextDatabase(ScanContextConfig config) : config_(config) {}

std::size_t ScanContextDatabase::add(const PointCloud& points, const Pose& T) {
  return add(make_scan_context(points, config_), T);
}

std::size_t ScanContextDatabase::add(ScanContextDescriptor d, const Pose& T) {
  descriptors_.push_back(std::move(d));
  poses_.push_back(T);
  return poses_.size() - 1;
}

ScanContextMatch ScanContextDatabase::query(const ScanContextDescriptor& q, const std::vector<std::uint8_t>& allowed) const {
  ScanContextMatch m;
  if (descriptors_.empty()) return m;
  std::vector<std::pair<float, std::size_t>> keys;
  keys.reserve(descriptors_.size());
  for (std::size_t i = 0; i < descriptors_.size(); ++i) {
    if (!allowed.empty() && !allowed[i]) continue;
    keys.push_back({(descriptors_[i].ring_key - q.ring_key).squaredNorm(), i});
  }
  const std::size_t nc = std::min<std::size_t>(keys.size(), static_cast<std::size_t>(config_.candidates));
  std::partial_sort(keys.begin(), keys.begin() + static_cast<std::ptrdiff_t>(nc), keys.end());
  for (std::size_t c = 0; c < nc; ++c) {
    int shift = 0;
    const double d = scan_context_distance(q, descriptors_[keys[c].second], &shift);
    if (d < m.distance) {
      m.distance = d;
      m.map_index = keys[c].second;
      // Column j of the query matches column j + shift of the map scan: a direction at
      // angle a in the query frame is at a + shift sectors in the map scan's frame.
      m.yaw_rad = 2.0 * M_PI * shift / config_.sectors;
    }
  }
  m.found = nc > 0 && m.distance <= config_.max_distance;
  return m;
}

Pose ScanContextDatabase::estimated_pose(const ScanContextMatch& m) const {
  Pose p = poses_.at(m.map_index);
  p.linear() = p.linear() * Eigen::AngleAxisd(m.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return p;
}

namespace {
constexpr char kScanContextMagic[8] = {'S', 'E', 'G', 'M', 'A', 'P', 'S', 'C'};
constexpr std::uint32_t kScanContextVersion = 1;
constexpr std::size_t kScanContextHeader = 8 + 4 + 4 + 4 + 8 + 8 + 8;

using io::append_bytes;
}  // namespace

void save_scan_context_database(const std::filesystem::path& path, const ScanContextDatabase& db) {
  const ScanContextConfig& c = db.config();
  std::string s(kScanContextMagic, sizeof(kScanContextMagic));
  append_bytes(s, kScanContextVersion);
  append_bytes(s, static_cast<std::uint32_t>(c.rings));
  append_bytes(s, static_cast<std::uint32_t>(c.sectors));
  append_bytes(s, c.max_range_m);
  append_bytes(s, c.height_offset_m);
  append_bytes(s, static_cast<std::uint64_t>(db.size()));
  for (std::size_t i = 0; i < db.size(); ++i) {
    const Pose& T = db.pose(i);
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 4; ++col) append_bytes(s, T.matrix()(r, col));
    const ScanContextDescriptor& d = db.descriptor(i);
    if (d.image.rows() != c.rings || d.image.cols() != c.sectors || d.ring_key.size() != c.rings)
      throw OutputError(path.string() + ": scan " + std::to_string(i) + " has an image of another size than the "
                        "database's config");
    for (int r = 0; r < c.rings; ++r)
      for (int col = 0; col < c.sectors; ++col) append_bytes(s, d.image(r, col));
    for (int r = 0; r < c.rings; ++r) append_bytes(s, d.ring_key[r]);
  }
  append_bytes(s, io::fnv1a64(s.data(), s.size()));
  io::write_file_atomic(path, s);
}

void append_scan_context_database(const std::filesystem::path& path, const Pose& placement, ScanContextDatabase& db) {
  const std::string s = io::read_file(path);
  const std::string file = path.string();
  if (s.size() < sizeof(kScanContextMagic) || std::memcmp(s.data(), kScanContextMagic, sizeof(kScanContextMagic)) != 0)
    throw InputError(file + ": not a Scan Context database (segmap-localize --save-scan-context)");
  io::ByteReader r(s, file, "Scan Context database");
  r.seek(sizeof(kScanContextMagic));
  const auto version = r.get<std::uint32_t>("the header");
  if (version != kScanContextVersion)
    throw InputError(file + ": Scan Context database version " + std::to_string(version) + "; this build reads version " +
                     std::to_string(kScanContextVersion));
  const auto rings = r.get<std::uint32_t>("the header"), sectors = r.get<std::uint32_t>("the header");
  const auto range = r.get<double>("the header"), offset = r.get<double>("the header");
  const auto scans = r.get<std::uint64_t>("the header");
  r.need(8, "the header");
  const ScanContextConfig& c = db.config();
  if (rings != static_cast<std::uint32_t>(c.rings) || sectors != static_cast<std::uint32_t>(c.sectors) ||
      range != c.max_range_m || offset != c.height_offset_m)
    throw InputError(file + ": images of " + std::to_string(rings) + " rings x " + std::to_string(sectors) +
                     " sectors, " + std::to_string(range) + " m, height offset " + std::to_string(offset) +
                     " m; this run's scan_context makes " + std::to_string(c.rings) + " x " + std::to_string(c.sectors) +
                     ", " + std::to_string(c.max_range_m) + " m, " + std::to_string(c.height_offset_m) + " m");
  const std::size_t record = 96 + 4 * (std::size_t{rings} * sectors + rings);
  if (scans > (s.size() - kScanContextHeader) / record || s.size() != kScanContextHeader + scans * record + 8) {
    const std::string counts = std::to_string(s.size()) + " bytes for " + std::to_string(scans) + " scans (" +
                               std::to_string(kScanContextHeader + scans * record + 8) + " expected)";
    if (s.size() < kScanContextHeader + scans * record + 8)
      throw InputError(file + ": truncated Scan Context database: " + counts);
    throw r.corrupt(counts);
  }
  std::uint64_t stored_sum;
  std::memcpy(&stored_sum, s.data() + s.size() - 8, 8);
  if (stored_sum != io::fnv1a64(s.data(), s.size() - 8)) throw r.corrupt("checksum mismatch");
  for (std::uint64_t i = 0; i < scans; ++i) {
    const std::string what = "scan " + std::to_string(i);
    Pose T = Pose::Identity();
    for (int row = 0; row < 3; ++row)
      for (int col = 0; col < 4; ++col) T.matrix()(row, col) = r.get<double>(what);
    ScanContextDescriptor d;
    d.image.resize(rings, sectors);
    for (std::uint32_t row = 0; row < rings; ++row)
      for (std::uint32_t col = 0; col < sectors; ++col) d.image(row, col) = r.get<float>(what);
    d.ring_key.resize(rings);
    for (std::uint32_t row = 0; row < rings; ++row) d.ring_key[row] = r.get<float>(what);
    if (!T.matrix().allFinite() || !d.image.allFinite() || !d.ring_key.allFinite())
      throw r.corrupt("non-finite value in " + what);
    db.add(std::move(d), placement * T);
  }
}

}  // namespace segmap::localization
