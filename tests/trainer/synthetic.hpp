#pragma once
// Small synthetic segment datasets for the trainer tests: each class is one object (a box,
// cylinder or wall of its own size), observed several times with noise, random yaw, a random
// position and a random partial view.

#include <cmath>
#include <random>

#include "segmap/dataset/segment_dataset.hpp"

namespace segmap::test {

inline dataset::SegmentDataset synthetic_dataset(int classes, int observations_per_class, int val_per_class,
                                                 unsigned seed = 1, int points = 400) {
  dataset::SegmentDataset d;
  d.num_classes = classes;
  d.sequences.push_back({"synthetic", "memory"});
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::normal_distribution<float> noise(0.f, 0.02f);
  for (int c = 0; c < classes; ++c) {
    const int shape = c % 3;
    const float size = 1.0f + 0.9f * static_cast<float>(c / 3);
    for (int o = 0; o < observations_per_class + val_per_class; ++o) {
      dataset::SegmentObservation obs;
      obs.track = static_cast<std::uint32_t>(c);
      obs.scan = static_cast<std::uint32_t>(o);
      obs.class_id = c;
      obs.split = o < observations_per_class ? dataset::Split::kTrain : dataset::Split::kValidation;
      obs.segment_class = shape == 0 ? SegmentClass::kVehicle : (shape == 1 ? SegmentClass::kOther : SegmentClass::kBuilding);
      const float keep = 0.7f + 0.3f * u(rng);  // partial view along x
      const float yaw = 6.2831853f * u(rng);
      const Eigen::Vector3f offset(20.f * u(rng), 20.f * u(rng), 0.f);
      for (int i = 0; i < points; ++i) {
        Eigen::Vector3f p;
        if (shape == 0) {  // box
          p = {4.f * size * u(rng) * keep, 1.8f * size * u(rng), 1.5f * u(rng)};
          const int face = static_cast<int>(u(rng) * 3);
          if (face == 0) p.z() = 1.5f;
          if (face == 1) p.y() = 0.f;
        } else if (shape == 1) {  // cylinder (pole or trunk)
          const float a = 6.2831853f * u(rng) * keep;
          p = {0.3f * size * std::cos(a), 0.3f * size * std::sin(a), 3.f * size * u(rng)};
        } else {  // wall with a wing
          if (u(rng) < 0.8f) p = {6.f * size * u(rng) * keep, 0.2f * u(rng), 3.f * u(rng)};
          else p = {0.2f * u(rng), 2.f * size * u(rng), 3.f * u(rng)};
        }
        p += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
        const Eigen::Vector3f r(std::cos(yaw) * p.x() - std::sin(yaw) * p.y(),
                                std::sin(yaw) * p.x() + std::cos(yaw) * p.y(), p.z());
        obs.points.push_back(r + offset);
      }
      Eigen::Vector3d c3 = Eigen::Vector3d::Zero();
      for (const auto& p : obs.points) c3 += p.cast<double>();
      obs.centroid = c3 / static_cast<double>(obs.points.size());
      d.observations.push_back(std::move(obs));
    }
  }
  return d;
}

}  // namespace segmap::test
