#include "fuzz_targets.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>

#include "segmap/app/yaml_config.hpp"
#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/point_cloud2.hpp"
#include "segmap/io/trajectory_file.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/segmap_system.hpp"

namespace segmap::fuzz {
namespace fs = std::filesystem;

namespace {

std::string g_input;  // what failure reports call the current input

[[noreturn]] void fail(const char* target, const std::string& what) {
  std::fprintf(stderr, "segmap-fuzz: target '%s'%s%s: %s\n", target, g_input.empty() ? "" : ", input ",
               g_input.c_str(), what.c_str());
  std::fflush(stderr);
  std::abort();
}

// A scratch folder of this process, removed at exit.
const fs::path& scratch() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("segmap-fuzz-" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    std::atexit([] { std::error_code ec; fs::remove_all(scratch(), ec); });
    return d;
  }();
  return dir;
}

void write_bytes(const fs::path& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) {
    std::fprintf(stderr, "segmap-fuzz: cannot write %s\n", path.c_str());
    std::exit(2);  // the machine's problem, not a finding
  }
}

// Runs `read`; a segmap::Error must name `names` (the file the input was written to), anything
// else thrown is a finding.
template <class F>
void expect_clean(const char* target, const std::string& names, F&& read) {
  try {
    read();
  } catch (const Error& e) {
    const std::string msg = e.what();
    if (msg.find(names) == std::string::npos) fail(target, "the error does not name the file '" + names + "': " + msg);
    if (msg.find('\n') != std::string::npos && msg.find('\n') + 1 < msg.size())
      fail(target, "the error is not one line: " + msg);
  } catch (const std::exception& e) {
    fail(target, std::string("an exception that is not a segmap error: ") + e.what());
  } catch (...) {
    fail(target, "an exception of unknown type");
  }
}

void require(const char* target, bool ok, const std::string& what) {
  if (!ok) fail(target, what);
}

bool rigid(const Pose& p) { return rigid_transform_problem(p.matrix().topRows<3>()).empty(); }

Pose pose_at(double yaw, double x, double y, double z) {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(x, y, z);
  return p;
}

// 64 returns on a ring 10 m around the sensor, three heights.
PointCloud ring_scan(std::size_t n = 64) {
  PointCloud pts(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 2 * M_PI * double(i) / double(n);
    pts[i] = {float(10 * std::cos(a)), float(10 * std::sin(a)), float(i % 3) - 1.f, 0.25f * float(i % 4)};
  }
  return pts;
}

// A one-frame sequence under scratch()/name with calibration, times and poses; its scan (and its
// label file) are what the targets overwrite.
const fs::path& sequence_root(const std::string& name) {
  static std::map<std::string, fs::path> made;  // node-based: the references stay valid
  if (auto it = made.find(name); it != made.end()) return it->second;
  const fs::path root = scratch() / name;
  io::KittiWriter w(root, "00");
  w.write_calibration({});
  w.write_times({0.0});
  w.write_poses({Pose::Identity()});
  w.write_scan(0, ring_scan());
  return made.emplace(name, root).first->second;
}

void target_scan(const std::uint8_t* data, std::size_t size) {
  const fs::path& root = sequence_root("scan");
  const fs::path bin = root / "sequences/00/velodyne/000000.bin";
  write_bytes(bin, data, size);
  expect_clean("scan", "000000.bin", [&] {
    const auto seq = io::KittiSequence::open(root, "00");
    const io::Scan s = seq.read_scan(0, false);
    require("scan", s.records_in_file == size / 16, "records_in_file is not the file's size / 16");
    require("scan", s.points.size() + s.dropped_nonfinite + s.dropped_far == s.records_in_file,
            "points + dropped != records");
    for (const PointXYZI& p : s.points) {
      require("scan", std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.intensity),
              "a non-finite point passed");
      require("scan", std::abs(p.x) <= 1e4f && std::abs(p.y) <= 1e4f && std::abs(p.z) <= 1e4f,
              "a return beyond 10 km passed");
    }
  });
}

