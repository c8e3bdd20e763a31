// segmap-localize end to end on a synthetic KITTI folder: both modes, the Scan Context
// baseline, and the output files.
#include <fstream>
#include <regex>
#include <sstream>

#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "segmap/io/kitti.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "synthetic_drive.hpp"
#include "test_support.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {
std::string read(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
// `key: N` inside the summary line that starts with `method: {`; -1 when absent.
long summary_count(const std::string& summary, const std::string& method, const std::string& key) {
  std::istringstream in(summary);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(method + ": {", 0) == 0) {
      std::smatch m;
      if (std::regex_search(line, m, std::regex("[{ ]" + key + ": ([0-9]+)"))) return std::stol(m[1]);
    }
  return -1;
}
// Column `col` of the pr_curve.csv row of `method` at `threshold`; empty when absent.
std::string pr_value(const std::string& csv, const std::string& method, const std::string& threshold,
                     const std::string& col) {
  std::istringstream in(csv);
  std::string header;
  std::getline(in, header);
  std::vector<std::string> names;
  {
    std::istringstream h(header);
    for (std::string c; std::getline(h, c, ',');) names.push_back(c);
  }
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> v;
    std::istringstream l(line);
    for (std::string c; std::getline(l, c, ',');) v.push_back(c);
    if (v.size() >= 2 && v[0] == method && v[1] == threshold)
      for (std::size_t i = 0; i < names.size() && i < v.size(); ++i)
        if (names[i] == col) return v[i];
  }
  return "";
}
}  // namespace

