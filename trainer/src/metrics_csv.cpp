// metrics.csv and semantic_metrics.csv: written after every epoch, read back on --resume.
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "segmap/common/error.hpp"
#include "segmap/trainer/training.hpp"

namespace segmap::trainer {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string fmt(double x) {
  if (std::isnan(x)) return "nan";
  std::ostringstream os;
  os.precision(17);  // round-trips: resumed rows equal the original ones
  os << x;
  return os.str();
}

}  // namespace

std::string metrics_csv(const std::vector<EpochMetrics>& rows) {
  std::string s =
      "epoch,train_loss,train_classification_loss,train_reconstruction_loss_scaled,train_triplet_loss,"
      "train_accuracy,val_loss,val_classification_loss,val_reconstruction_loss_scaled,val_triplet_loss,"
      "val_accuracy,seconds,samples_per_second,data_wait_fraction,learning_rate\n";
  for (const auto& r : rows) {
    s += std::to_string(r.epoch);
    for (double x : {r.train_loss, r.train_classification, r.train_reconstruction, r.train_triplet, r.train_accuracy,
                     r.val_loss, r.val_classification, r.val_reconstruction, r.val_triplet, r.val_accuracy,
                     r.seconds, r.samples_per_second, r.data_wait_fraction, r.learning_rate})
      s += "," + fmt(x);
    s += "\n";
  }
  return s;
}

std::vector<EpochMetrics> parse_metrics_csv(const std::string& text) {
  std::vector<EpochMetrics> rows;
  std::istringstream is(text);
  std::string line;
  std::getline(is, line);  // header
  while (std::getline(is, line)) {
    if (line.empty()) continue;
    std::vector<double> v;
    std::istringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) v.push_back(cell == "nan" ? kNaN : std::stod(cell));
    if (v.size() != 15) throw InputError("metrics.csv: a row has " + std::to_string(v.size()) + " columns, not 15");
    EpochMetrics r;
    r.epoch = static_cast<int>(v[0]);
    double* f[] = {&r.train_loss, &r.train_classification, &r.train_reconstruction, &r.train_triplet,
                   &r.train_accuracy, &r.val_loss, &r.val_classification, &r.val_reconstruction,
                   &r.val_triplet, &r.val_accuracy, &r.seconds, &r.samples_per_second, &r.data_wait_fraction,
                   &r.learning_rate};
    for (int k = 0; k < 14; ++k) *f[k] = v[static_cast<std::size_t>(k) + 1];
    rows.push_back(r);
  }
  return rows;
}

std::string semantic_metrics_csv(const std::vector<SemanticMetrics>& rows) {
  std::string s = "epoch,train_loss,train_accuracy,val_loss,val_accuracy,train_observations,val_observations\n";
  for (const auto& r : rows)
    s += std::to_string(r.epoch) + "," + fmt(r.train_loss) + "," + fmt(r.train_accuracy) + "," + fmt(r.val_loss) +
         "," + fmt(r.val_accuracy) + "," + std::to_string(r.train_observations) + "," +
         std::to_string(r.val_observations) + "\n";
  return s;
}

}  // namespace segmap::trainer
