// segmap-simulate: writes a simulated drive through a procedural town in the KITTI
// odometry layout (scans, SemanticKITTI labels, calib, times, poses, drifting odometry).

#include <cstdio>
#include <filesystem>

#include "segmap/app/cli.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/sim/odometry.hpp"
#include "segmap/sim/sequence_writer.hpp"
#include "segmap/sim/traffic.hpp"

using namespace segmap;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  CLI::App app{"Simulate a Velodyne HDL-64E drive through a procedural town, written as a KITTI odometry sequence.",
               "segmap-simulate"};
  app::CommonOptions common;
  std::string out, sequence = "00";
  bool force = false, quiet = false;
  app::add_common_options(app, common);
  app.add_option("--out", out, "Output folder (gets sequences/, poses/, odometry/); required")
      ->check(segmap::app::output_check(segmap::io::OutputKind::Folder));
  app.add_option("--sequence", sequence, "Sequence id; each id is another drive through the same town")->capture_default_str();
  app::add_shorthand(app, common, "--seed", "seed", "Seed of the town (shorthand for --set seed=N)");
  app.add_flag("--force", force, "Regenerate every scan even when a finished or interrupted run of the same config is there");
  app.add_flag("--quiet", quiet, "No progress output");

  return app::run(app, argc, argv, [&] {
    app::set_verbose(common.verbose);
    sim::SimConfig cfg;
    if (app::load_or_print(common, cfg)) return 0;
    if (out.empty()) throw ConfigError("--out DIR is required");
    if (sequence.empty() || sequence.find('/') != std::string::npos) throw ConfigError("--sequence must be a plain name like 00");

    const fs::path root(out);
    std::error_code ec;
    fs::create_directories(root / "sequences" / sequence, ec);
    if (ec) throw OutputError("cannot create " + (root / "sequences" / sequence).string() + ": " + ec.message());

    const auto t0 = std::chrono::steady_clock::now();
    sim::Simulator simulator(cfg, sequence);
    const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto& w = simulator.world();
    app::verbose("town: " + std::to_string(w.grid.nx() - 1) + " x " + std::to_string(w.grid.ny() - 1) + " blocks, " +
                 std::to_string(w.mesh.num_triangles()) + " triangles, " + std::to_string(w.next_instance - 1) +
                 " instance ids; built in " + app::format_duration(setup_s));

    // Resume only a run of exactly this configuration: the stamp holds the effective config
    // (less the thread count, which does not change the output).
    sim::SimConfig stamped = cfg;
    stamped.output.threads = 1;
    const fs::path stamp = root / "sequences" / sequence / io::kSimulateStampFile;
    const fs::path done_marker = root / "sequences" / sequence / io::kSimulateDoneFile;
    const std::string stamp_text = "# segmap-simulate run stamp\ngenerator: " + std::string(sim::kGeneratorVersion) +
                                   "\nsequence: " + app::quote_yaml(sequence) + "\n" + app::to_yaml(stamped);
    bool resume = false;
    if (!force && fs::exists(stamp)) resume = io::read_file(stamp) == stamp_text;
    // Until this run has written every file, the sequence is partial (readers refuse it).
    fs::remove(done_marker, ec);
    if (ec) throw OutputError(done_marker.string() + ": cannot remove the completion marker: " + ec.message());
    if (!resume) {
      sim::remove_scans(root, sequence);
      io::write_file_atomic(stamp, stamp_text);
    }

    const std::size_t n = simulator.num_scans();
    app::Progress progress("simulate " + sequence, n, "scans", !quiet);
    sim::WriteOptions opt;
    opt.resume = resume;
    opt.progress = [&](std::size_t done, std::size_t) { progress.set(done); };
    const auto st = sim::write_sequence(simulator, root, sequence, opt);
    progress.finish();
    io::write_file_atomic(done_marker, stamp_text);

    const auto& d = simulator.drive();
    const double length = n ? d.distance[n - 1] : 0.0;
    std::printf("sequence %s: %zu scans (%zu written, %zu kept from an earlier run), %.0f m in %.0f s", sequence.c_str(), n,
                st.scans, st.skipped, length, n ? d.times[n - 1] : 0.0);
    if (st.scans) std::printf(", %.0f points per written scan", static_cast<double>(st.points) / static_cast<double>(st.scans));
    std::printf("\n");
    std::printf("town: %zu triangles, %u instance ids, %zu parked-car changes; written to %s in %s (%.1f scans/s)\n",
                w.mesh.num_triangles(), w.next_instance - 1, simulator.traffic().num_changes(), root.c_str(),
                app::format_duration(st.total_s + setup_s).c_str(), st.total_s > 0 ? static_cast<double>(st.scans) / st.total_s : 0.0);
    const auto rv = sim::count_revisits(d, n);
    std::printf("revisits: %zu scans within 5 m of a place passed more than 30 s earlier (%zu same direction, %zu opposite)\n",
                rv.scans, rv.same_direction, rv.opposite);
    const PoseList truth(d.poses.begin(), d.poses.begin() + static_cast<std::ptrdiff_t>(n));
    const auto drift = sim::relative_drift(truth, simulator.odometry(), cfg.odometry.segment_m);
    if (drift.segments)
      std::printf("odometry: %.2f %% translation and %.4f deg/m rotation drift (RMS over %zu segments of %.0f m)\n",
                  drift.translation_pct, drift.rotation_deg_per_m, drift.segments, cfg.odometry.segment_m);
    return 0;
  });
}
