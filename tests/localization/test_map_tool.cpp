// segmap-map and localization/map_tools.hpp: merging placed maps against a by-hand oracle, subsets
// merged back to the original, storage conversions within the quantiser's step, the refusals
// (other descriptors, a truncated input, an output onto a folder, an empty subset), info's YAML,
// and the CSV and PLY exports.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "segmap/common/error.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/map_tools.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::localization;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

// `n` segments with random descriptors (fixed seed), centroids at x = x0 + 1.5 i + 0.25 (no two
// segments share an x), times t0 + 0.5 i, classes -1..2 in turn, source 7, a few points each.
recognition::SegmentMap synthetic_map(int n, int dim, unsigned seed, double x0, double t0) {
  recognition::SegmentMapConfig c;
  c.duplicate_distance_m = 0;  // every segment kept
  c.keep_points = true;
  c.descriptors.descriptor_storage = "float";
  recognition::SegmentMap map(dim, c);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> value(-1.f, 1.f);
  std::uniform_real_distribution<double> y(-20.0, 20.0), z(0.0, 3.0);
  for (int i = 0; i < n; ++i) {
    recognition::MapSegment s;
    s.id = std::uint64_t(100 + 3 * i);
    s.centroid = Eigen::Vector3d(x0 + 1.5 * i + 0.25, y(rng), z(rng));
    s.frame = std::uint64_t(i);
    s.time = t0 + 0.5 * i;
    s.semantic_class = std::int16_t(i % 4 - 1);
    s.source = 7;
    s.num_points = std::uint32_t(50 + i);
    for (int k = 0; k < 3 + i % 3; ++k)
      s.points.push_back(s.centroid.cast<float>() + Eigen::Vector3f(value(rng), value(rng), value(rng)));
    Eigen::VectorXf d(dim);
    for (int k = 0; k < dim; ++k) d[k] = value(rng);
    map.insert(s, d);
  }
  return map;
}

PoseList scan_poses(double x0, double x1) {
  PoseList poses;
  for (double x : {x0, x1}) {
    Pose p = Pose::Identity();
    p.linear() = Eigen::AngleAxisd(0.3 * x, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    p.translation() = Eigen::Vector3d(x, 2.0, 1.5);
    poses.push_back(p);
  }
  return poses;
}

description::DescriptorSignature eigen_signature() { return description::make_eigen_describer()->signature(); }

test::CommandResult segmap_map(const std::string& args) {
  return test::run_command(test::app_path("segmap-map") + " " + args);
}

// Rotation by yaw about z, then the shift, written out by hand.
Eigen::Vector3d placed(const Eigen::Vector3d& p, const Eigen::Vector4d& xyz_yaw) {
  const double a = xyz_yaw[3] * kPi / 180.0, c = std::cos(a), s = std::sin(a);
  return {c * p.x() - s * p.y() + xyz_yaw[0], s * p.x() + c * p.y() + xyz_yaw[1], p.z() + xyz_yaw[2]};
}

// The live slots of a map in slot order (the records' order of its file).
std::vector<std::uint32_t> live_slots(const recognition::SegmentMap& map) {
  std::vector<std::uint32_t> out;
  for (std::uint32_t s = 0; s < map.slots(); ++s)
    if (map.alive(s)) out.push_back(s);
  return out;
}

// What "the same segment" means across maps whose ids and sources differ: centroid, descriptor,
// time and class, sorted by time (unique in these tests).
struct Fields {
  double time;
  Eigen::Vector3d centroid;
  Eigen::VectorXf descriptor;
  int semantic_class;
};
std::vector<Fields> fields_of(const std::vector<const recognition::SegmentMap*>& maps) {
  std::vector<Fields> out;
  for (const recognition::SegmentMap* m : maps)
    for (std::uint32_t s : live_slots(*m))
      out.push_back({m->time(s), m->centroid(s), m->descriptor(s), m->entry(s).semantic_class});
  std::sort(out.begin(), out.end(), [](const Fields& a, const Fields& b) { return a.time < b.time; });
  return out;
}
void check_same_segments(const std::vector<Fields>& got, const std::vector<Fields>& want) {
  REQUIRE(got.size() == want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    INFO("segment at time " << want[i].time);
    CHECK(got[i].time == want[i].time);
    CHECK(got[i].centroid == want[i].centroid);
    CHECK(got[i].descriptor == want[i].descriptor);
    CHECK(got[i].semantic_class == want[i].semantic_class);
  }
}

struct Maps {
  test::TempDir tmp{"segmap-map-tool"};
  recognition::SegmentMap a = synthetic_map(40, 8, 11, 0.0, 10.0);
  recognition::SegmentMap b = synthetic_map(30, 8, 12, 500.0, 1000.0);
  PoseList poses_a = scan_poses(10.0, 40.0), poses_b = scan_poses(520.0, 530.0);
  fs::path file_a = tmp / "a.map", file_b = tmp / "b.map";
  Maps() {
    save_map_file(file_a, a, eigen_signature(), poses_a, true, "test a");
    save_map_file(file_b, b, eigen_signature(), poses_b, true, "test b");
  }
};

}  // namespace

