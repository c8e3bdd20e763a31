// segmap-eval: the paper's descriptor evaluation (ROC, retrieval versus completeness,
// reconstruction, semantics) for any set of exported models and the eigenvalue baseline,
// through libsegmap's deployment code path, as CSV, PNG and a summary table.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>

#include "eval_scan_pairs.hpp"
#include "segmap/app/cli.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/common/error.hpp"
#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/evaluation/descriptor_evaluation.hpp"
#include "segmap/evaluation/retrieval.hpp"
#include "segmap/evaluation/roc.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/npy.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

struct EvalConfig {
  evaluation::RocPairConfig roc;
  double min_time_gap_s = 30.0;
  std::int32_t completeness_bins = 10;
  std::string box_plot;  // descriptor names for kneighbours_box.png (default: the first two)
  double occupancy_threshold = 0.0;
  std::int32_t max_reconstructions = 2000;
  bool l2_normalized = false;
  bool write_descriptors = false;
  description::CnnDescriberConfig cnn;
  description::EigenDescriberConfig eigen;  // segmap-localize's eigen descriptor, the same defaults

  template <class V>
  void visit(V& v) {
    v.section("roc", roc, "Pairs of the ROC.");
    v.field("min_time_gap_s", min_time_gap_s,
            "Retrieval: database segments closer in time than this to the query's are its own visit [s].",
            {0.0, 1e6});
    v.field("completeness_bins", completeness_bins, "Bins of segment completeness for the k-neighbours curves.",
            {1, 100});
    v.field("box_plot", box_plot, "Comma-separated descriptor names for the box plot (empty: the first two).");
    v.field("occupancy_threshold", occupancy_threshold,
            "Reconstruction: decoder output above this is an occupied voxel; 0 keeps, per observation, as many of "
            "the most probable cells as it occupies (as segmap-localize's map reconstruction; independent of how "
            "well the briefly trained decoder's probabilities are calibrated: after a few minutes of training "
            "few cells are above 0.5).",
            {0.0, 1.0});
    v.field("max_reconstructions", max_reconstructions, "Observations used for the reconstruction ratio.",
            {1, 100000000});
    v.field("l2_normalized", l2_normalized,
            "Also score every CNN descriptor scaled to unit length, as NAME-l2 (ROC and retrieval only): does "
            "the descriptor's length carry information or noise?");
    v.field("write_descriptors", write_descriptors,
            "Write every descriptor as OUT/descriptors-NAME.npy (float32, one row per observation of --data, "
            "in dataset order) for analysis with numpy.");
    v.section("cnn", cnn, "The TorchScript describer.");
    v.section("eigen", eigen, "The eigenvalue baseline: the same descriptor as segmap-localize's 'eigen'.");
  }
};

struct DescriptorRun {
  std::string name;
  DescriptorMatrix desc;                                    // one column per observation
  std::unique_ptr<description::SegmentDescriber> model;  // null for the baseline and -l2 variants
};

