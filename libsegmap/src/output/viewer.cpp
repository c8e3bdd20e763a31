// The browser viewer's files: the scene into viewer/data/*.js, the page template into viewer/index.html
// (docs/viewer.md).
#include "segmap/output/viewer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <system_error>

#include "segmap/common/error.hpp"
#include "segmap/common/timing.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/io/cloud_export.hpp"

namespace segmap::output {

namespace fs = std::filesystem;

namespace {

constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

void append_number(std::string& out, double x, const char* format = "%.3f") {
  char buf[64];
  const int n = std::snprintf(buf, sizeof(buf), format, x);
  out.append(buf, static_cast<std::size_t>(n));
}

template <class It, class F>
void append_array(std::string& out, It begin, It end, F&& put) {
  out += '[';
  for (It it = begin; it != end; ++it) {
    if (it != begin) out += ',';
    put(*it);
  }
  out += ']';
}

void append_uints(std::string& out, const std::vector<std::size_t>& v) {
  append_array(out, v.begin(), v.end(), [&](std::size_t x) { out += std::to_string(x); });
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      out += buf;
    } else if (c == '<') {
      out += "\\u003c";  // no "</script>" in a script
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// Positions relative to `origin` as base64 float32 (x y z each).
template <class Points, class Get>
std::string positions_b64(const Points& pts, const Eigen::Vector3d& origin, Get&& get) {
  std::vector<float> buf;
  buf.reserve(pts.size() * 3);
  for (const auto& p : pts) {
    const Eigen::Vector3d q = get(p) - origin;
    buf.push_back(static_cast<float>(q.x()));
    buf.push_back(static_cast<float>(q.y()));
    buf.push_back(static_cast<float>(q.z()));
  }
  return base64_encode(buf.data(), buf.size() * sizeof(float));
}

std::string trajectory_b64(const PoseList& poses, const Eigen::Vector3d& origin) {
  if (poses.empty()) return "null";
  return "\"" + positions_b64(poses, origin, [](const Pose& p) { return Eigen::Vector3d(p.translation()); }) + "\"";
}

struct ChunkBuffers {
  std::vector<float> positions, reconstruction, mesh_positions;
  std::vector<std::uint32_t> mesh_indices;
  std::vector<std::size_t> segs;  // indices into scene.segments
  std::vector<std::size_t> kept, rec_kept, triangles, vertices;
  std::size_t load() const { return positions.size() / 3 + reconstruction.size() / 3 + mesh_indices.size() / 3; }
};

void push_relative(std::vector<float>& out, const Eigen::Vector3f& p, const Eigen::Vector3f& origin) {
  const Eigen::Vector3f q = p - origin;
  out.push_back(q.x());
  out.push_back(q.y());
  out.push_back(q.z());
}

std::string chunk_js(std::size_t index, const ViewerScene& scene, const ChunkBuffers& c, const Eigen::Vector3d& origin) {
  std::string js;
  js.reserve(64 + c.segs.size() * 96 + (c.positions.size() + c.reconstruction.size() + c.mesh_positions.size() +
                                        c.mesh_indices.size()) * 4 * 4 / 3);
  js += "segmapViewer.chunk({\"index\":" + std::to_string(index) + ",\"segments\":{\"id\":";
  const auto& S = scene.segments;
  append_array(js, c.segs.begin(), c.segs.end(), [&](std::size_t i) { js += std::to_string(S[i].id); });
  js += ",\"class\":";
  append_array(js, c.segs.begin(), c.segs.end(), [&](std::size_t i) { js += std::to_string(S[i].semantic_class); });
  js += ",\"frame\":";
  append_array(js, c.segs.begin(), c.segs.end(), [&](std::size_t i) { js += std::to_string(S[i].frame); });
  js += ",\"appear\":";
  append_array(js, c.segs.begin(), c.segs.end(), [&](std::size_t i) { js += std::to_string(S[i].appear_scan); });
  js += ",\"size\":";
  append_array(js, c.segs.begin(), c.segs.end(), [&](std::size_t i) { js += std::to_string(S[i].size); });
  js += ",\"observed\":";
  append_array(js, c.segs.begin(), c.segs.end(), [&](std::size_t i) {
    append_array(js, S[i].observed_frames.begin(), S[i].observed_frames.end(),
                 [&](std::uint64_t f) { js += std::to_string(f); });
  });
  js += ",\"centroid\":[";
  for (std::size_t k = 0; k < c.segs.size(); ++k) {
    const Eigen::Vector3d q = S[c.segs[k]].centroid - origin;
    for (int d = 0; d < 3; ++d) {
      if (k || d) js += ',';
      append_number(js, q[d]);
    }
  }
  js += "],\"color\":[";
  for (std::size_t k = 0; k < c.segs.size(); ++k) {
    const auto rgb = io::segment_color(static_cast<std::uint32_t>(S[c.segs[k]].id));
    for (int d = 0; d < 3; ++d) {
      if (k || d) js += ',';
      js += std::to_string(int(rgb[static_cast<std::size_t>(d)]));
    }
  }
  js += "],\"points\":";
  append_uints(js, c.kept);
  js += ",\"reconstruction\":";
  append_uints(js, c.rec_kept);
  js += ",\"triangles\":";
  append_uints(js, c.triangles);
  js += ",\"vertices\":";
  append_uints(js, c.vertices);
  js += "},\"positions\":\"" + base64_encode(c.positions.data(), c.positions.size() * sizeof(float));
  js += "\",\"reconstruction\":\"" + base64_encode(c.reconstruction.data(), c.reconstruction.size() * sizeof(float));
  js += "\",\"mesh_positions\":\"" + base64_encode(c.mesh_positions.data(), c.mesh_positions.size() * sizeof(float));
  js += "\",\"mesh_indices\":\"" + base64_encode(c.mesh_indices.data(), c.mesh_indices.size() * sizeof(std::uint32_t));
  js += "\"});\n";
  return js;
}

std::string chunk_name(std::size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%04zu.js", i);
  return buf;
}

// The index of a data file of ours ("NNNN.js", any number of digits), or -1.
long chunk_index(const std::string& name) {
  if (name.size() < 4 || name.compare(name.size() - 3, 3, ".js") != 0) return -1;
  long v = 0;
  for (std::size_t i = 0; i + 3 < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9' || v > 100000000) return -1;
    v = v * 10 + (name[i] - '0');
  }
  return v;
}

}  // namespace

std::string ViewerReport::yaml() const {
  char buf[640];
  std::snprintf(buf, sizeof(buf),
                "viewer: {file: viewer/index.html, segments: %zu, points: %zu, points_total: %zu, "
                "reconstruction_points: %zu, reconstruction_total: %zu, mesh_triangles: %zu, mesh_triangles_total: %zu, "
                "closures: %zu, chunks: %zu, MB: %.1f, write_s: %.2f}\n",
                segments, points, points_total, reconstruction_points, reconstruction_total, mesh_triangles,
                mesh_triangles_total, closures, chunks, double(bytes) / 1e6, seconds);
  return buf;
}

std::vector<std::size_t> lod_keep_counts(const std::vector<std::size_t>& counts, std::size_t budget) {
  const std::size_t total = std::accumulate(counts.begin(), counts.end(), std::size_t{0});
  if (total <= budget) return counts;
  std::vector<std::size_t> keep(counts.size());
  for (std::size_t i = 0; i < counts.size(); ++i)
    keep[i] = static_cast<std::size_t>(static_cast<unsigned __int128>(counts[i]) * budget / total);
  return keep;
}

std::vector<std::uint32_t> lod_sample(std::size_t n, std::size_t k, std::uint64_t seed, std::uint64_t key) {
  std::vector<std::uint32_t> out;
  if (k >= n) {
    out.resize(n);
    std::iota(out.begin(), out.end(), 0u);
    return out;
  }
  out.reserve(k);
  std::uint64_t state = seed * 0x9E3779B97F4A7C15ull ^ (key + 0x632BE59BD9B4E019ull);
  splitmix64(state);
  // Selection sampling (Knuth's Algorithm S): index i is taken with probability (k - taken) / (n - i).
  for (std::size_t i = 0; i < n && out.size() < k; ++i) {
    const std::uint64_t r = splitmix64(state) >> 11;  // 53 bits
    const double u = static_cast<double>(r) * (1.0 / 9007199254740992.0);
    if (u * static_cast<double>(n - i) < static_cast<double>(k - out.size())) out.push_back(static_cast<std::uint32_t>(i));
  }
  return out;
}

std::string base64_encode(const void* data, std::size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::string out((size + 2) / 3 * 4, '=');
  char* o = out.data();
  std::size_t i = 0;
  for (; i + 3 <= size; i += 3) {
    const std::uint32_t v = (std::uint32_t(p[i]) << 16) | (std::uint32_t(p[i + 1]) << 8) | p[i + 2];
    *o++ = kAlphabet[v >> 18];
    *o++ = kAlphabet[(v >> 12) & 63];
    *o++ = kAlphabet[(v >> 6) & 63];
    *o++ = kAlphabet[v & 63];
  }
  if (i < size) {
    std::uint32_t v = std::uint32_t(p[i]) << 16;
    if (i + 1 < size) v |= std::uint32_t(p[i + 1]) << 8;
    *o++ = kAlphabet[v >> 18];
    *o++ = kAlphabet[(v >> 12) & 63];
    if (i + 1 < size) *o++ = kAlphabet[(v >> 6) & 63];
  }
  return out;
}

std::vector<std::uint8_t> base64_decode(std::string_view text) {
  if (text.size() % 4 != 0) throw InputError("base64: length " + std::to_string(text.size()) + " is not a multiple of 4");
  std::array<int, 256> value;
  value.fill(-1);
  for (int i = 0; i < 64; ++i) value[static_cast<unsigned char>(kAlphabet[i])] = i;
  std::vector<std::uint8_t> out;
  out.reserve(text.size() / 4 * 3);
  for (std::size_t i = 0; i < text.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int j = 0; j < 4; ++j) {
      const char c = text[i + static_cast<std::size_t>(j)];
      if (c == '=' && i + 4 == text.size() && j >= 2) {
        v[j] = 0;
        ++pad;
        continue;
      }
      if (pad) throw InputError("base64: data after padding");
      v[j] = value[static_cast<unsigned char>(c)];
      if (v[j] < 0) throw InputError("base64: character " + std::to_string(int(static_cast<unsigned char>(c))) +
                                     " at " + std::to_string(i + static_cast<std::size_t>(j)) + " is not base64");
    }
    const std::uint32_t w = (std::uint32_t(v[0]) << 18) | (std::uint32_t(v[1]) << 12) | (std::uint32_t(v[2]) << 6) |
                            std::uint32_t(v[3]);
    out.push_back(static_cast<std::uint8_t>(w >> 16));
    if (pad < 2) out.push_back(static_cast<std::uint8_t>((w >> 8) & 255));
    if (pad < 1) out.push_back(static_cast<std::uint8_t>(w & 255));
  }
  return out;
}

ViewerSegment viewer_segment(const recognition::SegmentMap& map, std::uint32_t slot,
                             const std::vector<std::uint64_t>& frames) {
  const recognition::MapEntry e = map.entry(slot);
  const std::vector<Eigen::Vector3f>& points = map.points(slot);
  ViewerSegment s;
  s.id = e.id;
  s.semantic_class = e.semantic_class;
  s.frame = e.frame;
  s.observed_frames = map.observed_frames(slot);
  s.centroid = e.centroid;
  s.size = points.empty() ? e.num_points : points.size();
  s.points = points.empty() ? nullptr : &points;
  const std::uint64_t first = s.observed_frames.empty() ? e.frame : s.observed_frames.front();
  const auto it = std::lower_bound(frames.begin(), frames.end(), first);
  s.appear_scan = frames.empty() ? 0 : std::min<std::size_t>(static_cast<std::size_t>(it - frames.begin()), frames.size() - 1);
  return s;
}

ViewerReport write_viewer(const ViewerScene& scene, const ViewerConfig& config, const fs::path& dir,
                          const fs::path& page_template) {
  const auto t0 = Clock::now();
  ViewerReport rep;
  const std::string page = io::read_file(page_template);
  const auto& S = scene.segments;
  rep.segments = S.size();

  // The origin: the centre of the box of the centroids and the trajectories, in whole metres.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (const auto& s : S) lo = lo.cwiseMin(s.centroid), hi = hi.cwiseMax(s.centroid);
  for (const PoseList* t : {&scene.ground_truth, &scene.odometry, &scene.corrected})
    for (const Pose& p : *t) lo = lo.cwiseMin(p.translation()), hi = hi.cwiseMax(p.translation());
  const Eigen::Vector3d origin = lo.x() <= hi.x() ? Eigen::Vector3d((0.5 * (lo + hi)).array().round()) : Eigen::Vector3d::Zero();
  const Eigen::Vector3f origin_f = origin.cast<float>();

  // Level of detail: per segment, how many map and reconstruction points; which meshes fit.
  std::vector<std::size_t> n_map(S.size()), n_rec(S.size());
  for (std::size_t i = 0; i < S.size(); ++i) {
    n_map[i] = S[i].points ? S[i].points->size() : 0;
    n_rec[i] = S[i].reconstruction.size();
  }
  const auto budget = static_cast<std::size_t>(config.max_points);
  const std::vector<std::size_t> keep_map = lod_keep_counts(n_map, budget), keep_rec = lod_keep_counts(n_rec, budget);
  std::vector<std::uint8_t> meshed(S.size(), 0);
  {
    std::vector<std::size_t> order(S.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return S[a].mesh.triangles.size() > S[b].mesh.triangles.size(); });
    std::size_t tris = 0;
    for (std::size_t i : order) {
      const std::size_t t = S[i].mesh.triangles.size();
      rep.mesh_triangles_total += t;
      if (t == 0 || tris + t > static_cast<std::size_t>(config.max_mesh_triangles)) continue;
      tris += t;
      meshed[i] = 1;
    }
  }