void target_labels(const std::uint8_t* data, std::size_t size) {
  const fs::path& root = sequence_root("labels");
  fs::create_directories(root / "sequences/00/labels");
  write_bytes(root / "sequences/00/labels/000000.label", data, size);
  expect_clean("labels", "000000.label", [&] {
    const auto seq = io::KittiSequence::open(root, "00");
    const io::Scan s = seq.read_scan(0, true);
    require("labels", s.labels.size() == s.points.size(), "labels and points differ in number");
  });
}

void target_poses(const std::uint8_t* data, std::size_t size) {
  const fs::path file = scratch() / "poses.txt";
  write_bytes(file, data, size);
  expect_clean("poses", file.string(), [&] {
    for (const Pose& p : io::read_poses(file)) require("poses", rigid(p), "a pose that is not a rigid transform passed");
  });
}

void target_calib(const std::uint8_t* data, std::size_t size) {
  const fs::path file = scratch() / "calib.txt";
  write_bytes(file, data, size);
  expect_clean("calib", file.string(), [&] {
    const io::Calibration c = io::read_calibration(file);
    require("calib", rigid(c.Tr), "a Tr that is not a rigid transform passed");
    if (c.P)
      for (const auto& P : *c.P) require("calib", P.allFinite(), "a non-finite projection matrix passed");
  });
}

void target_times(const std::uint8_t* data, std::size_t size) {
  const fs::path file = scratch() / "times.txt";
  write_bytes(file, data, size);
  expect_clean("times", file.string(), [&] {
    for (double t : io::read_times(file)) require("times", std::isfinite(t), "a non-finite time passed");
  });
}

void target_trajectory(const std::uint8_t* data, std::size_t size) {
  const fs::path file = scratch() / "trajectory.txt";
  write_bytes(file, data, size);
  expect_clean("trajectory", file.string(), [&] {
    const io::TrajectoryFile t = io::read_trajectory(file);
    require("trajectory", !t.poses.empty(), "a trajectory without poses passed");
    for (const Pose& p : t.poses) require("trajectory", rigid(p), "a pose that is not a rigid transform passed");
    for (std::size_t i = 0; i < t.times.size(); ++i)
      require("trajectory", std::isfinite(t.times[i]) && (i == 0 || t.times[i] > t.times[i - 1]),
              "TUM times that are not finite and increasing passed");
    require("trajectory", t.times.empty() || t.times.size() == t.poses.size(), "a time count other than the poses'");
  });
}

// A PointCloud2 layout and its bytes: the first 4 bytes give the field count (at most 8), then
// 12 bytes a field (offset, datatype, count, a one-letter name from "xyzitTr"), then height, width,
// point_step, row_step (uint16 each) and a stamp byte; the rest is the data.
void target_cloud2(const std::uint8_t* data, std::size_t size) {
  const std::string where = "cloud2-input";
  std::size_t at = 0;
  auto take = [&](std::size_t n) -> std::uint32_t {
    std::uint32_t v = 0;
    for (std::size_t k = 0; k < n && at < size; ++k, ++at) v |= std::uint32_t(data[at]) << (8 * k);
    return v;
  };
  io::PointCloud2View view;
  const std::uint32_t fields = take(4) % 9;
  static const char* names[] = {"x", "y", "z", "intensity", "time", "t", "ring"};
  for (std::uint32_t f = 0; f < fields; ++f) {
    io::PointField2 pf;
    pf.offset = take(4) % 64;
    pf.datatype = std::uint8_t(take(2) % 10);
    pf.count = take(2) % 3;
    pf.name = names[take(4) % 7];
    view.fields.push_back(pf);
  }
  view.height = take(2) % 8;
  view.width = take(2);
  view.point_step = take(2) % 80;
  view.row_step = take(2);
  io::PointCloud2Options options;
  if (take(1) % 2) options.stamp_s = 1.7e9;
  view.data = data + std::min(at, size);
  view.data_size = size - std::min(at, size);
  try {
    const io::RawScan s = io::decode_point_cloud2(view, where, options);
    require("cloud2", s.points.size() == std::size_t(view.height) * view.width, "a point count other than height x width");
    require("cloud2", s.point_times.empty() || s.point_times.size() == s.points.size(), "point times not one a point");
  } catch (const Error& e) {
    const std::string m = e.what();
    if (m.rfind(where + ": ", 0) != 0 || m.find('\n') != std::string::npos)
      fail("cloud2", "an error that does not start with the cloud's name on one line: " + m);
  } catch (const std::exception& e) {
    fail("cloud2", std::string("an exception that is not a segmap::Error: ") + e.what());
  }
}

