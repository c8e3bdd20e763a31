// Routes through the street grid: legal shortest legs (no U-turns) and the loop
// patterns that make a drive revisit places in the same or the opposite direction.

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <sstream>

#include "segmap/common/error.hpp"
#include "segmap/sim/drive.hpp"
#include "segmap/sim/random.hpp"

namespace segmap::sim {

namespace {

const Node kStep[4] = {Node(1, 0), Node(0, 1), Node(-1, 0), Node(0, -1)};

bool inside(const StreetGrid& g, const Node& n) { return n.x() >= 0 && n.y() >= 0 && n.x() < g.nx() && n.y() < g.ny(); }

double route_length(const StreetGrid& g, const std::vector<Node>& r) {
  double len = 0;
  for (std::size_t k = 1; k < r.size(); ++k) len += (g.node(r[k].x(), r[k].y()) - g.node(r[k - 1].x(), r[k - 1].y())).norm();
  return len;
}

struct Loop {
  Node lo, hi;
  bool ccw = true;
};

std::vector<Node> loop_nodes(const Loop& l, bool ccw) {
  std::vector<Node> v;
  for (int i = l.lo.x(); i < l.hi.x(); ++i) v.emplace_back(i, l.lo.y());
  for (int j = l.lo.y(); j < l.hi.y(); ++j) v.emplace_back(l.hi.x(), j);
  for (int i = l.hi.x(); i > l.lo.x(); --i) v.emplace_back(i, l.hi.y());
  for (int j = l.hi.y(); j > l.lo.y(); --j) v.emplace_back(l.lo.x(), j);
  v.push_back(l.lo);
  if (!ccw) std::reverse(v.begin(), v.end());
  return v;  // starts and ends at lo
}

}  // namespace

std::vector<Node> plan_leg(const StreetGrid& grid, const Node& from, int heading_in, const Node& to,
                           int forbidden_arrival) {
  if (from == to && heading_in != forbidden_arrival) return {};
  const int W = grid.nx(), H = grid.ny();
  auto id = [&](const Node& n, int d) { return (n.y() * W + n.x()) * 5 + d; };
  const std::size_t N = static_cast<std::size_t>(W * H * 5);
  std::vector<double> dist(N, std::numeric_limits<double>::infinity());
  std::vector<int> prev(N, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  const int start = id(from, heading_in < 0 ? 4 : heading_in);
  dist[static_cast<std::size_t>(start)] = 0;
  q.push({0.0, start});
  int goal = -1;
  while (!q.empty()) {
    const auto [d, s] = q.top();
    q.pop();
    if (d > dist[static_cast<std::size_t>(s)]) continue;
    const int cell = s / 5, arr = s % 5;
    const Node n(cell % W, cell / W);
    if (s != start && n == to && arr != forbidden_arrival) {
      goal = s;
      break;
    }
    for (int k = 0; k < 4; ++k) {
      if (arr < 4 && k == (arr + 2) % 4) continue;  // no U-turns
      const Node m = n + kStep[k];
      if (!inside(grid, m)) continue;
      const double nd = d + (grid.node(m.x(), m.y()) - grid.node(n.x(), n.y())).norm();
      const int t = id(m, k);
      if (nd < dist[static_cast<std::size_t>(t)]) {
        dist[static_cast<std::size_t>(t)] = nd;
        prev[static_cast<std::size_t>(t)] = s;
        q.push({nd, t});
      }
    }
  }
  if (goal < 0) throw ConfigError("no legal route to an intersection (is the street grid at least 1 x 1 blocks?)");
  std::vector<Node> path;
  for (int s = goal; s != start && s >= 0; s = prev[static_cast<std::size_t>(s)]) path.emplace_back((s / 5) % W, (s / 5) / W);
  std::reverse(path.begin(), path.end());
  return path;
}

std::vector<Node> parse_waypoints(const std::string& text, const StreetGrid& grid) {
  std::vector<Node> v;
  std::istringstream in(text);
  std::string item;
  while (in >> item) {
    int i = 0, j = 0;
    char comma = 0, extra = 0;
    std::istringstream is(item);
    if (!(is >> i >> comma >> j) || comma != ',' || (is >> extra))
      throw ConfigError("drive.waypoints: '" + item + "' is not 'i,j'");
    if (!inside(grid, Node(i, j)))
      throw ConfigError("drive.waypoints: intersection " + item + " is off the grid (0 <= i < " + std::to_string(grid.nx()) +
                        ", 0 <= j < " + std::to_string(grid.ny()) + ")");
    v.emplace_back(i, j);
  }
  if (v.size() < 2) throw ConfigError("drive.waypoints needs at least two intersections 'i,j i,j'");
  return v;
}

std::vector<Node> plan_route(const StreetGrid& grid, const DriveConfig& cfg, std::uint64_t seed) {
  std::vector<Node> route;
  auto extend = [&](const Node& to, int forbidden) {
    const int heading = route.size() < 2 ? -1 : direction(route[route.size() - 2], route.back());
    for (const Node& n : plan_leg(grid, route.back(), heading, to, forbidden)) route.push_back(n);
  };
  if (cfg.pattern == "waypoints") {
    const auto wp = parse_waypoints(cfg.waypoints, grid);
    route.push_back(wp.front());
    for (std::size_t k = 1; k < wp.size(); ++k) extend(wp[k], -1);
    return route;
  }
  Rng rng(seed);
  const int bx = grid.nx() - 1, by = grid.ny() - 1;
  std::vector<Loop> loops(static_cast<std::size_t>(cfg.loops));
  for (auto& l : loops) {
    const int w = rng.integer(1, std::max(1, (bx + 1) / 2)), h = rng.integer(1, std::max(1, (by + 1) / 2));
    l.lo = Node(rng.integer(0, bx - w), rng.integer(0, by - h));
    l.hi = l.lo + Node(w, h);
    l.ccw = rng.chance(0.5);
  }
  const bool reverse = cfg.pattern == "reverse";
  std::size_t cur = 0;
  route.push_back(loops[0].lo);
  while (route_length(grid, route) < cfg.length_m + 50.0) {
    Loop& l = loops[cur];
    const auto nodes = loop_nodes(l, l.ccw);
    // Arrive at the loop's first corner without having to U-turn into it.
    extend(nodes.front(), (direction(nodes[0], nodes[1]) + 2) % 4);
    route.insert(route.end(), nodes.begin() + 1, nodes.end());
    if (reverse) l.ccw = !l.ccw;
    if (loops.size() > 1) {
      std::size_t next = cur;
      while (next == cur) next = static_cast<std::size_t>(rng.integer(0, static_cast<int>(loops.size()) - 1));
      cur = next;
    }
  }
  return route;
}

}  // namespace segmap::sim