TEST_CASE("segmap-map merge places each map by its transform: the by-hand oracle", "[map_tool][e2e]") {
  Maps m;
  const Eigen::Vector4d place_a(0, 0, 0, 0), place_b(2000, -30, 1.5, 90);
  const fs::path out = m.tmp / "merged.map";
  const auto r = segmap_map("merge --out " + out.string() + " " + m.file_a.string() + " " + m.file_b.string() +
                            "@2000,-30,1.5,90");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const MapFile merged = load_map_as_stored(out);
  CHECK(merged.producer == "segmap-map merge " + m.file_a.string() + "@0,0,0,0 " + m.file_b.string() + "@2000,-30,1.5,90");
  CHECK(storage_of(merged) == DescriptorStorage::kF32);
  CHECK(merged.with_points);
  CHECK(merged.descriptor.difference(eigen_signature()).empty());

  // The oracle: input after input, record after record, placed by hand.
  std::size_t next = 0;
  const std::vector<std::uint32_t> out_slots = live_slots(merged.map);
  REQUIRE(out_slots.size() == m.a.size() + m.b.size());
  const std::vector<std::pair<const recognition::SegmentMap*, Eigen::Vector4d>> inputs = {{&m.a, place_a},
                                                                                          {&m.b, place_b}};
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const recognition::SegmentMap& in = *inputs[i].first;
    for (std::uint32_t s : live_slots(in)) {
      INFO("input " << i << ", slot " << s);
      const std::uint32_t o = out_slots[next];
      const recognition::MapEntry e = merged.map.entry(o), want = in.entry(s);
      CHECK(e.id == next);
      CHECK(e.source == i);
      CHECK(e.frame == want.frame);
      CHECK(e.time == want.time);
      CHECK(e.semantic_class == want.semantic_class);
      CHECK(e.num_points == want.num_points);
      CHECK((e.centroid - placed(want.centroid, inputs[i].second)).norm() < 1e-3);  // float centroids
      CHECK(merged.map.descriptor(o) == in.descriptor(s));
      const auto& pts = merged.map.points(o);
      REQUIRE(pts.size() == in.points(s).size());
      for (std::size_t k = 0; k < pts.size(); ++k)
        CHECK((pts[k].cast<double>() - placed(in.points(s)[k].cast<double>(), inputs[i].second)).norm() < 1e-3);
      ++next;
    }
  }
  // Scan poses: a's, then b's, each T * pose.
  REQUIRE(merged.scan_poses.size() == 4);
  Pose T_b = Pose::Identity();
  T_b.linear() << 0, -1, 0, 1, 0, 0, 0, 0, 1;  // 90 degrees about z
  T_b.translation() = Eigen::Vector3d(2000, -30, 1.5);
  for (int k = 0; k < 2; ++k) {
    CHECK((merged.scan_poses[k].matrix() - m.poses_a[k].matrix()).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((merged.scan_poses[2 + k].matrix() - (T_b * m.poses_b[k]).matrix()).cwiseAbs().maxCoeff() < 1e-9);
  }

  SECTION("the library call gives the same map; int8 storage refits the quantiser on all descriptors") {
    const MapFile a = load_map_as_stored(m.file_a), b = load_map_as_stored(m.file_b);
    Placement pb;
    pb.translation = place_b.head<3>();
    pb.yaw_deg = place_b[3];
    MergeOptions opt;
    opt.storage = StorageOptions{DescriptorStorage::kInt8, 0};
    const MapFile lib = merge_map_files({{"a", &a, {}}, {"b", &b, pb}}, opt);
    REQUIRE(lib.map.size() == merged.map.size());
    REQUIRE(lib.int8_descriptors);
    const auto& q = lib.map.descriptors().quantiser();
    CHECK(lib.map.descriptors().values_clamped() == 0);
    for (std::uint32_t s : live_slots(lib.map)) {
      CHECK((lib.map.centroid(s) - merged.map.centroid(out_slots[s])).norm() < 1e-9);
      const Eigen::VectorXf err = (lib.map.descriptor(s) - merged.map.descriptor(out_slots[s])).cwiseAbs();
      CHECK((err.array() <= 0.5f * q.scale.array() + 1e-6f).all());
    }
  }
  SECTION("--drop-points drops them; an input repeated is merged twice") {
    const auto r2 = segmap_map("merge --drop-points --out " + (m.tmp / "twice.map").string() + " " +
                               m.file_a.string() + " " + m.file_a.string() + "@0,100,0,0");
    INFO(r2.output);
    REQUIRE(r2.exit_code == 0);
    const MapFile twice = load_map_as_stored(m.tmp / "twice.map");
    CHECK_FALSE(twice.with_points);
    CHECK(twice.map.size() == 2 * m.a.size());
    CHECK(twice.scan_poses.size() == 4);
  }
}

