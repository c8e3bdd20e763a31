#pragma once
// The browser viewer's files (docs/viewer.md), as segmap-localize writes them: <out>/viewer/index.html, a
// self-contained offline page (three.js inlined at build time), and <out>/viewer/data/*.js, the run's scene in
// chunks that the page loads one after another with <script> tags (so that it works from file:// without a server):
// data/scene.js (trajectories, closures, counts) and data/NNNN.js (segments with their points, decoded
// reconstruction and mesh, as base64 float32 / uint32 buffers relative to the scene's origin).
//
// Level of detail: each point layer (map, reconstruction) holds at most `max_points`; above it every
// segment keeps floor(n * max_points / total) of its n points, drawn uniformly without replacement by a
// generator seeded with (seed, segment id), so the same run gives the same files. The mesh keeps at most
// `max_mesh_triangles`, the segments with the most triangles first.

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"
#include "segmap/description/isosurface.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::output {

/// The `viewer` section of segmap-localize's config.
struct ViewerConfig {
  bool enabled = true;
  int max_points = 3000000;
  int max_mesh_triangles = 1000000;
  int chunk_points = 250000;
  int seed = 1;

  template <class V>
  void visit(V& v) {
    v.field("enabled", enabled,
            "online mode: write viewer/index.html and viewer/data/*.js, a 3D page of the map, the reconstruction, "
            "the trajectories and the closures that opens offline in a browser (docs/viewer.md; --no-viewer: false).");
    v.field("max_points", max_points,
            "Level of detail: at most this many points in each point layer (the map, the reconstruction); above it "
            "every segment keeps floor(n * max_points / total) of its n points, chosen uniformly with `seed` "
            "(about 16 bytes a point in the files).",
            {1, 1000000000});
    v.field("max_mesh_triangles", max_mesh_triangles,
            "At most this many triangles of the decoded mesh in the viewer, the segments with the most triangles "
            "first (about 24 bytes a triangle; 0: no mesh).",
            {0, 1000000000});
    v.field("chunk_points", chunk_points,
            "Points (map and reconstruction) plus mesh triangles per data file (whole segments): the page draws the "
            "files one after another as they arrive.",
            {1000, 100000000});
    v.field("seed", seed, "Seed of the level-of-detail subsampling (the same seed gives the same files).",
            {0, 2147483647});
  }
};

/// One map segment as the viewer shows it. Positions are in the world frame of the trajectories.
struct ViewerSegment {
  std::uint64_t id = 0;
  int semantic_class = -1;                     ///< -1: unknown
  std::uint64_t frame = 0;                     ///< frame of the observation that was described
  std::vector<std::uint64_t> observed_frames;  ///< frames of the track's observations (may be empty)
  std::size_t appear_scan = 0;                 ///< timeline: the scan index from which it is drawn
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::size_t size = 0;                                    ///< points of the segment as described
  const std::vector<Eigen::Vector3f>* points = nullptr;    ///< may be null (no points kept)
  std::vector<Eigen::Vector3f> reconstruction;             ///< decoded from the descriptor (may be empty)
  description::Mesh mesh;                                  ///< its isosurface (may be empty)
};

/// A loop closure (or an accepted localization): a line between two positions, coloured by its error.
struct ViewerClosure {
  std::size_t scan = 0;         ///< timeline: the scan index at which it appears
  std::uint64_t query_frame = 0, anchor_frame = 0;
  Eigen::Vector3d from = Eigen::Vector3d::Zero(), to = Eigen::Vector3d::Zero();
  double error_m = -1;          ///< < 0: unknown (no ground truth)
  std::size_t inliers = 0;
};

struct ViewerScene {
  std::string title;
  std::vector<std::uint64_t> frames;       ///< scan index -> frame
  PoseList ground_truth, odometry, corrected;  ///< one pose per scan, or empty
  std::vector<ViewerSegment> segments;
  std::vector<ViewerClosure> closures;
  std::string closure_kind = "loop closure";
  double correct_within_m = 3.0;           ///< closures beyond this error are drawn red
};

/// What write_viewer wrote (summary.yaml's `viewer:` line).
struct ViewerReport {
  std::size_t segments = 0, points = 0, points_total = 0, reconstruction_points = 0, reconstruction_total = 0;
  std::size_t mesh_triangles = 0, mesh_triangles_total = 0, closures = 0, chunks = 0, bytes = 0;
  double seconds = 0;
  std::string yaml() const;
};

/// Points each segment keeps of `counts` (the segments' points) under `budget`: all when the total is within
/// it, else floor(counts[i] * budget / total) each (so the sum is at most `budget`).
std::vector<std::size_t> lod_keep_counts(const std::vector<std::size_t>& counts, std::size_t budget);
/// `k` distinct indices of [0, n), uniformly at random, in increasing order; the same for the same
/// (seed, key) on every platform (selection sampling driven by splitmix64). k >= n gives all of them.
std::vector<std::uint32_t> lod_sample(std::size_t n, std::size_t k, std::uint64_t seed, std::uint64_t key);

std::string base64_encode(const void* data, std::size_t size);
/// Throws InputError on a character outside the alphabet or a bad length.
std::vector<std::uint8_t> base64_decode(std::string_view text);

/// Writes `dir`/index.html (a copy of `page_template`) and `dir`/data/*.js, every file atomically, and removes
/// data files of an earlier run that this one did not write. Throws OutputError naming the file on failure
/// and InputError when the template cannot be read.
ViewerReport write_viewer(const ViewerScene& scene, const ViewerConfig& config, const std::filesystem::path& dir,
                          const std::filesystem::path& page_template);

/// A map entry as a viewer segment (its points by pointer: the map must outlive the scene). `frames` is the
/// scan index -> frame list of the run (sorted); the segment appears at its first observation's scan.
ViewerSegment viewer_segment(const recognition::SegmentMap& map, std::uint32_t slot,
                             const std::vector<std::uint64_t>& frames);

}  // namespace segmap::output
