#include "segmap/sim/traffic.hpp"

#include <algorithm>
#include <cmath>

#include "segmap/io/semantic_classes.hpp"
#include "segmap/sim/random.hpp"

namespace segmap::sim {

using Eigen::Vector2d;

Traffic::Traffic(World& world, const TrafficConfig& cfg, const Drive& drive, double range, std::uint64_t seed)
    : world_(&world), period_(cfg.change_period_s) {
  const double duration = drive.times.empty() ? 0 : drive.times.back();
  num_epochs_ = static_cast<std::size_t>(duration / period_) + 1;
  parked_.resize(num_epochs_);
  auto& first = parked_[0];
  for (const auto& p : world.parking) {
    Parked c;
    c.centre = p.centre;
    c.heading = p.heading;
    c.shape = p.shape;
    c.reflectivity = p.reflectivity;
    c.instance = world.new_instance();
    first.push_back(c);
  }
  for (std::size_t e = 1; e < num_epochs_; ++e) {
    // Where the ego is when the epoch starts: cars farther than the sensor's range may change.
    const auto f = std::min(drive.poses.size() - 1, static_cast<std::size_t>(std::lround(e * period_ * (drive.poses.size() - 1) / std::max(duration, 1e-9))));
    const Vector2d ego = drive.poses[f].translation().head<2>();
    parked_[e] = parked_[e - 1];
    for (std::size_t k = 0; k < parked_[e].size(); ++k) {
      Parked& c = parked_[e][k];
      const ParkingSlot& slot = world.parking[k];
      if ((c.centre - ego).norm() < range + 15.0) continue;
      Rng rng(hash_of(seed, 0x7aff, e, k));
      const double u = rng.uniform();
      if (u < cfg.parked_vanish_prob) {
        c.present = !c.present;
        if (c.present) {  // another car takes the slot
          c.centre = slot.centre;
          c.shape = random_car_shape(rng);
          c.reflectivity = static_cast<float>(rng.uniform(0.08, 0.7));
          c.instance = world.new_instance();
        }
        ++changes_;
      } else if (c.present && u < cfg.parked_vanish_prob + cfg.parked_move_prob) {
        const Vector2d dir(std::cos(slot.heading), std::sin(slot.heading));
        c.centre = slot.centre + dir * rng.uniform(-0.5, 0.5) * slot.room;
        c.heading = slot.heading + rng.uniform(-0.05, 0.05);
        c.instance = world.new_instance();
        ++changes_;
      }
    }
  }
  // Moving cars: each drives its own loop around some blocks.
  const auto& g = world.grid;
  for (int m = 0; m < cfg.moving_cars; ++m) {
    Rng rng(hash_of(seed, 0x30f1, m));
    const int bx = g.nx() - 1, by = g.ny() - 1;
    const int w = rng.integer(1, std::max(1, (bx + 1) / 2)), h = rng.integer(1, std::max(1, (by + 1) / 2));
    const Node lo(rng.integer(0, bx - w), rng.integer(0, by - h)), hi = lo + Node(w, h);
    std::vector<Node> loop;
    for (int i = lo.x(); i < hi.x(); ++i) loop.emplace_back(i, lo.y());
    for (int j = lo.y(); j < hi.y(); ++j) loop.emplace_back(hi.x(), j);
    for (int i = hi.x(); i > lo.x(); --i) loop.emplace_back(i, hi.y());
    for (int j = hi.y(); j > lo.y(); --j) loop.emplace_back(lo.x(), j);
    if (rng.chance(0.5)) std::reverse(loop.begin(), loop.end());
    loop.push_back(loop[0]);
    loop.push_back(loop[1]);
    Mover mv;
    mv.path = Path::through(g, loop, 1.75, 8.0);
    // One lap: from the middle of the first street back to it.
    const Vector2d a = g.node(loop[0].x(), loop[0].y()), b = g.node(loop[1].x(), loop[1].y());
    const Vector2d d = (b - a).normalized(), right(d.y(), -d.x());
    const Vector2d mid = (a + b) / 2 + 1.75 * right;
    mv.s_begin = (mid - (a + 1.75 * right)).dot(d);
    mv.lap = mv.path.length() - (b + 1.75 * right - mid).dot(d) - mv.s_begin;
    mv.s0 = rng.uniform(0, mv.lap);
    mv.speed = cfg.moving_speed_mps * rng.uniform(0.8, 1.2);
    mv.shape = random_car_shape(rng);
    mv.reflectivity = static_cast<float>(rng.uniform(0.08, 0.7));
    mv.instance = world.new_instance();
    movers_.push_back(std::move(mv));
  }
}

std::size_t Traffic::epoch_of(double t) const {
  return std::min(num_epochs_ - 1, static_cast<std::size_t>(std::max(0.0, t) / period_));
}

void Traffic::parked_cars(std::size_t epoch, Mesh& mesh, std::vector<ObjectInfo>& objects) const {
  for (const Parked& c : parked_[std::min(epoch, num_epochs_ - 1)]) {
    if (!c.present) continue;
    const std::uint32_t obj = add_object(objects, semantic_id::kCar, c.instance, c.reflectivity);
    add_car(mesh, ground_pose(world_->terrain, c.centre, c.heading), c.shape, obj, objects);
  }
}

void Traffic::moving_cars(double t, const Eigen::Vector3d& ego, double range, Mesh& mesh,
                          std::vector<ObjectInfo>& objects) const {
  for (const Mover& m : movers_) {
    const double s = m.s_begin + std::fmod(m.s0 + m.speed * t, m.lap);
    const Vector2d xy = m.path.position(s);
    const double dist = (xy - ego.head<2>()).norm();
    if (dist < 7.0 || dist > range + 5.0) continue;
    const std::uint32_t obj = add_object(objects, semantic_id::kMovingCar, m.instance, m.reflectivity);
    add_car(mesh, ground_pose(world_->terrain, xy, m.path.heading(s)), m.shape, obj, objects);
  }
}

}  // namespace segmap::sim