TEST_CASE("segmap-map subset by box or source, merged again, gives back the original segments", "[map_tool][e2e]") {
  Maps m;
  const std::string exe_merged = (m.tmp / "ab.map").string();
  REQUIRE(segmap_map("merge --out " + exe_merged + " " + m.file_a.string() + " " + m.file_b.string()).exit_code == 0);

  SECTION("by source: input i of the merge") {
    for (int i = 0; i < 2; ++i) {
      const fs::path part = m.tmp / ("source" + std::to_string(i) + ".map");
      const auto r = segmap_map("subset " + exe_merged + " --source " + std::to_string(i) + " --out " + part.string());
      INFO(r.output);
      REQUIRE(r.exit_code == 0);
      const MapFile p = load_map_as_stored(part);
      check_same_segments(fields_of({&p.map}), fields_of({i == 0 ? &m.a : &m.b}));
      CHECK(p.scan_poses.size() == 4);  // without a box: all of them
    }
    const auto both = segmap_map("subset " + exe_merged + " --source 0 --source 1 --out " + (m.tmp / "both.map").string());
    REQUIRE(both.exit_code == 0);
    CHECK(load_map_as_stored(m.tmp / "both.map").map.size() == m.a.size() + m.b.size());
  }
  SECTION("by box: two halves of a, merged") {
    const fs::path left = m.tmp / "left.map", right = m.tmp / "right.map", back = m.tmp / "back.map";
    REQUIRE(segmap_map("subset " + m.file_a.string() + " --box -1000,-1000,-1000,30.5,1000,1000 --out " + left.string())
                .exit_code == 0);
    REQUIRE(segmap_map("subset " + m.file_a.string() + " --box 30.6,-1000,-1000,1000,1000,1000 --out " + right.string())
                .exit_code == 0);
    const MapFile l = load_map_as_stored(left), r = load_map_as_stored(right);
    CHECK(l.map.size() == 21);  // x = 1.5 i + 0.25 <= 30.5: i = 0 .. 20
    REQUIRE(l.scan_poses.size() == 1);
    CHECK(l.scan_poses[0].translation().x() == 10.0);
    REQUIRE(r.scan_poses.size() == 1);
    CHECK(r.scan_poses[0].translation().x() == 40.0);
    for (std::uint32_t s : live_slots(l.map)) CHECK(l.map.id(s) == m.a.id(s));  // ids kept
    const auto rm = segmap_map("merge --out " + back.string() + " " + left.string() + " " + right.string());
    INFO(rm.output);
    REQUIRE(rm.exit_code == 0);
    const MapFile merged = load_map_as_stored(back);
    check_same_segments(fields_of({&merged.map}), fields_of({&m.a}));
  }
  SECTION("by time, together with a box") {
    const fs::path part = m.tmp / "t.map";
    REQUIRE(segmap_map("subset " + m.file_a.string() + " --time 12,14.5 --box -1,-100,-100,100,100,100 --out " +
                       part.string())
                .exit_code == 0);
    const MapFile p = load_map_as_stored(part);
    CHECK(p.map.size() == 6);  // t = 10 + 0.5 i in [12, 14.5]: i = 4 .. 9
  }
  SECTION("an int8 map's subset keeps its codes and quantiser") {
    const fs::path a8 = m.tmp / "a8.map", part = m.tmp / "a8-part.map";
    REQUIRE(segmap_map("convert " + m.file_a.string() + " --storage int8 --out " + a8.string()).exit_code == 0);
    REQUIRE(segmap_map("subset " + a8.string() + " --source 7 --time 0,20 --out " + part.string()).exit_code == 0);
    const MapFile full = load_map_as_stored(a8), p = load_map_as_stored(part);
    REQUIRE(p.int8_descriptors);
    CHECK(p.map.descriptors().quantiser().scale == full.map.descriptors().quantiser().scale);
    CHECK(p.map.size() == 21);  // t <= 20: i = 0 .. 20
    for (std::uint32_t s : live_slots(p.map)) CHECK(p.map.descriptor(s) == full.map.descriptor(s));
  }
}

