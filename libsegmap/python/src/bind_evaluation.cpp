// Scoring map-query localizations as segmap-localize does (localization/query_evaluation.hpp): revisit
// classification against the map scans and the summary (recall, precision, errors).

#include <cmath>

#include "common.hpp"
#include "segmap/localization/query_evaluation.hpp"

namespace segmap::python {

namespace {

using localization::QueryEvaluationConfig;

template <class T>
std::vector<T> column(const py::dict& d, const char* key, std::size_t n, bool required) {
  if (!d.contains(key)) {
    if (required) throw py::value_error(std::string("outcomes: no column '") + key + "'");
    return std::vector<T>(n, T{});
  }
  const py::array a = py::array::ensure(d[key]);
  if (!a || a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != n)
    throw py::value_error(std::string("outcomes['") + key + "']: expected " + std::to_string(n) +
                          " values (one per query, as outcomes['error_m'])");
  const auto t = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
  return std::vector<T>(t.data(), t.data() + n);
}

}  // namespace

void bind_evaluation(py::module_& m) {
  m.def(
      "classify_revisits",
      [](const py::handle& map_poses, const py::handle& query_poses, const QueryEvaluationConfig& config) {
        const auto rv = localization::classify_revisits(to_poses(map_poses, "map_poses"), to_poses(query_poses, "query_poses"), config);
        const auto n = static_cast<py::ssize_t>(rv.size());
        py::array_t<std::int64_t> index(n);
        py::array_t<double> dist(n), heading(n);
        py::array_t<bool> opposite(n);
        for (py::ssize_t i = 0; i < n; ++i) {
          const auto& r = rv[static_cast<std::size_t>(i)];
          index.mutable_at(i) = r.nearest.index == localization::NearestMapScan::kNone ? -1 : static_cast<std::int64_t>(r.nearest.index);
          dist.mutable_at(i) = r.nearest.distance_m;
          heading.mutable_at(i) = r.heading_difference_deg;
          opposite.mutable_at(i) = r.opposite_direction;
        }
        py::dict d;
        d["nearest_index"] = index;
        d["nearest_map_m"] = dist;
        d["heading_difference_deg"] = heading;
        d["opposite_direction"] = opposite;
        return d;
      },
      py::arg("map_poses"), py::arg("query_poses"), py::arg("config") = QueryEvaluationConfig{},
      "Each query's nearest map scan by true position (nearest_index, nearest_map_m) and whether it drives the "
      "other way (heading_difference_deg, opposite_direction): arrays in a dict.");
  m.def(
      "summarize_queries",
      [](const py::dict& outcomes, double threshold, bool higher_accepts, const QueryEvaluationConfig& config) {
        if (!outcomes.contains("nearest_map_m")) throw py::value_error("outcomes: no column 'nearest_map_m'");
        const std::size_t n = static_cast<std::size_t>(py::len(outcomes["nearest_map_m"]));
        const auto nearest = column<double>(outcomes, "nearest_map_m", n, true);
        const auto has = column<bool>(outcomes, "has_estimate", n, true);
        const auto score = column<double>(outcomes, "score", n, true);
        const auto err = column<double>(outcomes, "error_m", n, true);
        const auto rot = column<double>(outcomes, "rotation_error_deg", n, false);
        const auto opp = column<bool>(outcomes, "opposite_direction", n, false);
        std::vector<localization::QueryOutcome> o(n);
        for (std::size_t i = 0; i < n; ++i)
          o[i] = {nearest[i], has[i], score[i], err[i], rot[i], opp[i]};
        const auto order = higher_accepts ? localization::ScoreOrder::kHigherAccepts : localization::ScoreOrder::kLowerAccepts;
        const auto s = localization::summarize_queries(o, threshold, order, config);
        py::dict d;
        d["threshold"] = s.threshold;
        d["queries"] = s.queries;
        d["revisit"] = s.revisit;
        d["revisit_paper"] = s.revisit_paper;
        d["localized"] = s.localized;
        d["correct"] = s.correct;
        d["within_precise"] = s.within_precise;
        d["revisit_correct"] = s.revisit_correct;
        d["revisit_same"] = s.revisit_same;
        d["revisit_opposite"] = s.revisit_opposite;
        d["non_finite"] = s.non_finite;
        d["recall_revisit"] = s.recall_revisit;
        d["recall_revisit_paper"] = s.recall_revisit_paper;
        d["recall_all"] = s.recall_all;
        d["recall_revisit_same"] = s.recall_revisit_same;
        d["recall_revisit_opposite"] = s.recall_revisit_opposite;
        d["precision_precise"] = s.precision_precise;
        d["precision_correct"] = s.precision_correct;
        d["median_error_m"] = s.median_error_m;
        d["p90_error_m"] = s.p90_error_m;
        d["median_rotation_error_deg"] = s.median_rotation_error_deg;
        d["yaml"] = localization::query_summary_yaml(s, config);
        return d;
      },
      py::arg("outcomes"), py::arg("threshold"), py::arg("higher_accepts") = true,
      py::arg("config") = QueryEvaluationConfig{},
      "segmap-localize's map-query summary of per-query columns (a dict of equal-length arrays: nearest_map_m, "
      "has_estimate, score, error_m, and optionally rotation_error_deg, opposite_direction): recall over revisits "
      "and all queries, precision, median and p90 error; 'yaml' is the summary.yaml line. A query is accepted when "
      "its score reaches threshold (higher_accepts) or stays within it.");
}

}  // namespace segmap::python
