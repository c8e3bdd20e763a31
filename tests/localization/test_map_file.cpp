// Map files (localization/map_file.hpp): a map saved from one drive and loaded for another gives
// the same localizations as the in-memory map; version mismatch, truncation, corruption and a
// descriptor that differs from the map's each give their own one-line error.
#include <cstring>
#include <fstream>
#include <limits>

#include <catch2/catch.hpp>

#include "segmap/io/binary.hpp"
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

// `s` with its trailing checksum recomputed (a file changed by another writer, checksum intact).
std::string resealed(std::string s) {
  const std::uint64_t sum = io::fnv1a64(s.data(), s.size() - 8);
  std::memcpy(&s[s.size() - 8], &sum, 8);
  return s;
}

recognition::SegmentMapConfig int8_map_config(int fit_size) {
  recognition::SegmentMapConfig c;
  c.descriptors.descriptor_storage = "int8";
  c.descriptors.int8_fit_size = fit_size;
  return c;
}

recognition::SegmentMapConfig float_map_config() {
  recognition::SegmentMapConfig c;
  c.descriptors.descriptor_storage = "float";
  return c;
}

// Offset of the byte after the header (version 2: where an int8 file's quantiser starts).
std::size_t after_header(const std::string& bytes) {
  std::uint32_t h = 0;
  std::memcpy(&h, bytes.data() + 12, 4);
  return 16 + h;
}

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
    for (std::uint32_t s = 0; s < m.map.slots(); ++s) pts += m.map.points(s).size();
    for (std::uint32_t s = 0; s < with_points.map().slots(); ++s)
      if (with_points.map().alive(s)) want += with_points.map().points(s).size();
    CHECK(pts == want);
    CHECK(pts > 1000);
    CHECK(load_map_file(tmp / "points.map").map.points(0).empty());  // not kept unless asked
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
    CHECK(e.find("map file version 7; this build reads versions 1 to 3") != std::string::npos);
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
  SECTION("not a map file") {
    write_bytes(tmp / "junk.map", "hello world, this is not a map");
    CHECK(error_of(tmp / "junk.map").find("junk.map: not a segmap map file") != std::string::npos);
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

TEST_CASE("map file: int8 descriptors round trip, codes and localizations as in memory", "[localization][map_file][int8]") {
  test::TempDir tmp("segmap-map-file-int8");
  const Town t;
  auto describer = description::make_eigen_describer();
  const int dim = describer->dim();
  SegMapSystemConfig c8 = query_config(int(t.map_poses.size()));
  c8.map.descriptors = int8_map_config(32).descriptors;
  SegMapSystem built(c8, *describer);
  build_map(t, built);
  const recognition::SegmentMap& map = built.map();
  REQUIRE(map.size() > 50);
  REQUIRE(map.descriptors().quantised());
  save_map_file(tmp / "int8.map", map, describer->signature(), t.map_poses, false, "test");
  SegMapSystemConfig cf = query_config(int(t.map_poses.size()));
  cf.map.descriptors = float_map_config().descriptors;
  SegMapSystem built_float(cf, *describer);
  build_map(t, built_float);
  save_map_file(tmp / "float.map", built_float.map(), describer->signature(), t.map_poses, false, "test");
  // 3 bytes less per value and segment; 2 D floats and a count more once.
  CHECK(io::read_file(tmp / "float.map").size() - io::read_file(tmp / "int8.map").size() ==
        3 * std::size_t(dim) * built_float.map().size() - 8 * std::size_t(dim) - 8);

  const MapFile loaded = load_map_file(tmp / "int8.map", int8_map_config(32));
  CHECK(loaded.int8_descriptors);
  const recognition::DescriptorIndex& a = map.descriptors();
  const recognition::DescriptorIndex& b = loaded.map.descriptors();
  REQUIRE(b.quantised());
  REQUIRE(loaded.map.size() == map.size());
  CHECK(b.quantiser().scale == a.quantiser().scale);
  CHECK(b.quantiser().zero == a.quantiser().zero);
  CHECK(b.values_clamped() == a.values_clamped());
  std::vector<std::int8_t> ca(static_cast<std::size_t>(dim)), cb(ca.size());
  std::uint32_t k = 0;
  for (std::uint32_t i = 0; i < map.slots(); ++i) {
    if (!map.alive(i)) continue;
    a.codes(i, ca.data());
    b.codes(k, cb.data());
    CHECK(ca == cb);
    CHECK(loaded.map.entry(k).id == map.entry(i).id);
    ++k;
  }

  // Localizing against the loaded map gives the in-memory int8 map's localizations, bit for bit.
  const std::vector<ScanReport> in_memory = t.run_queries(built);
  SegMapSystemConfig q8 = query_config(0);
  q8.map.descriptors = c8.map.descriptors;
  SegMapSystem from_file(q8, *describer, 0, load_map_file(tmp / "int8.map", q8.map).map);
  const std::vector<ScanReport> reloaded = t.run_queries(from_file);
  REQUIRE(in_memory.size() == reloaded.size());
  std::size_t localized = 0;
  for (std::size_t i = 0; i < in_memory.size(); ++i) {
    INFO("query " << i);
    CHECK(reloaded[i].localized == in_memory[i].localized);
    CHECK(reloaded[i].localization.matches == in_memory[i].localization.matches);
    CHECK((reloaded[i].T_world_sensor.matrix() - in_memory[i].T_world_sensor.matrix()).cwiseAbs().maxCoeff() == 0.0);
    localized += in_memory[i].localized ? 1 : 0;
  }
  CHECK(localized > in_memory.size() / 2);

  SECTION("a float map loads the file's codes decoded") {
    const MapFile f = load_map_file(tmp / "int8.map", float_map_config());
    CHECK_FALSE(f.map.descriptors().int8());
    for (std::uint32_t i = 0; i < f.map.slots(); ++i) CHECK(f.map.descriptor(i) == b.descriptor(i));
  }
  SECTION("a float file loads into an int8 map, quantised as when built") {
    const MapFile f = load_map_file(tmp / "float.map", int8_map_config(32));
    CHECK_FALSE(f.int8_descriptors);
    REQUIRE(f.map.descriptors().quantised());
    const MapFile exact = load_map_file(tmp / "float.map", float_map_config());
    const float bound = f.map.descriptors().quantiser().error_bound();
    for (std::uint32_t i = 0; i < f.map.slots(); ++i)
      CHECK((f.map.descriptor(i) - exact.map.descriptor(i)).norm() <= bound * 1.0001f + 1e-6f);
    // Below its fit size it stays float in memory.
    CHECK_FALSE(load_map_file(tmp / "float.map", int8_map_config(100000)).map.descriptors().quantised());
  }
  SECTION("an int8 map below its fit size is saved as it is held: f32, and loads the same") {
    SegMapSystemConfig big = c8;
    big.map.descriptors.int8_fit_size = 100000;
    SegMapSystem small(big, *describer);
    build_map(t, small);
    REQUIRE_FALSE(small.map().descriptors().quantised());
    save_map_file(tmp / "small.map", small.map(), describer->signature());
    const MapFile f = load_map_file(tmp / "small.map", big.map);
    CHECK_FALSE(f.int8_descriptors);
    CHECK(f.map.descriptors().int8());
    CHECK_FALSE(f.map.descriptors().quantised());
    std::uint32_t j = 0;
    for (std::uint32_t i = 0; i < small.map().slots(); ++i)
      if (small.map().alive(i)) CHECK(f.map.descriptor(j++) == small.map().descriptor(i));
  }
}

TEST_CASE("map file: a version 1 file (float descriptors) still loads", "[localization][map_file][int8]") {
  // Written by the version 1 writer (the fuzz seed corpus's with-points.map: three segments, ids
  // 7 to 9, descriptor i = 8 values evenly from i to i + 1, four points each, two scan poses).
  const fs::path v1 = fs::path(SEGMAP_SOURCE_DIR) / "tests/localization/data/map_v1_three_segments.map";
  const std::string bytes = io::read_file(v1);
  std::uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  REQUIRE(version == 1);
  recognition::SegmentMapConfig keep;
  keep.keep_points = true;
  for (const bool int8 : {false, true}) {
    INFO("int8 map " << int8);
    recognition::SegmentMapConfig c = keep;
    if (int8) c.descriptors = int8_map_config(1).descriptors;
    const MapFile m = load_map_file(v1, c);
    CHECK_FALSE(m.int8_descriptors);
    CHECK(m.producer == "seed corpus");
    CHECK(m.descriptor.kind == "eigen");
    CHECK(m.scan_poses.size() == 2);
    REQUIRE(m.map.size() == 3);
    CHECK(m.map.descriptors().quantised() == int8);
    for (std::uint32_t i = 0; i < 3; ++i) {
      CHECK(m.map.entry(i).id == 7 + i);
      CHECK(m.map.points(i).size() == 4);
      const Eigen::VectorXf want = Eigen::VectorXf::LinSpaced(8, float(i), float(i) + 1.f);
      if (int8) CHECK((m.map.descriptor(i) - want).norm() <= m.map.descriptors().quantiser().error_bound() * 1.0001f + 1e-6f);
      else CHECK(m.map.descriptor(i) == want);
    }
  }
}

TEST_CASE("map file: a truncated or inconsistent quantiser is a clear error", "[localization][map_file][int8]") {
  test::TempDir tmp("segmap-map-file-int8-errors");
  auto describer = description::make_eigen_describer();
  const int dim = describer->dim();
  recognition::SegmentMap map(dim, int8_map_config(1));
  for (int i = 0; i < 30; ++i) {
    recognition::MapSegment s;
    s.id = std::uint64_t(i);
    s.centroid = Eigen::Vector3d(5.0 * i, 1, 0);
    s.num_points = 100;
    map.insert(s, Eigen::VectorXf::LinSpaced(dim, float(i), float(2 * i)));
  }
  const fs::path good = tmp / "good.map";
  save_map_file(good, map, describer->signature(), {Pose::Identity()});
  CHECK(error_of(good).empty());
  const std::string bytes = io::read_file(good);
  const std::size_t q0 = after_header(bytes);  // scales, zero points, u64 clamped

  SECTION("truncated inside the quantiser") {
    for (std::size_t n : {q0 + 1, q0 + 4 * std::size_t(dim), q0 + 8 * std::size_t(dim) + 3}) {
      INFO("length " << n);
      write_bytes(tmp / "cut.map", bytes.substr(0, n));
      const std::string e = error_of(tmp / "cut.map");
      CHECK(e.find("cut.map: truncated map file: " + std::to_string(n) + " bytes, ends inside the descriptor quantiser") !=
            std::string::npos);
    }
  }
  SECTION("a negative or non-finite scale, checksum intact") {
    std::string s = bytes;
    const float minus = -0.5f;
    std::memcpy(&s[q0 + 4 * 3], &minus, 4);
    write_bytes(tmp / "neg.map", resealed(s));
    CHECK(error_of(tmp / "neg.map") ==
          (tmp / "neg.map").string() + ": corrupt map file: descriptor quantiser: dimension 3 has a negative scale");
    s = bytes;
    const float inf = std::numeric_limits<float>::infinity();
    std::memcpy(&s[q0 + 4 * std::size_t(dim) + 4], &inf, 4);  // zero point of dimension 1
    write_bytes(tmp / "inf.map", resealed(s));
    CHECK(error_of(tmp / "inf.map").find("inf.map: corrupt map file: descriptor quantiser: dimension 1 has a non-finite") !=
          std::string::npos);
  }
  SECTION("an unknown storage, a FAISS index in a version 2 file, or int8 in a version 1 file") {
    std::string s = bytes;
    s[16 + 4 + 8 + 8 + 3] = 3;  // the storage byte of the header
    write_bytes(tmp / "storage.map", resealed(s));
    CHECK(error_of(tmp / "storage.map").find("storage.map: corrupt map file: descriptor storage 3 in a version 3 file") !=
          std::string::npos);
    s = bytes;
    s[16 + 4 + 8 + 8 + 3] = 2;
    const std::uint32_t two = 2;
    std::memcpy(&s[8], &two, 4);
    write_bytes(tmp / "v2faiss.map", resealed(s));
    CHECK(error_of(tmp / "v2faiss.map").find("v2faiss.map: corrupt map file: descriptor storage 2 in a version 2 file") !=
          std::string::npos);
    s = bytes;
    const std::uint32_t one = 1;
    std::memcpy(&s[8], &one, 4);
    write_bytes(tmp / "v1int8.map", resealed(s));
    CHECK(error_of(tmp / "v1int8.map").find("descriptor storage 1 in a version 1 file") != std::string::npos);
  }
  SECTION("truncated records of codes, at several lengths") {
    for (std::size_t n : {bytes.size() / 2, bytes.size() - 9, bytes.size() - 1}) {
      write_bytes(tmp / "cut.map", bytes.substr(0, n));
      CHECK(error_of(tmp / "cut.map").find("cut.map: truncated map file") != std::string::npos);
    }
  }
}

TEST_CASE("map file: a version 2 file (int8 codes, no index part) still loads", "[localization][map_file][int8]") {
  // Written by the version 2 writer (the fuzz seed corpus's three-int8.map: three segments, ids 7 to
  // 9, descriptor i = 8 values evenly from i to i + 1, quantised from the first, two scan poses).
  const fs::path v2 = fs::path(SEGMAP_SOURCE_DIR) / "tests/localization/data/map_v2_three_segments_int8.map";
  const std::string bytes = io::read_file(v2);
  std::uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  REQUIRE(version == 2);
  for (const bool int8 : {false, true}) {
    INFO("int8 map " << int8);
    const MapFile m = load_map_file(v2, int8 ? int8_map_config(1) : float_map_config());
    CHECK(m.int8_descriptors);
    CHECK_FALSE(m.faiss_index);
    CHECK(m.scan_poses.size() == 2);
    REQUIRE(m.map.size() == 3);
    CHECK(m.map.descriptors().quantised() == int8);
    const MapFile f = load_map_file(v2, float_map_config());
    for (std::uint32_t i = 0; i < 3; ++i) {
      CHECK(m.map.entry(i).id == 7 + i);
      CHECK(m.map.entry(i).centroid == Eigen::Vector3d(10.0 * i, -3.0, 0.5));
      CHECK(m.map.descriptor(i) == f.map.descriptor(i));  // the codes as stored, decoded alike
      // Fitted to entry 0 alone (a stress setting): entry 0 within half a step, the other two entries'
      // values clamped (16 clamped values recorded by the file).
      const Eigen::VectorXf want = Eigen::VectorXf::LinSpaced(8, float(i), float(i) + 1.f);
      if (i == 0) CHECK((m.map.descriptor(i) - want).cwiseAbs().maxCoeff() <= 0.0021f);
    }
    if (int8) CHECK(m.map.descriptors().values_clamped() == 16);
  }
}

TEST_CASE("map file: version 3's index part", "[localization][map_file]") {
  test::TempDir tmp("segmap-map-file-v3");
  // A file of 60 segments whose descriptors are a FAISS IVF-SQ8 index (written by a FAISS build's
  // segmap-fuzz-replay seeds: its sixty-faiss.map; descriptor i = 8 values evenly from i to i + 1).
  const fs::path faiss_file = fs::path(SEGMAP_SOURCE_DIR) / "tests/localization/data/map_v3_sixty_segments_faiss.map";
  if (recognition::have_faiss()) {
    recognition::SegmentMapConfig ivf;
    ivf.index.type = "faiss-ivf";
    const MapFile m = load_map_file(faiss_file, ivf);
    CHECK(m.faiss_index);
    REQUIRE(m.map.size() == 60);
    CHECK(m.map.index().approximate());
    const MapFile decoded = load_map_file(faiss_file, float_map_config());  // exact: decoded
    CHECK_FALSE(decoded.map.index().approximate());
    for (std::uint32_t i = 0; i < 60; ++i) {
      CHECK(m.map.entry(i).id == 7 + i);
      const Eigen::VectorXf want = Eigen::VectorXf::LinSpaced(8, float(i), float(i) + 1.f);
      CHECK((m.map.descriptor(i) - want).cwiseAbs().maxCoeff() <= 0.2f);
      CHECK(decoded.map.descriptor(i) == m.map.descriptor(i));
    }
    const auto r = m.map.knn(Eigen::VectorXf::LinSpaced(8, 20.f, 21.f), 1);
    REQUIRE(r[0].size() == 1);
    CHECK(m.map.entry(r[0][0].index).id == 27);
  } else {
    // No FAISS here: a ConfigError naming the file, whatever the map's configured index.
    try {
      load_map_file(faiss_file);
      FAIL("a FAISS map file loaded without FAISS");
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      CHECK(what.find(faiss_file.string()) != std::string::npos);
      CHECK(what.find("holds a FAISS index, but this build of libsegmap has no FAISS") != std::string::npos);
    }
  }
  // Without a FAISS index the part is kind 0 and empty: anything else is corrupt.
  recognition::SegmentMap map(8, float_map_config());
  for (int i = 0; i < 5; ++i) {
    recognition::MapSegment s;
    s.id = std::uint64_t(i);
    s.centroid = Eigen::Vector3d(5.0 * i, 1, 0);
    map.insert(s, Eigen::VectorXf::Constant(8, float(i)));
  }
  description::DescriptorSignature sig;
  sig.kind = "eigen";
  sig.dim = 8;
  save_map_file(tmp / "five.map", map, sig);
  std::string s = io::read_file(tmp / "five.map");
  std::uint32_t version = 0;
  std::memcpy(&version, s.data() + 8, 4);
  CHECK(version == 3);
  CHECK(s.substr(s.size() - 17, 9) == std::string(9, '\0'));  // kind 0, 0 bytes, then the checksum
  s[s.size() - 17] = 1;
  write_bytes(tmp / "kind.map", resealed(s));
  CHECK(error_of(tmp / "kind.map").find("kind.map: corrupt map file: index part of kind 1 and 0 bytes") != std::string::npos);
}