TEST_CASE("segmap-map convert f32 -> int8 -> f32 stays within the quantiser's step", "[map_tool][e2e]") {
  Maps m;
  const fs::path a8 = m.tmp / "a8.map", a32 = m.tmp / "a32.map";
  const auto r = segmap_map("convert " + m.file_a.string() + " --out " + a8.string() + " --storage int8");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  REQUIRE(segmap_map("convert " + a8.string() + " --out " + a32.string() + " --storage f32").exit_code == 0);
  const MapFile q = load_map_as_stored(a8), back = load_map_as_stored(a32);
  REQUIRE(storage_of(q) == DescriptorStorage::kInt8);
  REQUIRE(storage_of(back) == DescriptorStorage::kF32);
  CHECK(q.with_points);
  CHECK(q.scan_poses.size() == 2);
  const recognition::DescriptorQuantiser& quantiser = q.map.descriptors().quantiser();
  // Fitted to these very descriptors: none clamped, each value within half a step.
  CHECK(q.map.descriptors().values_clamped() == 0);
  REQUIRE(back.map.size() == m.a.size());
  for (std::uint32_t s : live_slots(m.a)) {
    INFO("slot " << s);
    CHECK(back.map.id(s) == m.a.id(s));
    CHECK(back.map.centroid(s) == m.a.centroid(s));
    CHECK(back.map.points(s) == m.a.points(s));
    const Eigen::VectorXf err = (back.map.descriptor(s) - m.a.descriptor(s)).cwiseAbs();
    CHECK((err.array() <= 0.5f * quantiser.scale.array() + 1e-6f).all());
  }
}

