// Map files (localization/map_file.hpp): a map saved from one drive and loaded for another gives
// the same localizations as the in-memory map; version mismatch, truncation, corruption and a
// descriptor that differs from the map's each give their own one-line error.
#include <cstring>
#include <fstream>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "synthetic_drive.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::localization;
namespace fs = std::filesystem;

namespace {

SegMapSystemConfig query_config(int map_scans) {
  SegMapSystemConfig c;
  c.mode = "map-query";
  c.map_scans = map_scans;
  c.segmentation = test::synthetic_town_segmentation();
  return c;
}

// Map: one lap with ground-truth poses; queries: the other way round, 2 m to the side, in an
// odometry frame far from the map's (as the end-to-end test).
struct Town {
  test::SyntheticTown town{3, 0.2};
  PoseList map_poses;
  std::vector<std::pair<Pose, Pose>> queries;  // (odometry, truth)
  Town() {
    for (double s = 0; s < town.perimeter(); s += 2.0) map_poses.push_back(town.road_pose(s));
    Pose T_odom_world = Pose::Identity();
    T_odom_world.linear() = Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T_odom_world.translation() = Eigen::Vector3d(40, -25, 3);
    for (double s = 400; s > 300; s -= 2.5) {
      const Pose gt = town.road_pose(s, 2.0, /*reverse=*/true);
      queries.emplace_back(T_odom_world * gt, gt);
    }
  }
  std::vector<ScanReport> run_queries(SegMapSystem& system) const {
    std::vector<ScanReport> out;
    std::size_t f = 1000;
    for (const auto& [od, gt] : queries) {
      const PointCloud cloud = town.scan(gt);
      out.push_back(system.process({&cloud, nullptr, od, 0.0, f++, gt}));
    }
    return out;
  }
};

void build_map(const Town& t, SegMapSystem& system) {
  for (std::size_t i = 0; i < t.map_poses.size(); ++i) {
    const PointCloud cloud = t.town.scan(t.map_poses[i]);
    system.process({&cloud, nullptr, t.map_poses[i], 0.2 * double(i), i, t.map_poses[i]});
  }
  system.finish_map();
}

std::string error_of(const fs::path& p, const description::DescriptorSignature* model = nullptr) {
  try {
    const MapFile m = load_map_file(p);
    if (model) check_map_descriptor(p, m.descriptor, *model);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void write_bytes(const fs::path& p, const std::string& s) { io::write_file_atomic(p, s); }

}  // namespace

TEST_CASE("map file: save, load, localize gives the in-memory map's localizations", "[localization][map_file]") {
  test::TempDir tmp("segmap-map-file");
  const Town t;
  auto describer = description::make_eigen_describer();
  SegMapSystem built(query_config(int(t.map_poses.size())), *describer);
  build_map(t, built);
  REQUIRE(built.map().size() > 50);
  save_map_file(tmp / "day1.map", built.map(), describer->signature(), t.map_poses, false, "test");

  const MapFile loaded = load_map_file(tmp / "day1.map");
  CHECK(loaded.descriptor.difference(describer->signature()).empty());
  CHECK(loaded.producer == "test");
  CHECK(loaded.scan_poses.size() == t.map_poses.size());
  CHECK((loaded.scan_poses[7].matrix() - t.map_poses[7].matrix()).norm() == 0.0);
  REQUIRE(loaded.map.size() == built.map().size());
  CHECK(loaded.map.descriptor_dim() == describer->dim());

  const std::vector<ScanReport> in_memory = t.run_queries(built);
  SegMapSystem from_file(query_config(0), *describer, 0, load_map_file(tmp / "day1.map").map);
  const std::vector<ScanReport> reloaded = t.run_queries(from_file);
  REQUIRE(in_memory.size() == reloaded.size());
  std::size_t localized = 0;
  for (std::size_t i = 0; i < in_memory.size(); ++i) {
    INFO("query " << i);
    CHECK(reloaded[i].role == ScanRole::kQuery);
    CHECK(reloaded[i].localized == in_memory[i].localized);
    CHECK(reloaded[i].localization.clique_size == in_memory[i].localization.clique_size);
    CHECK(reloaded[i].localization.matches == in_memory[i].localization.matches);
    CHECK((reloaded[i].T_world_sensor.matrix() - in_memory[i].T_world_sensor.matrix()).cwiseAbs().maxCoeff() == 0.0);
    localized += in_memory[i].localized ? 1 : 0;
    if (in_memory[i].localized) CHECK(in_memory[i].error_m < 1.0);
  }
  CHECK(localized > in_memory.size() / 2);

  SECTION("with points, they come back when the map keeps them") {
    recognition::SegmentMapConfig keep;
    keep.keep_points = true;
    SegMapSystemConfig c = query_config(int(t.map_poses.size()));
    c.map.keep_points = true;
    SegMapSystem with_points(c, *describer);
    build_map(t, with_points);
    save_map_file(tmp / "points.map", with_points.map(), describer->signature(), t.map_poses, true);
    const MapFile m = load_map_file(tmp / "points.map", keep);
    CHECK(m.with_points);
    std::size_t pts = 0, want = 0;
    for (std::uint32_t s = 0; s < m.map.slots(); ++s) pts += m.map.entry(s).points.size();
    for (std::uint32_t s = 0; s < with_points.map().slots(); ++s)
      if (with_points.map().alive(s)) want += with_points.map().entry(s).points.size();
    CHECK(pts == want);
    CHECK(pts > 1000);
    CHECK(load_map_file(tmp / "points.map").map.entry(0).points.empty());  // not kept unless asked
  }
}

TEST_CASE("map file: version, truncation, corruption and descriptor mismatches are clear errors",
          "[localization][map_file]") {
  test::TempDir tmp("segmap-map-file-errors");
  auto describer = description::make_eigen_describer();
  recognition::SegmentMap map(describer->dim());
  for (int i = 0; i < 30; ++i) {
    recognition::MapSegment s;
    s.id = std::uint64_t(i);
    s.centroid = Eigen::Vector3d(5.0 * i, 1, 0);
    s.num_points = 100;
    map.insert(s, Eigen::VectorXf::Constant(describer->dim(), float(i)));
  }
  const fs::path good = tmp / "good.map";
  save_map_file(good, map, describer->signature(), {Pose::Identity()});
  CHECK(error_of(good, nullptr).empty());
  const std::string bytes = io::read_file(good);

  SECTION("another version") {
    std::string s = bytes;
    const std::uint32_t v = 7;
    std::memcpy(&s[8], &v, 4);
    write_bytes(tmp / "v7.map", s);
    const std::string e = error_of(tmp / "v7.map");
    CHECK(e.find("v7.map") != std::string::npos);
    CHECK(e.find("map file version 7; this build reads version 1") != std::string::npos);
  }
  SECTION("truncated, at every length") {
    for (std::size_t n : {std::size_t(12), std::size_t(40), bytes.size() / 2, bytes.size() - 9, bytes.size() - 1}) {
      INFO("length " << n);
      write_bytes(tmp / "cut.map", bytes.substr(0, n));
      const std::string e = error_of(tmp / "cut.map");
      CHECK(e.find("cut.map: truncated map file") != std::string::npos);
      CHECK(e.find('\n') == std::string::npos);
    }
  }
  SECTION("a scan pose that is not a rigid transform (written by another tool, checksum intact)") {
    Pose scaled = Pose::Identity();
    scaled.linear() *= 2.0;
    save_map_file(tmp / "scaled.map", map, describer->signature(), {Pose::Identity(), scaled});
    const std::string e = error_of(tmp / "scaled.map");
    CHECK(e.find("scaled.map") != std::string::npos);
    CHECK(e.find("scan pose 1 is not a rigid transform") != std::string::npos);
  }
  SECTION("a changed byte is caught by the checksum") {
    std::string s = bytes;
    s[s.size() - 20] ^= 0x10;  // inside the last descriptor
    write_bytes(tmp / "flip.map", s);
    CHECK(error_of(tmp / "flip.map").find("flip.map: corrupt map file: checksum mismatch") != std::string::npos);
  }
  SECTION("not a map file, and the old SEGMAPM1 format") {
    write_bytes(tmp / "junk.map", "hello world, this is not a map");
    CHECK(error_of(tmp / "junk.map").find("junk.map: not a segmap map file") != std::string::npos);
    map.save(tmp / "old.bin");
    CHECK(error_of(tmp / "old.bin").find("old format (SEGMAPM1") != std::string::npos);
  }
  SECTION("a descriptor of another size is refused, naming both") {
    description::EigenDescriberConfig seven;
    seven.features.vertical_extent = false;
    auto other = description::make_eigen_describer(seven);
    const auto sig = other->signature();
    const std::string e = error_of(good, &sig);
    INFO(e);
    CHECK(e.find("good.map: the map was described by eigen") != std::string::npos);
    CHECK(e.find("8 values") != std::string::npos);
    CHECK(e.find("7 values") != std::string::npos);
    CHECK(e.find("they differ in descriptor size (8 vs 7 values)") != std::string::npos);
  }
  SECTION("another kind or other weights are refused, naming both") {
    description::DescriptorSignature cnn;
    cnn.kind = "cnn";
    cnn.dim = 64;
    cnn.parameters = "architecture=segmap";
    cnn.has_preprocessing = true;
    cnn.model_hash = 0x1234;
    CHECK(error_of(good, &cnn).find("they differ in descriptor kind (eigen vs cnn)") != std::string::npos);
    description::DescriptorSignature retrained = cnn;
    retrained.model_hash = 0x5678;
    CHECK(retrained.difference(cnn) == "model weights (file fingerprints)");
    CHECK(cnn.describe().find("grid 32x32x16") != std::string::npos);
    description::DescriptorSignature regridded = cnn;
    regridded.preprocessing.grid_z = 8;
    CHECK(regridded.difference(cnn) == "CNN preprocessing");
    CHECK(cnn.difference(cnn).empty());
  }
  SECTION("an eigen map with another vertical-extent scale is refused") {
    description::EigenDescriberConfig scaled;
    scaled.vertical_extent_scale = 0.5;
    const auto sig = description::make_eigen_describer(scaled)->signature();
    CHECK(error_of(good, &sig).find("they differ in descriptor parameters") != std::string::npos);
  }
  SECTION("a non-finite value is an error") {
    recognition::SegmentMap bad(describer->dim());
    recognition::MapSegment s;
    s.centroid = Eigen::Vector3d(0, 0, 0);
    s.time = std::nan("");
    bad.insert(s, Eigen::VectorXf::Zero(describer->dim()));
    save_map_file(tmp / "nan.map", bad, describer->signature());
    CHECK(error_of(tmp / "nan.map").find("non-finite") != std::string::npos);
  }
}
