#include "dataset_merge.hpp"

namespace segmap::tools {

dataset::SegmentDataset merge_datasets(const std::vector<dataset::SegmentDataset>& parts) {
  dataset::SegmentDataset out;
  for (const auto& p : parts) {
    const auto seq0 = static_cast<std::uint32_t>(out.sequences.size());
    const auto obs0 = static_cast<std::uint32_t>(out.observations.size());
    const std::int32_t class0 = out.num_classes;
    out.sequences.insert(out.sequences.end(), p.sequences.begin(), p.sequences.end());
    for (auto o : p.observations) {
      o.sequence += seq0;
      if (o.class_id >= 0) o.class_id += class0;
      out.observations.push_back(std::move(o));
    }
    for (auto c : p.correspondences) {
      c.a += obs0, c.b += obs0;
      out.correspondences.push_back(c);
    }
    for (auto m : p.merges) {
      m.sequence += seq0;
      out.merges.push_back(m);
    }
    out.num_classes += p.num_classes;
    if (!p.config_yaml.empty()) {
      if (!out.config_yaml.empty()) out.config_yaml += "\n---\n";
      out.config_yaml += p.config_yaml;
    }
  }
  return out;
}

}  // namespace segmap::tools