TEST_CASE("segmap-map refuses other descriptors, bad inputs and outputs, empty subsets", "[map_tool][e2e]") {
  Maps m;
  const std::string out = (m.tmp / "out.map").string();

  SECTION("another descriptor kind and size: both files named") {
    description::DescriptorSignature other;
    other.kind = "test";
    other.dim = 16;
    const fs::path c = m.tmp / "other-kind.map";
    save_map_file(c, synthetic_map(5, 16, 3, 0, 0), other);
    const auto r = segmap_map("merge --out " + out + " " + m.file_a.string() + " " + c.string());
    CHECK(r.exit_code != 0);
    CHECK(r.output.find(c.string() + ": cannot be merged with " + m.file_a.string()) != std::string::npos);
    CHECK(r.output.find("they differ in descriptor kind (eigen vs test)") != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
  SECTION("another model fingerprint") {
    description::DescriptorSignature cnn;
    cnn.kind = "cnn";
    cnn.dim = 8;
    cnn.parameters = "architecture=segmap";
    cnn.model_hash = 0x1234;
    const fs::path c1 = m.tmp / "cnn1.map", c2 = m.tmp / "cnn2.map";
    save_map_file(c1, synthetic_map(5, 8, 3, 0, 0), cnn);
    cnn.model_hash = 0x5678;
    save_map_file(c2, synthetic_map(5, 8, 4, 0, 0), cnn);
    const auto r = segmap_map("merge --out " + out + " " + c1.string() + " " + c2.string());
    CHECK(r.exit_code != 0);
    CHECK(r.output.find(c2.string() + ": cannot be merged with " + c1.string()) != std::string::npos);
    CHECK(r.output.find("model weights") != std::string::npos);
    CHECK(r.output.find("model 0000000000001234") != std::string::npos);
  }
  SECTION("a truncated input: load_map_file's message, naming the file") {
    const std::string bytes = io::read_file(m.file_a);
    const fs::path cut = m.tmp / "cut.map";
    io::write_file_atomic(cut, bytes.substr(0, bytes.size() / 2));
    for (const std::string& cmd : {"info " + cut.string(), "merge --out " + out + " " + m.file_a.string() + " " + cut.string(),
                                   "export " + cut.string() + " --csv " + (m.tmp / "cut.csv").string()}) {
      const auto r = segmap_map(cmd);
      INFO(cmd << "\n" << r.output);
      CHECK(r.exit_code != 0);
      CHECK(r.output.find(cut.string() + ": truncated map file") != std::string::npos);
    }
  }
  SECTION("not a map file; a placement that is not four numbers") {
    test::write_text(m.tmp / "junk.map", "hello");
    const auto r = segmap_map("info " + (m.tmp / "junk.map").string());
    CHECK(r.exit_code != 0);
    CHECK(r.output.find("junk.map: not a segmap map file") != std::string::npos);
    const auto p = segmap_map("merge --out " + out + " " + m.file_a.string() + "@1,2,x,4");
    CHECK(p.exit_code != 0);
    CHECK(p.output.find("'x' is not a number") != std::string::npos);
  }
  SECTION("an output onto an existing folder") {
    fs::create_directories(m.tmp / "folder.map");
    for (const std::string& cmd : {"convert " + m.file_a.string() + " --storage int8 --out " + (m.tmp / "folder.map").string(),
                                   "merge --out " + (m.tmp / "folder.map").string() + " " + m.file_a.string()}) {
      const auto r = segmap_map(cmd);
      INFO(cmd << "\n" << r.output);
      CHECK(r.exit_code != 0);
      CHECK(r.output.find((m.tmp / "folder.map").string() + ": the output path is an existing folder") != std::string::npos);
    }
  }
  SECTION("an empty subset names the file and the filters") {
    const auto r = segmap_map("subset " + m.file_a.string() + " --box 1e6,1e6,1e6,2e6,2e6,2e6 --source 3 --out " + out);
    CHECK(r.exit_code != 0);
    CHECK(r.output.find(m.file_a.string() + ": no segment passes box [1000000,1000000,1000000]..[2000000,2000000,"
                                            "2000000], source 3 (of 40 segments)") != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
  SECTION("export --points of a map without points") {
    const fs::path bare = m.tmp / "bare.map";
    save_map_file(bare, m.a, eigen_signature());
    const auto r = segmap_map("export " + bare.string() + " --points --ply " + (m.tmp / "p.ply").string());
    CHECK(r.exit_code != 0);
    CHECK(r.output.find(bare.string() + ": stores no segment points") != std::string::npos);
  }
}

TEST_CASE("segmap-map info prints counts, extents and sizes as YAML", "[map_tool][e2e]") {
  Maps m;
  const auto r = segmap_map("info " + m.file_a.string() + " " + m.file_b.string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const YAML::Node doc = YAML::Load(r.output);
  REQUIRE(doc.IsSequence());
  REQUIRE(doc.size() == 2);
  const YAML::Node a = doc[0];
  CHECK(a["file"].as<std::string>() == m.file_a.string());
  CHECK(a["file_bytes"].as<std::uintmax_t>() == fs::file_size(m.file_a));
  CHECK(a["version"].as<int>() == int(kMapFileVersion));
  CHECK(a["producer"].as<std::string>() == "test a");
  CHECK(a["segments"].as<std::size_t>() == 40);
  CHECK(a["scan_poses"].as<std::size_t>() == 2);
  CHECK(a["descriptor"]["kind"].as<std::string>() == "eigen");
  CHECK(a["descriptor"]["size"].as<int>() == 8);
  CHECK(a["descriptor"]["model"].as<std::string>() == "0000000000000000");
  CHECK(a["descriptor"]["storage"].as<std::string>() == "f32");
  CHECK(a["points_stored"].as<bool>());
  std::size_t points = 0;
  Eigen::AlignedBox3d box;
  for (std::uint32_t s : live_slots(m.a)) {
    points += m.a.points(s).size();
    box.extend(m.a.centroid(s));
  }
  CHECK(a["stored_points"].as<std::size_t>() == points);
  for (int k = 0; k < 3; ++k) {
    CHECK(a["centroid_box"]["min"][k].as<float>() == float(box.min()[k]));
    CHECK(a["centroid_box"]["max"][k].as<float>() == float(box.max()[k]));
  }
  CHECK(a["time_range"][0].as<double>() == 10.0);
  CHECK(a["time_range"][1].as<double>() == 29.5);
  CHECK(a["sources"]["7"].as<std::size_t>() == 40);
  CHECK(a["semantic_classes"]["unknown"].as<std::size_t>() == 10);
  CHECK(a["semantic_classes"]["building"].as<std::size_t>() == 10);
  CHECK(a["bytes_per_segment_file"].as<double>() == Approx(double(fs::file_size(m.file_a)) / 40));
  CHECK(a["memory_bytes_per_segment"].as<double>() > 8 * 4);
  CHECK(doc[1]["segments"].as<std::size_t>() == 30);
}

TEST_CASE("segmap-map export: CSV rows and values, PLY vertex counts", "[map_tool][e2e]") {
  Maps m;
  const fs::path csv = m.tmp / "a.csv", ply = m.tmp / "a.ply", points = m.tmp / "points.ply";
  REQUIRE(segmap_map("export " + m.file_a.string() + " --csv " + csv.string()).exit_code == 0);
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  CHECK(line == "id,x,y,z,frame,time,class,source,num_points,d0,d1,d2,d3,d4,d5,d6,d7");
  std::vector<std::uint32_t> slots = live_slots(m.a);
  std::size_t rows = 0;
  for (; std::getline(in, line); ++rows) {
    REQUIRE(rows < slots.size());
    const std::uint32_t s = slots[rows];
    std::vector<std::string> v;
    std::istringstream l(line);
    for (std::string c; std::getline(l, c, ',');) v.push_back(c);
    REQUIRE(v.size() == 9 + 8);
    const recognition::MapEntry e = m.a.entry(s);
    CHECK(std::stoull(v[0]) == e.id);
    for (int k = 0; k < 3; ++k) CHECK(std::stof(v[1 + std::size_t(k)]) == float(e.centroid[k]));
    CHECK(std::stoull(v[4]) == e.frame);
    CHECK(std::stod(v[5]) == e.time);
    CHECK(std::stoi(v[6]) == e.semantic_class);
    CHECK(std::stoi(v[7]) == e.source);
    CHECK(std::stoul(v[8]) == e.num_points);
    for (int k = 0; k < 8; ++k) CHECK(std::stof(v[9 + std::size_t(k)]) == m.a.descriptor(s)[k]);
  }
  CHECK(rows == 40);

  // PLY: "element vertex N" and N fixed-size binary records after the header.
  const auto vertices = [](const fs::path& p, std::size_t record_bytes) {
    const std::string bytes = io::read_file(p);
    const std::size_t at = bytes.find("element vertex "), end = bytes.find("end_header\n");
    REQUIRE(at != std::string::npos);
    REQUIRE(end != std::string::npos);
    const std::size_t n = std::stoul(bytes.substr(at + 15));
    CHECK(bytes.size() == end + 11 + n * record_bytes);
    return n;
  };
  REQUIRE(segmap_map("export " + m.file_a.string() + " --ply " + ply.string()).exit_code == 0);
  CHECK(vertices(ply, 23) == 40);  // x y z float, rgb, class short, source ushort, segment uint
  CHECK(io::read_file(ply).find("property short class\nproperty ushort source\n") != std::string::npos);
  REQUIRE(segmap_map("export " + m.file_a.string() + " --points --ply " + points.string()).exit_code == 0);
  std::size_t stored = 0;
  for (std::uint32_t s : slots) stored += m.a.points(s).size();
  CHECK(vertices(points, 19) == stored);  // io::write_segments: x y z, rgb, segment
}

TEST_CASE("segmap-map convert to faiss-ivf and back keeps the segments", "[map_tool][faiss][e2e]") {
  if (!recognition::have_faiss()) {
    WARN("SKIPPED: this build of libsegmap has no FAISS");
    return;
  }
  test::TempDir tmp("segmap-map-tool-faiss");
  const recognition::SegmentMap big = synthetic_map(400, 8, 21, 0.0, 0.0);
  const fs::path in = tmp / "big.map", ivf = tmp / "ivf.map", back = tmp / "back.map";
  save_map_file(in, big, eigen_signature(), scan_poses(1, 2), false);
  const auto r = segmap_map("convert " + in.string() + " --storage faiss-ivf --nlist 4 --out " + ivf.string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const MapFile f = load_map_as_stored(ivf);
  CHECK(storage_of(f) == DescriptorStorage::kFaissIvf);
  CHECK(f.map.index().approximate());
  const auto info = YAML::Load(segmap_map("info " + ivf.string()).output);
  CHECK(info[0]["descriptor"]["storage"].as<std::string>() == "faiss-ivf");
  REQUIRE(segmap_map("convert " + ivf.string() + " --storage f32 --out " + back.string()).exit_code == 0);
  const MapFile b = load_map_as_stored(back);
  REQUIRE(b.map.size() == big.size());
  CHECK(b.scan_poses.size() == 2);
  for (std::uint32_t s : live_slots(big)) {
    CHECK(b.map.id(s) == big.id(s));
    CHECK(b.map.centroid(s) == big.centroid(s));
    // SQ8: 256 levels over each dimension's range of [-1, 1].
    CHECK((b.map.descriptor(s) - big.descriptor(s)).cwiseAbs().maxCoeff() < 0.02f);
  }
  // A subset of a FAISS map keeps its FAISS codes.
  REQUIRE(segmap_map("subset " + ivf.string() + " --time 0,50 --out " + (tmp / "part.map").string()).exit_code == 0);
  const MapFile part = load_map_as_stored(tmp / "part.map");
  CHECK(part.faiss_index);
  CHECK(part.map.size() == 101);
  for (std::uint32_t s : live_slots(part.map)) CHECK(part.map.descriptor(s) == f.map.descriptor(s));
}