// The YAML loader with the largest config struct (SegMapSystemConfig: nested sections, choices,
// numbers, flags). What loads must write back to YAML that loads to the same config.
void target_yaml(const std::uint8_t* data, std::size_t size) {
  using Config = localization::SegMapSystemConfig;
  const fs::path file = scratch() / "config.yaml";
  write_bytes(file, data, size);
  expect_clean("yaml", file.string(), [&] {
    const Config cfg = app::load_labelled_config<Config>(file.string(), {});
    const std::string text = app::to_yaml(cfg);
    const fs::path again = scratch() / "config-again.yaml";
    write_bytes(again, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
    Config back;
    try {
      back = app::load_labelled_config<Config>(again.string(), {});
    } catch (const Error& e) {
      fail("yaml", std::string("the config it loaded does not load back from its own YAML: ") + e.what());
    }
    require("yaml", app::to_yaml(back) == text, "the config it loaded changes in a round trip through YAML");
  });
}

void target_dataset(const std::uint8_t* data, std::size_t size) {
  const fs::path file = scratch() / "dataset.h5";
  write_bytes(file, data, size);
  expect_clean("dataset", file.string(), [&] {
    const dataset::SegmentDataset d = dataset::read_hdf5(file);
    const std::size_t n = d.observations.size();
    for (const auto& o : d.observations) {
      require("dataset", o.sequence < d.sequences.size(), "an observation of a sequence that is not there");
      require("dataset", o.class_id >= -1 && o.class_id < d.num_classes, "a class id out of range");
      require("dataset", o.centroid.allFinite() && rigid(o.robot_pose) && rigid(o.T_world_local),
              "a non-finite centroid or a pose that is not rigid");
      for (const auto& p : o.points) require("dataset", p.allFinite(), "a non-finite point passed");
    }
    for (const auto& c : d.correspondences) {
      require("dataset", c.a < n && c.b < n, "a correspondence of an observation that is not there");
      require("dataset", std::isfinite(c.jaccard) && std::isfinite(c.centroid_distance),
              "a non-finite correspondence");
    }
    for (const auto& m : d.merges) require("dataset", m.sequence < d.sequences.size(), "a merge of a missing sequence");
  });
}

void target_map(const std::uint8_t* data, std::size_t size) {
  const fs::path file = scratch() / "segments.map";
  write_bytes(file, data, size);
  expect_clean("map", file.string(), [&] {
    recognition::SegmentMapConfig config;
    config.keep_points = true;
    const localization::MapFile m = localization::load_map_file(file, config);
    require("map", m.map.descriptor_dim() == m.descriptor.dim, "the map's descriptor size is not the header's");
    for (std::uint32_t i = 0; i < m.map.slots(); ++i) {
      if (!m.map.alive(i)) continue;
      require("map", m.map.descriptor(i).allFinite() && m.map.entry(i).centroid.allFinite(),
              "a non-finite descriptor or centroid passed");
    }
    for (const Pose& p : m.scan_poses) require("map", rigid(p), "a scan pose that is not rigid passed");
  });
}

}  // namespace

const std::vector<Target>& targets() {
  static const std::vector<Target> all = {
      {"scan", "KittiSequence::read_scan, a velodyne .bin", target_scan},
      {"labels", "KittiSequence::read_scan with labels, a SemanticKITTI .label", target_labels},
      {"poses", "io::read_poses, poses/XX.txt", target_poses},
      {"calib", "io::read_calibration, calib.txt", target_calib},
      {"times", "io::read_times, times.txt", target_times},
      {"yaml", "app::load_labelled_config<SegMapSystemConfig>, a YAML config", target_yaml},
      {"dataset", "dataset::read_hdf5, a segment dataset", target_dataset},
      {"map", "localization::load_map_file, a segment map file", target_map},
      {"trajectory", "io::read_trajectory, a KITTI or TUM trajectory", target_trajectory},
      {"cloud2", "io::decode_point_cloud2, a PointCloud2 layout and data", target_cloud2},
  };
  return all;
}