std::string fmt(const char* f, double x) {
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Evaluate segment descriptors on a dataset file: ROC, k-neighbours versus completeness, "
               "reconstruction and semantics, as CSV, PNG and summary.md.",
               "segmap-eval"};
  app::CommonOptions common;
  app::add_common_options(app, common);
  std::string data_file, out_dir = "eval";
  std::vector<std::string> models, baselines;
  app.add_option("--data", data_file, "Dataset file (segmap-dataset extract), e.g. the test drive");
  app.add_option("--model", models, "NAME=model.pt, a TorchScript model exported by segmap-train (repeatable)");
  app.add_option("--baseline", baselines, "Handcrafted baseline to include: eigen (repeatable)");
  app.add_option("--out", out_dir, "Output folder")->capture_default_str()
      ->check(segmap::app::output_check(segmap::io::OutputKind::Folder));
  app::ScanPairOptions scan_pairs;
  auto* sp = app.add_subcommand("scan-pairs",
                                "Retrieval between the segments of pairs of real scans with poses (a KITTI-layout "
                                "folder): each side segmented as segmap-localize does, segments paired by centroid, "
                                "each ranked among the other side's segments by descriptor distance");
  app::add_scan_pair_options(*sp, scan_pairs);

  return app::run(app, argc, argv, [&] {
    if (sp->parsed()) {
      app::set_verbose(scan_pairs.common.verbose);
      return app::run_scan_pairs(scan_pairs);
    }
    app::set_verbose(common.verbose);
    EvalConfig cfg;
    if (app::load_or_print(common, cfg)) return 0;
    if (data_file.empty()) throw ConfigError("--data FILE.h5 is required");
    if (models.empty() && baselines.empty()) throw ConfigError("nothing to evaluate: give --model NAME=FILE and/or --baseline eigen");
    const auto data = dataset::read_hdf5(data_file);
    if (data.correspondences.empty())
      throw InputError(data_file + ": has no correspondences between visits: nothing to evaluate (a drive with revisits is needed)");

    std::vector<DescriptorRun> runs;
    for (const auto& b : baselines) {
      if (b != "eigen") throw ConfigError("--baseline " + b + ": unknown (available: eigen)");
      // segmap-localize's eigen describer; observations under 3 points (no covariance) get zeros.
      const auto eigen = description::make_eigen_describer(cfg.eigen);
      runs.push_back({"eigen", evaluation::describe_observations(data, *eigen, 3), nullptr});
    }
    for (const auto& m : models) {
      const auto eq = m.find('=');
      if (eq == std::string::npos || eq == 0) throw ConfigError("--model " + m + ": expected NAME=FILE");
      DescriptorRun r;
      r.name = m.substr(0, eq);
      r.model = description::make_cnn_describer(m.substr(eq + 1), cfg.cnn);
      app::Progress bar("describe " + r.name, data.observations.size(), "segments");
      r.desc = evaluation::describe_observations(data, *r.model, 0, 512, [&](std::size_t done) { bar.set(done); });
      bar.finish();
      DescriptorMatrix unit;
      if (cfg.l2_normalized) unit = r.desc.colwise().normalized();
      runs.push_back(std::move(r));
      if (cfg.l2_normalized) runs.push_back({runs.back().name + "-l2", std::move(unit), nullptr});
    }

    for (const auto& r : runs) {  // NaN descriptors would score as perfect retrieval: refuse them
      const std::size_t bad = evaluation::non_finite_columns(r.desc);
      if (bad)
        throw InputError(data_file + ": descriptor '" + r.name + "' is NaN or infinite for " + std::to_string(bad) +
                         " of " + std::to_string(r.desc.cols()) + " observations (non-finite points in the "
                         "dataset, or a model that produces them)");
    }
    const auto pairs = evaluation::roc_pairs(data, cfg.roc);
    const auto setup = evaluation::retrieval_setup(data);
    fs::create_directories(out_dir);
    std::string roc_csv = "descriptor,threshold,true_positive_rate,false_positive_rate\n";
    std::string auc_csv = "descriptor,auc,positives,negatives\n";
    std::string kn_csv = "descriptor,completeness_lo,completeness_hi,count,median,q1,q3,p5,p95,mean\n";
    std::string rec_csv = "descriptor,descriptor_size,reconstruction_ratio,observations\n";
    std::string sem_csv = "descriptor,observations,accuracy,true_class,predicted_class,count\n";
    std::ostringstream summary;
    // Bin of each positive pair: the completeness of its less complete observation.
    const std::size_t nbins = std::size_t(cfg.completeness_bins);
    const std::vector<std::size_t> pair_bin = evaluation::pair_completeness_bins(data, pairs.positives, nbins);
    std::string auc_bin_csv = "descriptor,completeness_lo,completeness_hi,positives,auc\n";
    std::ostringstream auc_summary;
    auc_summary << "| descriptor";
    for (std::size_t b = 0; b < nbins; ++b) auc_summary << " | " << 100 * b / nbins << "-" << 100 * (b + 1) / nbins << " %";
    auc_summary << " |\n| ---";
    for (std::size_t b = 0; b < nbins; ++b) auc_summary << " | ---";
    auc_summary << " |\n";
    summary << "| descriptor | size | ROC AUC | median k, completeness 90-100 % | median k, 40-50 % | reconstruction | semantic accuracy |\n"
            << "| --- | --- | --- | --- | --- | --- | --- |\n";
    for (const auto& r : runs) {
      if (cfg.write_descriptors)  // the columns' bytes are the rows of the .npy
        io::write_npy_float32(fs::path(out_dir) / ("descriptors-" + r.name + ".npy"), r.desc.data(),
                              std::size_t(r.desc.cols()), std::size_t(r.desc.rows()));
      const auto pos_dist = evaluation::pair_distances(r.desc, pairs.positives);
      auto neg_dist = evaluation::pair_distances(r.desc, pairs.negatives);
      std::sort(neg_dist.begin(), neg_dist.end());  // the ROC's order-free: sorted once, later sorts are cheap
      const auto curve = evaluation::roc_from_distances(pos_dist, neg_dist);
      {  // AUC of the positives by the completeness of the pair's less complete observation
        const auto by_bin = evaluation::auc_by_group(pos_dist, pair_bin, nbins, neg_dist);
        auc_summary << "| " << r.name;
        for (std::size_t b = 0; b < nbins; ++b) {
          auc_bin_csv += r.name + "," + fmt("%.3f", double(b) / double(nbins)) + "," +
                         fmt("%.3f", double(b + 1) / double(nbins)) + "," + std::to_string(by_bin[b].count) + "," +
                         (by_bin[b].count ? fmt("%.6f", by_bin[b].auc) : std::string("nan")) + "\n";
          auc_summary << " | " << (by_bin[b].count ? fmt("%.3f", by_bin[b].auc) : std::string("-"));
        }
        auc_summary << " |\n";
      }
      for (const auto& p : curve.points)
        roc_csv += r.name + "," + fmt("%.6g", p.threshold) + "," + fmt("%.6f", p.true_positive_rate) + "," +
                   fmt("%.6f", p.false_positive_rate) + "\n";
      auc_csv += r.name + "," + fmt("%.6f", curve.auc) + "," + std::to_string(pairs.positives.size()) + "," +
                 std::to_string(pairs.negatives.size()) + "\n";
      const auto ranks = evaluation::retrieval_ranks(data, r.desc, setup, cfg.min_time_gap_s);
      const auto bins = evaluation::ranks_by_completeness(setup, ranks, std::size_t(cfg.completeness_bins));
      for (std::size_t b = 0; b < bins.size(); ++b) {
        const auto& s = bins[b];
        kn_csv += r.name + "," + fmt("%.3f", double(b) / double(bins.size())) + "," +
                  fmt("%.3f", double(b + 1) / double(bins.size())) + "," + std::to_string(s.count) + "," +
                  fmt("%.3f", s.median) + "," + fmt("%.3f", s.q1) + "," + fmt("%.3f", s.q3) + "," +
                  fmt("%.3f", s.p5) + "," + fmt("%.3f", s.p95) + "," + fmt("%.3f", s.mean) + "\n";
      }
      auto bin_median = [&](double c) {
        const auto& s = bins[std::min(bins.size() - 1, std::size_t(c * double(bins.size())))];
        return s.count ? fmt("%.1f", s.median) : std::string("-");
      };
      std::string rec = "-", sem = "-";
      if (r.model && r.model->can_reconstruct()) {
        const double ratio = evaluation::mean_reconstruction_ratio(data, *r.model, r.desc, cfg.occupancy_threshold,
                                                                   std::size_t(cfg.max_reconstructions));
        rec = fmt("%.3f", ratio);
        rec_csv += r.name + "," + std::to_string(r.desc.rows()) + "," + fmt("%.6f", ratio) + "," +
                   std::to_string(std::min<std::size_t>(data.observations.size(), std::size_t(cfg.max_reconstructions))) + "\n";
      }
      if (r.model && r.model->can_classify()) {
        const evaluation::SemanticScore score = evaluation::semantic_score(data, r.model->classify(r.desc));
        const double acc = score.accuracy();
        sem = score.observations ? fmt("%.3f", acc) : "no labels";
        for (const auto& kv : score.confusion)
          sem_csv += r.name + "," + std::to_string(score.observations) + "," + fmt("%.6f", acc) + "," +
                     segment_class_name(SegmentClass(kv.first.first)) + "," +
                     segment_class_name(SegmentClass(kv.first.second)) + "," + std::to_string(kv.second) + "\n";
      }
      summary << "| " << r.name << " | " << r.desc.rows() << " | " << fmt("%.3f", curve.auc) << " | " << bin_median(0.95)
              << " | " << bin_median(0.45) << " | " << rec << " | " << sem << " |\n";
    }
    const fs::path out(out_dir);
    io::write_file_atomic(out / "roc.csv", roc_csv);
    io::write_file_atomic(out / "auc.csv", auc_csv);
    io::write_file_atomic(out / "auc_by_completeness.csv", auc_bin_csv);
    io::write_file_atomic(out / "kneighbours.csv", kn_csv);
    io::write_file_atomic(out / "reconstruction.csv", rec_csv);
    io::write_file_atomic(out / "semantics.csv", sem_csv);
    std::ostringstream md;
    md << "# Descriptor evaluation\n\nData: `" << data_file << "`: " << data.observations.size() << " observations, "
       << data.correspondences.size() << " correspondences, " << pairs.positives.size() << " positive and "
       << pairs.negatives.size() << " negative pairs, " << setup.queries.size() << " retrieval queries against "
       << setup.database.size() << " complete segments.\n\n"
       << summary.str()
       << "\nmedian k: neighbours needed to retrieve the correct segment among the complete segments of the other "
          "visits (1 is best), for observations of that completeness.\n\n"
       << "ROC AUC of the positive pairs by the completeness of the pair's less complete observation, against all "
          "negatives (auc_by_completeness.csv):\n\n"
       << auc_summary.str();
    io::write_file_atomic(out / "summary.md", md.str());
    std::printf("%s", md.str().c_str());

    // Plots from the CSVs with Debian's matplotlib; the CSVs stand on their own without it.
    std::string script = SEGMAP_PLOT_EVAL_SCRIPT;
    if (!fs::exists(script)) script = (fs::path(argv[0]).parent_path() / "../share/segmap/plot_eval.py").string();
    std::vector<std::string> plot_args{out.string()};
    if (!cfg.box_plot.empty()) plot_args.insert(plot_args.end(), {"--box", cfg.box_plot});
    if (app::run_python_script(script, plot_args))
      std::printf("\nwrote %s/{roc,kneighbours,kneighbours_box}.png and the CSVs\n", out.c_str());
    return 0;
  });
}
