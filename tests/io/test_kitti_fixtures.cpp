// The reader on real KITTI extracts ($SEGMAP_KITTI_FIXTURES, normally ../shared/kitti).

#include <algorithm>
#include <cmath>
#include <set>

#include <catch2/catch.hpp>
#include <nanoflann.hpp>

#include "segmap/io/kitti.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "test_support.hpp"

using namespace segmap;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

struct Cloud3 {
  std::vector<Eigen::Vector3f> pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return pts[i][static_cast<int>(d)]; }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud3>, Cloud3, 3>;

Cloud3 to_world(const io::Scan& scan, const Pose& T, const std::vector<bool>* keep = nullptr,
                float max_range = 1e9f) {
  Cloud3 c;
  const Eigen::Matrix4f M = T.matrix().cast<float>();
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    if (keep && !(*keep)[i]) continue;
    if (scan.points[i].xyz().norm() > max_range) continue;
    const Eigen::Vector4f p(scan.points[i].x, scan.points[i].y, scan.points[i].z, 1.f);
    c.pts.push_back((M * p).head<3>());
  }
  return c;
}

// Median distance from each of `query` (every 10th point) to its nearest neighbour in `ref`.
double median_nn_distance(const Cloud3& query, const Cloud3& ref) {
  Tree tree(3, ref, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  std::vector<double> d;
  for (std::size_t i = 0; i < query.pts.size(); i += 10) {
    std::size_t idx;
    float d2;
    nanoflann::KNNResultSet<float> rs(1);
    rs.init(&idx, &d2);
    tree.findNeighbors(rs, query.pts[i].data(), nanoflann::SearchParams());
    d.push_back(std::sqrt(d2));
  }
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

}  // namespace

TEST_CASE("real KITTI 00: frames, poses and the first scan", "[io][fixtures]") {
  const auto root = test::kitti_fixtures("real KITTI 00 frames");
  if (!root) return;
  const auto seq = io::KittiSequence::open(*root, "00");
  CHECK(seq.frames() == std::vector<std::size_t>{0, 1, 2, 3, 4, 5, 15});
  CHECK(seq.num_poses() == 4541);
  CHECK(seq.calibration().P.has_value());
  const auto scan = seq.read_scan(0);
  CHECK(scan.points.size() == 124668);
  CHECK(scan.dropped_nonfinite == 0);
}

TEST_CASE("real KITTI 00: scans 0 and 5 overlap once transformed by their poses", "[io][fixtures]") {
  const auto root = test::kitti_fixtures("real KITTI 00 overlap");
  if (!root) return;
  const auto seq = io::KittiSequence::open(*root, "00");
  const auto s0 = seq.read_scan(0), s5 = seq.read_scan(5);
  REQUIRE(s0.labels.size() == s0.points.size());
  // Static structure of scan 0: not ground (the road plane matches itself under any shift
  // along it), not moving (SemanticKITTI ids >= 252), not unlabeled/outlier.
  std::vector<bool> is_static(s0.points.size());
  for (std::size_t i = 0; i < s0.points.size(); ++i) {
    const auto id = s0.labels[i].semantic;
    is_static[i] = !is_moving(id) && !is_ground(id) && id > semantic_id::kOutlier;
  }

  // Within 20 m, where the scan pattern is dense enough for nearest neighbours to mean overlap.
  const auto cloud5 = to_world(s5, seq.pose_velo(5));
  auto nn_from_scan0 = [&](const Pose& T) { return median_nn_distance(to_world(s0, T, &is_static, 20.f), cloud5); };
  const double posed = nn_from_scan0(seq.pose_velo(0));
  // Without poses: scan 0 left where scan 5 is, 4.3 m behind. Much of a street is elongated
  // along the drive (facades, parked cars), so even this stays under a metre in the median.
  const double unposed = median_nn_distance(to_world(s0, Pose::Identity(), &is_static, 20.f),
                                            to_world(s5, Pose::Identity()));
  const double consecutive = median_nn_distance(to_world(s0, seq.pose_velo(0), &is_static, 20.f),
                                                to_world(seq.read_scan(1), seq.pose_velo(1)));
  WARN("KITTI 00 median NN distance of static non-ground points within 20 m: scan 0->5 with poses "
       << posed << " m, without " << unposed << " m, scan 0->1 with poses " << consecutive << " m");
  CHECK(posed < 0.2);
  CHECK(consecutive < 0.1);
  CHECK(unposed > 1.5 * posed);
}

TEST_CASE("real KITTI 00: the label of scan 0 has one entry per point and car instances", "[io][fixtures]") {
  const auto root = test::kitti_fixtures("real KITTI 00 labels");
  if (!root) return;
  const auto seq = io::KittiSequence::open(*root, "00");
  REQUIRE(seq.has_label_file(0));
  CHECK_FALSE(seq.has_label_file(1));
  const auto scan = seq.read_scan(0);
  REQUIRE(scan.labels.size() == scan.points.size());
  std::set<std::uint16_t> cars;
  std::size_t ground = 0;
  for (const auto& l : scan.labels) {
    if (l.semantic == semantic_id::kCar && l.instance != 0) cars.insert(l.instance);
    ground += is_ground(l.semantic) ? 1 : 0;
  }
  WARN("KITTI 00 scan 0: " << cars.size() << " car instances, " << ground << " ground points of "
                           << scan.points.size());
  CHECK(cars.size() >= 3);
  CHECK(ground > scan.points.size() / 4);
}

TEST_CASE("real KITTI 08: Tr-only calibration and sparse frames", "[io][fixtures]") {
  const auto root = test::kitti_fixtures("real KITTI 08");
  if (!root) return;
  const auto seq = io::KittiSequence::open(*root, "08");
  CHECK(seq.frames() == std::vector<std::size_t>{720, 1500});
  CHECK_FALSE(seq.calibration().P.has_value());
  const Eigen::Vector3d a = seq.pose_velo(720).translation(), b = seq.pose_velo(1500).translation();
  CHECK((a - b).norm() == Approx(3.1).margin(0.3));
  CHECK(seq.read_scan(1500).labels.size() == seq.read_scan(1500).points.size());
}

TEST_CASE("segmap-kitti-info on the real fixtures and on a truncated scan", "[io][fixtures][app][e2e]") {
  const auto root = test::kitti_fixtures("segmap-kitti-info");
  if (!root) return;
  const auto ok = test::run_command(test::app_path("segmap-kitti-info") + " --kitti " + root->string() +
                                    " --sequence 00");
  INFO(ok.output);
  REQUIRE(ok.exit_code == 0);
  CHECK_THAT(ok.output, Contains("7 (frames 0-5, 15)"));
  CHECK_THAT(ok.output, Contains("4541"));
  CHECK_THAT(ok.output, Contains("124668 points"));
  CHECK_THAT(ok.output, Contains("labels:         yes (1 of 7 scans)"));

  // A copy of the extract with one scan cut short.
  test::TempDir tmp;
  fs::create_directories(tmp / "sequences");
  fs::copy(*root / "sequences" / "00", tmp / "sequences/00", fs::copy_options::recursive);
  fs::create_directories(tmp / "poses");
  fs::copy(*root / "poses" / "00.txt", tmp / "poses/00.txt");
  for (const auto& e : fs::recursive_directory_iterator(tmp.path()))
    fs::permissions(e.path(), fs::perms::owner_write, fs::perm_options::add);
  const fs::path cut = tmp / "sequences/00/velodyne/000003.bin";
  fs::resize_file(cut, fs::file_size(cut) - 7);
  const auto bad = test::run_command(test::app_path("segmap-kitti-info") + " --kitti " + tmp.path().string() +
                                     " --sequence 00");
  INFO(bad.output);
  CHECK(bad.exit_code != 0);
  CHECK_THAT(bad.output, Contains("000003.bin") && Contains("not a multiple of 16"));
  CHECK(std::count(bad.output.begin(), bad.output.end(), '\n') == 1);
}