TEST_CASE("segmap-localize writes localizations, poses, timings in both modes", "[localization][app][e2e]") {
  // Written once for all sections (Catch runs the test case once per section).
  static test::TempDir tmp("segmap-localize-app");
  static PoseList gt;
  if (gt.empty()) {
    const test::SyntheticTown town(8, 0.2);
    gt = test::write_town_drive(town, tmp.path(), 1.3, 4.5, true);
  }
  const std::string common = test::app_path("segmap-localize") + " --kitti " + tmp.path().string() +
                             " --sequence 00 --no-plots --set segmentation.ground_removal.enabled=false"
                             " --set segmentation.local_map.radius_m=40 --set segmentation.local_map.voxel_size_m=0.2"
                             " --set segmentation.euclidean.growing_radius_m=0.35"
                             " --set segmentation.tracks.min_segment_points=40";

  SECTION("map-query with the Scan Context baseline") {
    const auto r = test::run_command(common + " --mode map-query --set map_scans=116 --baseline scancontext --out " +
                                     (tmp / "mq").string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const std::string csv = read(tmp / "mq/localizations.csv");
    CHECK(csv.find(",segmap,1,") != std::string::npos);
    CHECK(csv.find(",scancontext,") != std::string::npos);
    CHECK(fs::exists(tmp / "mq/timings.csv"));
    const std::string sum = read(tmp / "mq/summary.yaml");
    INFO(sum);
    CHECK(sum.find("rate_hz:") != std::string::npos);
    CHECK(sum.find("map_compression:") != std::string::npos);
    CHECK(sum.find("revisit_queries: ") != std::string::npos);
    CHECK(sum.find("segmap: {threshold: 7,") != std::string::npos);
    CHECK(sum.find("scancontext: {threshold: 0.2,") != std::string::npos);
    CHECK(sum.find("scancontext_icp: {threshold: 0.2,") != std::string::npos);
    // The drive revisits its start after 1.3 laps: every query is within 5 m of a map scan.
    CHECK(summary_count(sum, "segmap", "revisit_queries") == summary_count(sum, "segmap", "queries"));
    // ... driving the same way round: every revisit is a same-direction one, for every method.
    CHECK(sum.find("\nrevisit_queries_opposite: 0\n") != std::string::npos);
    CHECK(sum.find("\nrevisit_queries_same: " + std::to_string(summary_count(sum, "segmap", "revisit_queries")) +
                   "\n") != std::string::npos);
    for (const char* method : {"segmap", "scancontext", "scancontext_icp"}) {
      INFO(method);
      CHECK(summary_count(sum, method, "revisit_same") == summary_count(sum, method, "revisit_queries"));
      CHECK(summary_count(sum, method, "revisit_opposite") == 0);
      CHECK(summary_count(sum, method, "revisit_same_correct") == summary_count(sum, method, "correct"));
    }
    CHECK(sum.find("recall_revisit_opposite: null") != std::string::npos);
    const long localized = summary_count(sum, "segmap", "localized");
    CHECK(localized > 0);
    std::size_t csv_localized = 0;
    for (std::size_t p = csv.find(",segmap,1,"); p != std::string::npos; p = csv.find(",segmap,1,", p + 1)) ++csv_localized;
    CHECK(long(csv_localized) == localized);
    // The precision-recall curve's point at the configured threshold is the summary.
    const std::string pr = read(tmp / "mq/pr_curve.csv");
    CHECK(pr_value(pr, "segmap", "7", "localized") == std::to_string(localized));
    CHECK(pr_value(pr, "segmap", "3", "localized") != "");
    CHECK(pr_value(pr, "scancontext", "0.2", "localized") ==
          std::to_string(summary_count(sum, "scancontext", "localized")));
    // ... and its point at 9 is what a run with min_consistent 9 reports (queries verified down to
    // 3 give the same cliques and poses as a run at 9).
    const auto r9 = test::run_command(common + " --mode map-query --set map_scans=116"
                                               " --set localizer.verification.min_consistent=9 --out " +
                                      (tmp / "mq9").string());
    INFO(r9.output);
    REQUIRE(r9.exit_code == 0);
    const std::string sum9 = read(tmp / "mq9/summary.yaml");
    CHECK(sum9.find("segmap: {threshold: 9,") != std::string::npos);
    CHECK(pr_value(pr, "segmap", "9", "localized") == std::to_string(summary_count(sum9, "segmap", "localized")));
    CHECK(pr_value(pr, "segmap", "9", "correct") == std::to_string(summary_count(sum9, "segmap", "correct")));
    CHECK(summary_count(sum9, "segmap", "localized") <= localized);
  }
  SECTION("online loop closure") {
    const auto r = test::run_command(common + " --mode online --set localizer.time_filter_s=20"
                                              " --set map.duplicate_time_window_s=20 --save-map " +
                                     (tmp / "map.bin").string() + " --out " + (tmp / "on").string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(fs::exists(tmp / "on/poses_optimized.txt"));
    CHECK(io::read_poses(tmp / "on/poses_optimized.txt").size() == gt.size());
    CHECK(fs::exists(tmp / "map.bin"));
    // The summary's values, parsed: closures found, few of them wrong, and the loop-closed trajectory
    // better than the odometry it started from.
    INFO(read(tmp / "on/summary.yaml"));
    const YAML::Node s = YAML::LoadFile((tmp / "on/summary.yaml").string());
    const long closures = s["loop_closures"].as<long>();
    CHECK(closures > 0);
    CHECK(s["scans"].as<std::size_t>() == gt.size());
    CHECK(s["revisit_scans"].as<long>() > 0);
    CHECK(s["closures_wrong"]["beyond_m"].as<double>() == 3);
    CHECK(s["closures_wrong"]["count"].as<long>() * 10 <= closures);
    CHECK(s["closure_median_error_m"].as<double>() < 1.0);
    CHECK(s["mean_position_error_m"]["with_loop_closures"].as<double>() <
          s["mean_position_error_m"]["odometry"].as<double>());
    CHECK(s["end_point_drift_m"]["with_loop_closures"].as<double>() < s["end_point_drift_m"]["odometry"].as<double>());
    REQUIRE(s["kitti_errors_with_loop_closures"].IsMap());
  }
  SECTION("online: the app's closures and trajectory are the component's, fed the same scans") {
    const auto r = test::run_command(common + " --mode online --set localizer.time_filter_s=20"
                                              " --set map.duplicate_time_window_s=20 --out " + (tmp / "on2").string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    // The same configuration, without the app: the --set overrides of `common` and the online ones.
    localization::SegMapSystemConfig c;
    c.mode = "online";
    c.segmentation.ground_removal.enabled = false;
    c.segmentation.local_map.radius_m = 40;
    c.segmentation.local_map.voxel_size_m = 0.2;
    c.segmentation.euclidean.growing_radius_m = 0.35;
    c.segmentation.tracks.min_segment_points = 40;
    c.localizer.time_filter_s = 20;
    c.map.duplicate_time_window_s = 20;
    c.map.keep_points = true;  // the app keeps them for map.ply
    io::KittiReaderConfig rc;
    rc.poses_file = tmp / "odometry/00.txt";
    const auto seq = io::KittiSequence::open(tmp.path(), "00", rc);
    auto describer = description::make_eigen_describer();
    localization::SegMapSystem system(c, *describer);
    std::vector<std::pair<std::size_t, std::size_t>> closures;
    for (std::size_t f : seq.frames()) {
      const io::Scan scan = seq.read_scan(f);
      const auto rep = system.process({&scan.points, &scan.labels, seq.pose_velo(f), seq.time(f), f, gt[f]});
      if (rep.closure.added) closures.emplace_back(f, rep.anchor_frame);
    }
    system.finish();
    REQUIRE(closures.size() > 0);
    std::vector<std::pair<std::size_t, std::size_t>> app_closures;
    {
      std::istringstream in(read(tmp / "on2/localizations.csv"));
      std::string line;
      std::getline(in, line);
      while (std::getline(in, line)) {
        std::istringstream l(line);
        std::string a, b;
        std::getline(l, a, ',');
        std::getline(l, b, ',');
        app_closures.emplace_back(std::stoul(a), std::stoul(b));
      }
    }
    CHECK(app_closures == closures);
    const PoseList app_poses = io::read_poses(tmp / "on2/poses_optimized.txt");  // Tr = identity
    const PoseList est = system.poses();
    REQUIRE(app_poses.size() == est.size());
    double worst = 0;
    for (std::size_t i = 0; i < est.size(); ++i)
      worst = std::max(worst, (app_poses[i].matrix() - est[i].matrix()).cwiseAbs().maxCoeff());
    CHECK(worst < 1e-9);  // written with 17 digits, through the identity Tr
  }
  SECTION("--save-map writes a map file that --map localizes against; mismatches are one clear line") {
    const std::string map = (tmp / "day1.map").string();
    const auto r = test::run_command(common + " --mode map-query --set map_scans=116 --save-map " + map + " --out " +
                                     (tmp / "save").string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const auto q = test::run_command(common + " --mode map-query --map " + map + " --out " + (tmp / "load").string());
    INFO(q.output);
    REQUIRE(q.exit_code == 0);
    const std::string sum = read(tmp / "load/summary.yaml");
    CHECK(sum.find("map_file: " + map + "\n") != std::string::npos);
    CHECK(sum.find("map_file_scans: 116\n") != std::string::npos);
    CHECK(summary_count(sum, "segmap", "queries") == long(gt.size()));  // every scan is a query
    CHECK(summary_count(sum, "segmap", "correct") > long(gt.size()) / 2);
    const auto bad = test::run_command(common + " --mode map-query --set eigen.features.vertical_extent=false --map " +
                                       map + " --out " + (tmp / "bad").string());
    CHECK(bad.exit_code == 1);
    CHECK(bad.output.find("day1.map: the map was described by eigen") != std::string::npos);
    CHECK(bad.output.find("descriptor size (8 vs 7 values)") != std::string::npos);
    {
      std::string bytes = read(map);
      bytes.resize(bytes.size() / 2);
      std::ofstream(tmp / "half.map", std::ios::binary) << bytes;
    }
    const auto cut = test::run_command(common + " --mode map-query --map " + (tmp / "half.map").string() + " --out " +
                                       (tmp / "cut").string());
    CHECK(cut.exit_code == 1);
    CHECK(cut.output.find("half.map: truncated map file") != std::string::npos);
    // Online with the saved map as the drive's prior: constraints against it, estimates in its frame.
    const auto online = test::run_command(common + " --mode online --set localizer.time_filter_s=20 --map " + map +
                                          " --save-map " + (tmp / "day2.map").string() + " --out " +
                                          (tmp / "prior").string());
    INFO(online.output);
    REQUIRE(online.exit_code == 0);
    const YAML::Node y = YAML::LoadFile((tmp / "prior/summary.yaml").string());
    CHECK(y["map_file"].as<std::string>() == map);
    CHECK(y["robots_linked_to_map"][0].as<int>() == 1);
    CHECK(y["constraints_against_map"].as<int>() >= 2);
    CHECK(y["closures_wrong"]["map"].as<int>() == 0);
    const YAML::Node robot = y["trajectory_errors_per_robot"][0];
    CHECK(robot["mean_position_error_m"]["joint_graph"].as<double>() <
          robot["mean_position_error_m"]["odometry"].as<double>());
    long prior_rows = 0;
    std::istringstream rows(read(tmp / "prior/localizations.csv"));
    for (std::string line; std::getline(rows, line);) prior_rows += line.find(",map,prior,") != std::string::npos;
    CHECK(prior_rows == y["constraints_against_map"].as<long>());
    // The saved map holds the prior's segments and the drive's new ones, and day 1's scans then day 2's.
    const localization::MapFile day2 = localization::load_map_file(tmp / "day2.map");
    CHECK(long(day2.map.size()) == y["map_file_saved"]["segments"].as<long>());
    CHECK(day2.map.size() > localization::load_map_file(map).map.size());
    CHECK(day2.scan_poses.size() == 116 + gt.size());
    const auto robots_map_query = test::run_command(common + " --robots 2 --map " + map + " --out " + (tmp / "x").string());
    CHECK(robots_map_query.exit_code == 1);
    CHECK(robots_map_query.output.find("--map with --robots works with --mode online") != std::string::npos);
  }
  SECTION("two robots against one central map") {
    const auto r = test::run_command(common + " --robots 2 --set localizer.time_filter_s=20 --out " +
                                     (tmp / "robots").string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const std::string sum = read(tmp / "robots/summary.yaml");
    CHECK(sum.find("bandwidth_kB_per_s:") != std::string::npos);
    CHECK(sum.find("global_associations:") != std::string::npos);
  }
  SECTION("two robots online: the joint pose graph's summary and closures") {
    const fs::path dir = tmp / "robots_online";
    const std::string joint_map = (tmp / "joint.map").string();
    const auto r = test::run_command(common + " --robots 2 --mode online --set localizer.time_filter_s=20"
                                              " --set map.duplicate_time_window_s=20 --save-map " + joint_map +
                                     " --out " + dir.string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const std::string sum = read(dir / "summary.yaml");
    INFO(sum);
    // Parsed: both robots linked into robot 0's graph, each trajectory better than its odometry.
    const YAML::Node y = YAML::Load(sum);
    REQUIRE(y["trajectory_errors_per_robot"].size() == 2);
    for (const YAML::Node& robot : y["trajectory_errors_per_robot"]) {
      INFO("robot " << robot["robot"].as<int>());
      CHECK(robot["linked"].as<int>() == 1);
      CHECK(robot["mean_position_error_m"]["joint_graph"].as<double>() <
            robot["mean_position_error_m"]["odometry"].as<double>());
    }
    CHECK(y["mean_position_error_m_joint"]["joint_graph"].as<double>() <
          y["mean_position_error_m_joint"]["odometry"].as<double>());
    CHECK(y["multi_robot"].as<std::string>() == "joint_pose_graph");
    CHECK(sum.find("robots_linked_to_robot_0: [1, ") != std::string::npos);
    CHECK(sum.find("  - {robot: 0, linked: 1, end_point_drift_m: {odometry: ") != std::string::npos);
    CHECK(sum.find("  - {robot: 1, linked: ") != std::string::npos);
    CHECK(sum.find("mean_position_error_m_joint: {odometry: ") != std::string::npos);
    CHECK(sum.find("closures_wrong: {beyond_m: 3, ") != std::string::npos);
    // Not the map-query multi-robot run (whose table starts with local_clouds): online's own bandwidth keys.
    CHECK(sum.find("bandwidth_kB_per_s: {descriptors: ") != std::string::npos);
    CHECK(sum.find("local_clouds") == std::string::npos);
    CHECK(y["bandwidth_counts"]["map_segments_inserted"].as<int>() > 0);
    // Every constraint is one row of localizations.csv, and the summary counts them by kind.
    std::smatch m;
    REQUIRE(std::regex_search(sum, m, std::regex("loop_closures_intra: ([0-9]+)\n")));
    const long intra = std::stol(m[1]);
    REQUIRE(std::regex_search(sum, m, std::regex("loop_closures_inter: ([0-9]+)\n")));
    const long inter = std::stol(m[1]);
    std::istringstream csv(read(dir / "localizations.csv"));
    std::string line;
    std::getline(csv, line);
    CHECK(line.rfind("query_frame,robot,anchor_frame,anchor_robot,kind,", 0) == 0);
    long rows_intra = 0, rows_inter = 0;
    while (std::getline(csv, line)) {
      rows_intra += line.find(",intra,") != std::string::npos;
      rows_inter += line.find(",inter,") != std::string::npos;
    }
    CHECK(rows_intra == intra);
    CHECK(rows_inter == inter);
    for (int k = 0; k < 2; ++k) {
      CHECK(fs::exists(dir / ("poses_optimized_robot" + std::to_string(k) + ".txt")));
      CHECK(fs::exists(dir / ("poses_odometry_robot" + std::to_string(k) + ".txt")));
    }
    const auto bad = test::run_command(common + " --robots 2 --mode online --set multi_robot.confirmations=0 --out " +
                                       (tmp / "x").string());
    CHECK(bad.exit_code == 1);
    CHECK(bad.output.find("confirmations") != std::string::npos);
    // The joint map: both robots' segments, corrected into robot 0's frame; the whole drive localizes
    // against it (map-query, every scan a query).
    long per_robot = 0;
    for (const YAML::Node& n : y["map_segments_per_robot"]) per_robot += n.as<long>();
    CHECK(y["map_file_saved"]["segments"].as<long>() == per_robot);
    CHECK(y["map_file_saved"]["left_out_unlinked"].as<long>() == 0);
    const auto q = test::run_command(common + " --mode map-query --map " + joint_map + " --out " +
                                     (tmp / "joint_query").string());
    INFO(q.output);
    REQUIRE(q.exit_code == 0);
    const std::string qs = read(tmp / "joint_query/summary.yaml");
    CHECK(summary_count(qs, "segmap", "queries") == long(gt.size()));
    // The map is as good as the joint graph made it: about half the queries within 3 m, and the median
    // error of the localizations below the mean error of the odometry the map was built from.
    const YAML::Node qy = YAML::Load(qs);
    INFO(qs);
    CHECK(summary_count(qs, "segmap", "correct") * 5 > long(gt.size()) * 2);
    CHECK(qy["segmap"]["median_error_m"].as<double>() < y["mean_position_error_m_joint"]["odometry"].as<double>());
    CHECK(qy["segmap"]["median_error_m"].as<double>() < 2 * y["mean_position_error_m_joint"]["joint_graph"].as<double>() + 2);
  }
  SECTION("usage errors are one clear line") {
    const auto r = test::run_command(common + " --out " + (tmp / "x").string() + " --baseline locnet");
    CHECK(r.exit_code == 1);
    CHECK(r.output.find("scancontext") != std::string::npos);
    const auto r2 = test::run_command(common + " --out " + (tmp / "x").string() + " --descriptor cnn");
    CHECK(r2.exit_code == 1);
    CHECK(r2.output.find("--model") != std::string::npos);
  }
}
