#include "localize_timing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace segmap::app {

std::string timings_csv(const std::vector<Timing>& rows) {
  std::ostringstream os;
  os << "frame,segmentation_ms,description_ms,retrieval_ms,verification_ms,icp_ms,map_update_ms,pose_graph_ms,"
        "total_ms,baseline_ms,read_ms,description_worker_ms,baseline_icp_ms,odometry_ms\n";
  char buf[512];
  for (const Timing& r : rows) {
    const double total = r.total_ms();
    std::snprintf(buf, sizeof(buf), "%zu,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f\n", r.frame,
                  r.t.segmentation_ms, r.t.description_ms, r.t.retrieval_ms, r.t.verification_ms, r.t.icp_ms,
                  r.map_update_ms, r.pose_graph_ms, total, r.baseline_ms, r.io_ms, r.t.description_worker_ms,
                  r.baseline_icp_ms, r.odometry_ms);
    os << buf;
  }
  return os.str();
}

// Mean per stage and the rate of the pipeline (without reading scans from disk). The stages are
// the calling thread's wall time; with localizer.describe_on_worker, "description" is the wait
// for the worker, whose own time is description_worker_mean_ms (it runs beside the others).
std::string timing_summary(const std::vector<Timing>& rows) {
  if (rows.empty()) return "";
  double seg = 0, desc = 0, ret = 0, ver = 0, icp = 0, mu = 0, pg = 0, worker = 0, odo = 0;
  std::vector<double> totals;
  for (const Timing& r : rows) {
    seg += r.t.segmentation_ms, desc += r.t.description_ms, ret += r.t.retrieval_ms, ver += r.t.verification_ms;
    icp += r.t.icp_ms, mu += r.map_update_ms, pg += r.pose_graph_ms, worker += r.t.description_worker_ms;
    odo += r.odometry_ms;
    totals.push_back(r.total_ms());
  }
  const double n = double(rows.size());
  double sum = 0;
  for (double t : totals) sum += t;
  std::ostringstream os;
  char buf[1024];
  std::snprintf(buf, sizeof(buf),
                "timing_scans: %zu\nmean_ms: {segmentation: %.2f, description: %.2f, retrieval: %.2f, "
                "verification: %.2f, icp: %.2f, map_update: %.2f, pose_graph: %.2f, odometry: %.2f, total: %.2f}\n"
                "description_worker_mean_ms: %.2f\n"
                "median_total_ms: %.2f\np95_total_ms: %.2f\nrate_hz: %.2f\n",
                rows.size(), seg / n, desc / n, ret / n, ver / n, icp / n, mu / n, pg / n, odo / n, sum / n, worker / n,
                median(totals),
                percentile_nearest_rank(totals, 0.95), sum > 0 ? 1000.0 * n / sum : 0.0);
  os << buf;
  return os.str();
}

}  // namespace segmap::app
