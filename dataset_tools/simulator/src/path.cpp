// Smooth lane-following paths through a route of intersections.

#include <algorithm>
#include <cmath>

#include "segmap/common/error.hpp"
#include "segmap/sim/drive.hpp"

namespace segmap::sim {

using Eigen::Vector2d;

int direction(const Node& a, const Node& b) {
  const Node d = b - a;
  if (d.x() > 0) return 0;
  if (d.y() > 0) return 1;
  if (d.x() < 0) return 2;
  return 3;
}

Path Path::through(const StreetGrid& grid, const std::vector<Node>& route, double lane, double radius,
                   double transition) {
  if (route.size() < 2) throw ConfigError("a drive needs at least two intersections");
  auto pos = [&](const Node& n) { return grid.node(n.x(), n.y()); };
  auto right = [](const Vector2d& d) { return Vector2d(d.y(), -d.x()); };
  // Corner points of the lane polyline: the offset lines meet at each interior node.
  std::vector<Vector2d> corners;
  std::vector<Vector2d> dirs;
  for (std::size_t k = 0; k + 1 < route.size(); ++k) dirs.push_back((pos(route[k + 1]) - pos(route[k])).normalized());
  corners.push_back(pos(route.front()) + lane * right(dirs.front()));
  for (std::size_t k = 1; k + 1 < route.size(); ++k) {
    const Vector2d& a = dirs[k - 1];
    const Vector2d& b = dirs[k];
    if (a.dot(b) < -0.5) throw ConfigError("a drive route makes a U-turn");
    corners.push_back(pos(route[k]) + lane * (std::abs(a.dot(b)) > 0.5 ? right(a) : Vector2d(right(a) + right(b))));
  }
  corners.push_back(pos(route.back()) + lane * right(dirs.back()));

  Path p;
  Vector2d cur = corners.front();
  for (std::size_t k = 0; k + 1 < corners.size(); ++k) {
    const Vector2d& a = dirs[k];
    const bool turn_at_end = k + 2 < corners.size() && std::abs(a.dot(dirs[k + 1])) < 0.5;
    const Vector2d end = turn_at_end ? Vector2d(corners[k + 1] - radius * a) : corners[k + 1];
    Piece line;
    line.p0 = cur;
    line.a = a;
    line.length = std::max(0.0, (end - cur).dot(a));
    p.pieces_.push_back(line);
    cur = end;
    if (turn_at_end) {
      const Vector2d& b = dirs[k + 1];
      Piece arc;
      arc.arc = true;
      arc.a = a;
      arc.b = b;
      arc.radius = radius;
      arc.centre = corners[k + 1] - radius * a + radius * b;
      arc.length = radius * M_PI / 2;
      p.pieces_.push_back(arc);
      cur = corners[k + 1] + radius * b;
    }
  }
  double s = 0;
  for (const auto& pc : p.pieces_) p.cumulative_.push_back(s += pc.length);
  p.transition_ = transition;
  return p;
}

std::size_t Path::piece_at(double s) const {
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), s);
  return std::min<std::size_t>(static_cast<std::size_t>(it - cumulative_.begin()), pieces_.size() - 1);
}

Vector2d Path::raw_position(double s) const {
  if (s < 0) return pieces_.front().p0 + s * pieces_.front().a;
  const double total = length();
  if (s > total) {
    const Piece& pc = pieces_.back();
    return raw_position(total) + (s - total) * (pc.arc ? pc.b : pc.a);
  }
  const std::size_t k = piece_at(s);
  const Piece& pc = pieces_[k];
  const double u = std::clamp(s - (cumulative_[k] - pc.length), 0.0, pc.length);
  if (!pc.arc) return pc.p0 + u * pc.a;
  const double phi = u / pc.radius;
  return pc.centre - pc.b * pc.radius * std::cos(phi) + pc.a * pc.radius * std::sin(phi);
}

Vector2d Path::position(double s) const {
  if (transition_ <= 0) return raw_position(std::clamp(s, 0.0, length()));
  // The mean of the polyline over [s - T/2, s + T/2] (Simpson's rule, 16 intervals: the polyline is
  // smooth within a piece and C1 across pieces, so this is exact to well below a millimetre).
  constexpr int kN = 16;
  const double h = transition_ / kN, s0 = s - 0.5 * transition_;
  Vector2d sum = raw_position(s0) + raw_position(s0 + transition_);
  for (int i = 1; i < kN; ++i) sum += (i % 2 ? 4.0 : 2.0) * raw_position(s0 + i * h);
  return sum / (3.0 * kN);
}

double Path::heading(double s) const {
  if (transition_ > 0) {  // the derivative of the mean: the chord of the averaging window
    const Vector2d d = raw_position(s + 0.5 * transition_) - raw_position(s - 0.5 * transition_);
    return std::atan2(d.y(), d.x());
  }
  const std::size_t k = piece_at(s);
  const Piece& pc = pieces_[k];
  Vector2d t = pc.a;
  if (pc.arc) {
    const double phi = std::clamp(s - (cumulative_[k] - pc.length), 0.0, pc.length) / pc.radius;
    t = pc.b * std::sin(phi) + pc.a * std::cos(phi);
  }
  return std::atan2(t.y(), t.x());
}

bool Path::in_turn(double s) const { return pieces_[piece_at(s)].arc; }

}  // namespace segmap::sim