  // Segments in the order they appear on the timeline, chunk by chunk.
  std::vector<std::size_t> order(S.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return S[a].appear_scan != S[b].appear_scan ? S[a].appear_scan < S[b].appear_scan : S[a].id < S[b].id;
  });
  const fs::path data = dir / "data";
  std::vector<float> zs;
  ChunkBuffers c;
  auto flush = [&] {
    if (c.segs.empty()) return;
    const std::string js = chunk_js(rep.chunks, scene, c, origin);
    io::write_file_atomic(data / chunk_name(rep.chunks), js);
    rep.bytes += js.size();
    ++rep.chunks;
    c = ChunkBuffers{};
  };
  const auto seed = static_cast<std::uint64_t>(config.seed);
  for (std::size_t i : order) {
    const ViewerSegment& s = S[i];
    c.segs.push_back(i);
    rep.points_total += n_map[i];
    rep.reconstruction_total += n_rec[i];
    std::size_t kept = 0;
    if (s.points) {
      const auto idx = lod_sample(n_map[i], keep_map[i], seed, s.id);
      for (std::uint32_t k : idx) push_relative(c.positions, (*s.points)[k], origin_f);
      kept = idx.size();
      for (std::size_t k = 0; k < idx.size(); k += 8) zs.push_back((*s.points)[idx[k]].z() - origin_f.z());
    }
    c.kept.push_back(kept);
    rep.points += kept;
    // The reconstruction's points with another stream of the same seed.
    const auto ridx = lod_sample(n_rec[i], keep_rec[i], seed ^ 0x5EC0u, s.id);
    for (std::uint32_t k : ridx) push_relative(c.reconstruction, s.reconstruction[k], origin_f);
    c.rec_kept.push_back(ridx.size());
    rep.reconstruction_points += ridx.size();
    if (meshed[i]) {
      const auto base = static_cast<std::uint32_t>(c.mesh_positions.size() / 3);
      for (const auto& v : s.mesh.vertices) push_relative(c.mesh_positions, v, origin_f);
      for (const auto& t : s.mesh.triangles)
        for (std::uint32_t v : t) c.mesh_indices.push_back(base + v);
      c.triangles.push_back(s.mesh.triangles.size());
      c.vertices.push_back(s.mesh.vertices.size());
      rep.mesh_triangles += s.mesh.triangles.size();
    } else {
      c.triangles.push_back(0);
      c.vertices.push_back(0);
    }
    if (c.load() >= static_cast<std::size_t>(config.chunk_points)) flush();
  }
  flush();

  // Colour by height: the 1st to 99th percentile of the drawn map points' heights.
  double z_lo = 0, z_hi = 1;
  if (!zs.empty()) {
    const auto at = [&](double q) {
      auto it = zs.begin() + static_cast<std::ptrdiff_t>(q * double(zs.size() - 1));
      std::nth_element(zs.begin(), it, zs.end());
      return double(*it);
    };
    z_lo = at(0.01), z_hi = at(0.99);
    if (z_hi <= z_lo) z_hi = z_lo + 1;
  }

  rep.closures = scene.closures.size();
  std::vector<std::size_t> corder(scene.closures.size());
  std::iota(corder.begin(), corder.end(), std::size_t{0});
  std::stable_sort(corder.begin(), corder.end(),
                   [&](std::size_t a, std::size_t b) { return scene.closures[a].scan < scene.closures[b].scan; });
  std::vector<ViewerClosure> closures;
  for (std::size_t i : corder) closures.push_back(scene.closures[i]);

  std::string js = "segmapViewer.scene({\"version\":1,\"title\":" + json_string(scene.title) + ",\"origin\":[";
  for (int d = 0; d < 3; ++d) append_number(js, origin[d], d < 2 ? "%.0f," : "%.0f");
  js += "],\"scans\":" + std::to_string(std::max({scene.frames.size(), scene.corrected.size(), scene.odometry.size(),
                                                  scene.ground_truth.size()}));
  js += ",\"frames\":";
  append_array(js, scene.frames.begin(), scene.frames.end(), [&](std::uint64_t f) { js += std::to_string(f); });
  js += ",\"trajectories\":{\"ground_truth\":" + trajectory_b64(scene.ground_truth, origin) +
        ",\"odometry\":" + trajectory_b64(scene.odometry, origin) +
        ",\"corrected\":" + trajectory_b64(scene.corrected, origin) + "}";
  // The semantic head's classes: names and colours (one palette with map_mesh.ply); index -1 the unknown.
  js += ",\"classes\":[";
  for (int cls = -1; cls <= 2; ++cls) {
    const auto rgb = segment_class_colour(cls);
    js += std::string(cls > -1 ? "," : "") + "{\"name\":" +
          json_string(cls < 0 ? "unknown" : segment_class_name(static_cast<SegmentClass>(cls))) + ",\"colour\":[" +
          std::to_string(rgb[0]) + "," + std::to_string(rgb[1]) + "," + std::to_string(rgb[2]) + "]}";
  }
  js += "]";
  js += ",\"closure_kind\":" + json_string(scene.closure_kind) + ",\"correct_within_m\":";
  append_number(js, scene.correct_within_m, "%g");
  js += ",\"closures\":{\"scan\":";
  append_array(js, closures.begin(), closures.end(), [&](const ViewerClosure& k) { js += std::to_string(k.scan); });
  js += ",\"query_frame\":";
  append_array(js, closures.begin(), closures.end(), [&](const ViewerClosure& k) { js += std::to_string(k.query_frame); });
  js += ",\"anchor_frame\":";
  append_array(js, closures.begin(), closures.end(), [&](const ViewerClosure& k) { js += std::to_string(k.anchor_frame); });
  js += ",\"inliers\":";
  append_array(js, closures.begin(), closures.end(), [&](const ViewerClosure& k) { js += std::to_string(k.inliers); });
  js += ",\"error_m\":";
  append_array(js, closures.begin(), closures.end(), [&](const ViewerClosure& k) {
    if (k.error_m < 0 || !std::isfinite(k.error_m)) js += "null";
    else append_number(js, k.error_m, "%.3f");
  });
  std::vector<Eigen::Vector3d> ends;
  for (const auto& k : closures) ends.push_back(k.from), ends.push_back(k.to);
  js += ",\"lines\":\"" + positions_b64(ends, origin, [](const Eigen::Vector3d& p) { return p; }) + "\"}";
  js += ",\"chunks\":" + std::to_string(rep.chunks) + ",\"z_range\":[";
  append_number(js, z_lo);
  js += ',';
  append_number(js, z_hi);
  js += "],\"counts\":{\"segments\":" + std::to_string(rep.segments) + ",\"points\":" + std::to_string(rep.points) +
        ",\"points_total\":" + std::to_string(rep.points_total) +
        ",\"reconstruction_points\":" + std::to_string(rep.reconstruction_points) +
        ",\"reconstruction_total\":" + std::to_string(rep.reconstruction_total) +
        ",\"mesh_triangles\":" + std::to_string(rep.mesh_triangles) +
        ",\"mesh_triangles_total\":" + std::to_string(rep.mesh_triangles_total) +
        ",\"closures\":" + std::to_string(rep.closures) + "}";
  js += ",\"lod\":{\"max_points\":" + std::to_string(config.max_points) +
        ",\"max_mesh_triangles\":" + std::to_string(config.max_mesh_triangles) + ",\"seed\":" + std::to_string(config.seed) +
        "}});\n";
  io::write_file_atomic(data / "scene.js", js);
  rep.bytes += js.size();
  io::write_file_atomic(dir / "index.html", page);
  rep.bytes += page.size();

  // Data files of an earlier, larger run.
  std::error_code ec;
  for (fs::directory_iterator it(data, ec), end; !ec && it != end; it.increment(ec)) {
    const long k = chunk_index(it->path().filename().string());
    if (k >= 0 && static_cast<std::size_t>(k) >= rep.chunks && it->is_regular_file()) {
      std::error_code rm;
      fs::remove(it->path(), rm);
    }
  }
  rep.seconds = ms_since(t0) / 1000.0;
  return rep;
}

}  // namespace segmap::output