const Target* find_target(const std::string& name) {
  for (const Target& t : targets())
    if (name == t.name) return &t;
  return nullptr;
}

void set_input_name(const std::string& name) { g_input = name; }

std::size_t write_seeds(const fs::path& dir) {
  std::size_t files = 0;
  auto put = [&](const char* target, const std::string& name, const std::string& bytes) {
    fs::create_directories(dir / target);
    io::write_file_atomic(dir / target / name, bytes);
    ++files;
  };
  auto bytes_of = [](const void* p, std::size_t n) { return std::string(static_cast<const char*>(p), n); };

  // KITTI files, through segmap's own writer.
  const fs::path kitti = scratch() / "seed-kitti";
  io::KittiWriter w(kitti, "00");
  io::Calibration calib;
  calib.Tr = pose_at(0.1, 0.3, -0.1, 0.8);
  w.write_calibration(calib);
  put("calib", "tr-only.txt", io::read_file(kitti / "sequences/00/calib.txt"));
  calib.P.emplace();
  for (int i = 0; i < 4; ++i) (*calib.P)[i] = Eigen::Matrix<double, 3, 4>::Identity() * (700.0 + i);
  w.write_calibration(calib);
  put("calib", "with-p.txt", io::read_file(kitti / "sequences/00/calib.txt"));
  w.write_times({0.0, 0.1, 0.2, 0.30000001, 1e5});
  put("times", "five.txt", io::read_file(kitti / "sequences/00/times.txt"));
  w.write_poses({Pose::Identity(), pose_at(0.5, 1, 2, 0.1), pose_at(-2.0, -40, 3.5, 1e-3), pose_at(3.1, 1e4, -1e4, 2)});
  put("poses", "four.txt", io::read_file(kitti / "poses/00.txt"));

  put("trajectory", "kitti.txt", io::read_file(kitti / "poses/00.txt"));
  put("trajectory", "tum.txt",
      "# timestamp tx ty tz qx qy qz qw\n1.5 0 0 0 0 0 0 1\n1.6 1 2 3 0 0 0.7071067811865476 0.7071067811865476\n");
  {
    // x y z intensity float32 and a uint32 time over 3 points, in target_cloud2's encoding.
    std::string c;
    auto u = [&](std::uint32_t v, int n) { for (int k = 0; k < n; ++k) c.push_back(char((v >> (8 * k)) & 0xff)); };
    u(5, 4);
    const std::uint32_t name_index[] = {0, 1, 2, 3, 5};
    for (std::uint32_t f = 0; f < 5; ++f) {
      u(4 * f, 4);
      u(f == 4 ? 6 : 7, 2);
      u(1, 2);
      u(name_index[f], 4);
    }
    u(1, 2);
    u(3, 2);
    u(20, 2);
    u(60, 2);
    u(0, 1);
    for (int p = 0; p < 3; ++p) {
      const float v[4] = {1.5f * p, -2.0f, 0.25f, 7.0f};
      c.append(reinterpret_cast<const char*>(v), 16);
      u(1000u * p, 4);
    }
    put("cloud2", "xyzit.bin", c);
  }

  PointCloud scan = ring_scan();
  put("scan", "ring.bin", bytes_of(scan.data(), scan.size() * sizeof(PointXYZI)));
  put("scan", "empty.bin", "");
  scan[3].x = std::nanf("");
  scan[40].intensity = INFINITY;
  put("scan", "nonfinite.bin", bytes_of(scan.data(), 16 * sizeof(PointXYZI)));
  std::vector<std::uint32_t> labels(64);
  for (std::size_t i = 0; i < labels.size(); ++i) labels[i] = PointLabel{std::uint16_t(i % 3 ? 10 : 40), std::uint16_t(i / 8)}.encode();
  put("labels", "ring.label", bytes_of(labels.data(), labels.size() * 4));
  put("labels", "short.label", bytes_of(labels.data(), 60 * 4));

  // YAML: the defaults as segmap writes them, and a small file as a person writes it.
  put("yaml", "defaults.yaml", app::to_yaml(localization::SegMapSystemConfig{}));
  put("yaml", "small.yaml",
      "mode: online\nmap_scans: 10\nsegmentation:\n  min_range_m: 2.5\nmap: {duplicate_distance_m: 0.5, keep_points: "
      "true}\n# a comment\n");

  // A dataset of two sequences, four observations, a correspondence and a merge.
  dataset::SegmentDataset d;
  d.sequences = {{"00", "sim/a"}, {"01", "sim/b"}};
  for (std::uint32_t i = 0; i < 4; ++i) {
    dataset::SegmentObservation o;
    o.sequence = i / 2;
    o.track = i % 2;
    o.scan = 3 * i;
    o.time = 0.1 * o.scan;
    o.robot_pose = pose_at(0.2 * i, i, 2 * i, 0);
    o.T_world_local = pose_at(0.1 * i, 5 + i, 1, 0);
    for (int k = 0; k < 5 + int(i); ++k) o.points.emplace_back(0.1f * k, 0.2f * i, 0.05f * k * k);
    o.centroid = o.T_world_local * Eigen::Vector3d(0.2, 0.2 * i, 0.3);
    o.semantic = 10;
    o.segment_class = SegmentClass::kVehicle;
    o.class_id = int(i % 2);
    o.split = i == 3 ? dataset::Split::kValidation : dataset::Split::kTrain;
    d.observations.push_back(o);
  }
  d.correspondences.push_back({1, 3, 0.6, 0.4, dataset::Split::kTrain});
  d.merges.push_back({0, 3, 1, 0});
  d.num_classes = 2;
  d.config_yaml = "seed: true\n";
  const fs::path h5 = scratch() / "seed.h5";
  dataset::write_hdf5(h5, d);
  put("dataset", "four.h5", io::read_file(h5));

  // Map files of three segments, with and without their points, and with int8 descriptors; with
  // FAISS (the main build's replay) also one of 60 segments whose descriptors are a FAISS IVF-SQ8
  // index (version 3's index part).
  for (int variant = 0; variant < 4; ++variant) {
    const bool with_points = variant == 1, int8 = variant == 2, faiss = variant == 3;
    if (faiss && !recognition::have_faiss()) continue;
    recognition::SegmentMapConfig mc;
    mc.keep_points = with_points;
    mc.descriptors.descriptor_storage = int8 ? "int8" : "float";
    mc.descriptors.int8_fit_size = 1;
    if (faiss) {
      mc.duplicate_distance_m = 0;
      mc.index.type = "faiss-ivf";
      mc.index.exact_below = 60;  // trained on all 60 (SQ8's ranges cover them: no clamped value)
      mc.index.nlist = 1;
    }
    recognition::SegmentMap map(8, mc);
    for (std::uint64_t i = 0; i < (faiss ? 60u : 3u); ++i) {
      recognition::MapSegment e;
      e.id = 7 + i;
      e.centroid = Eigen::Vector3d(10.0 * double(i), -3.0, 0.5);
      e.frame = 2 * i;
      e.time = 0.2 * double(i);
      e.semantic_class = std::int16_t(i % 3) - 1;
      e.num_points = 4;
      if (with_points)
        for (int k = 0; k < 4; ++k) e.points.emplace_back(float(k), 0.5f, float(i));
      Eigen::VectorXf desc = Eigen::VectorXf::LinSpaced(8, float(i), float(i) + 1.f);
      map.insert(std::move(e), desc);
    }
    if (faiss && !map.index().approximate()) throw Error("fuzz seeds: the FAISS seed map is not approximate");
    description::DescriptorSignature sig;
    sig.kind = "eigen";
    sig.dim = 8;
    sig.parameters = "seed";
    const fs::path f = scratch() / "seed.map";
    localization::save_map_file(f, map, sig, {Pose::Identity(), pose_at(0.3, 1, 1, 0)}, with_points, "seed corpus");
    put("map", faiss ? "sixty-faiss.map" : int8 ? "three-int8.map" : with_points ? "with-points.map" : "three.map",
        io::read_file(f));
  }
  return files;
}

}  // namespace segmap::fuzz
