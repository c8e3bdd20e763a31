// Incremental segmentation against a batch clustering oracle, merge events, tracks.

#include <algorithm>
#include <limits>
#include <map>
#include <set>

#include <catch2/catch.hpp>
#include <nanoflann.hpp>

#include "segmap/common/error.hpp"
#include "segmap/segmentation/pipeline.hpp"
#include "synthetic_scene.hpp"

using namespace segmap;
using namespace segmap::segmentation;

namespace {

struct Centres {
  std::vector<Eigen::Vector3f> pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return pts[i][static_cast<int>(d)]; }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Centres>, Centres, 3>;

// Batch clustering of the segmentable active voxels: breadth-first search with a kd-tree
// radius query over voxel centres, edges filtered by the segmenter's predicate. Returns
// voxel id -> component index.
std::map<mapping::VoxelId, int> batch_components(const mapping::LocalMap& map, const IncrementalSegmenter& seg) {
  std::vector<mapping::VoxelId> ids;
  Centres c;
  map.for_each([&](mapping::VoxelId id, const mapping::Voxel& v) {
    if (!v.active || !seg.segmentable(v)) return;
    ids.push_back(id);
    c.pts.push_back(map.center_of(v.key));
  });
  Tree tree(3, c, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const float r = static_cast<float>(seg.growing_radius_m());
  const float r2 = r * r * 1.0001f;
  std::vector<int> comp(ids.size(), -1);
  std::vector<std::pair<uint32_t, float>> hits;
  int ncomp = 0;
  for (std::size_t s = 0; s < ids.size(); ++s) {
    if (comp[s] >= 0) continue;
    std::vector<std::size_t> stack{s};
    comp[s] = ncomp;
    while (!stack.empty()) {
      const std::size_t u = stack.back();
      stack.pop_back();
      hits.clear();
      tree.radiusSearch(c.pts[u].data(), r2, hits, nanoflann::SearchParams());
      for (const auto& h : hits) {
        if (comp[h.first] >= 0) continue;
        if (!seg.connected(map.voxel(ids[u]), map.voxel(ids[h.first]))) continue;
        comp[h.first] = ncomp;
        stack.push_back(h.first);
      }
    }
    ++ncomp;
  }
  std::map<mapping::VoxelId, int> out;
  for (std::size_t i = 0; i < ids.size(); ++i) out[ids[i]] = comp[i];
  return out;
}

// The incremental segments equal the batch components up to renaming.
void check_against_oracle(const SegmentationPipeline& pipe) {
  const auto& map = pipe.local_map();
  const auto oracle = batch_components(map, pipe.segmenter());
  std::map<int, SegmentId> comp_to_seg;
  std::map<SegmentId, int> seg_to_comp;
  std::size_t in_segments = 0;
  for (const auto& [id, s] : pipe.segment_set().all()) {
    REQUIRE(!s.voxels.empty());
    for (mapping::VoxelId v : s.voxels) {
      REQUIRE(map.voxel(v).alive);
      REQUIRE(map.voxel(v).segment == id);
      ++in_segments;
    }
  }
  REQUIRE(in_segments == oracle.size());
  for (const auto& [vid, comp] : oracle) {
    const SegmentId sid = map.voxel(vid).segment;
    REQUIRE(sid != mapping::kNoSegment);
    auto [a, fresh_a] = comp_to_seg.emplace(comp, sid);
    auto [b, fresh_b] = seg_to_comp.emplace(sid, comp);
    REQUIRE(a->second == sid);
    REQUIRE(b->second == comp);
    (void)fresh_a;
    (void)fresh_b;
  }
  REQUIRE(comp_to_seg.size() == pipe.segment_set().size());
}

test::LidarModel small_lidar() {
  test::LidarModel l;
  l.beams = 32;
  l.azimuths = 720;
  return l;
}

}  // namespace

TEST_CASE("incremental Euclidean segments equal a batch clustering of the active voxels", "[segmentation]") {
  const auto scene = test::road_scene(120, 7);
  const auto lidar = small_lidar();
  SegmentationPipelineConfig cfg;
  cfg.local_map.radius_m = 30;  // things leave the map during the drive
  int min_pts = GENERATE(1, 3);
  cfg.local_map.min_points_per_voxel = min_pts;
  SegmentationPipeline pipe(cfg);
  std::size_t merges = 0, left = 0;
  for (int k = 0; k < 40; ++k) {
    const Pose T = test::sensor_pose(scene, 2.2 * k, 0.3 * std::sin(0.1 * k), 0.02 * k, lidar);
    const auto scan = test::simulate(scene, T, lidar);
    const auto& r = pipe.process(scan.points, scan.labels, T, 0.1 * k, static_cast<std::size_t>(k));
    merges += r.merges.size();
    for (const auto& t : r.completed) left += t.end == TrackEnd::kLeftMap;
    if (k % 13 == 12) check_against_oracle(pipe);
  }
  check_against_oracle(pipe);
  INFO("merges " << merges << ", tracks that left the map " << left);
  CHECK(merges > 0);  // the drive must exercise merging...
  CHECK(left > 0);    // ...and removal, or the comparison proves little
}

TEST_CASE("incremental smoothness segments equal a batch clustering with the same predicate", "[segmentation]") {
  const auto scene = test::road_scene(60, 3);
  const auto lidar = small_lidar();
  SegmentationPipelineConfig cfg;
  cfg.segmenter = "smoothness";
  cfg.ground_removal.enabled = false;
  cfg.local_map.radius_m = 25;
  SegmentationPipeline pipe(cfg);
  for (int k = 0; k < 25; ++k) {
    const Pose T = test::sensor_pose(scene, 1.5 * k, 0, 0, lidar);
    const auto scan = test::simulate(scene, T, lidar);
    pipe.process(scan.points, {}, T, 0.1 * k, static_cast<std::size_t>(k));
  }
  check_against_oracle(pipe);
  CHECK(pipe.segments().size() > 0);
}

namespace {
// Points every 2 cm along x in [x0, x1) at y = z = 0.05 (inside one row of voxels).
PointCloud line(double x0, double x1) {
  PointCloud pc;
  for (double x = x0; x < x1; x += 0.02)
    pc.push_back({static_cast<float>(x), 0.05f, 0.05f, 0.f});
  return pc;
}
PointCloud operator+(PointCloud a, const PointCloud& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
SegmentationPipelineConfig bare_config() {
  SegmentationPipelineConfig cfg;
  cfg.ground_removal.enabled = false;
  cfg.min_range_m = 0;
  cfg.tracks.min_segment_points = 5;
  return cfg;
}
}  // namespace

TEST_CASE("segments that grow into each other merge into the smaller id, one event each", "[segmentation]") {
  SegmentationPipeline pipe(bare_config());
  const Pose I = Pose::Identity();
  // Three separate pieces: 1 m, 1 m and 1 m long, gaps of 0.5 m.
  auto r0 = pipe.process(line(0, 1) + line(1.5, 2.5) + line(3, 4), {}, I, 0, 0);
  REQUIRE(r0.merges.empty());
  REQUIRE(pipe.segment_set().size() == 3);
  std::vector<SegmentId> ids;
  for (const auto& s : pipe.segments()) ids.push_back(s.id);
  REQUIRE(ids == std::vector<SegmentId>{1, 2, 3});
  // Nothing new: no events.
  REQUIRE(pipe.process(line(0, 1), {}, I, 0.1, 1).merges.empty());
  // Bridge the first gap twice over (two bridging voxel runs): one event 2 -> 1.
  const auto& r2 = pipe.process(line(1.0, 1.5), {}, I, 0.2, 2);
  REQUIRE(r2.merges.size() == 1);
  CHECK(r2.merges[0].from == 2);
  CHECK(r2.merges[0].into == 1);
  CHECK(r2.merges[0].frame == 2);
  REQUIRE(r2.completed.size() == 1);
  CHECK(r2.completed[0].id == 2);
  CHECK(r2.completed[0].end == TrackEnd::kMerged);
  CHECK(r2.completed[0].merged_into == 1);
  REQUIRE(pipe.segment_set().size() == 2);
  // The same bridge again adds nothing and reports nothing.
  REQUIRE(pipe.process(line(1.0, 1.5), {}, I, 0.3, 3).merges.empty());
  // Bridge the second gap: 3 -> 1.
  const auto& r4 = pipe.process(line(2.5, 3.0), {}, I, 0.4, 4);
  REQUIRE(r4.merges.size() == 1);
  CHECK(r4.merges[0].from == 3);
  CHECK(r4.merges[0].into == 1);
  REQUIRE(pipe.segment_set().size() == 1);
  const Segment* s = pipe.segment_set().find(1);
  REQUIRE(s);
  CHECK(s->voxels.size() == 40);  // 4 m of 0.1 m voxels
}

TEST_CASE("a scan whose new voxels touch three segments merges them at once", "[segmentation]") {
  SegmentationPipeline pipe(bare_config());
  const Pose I = Pose::Identity();
  pipe.process(line(0, 1) + line(1.5, 2.5) + line(3, 4), {}, I, 0, 0);
  const auto& r = pipe.process(line(1.0, 1.5) + line(2.5, 3.0), {}, I, 0.1, 1);
  REQUIRE(r.merges.size() == 2);
  std::set<SegmentId> from;
  for (const auto& e : r.merges) {
    CHECK(e.into == 1);
    from.insert(e.from);
  }
  CHECK(from == std::set<SegmentId>{2, 3});
}

TEST_CASE("segment ids belong to the pipeline instance", "[segmentation]") {
  SegmentationPipeline a(bare_config()), b(bare_config());
  a.process(line(0, 1), {}, Pose::Identity(), 0, 0);
  a.process(line(5, 6), {}, Pose::Identity(), 0, 1);
  b.process(line(0, 1), {}, Pose::Identity(), 0, 0);
  CHECK(a.segment_set().find(2));
  CHECK(b.segment_set().find(1));
  CHECK_FALSE(b.segment_set().find(2));
}

TEST_CASE("a track gets a new observation when its segment grew by the configured fraction", "[segmentation]") {
  auto cfg = bare_config();
  cfg.tracks.min_segment_points = 10;
  cfg.tracks.max_segment_points = 30;
  cfg.tracks.observation_growth = 0.5;
  SegmentationPipeline pipe(cfg);
  const Pose I = Pose::Identity();
  std::vector<std::size_t> obs;
  // grows 5 voxels per scan: 5, 10, 15, 20, 25, 30, 35
  for (int k = 0; k < 7; ++k) {
    const auto& r = pipe.process(line(0.5 * k, 0.5 * (k + 1)), {}, I, k, static_cast<std::size_t>(k));
    obs.push_back(r.new_observations);
  }
  // observations at 10 (first), 15 (>= 10*1.5), 25 (>= 15*1.5); 30 < 37.5; 35 too large
  CHECK(obs == std::vector<std::size_t>{0, 1, 1, 0, 1, 0, 0});
  REQUIRE(pipe.open_track(1));
  CHECK(pipe.open_track(1)->observations.size() == 3);
  CHECK(pipe.num_open_tracks() == 1);
  CHECK_FALSE(pipe.open_track(2));
  auto tracks = pipe.flush();
  REQUIRE(tracks.size() == 1);
  const Track& t = tracks[0];
  CHECK(t.end == TrackEnd::kFlushed);
  CHECK(t.exceeded_max_size);
  CHECK(t.final_size == 35);
  REQUIRE(t.observations.size() == 3);
  CHECK(t.observations[0].points.size() == 10);
  CHECK(t.observations[1].points.size() == 15);
  CHECK(t.observations[2].points.size() == 25);
  CHECK(t.observations[2].frame == 4);
  CHECK(t.observations[2].scan_index == 4);
  CHECK(t.observations[2].time == 4.0);
  CHECK(t.observations[2].centroid.x() == Approx(1.25).margin(0.02));
  CHECK(pipe.local_map().num_voxels() == 0);
}

TEST_CASE("a track completes once when its segment stops growing, and stays complete", "[segmentation]") {
  auto cfg = bare_config();
  cfg.tracks.complete_after_scans = 3;
  SegmentationPipeline pipe(cfg);
  const Pose I = Pose::Identity();
  auto far_line = [](double x0, double x1) {  // a second segment, 5 m away in y
    PointCloud pc = line(x0, x1);
    for (auto& p : pc) p.y += 5.f;
    return pc;
  };
  std::vector<Track> done;
  std::vector<std::size_t> done_at;
  // Segment 1 grows in scans 0-1 only; segment 2 grows every scan; segment 1 grows again at scan 8.
  for (int k = 0; k < 10; ++k) {
    PointCloud pc = far_line(0.3 * k, 0.3 * (k + 1));
    if (k < 2) pc = pc + line(0.5 * k, 0.5 * (k + 1));
    if (k == 8) pc = pc + line(1.0, 2.0);
    const auto& r = pipe.process(pc, {}, I, k, static_cast<std::size_t>(k));
    for (const auto& t : r.completed) {
      done.push_back(t);
      done_at.push_back(static_cast<std::size_t>(k));
    }
  }
  // last growth at scan 1, quiet in scans 2, 3, 4: complete after scan 4
  REQUIRE(done.size() == 1);
  CHECK(done[0].end == TrackEnd::kStoppedGrowing);
  CHECK(std::string(track_end_name(done[0].end)) == "stopped-growing");
  CHECK(done_at[0] == 4);
  CHECK(done[0].completed_frame == 4);
  const SegmentId first = done[0].id;
  CHECK(done[0].observations.size() == 2);
  CHECK(done[0].final_size == 10);
  // The segment is still in the map, grew at scan 8, but has no open track and no new observation.
  CHECK_FALSE(pipe.open_track(first));
  REQUIRE(pipe.segment_set().find(first));
  CHECK(pipe.segment_set().find(first)->voxels.size() == 20);
  // The end of the sequence reports only the other, still growing segment.
  auto rest = pipe.flush();
  REQUIRE(rest.size() == 1);
  CHECK(rest[0].id != first);
  CHECK(rest[0].end == TrackEnd::kFlushed);

  // 0 turns it off: the same drive completes nothing before the flush.
  cfg.tracks.complete_after_scans = 0;
  SegmentationPipeline off(cfg);
  std::size_t completed = 0;
  for (int k = 0; k < 10; ++k) {
    PointCloud pc = far_line(0.3 * k, 0.3 * (k + 1));
    if (k < 2) pc = pc + line(0.5 * k, 0.5 * (k + 1));
    completed += off.process(pc, {}, I, k, static_cast<std::size_t>(k)).completed.size();
  }
  CHECK(completed == 0);
  CHECK(off.flush().size() == 2);
}

TEST_CASE("labels travel with the voxels into observations as the majority label", "[segmentation]") {
  auto cfg = bare_config();
  SegmentationPipeline pipe(cfg);
  PointCloud pts = line(0, 1);
  std::vector<PointLabel> labels(pts.size(), PointLabel{10, 7});
  // one point in five of voxel x in [0, 0.1) disagrees: the majority survives
  labels[1] = PointLabel{50, 0};
  pipe.process(pts, labels, Pose::Identity(), 0, 0);
  auto segs = pipe.segments();
  REQUIRE(segs.size() == 1);
  REQUIRE(segs[0].labels.size() == segs[0].points.size());
  for (const auto& l : segs[0].labels) {
    CHECK(l.semantic == 10);
    CHECK(l.instance == 7);
  }
  CHECK_THROWS_AS(pipe.process(pts, std::vector<PointLabel>(3), Pose::Identity(), 0, 1), segmap::InputError);
  PointCloud bad = pts;
  bad[3].y = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(pipe.process(bad, {}, Pose::Identity(), 0, 2), segmap::InputError);
}

TEST_CASE("the local map stays within its radius on a long drive", "[segmentation]") {
  const double length = 400;
  const auto scene = test::road_scene(length, 11);
  test::LidarModel lidar;
  lidar.beams = 32;
  lidar.azimuths = 300;
  SegmentationPipelineConfig cfg;
  cfg.local_map.radius_m = 25;
  SegmentationPipeline pipe(cfg);
  std::size_t capacity_at_50 = 0, max_voxels = 0, completed = 0;
  for (int k = 0; k * 2.5 < length; ++k) {
    const Pose T = test::sensor_pose(scene, 2.5 * k, 0, 0, lidar);
    const auto scan = test::simulate(scene, T, lidar);
    const auto& r = pipe.process(scan.points, scan.labels, T, 0.1 * k, static_cast<std::size_t>(k));
    completed += r.completed.size();
    max_voxels = std::max(max_voxels, r.num_voxels);
    if (k == 50) capacity_at_50 = pipe.local_map().capacity();
    // every voxel is inside the cylinder around the current position
    const Eigen::Vector2d c = T.translation().head<2>();
    bool inside = true;
    pipe.local_map().for_each([&](mapping::VoxelId, const mapping::Voxel& v) {
      inside = inside && (pipe.local_map().center_of(v.key).head<2>().cast<double>() - c).norm() <= 25.0 + 1e-6;
    });
    REQUIRE(inside);
  }
  INFO("max voxels " << max_voxels << ", capacity at scan 50 " << capacity_at_50 << ", at the end "
                     << pipe.local_map().capacity());
  CHECK(completed > 50);
  // Slots are recycled: after the first 125 m the memory no longer grows with the distance.
  CHECK(pipe.local_map().capacity() <= capacity_at_50 * 13 / 10);
  CHECK(pipe.local_map().capacity() < 3 * max_voxels);
}

TEST_CASE("smoothness segmentation separates the floor and the walls of a room", "[segmentation]") {
  // A 12 x 9 m room with 3 m walls: floor (instance 0, road label) and four walls.
  test::Scene room;
  auto wall = [&](Eigen::Vector3d lo, Eigen::Vector3d hi, std::uint16_t inst) {
    test::Box b;
    b.lo = lo;
    b.hi = hi;
    b.semantic = 50;
    b.instance = inst;
    room.boxes.push_back(b);
  };
  wall({-6.2, -4.5, -0.5}, {-6.0, 4.5, 3.0}, 1);
  wall({6.0, -4.5, -0.5}, {6.2, 4.5, 3.0}, 2);
  wall({-6.2, -4.7, -0.5}, {6.2, -4.5, 3.0}, 3);
  wall({-6.2, 4.5, -0.5}, {6.2, 4.7, 3.0}, 4);
  test::LidarModel lidar;
  lidar.beams = 32;
  lidar.azimuths = 1000;
  lidar.sensor_height = 1.0;
  SegmentationPipelineConfig cfg;
  cfg.segmenter = "smoothness";
  cfg.ground_removal.enabled = false;
  cfg.min_range_m = 0.3;
  cfg.tracks.max_segment_points = 100000;
  SegmentationPipeline pipe(cfg);
  for (int k = 0; k < 5; ++k) {
    const Pose T = test::sensor_pose(room, -2.0 + 1.0 * k, 0.5, 0, lidar);
    const auto scan = test::simulate(room, T, lidar);
    pipe.process(scan.points, scan.labels, T, 0.1 * k, static_cast<std::size_t>(k));
  }
  // instance -> (segment -> voxels), and segment -> voxels
  std::map<int, std::map<SegmentId, std::size_t>> by_instance;
  std::map<int, std::size_t> instance_total;
  std::map<SegmentId, std::size_t> seg_total;
  for (const auto& s : pipe.segments())
    for (const auto& l : s.labels) {
      ++by_instance[l.instance][s.id];
      ++seg_total[s.id];
    }
  pipe.local_map().for_each([&](mapping::VoxelId, const mapping::Voxel& v) {
    if (v.active) ++instance_total[PointLabel::decode(v.label).instance];
  });
  REQUIRE(instance_total.size() == 5);
  for (const auto& [inst, total] : instance_total) {
    SegmentId best = 0;
    std::size_t n = 0;
    for (const auto& [sid, k] : by_instance[inst])
      if (k > n) n = k, best = sid;
    INFO("instance " << inst << ": " << n << " of " << total << " voxels in segment " << best);
    CHECK(n >= total * 7 / 10);               // one segment holds most of the surface...
    CHECK(n >= seg_total[best] * 95 / 100);  // ...and hardly anything else
  }
}
