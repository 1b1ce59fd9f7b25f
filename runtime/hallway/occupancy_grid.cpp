// Occupancy-grid updates and A* search (docs/hallway.md, "Path planner").
#include "runtime/hallway/occupancy_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace marie::runtime::hallway {

OccupancyGrid::OccupancyGrid(const Map& map, const GridParameters& parameters)
    : parameters_(parameters), origin_(map.bounds.min) {
  double r = parameters.resolution;
  width_ = static_cast<int>(std::ceil((map.bounds.max.x() - map.bounds.min.x()) / r));
  height_ = static_cast<int>(std::ceil((map.bounds.max.y() - map.bounds.min.y()) / r));
  logOdds_.assign(static_cast<std::size_t>(width_) * height_, float(parameters.freePrior));
  for (const Wall& wall : map.walls) {
    if (wall.obstacle) continue;
    const Segment& s = wall.segment;
    int steps = std::max(1, static_cast<int>(std::ceil((s.b - s.a).norm() / (r * 0.5))));
    for (int i = 0; i <= steps; ++i) {
      int cx, cy;
      if (cellOf(s.a + (s.b - s.a) * (double(i) / steps), cx, cy))
        logOdds_[index(cx, cy)] = float(parameters.wallPrior);
    }
  }
}

bool OccupancyGrid::cellOf(const Vec2& p, int& cx, int& cy) const {
  cx = static_cast<int>(std::floor((p.x() - origin_.x()) / parameters_.resolution));
  cy = static_cast<int>(std::floor((p.y() - origin_.y()) / parameters_.resolution));
  return cx >= 0 && cy >= 0 && cx < width_ && cy < height_;
}

void OccupancyGrid::integrate(const Pose& pose, double halfBeam, double reading, double maxRange) {
  // A beam that heard nothing says nothing: the sound may have been mirrored
  // away by the very wall it should have found.
  if (reading >= maxRange) return;
  const double res = parameters_.resolution;
  bool echo = reading <= parameters_.mapRange;  // too far to place the arc, but free before it
  double reach = echo ? reading + res : parameters_.mapRange;
  // Visit the cells of the cone's bounding box.
  Vec2 o = pose.position();
  double lo = pose.heading - halfBeam, hi = pose.heading + halfBeam;
  Vec2 corners[3] = {o, o + reach * Vec2(std::cos(lo), std::sin(lo)),
                     o + reach * Vec2(std::cos(hi), std::sin(hi))};
  Vec2 bmin = corners[0], bmax = corners[0];
  for (const Vec2& c : corners) {
    bmin = bmin.cwiseMin(c);
    bmax = bmax.cwiseMax(c);
  }
  Vec2 tip = o + reach * Vec2(std::cos(pose.heading), std::sin(pose.heading));
  bmin = bmin.cwiseMin(tip);
  bmax = bmax.cwiseMax(tip);
  int x0, y0, x1, y1;
  cellOf(bmin, x0, y0);
  cellOf(bmax, x1, y1);
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, width_ - 1);
  y1 = std::min(y1, height_ - 1);
  const double cosHalf = std::cos(halfBeam);
  const Vec2 axis{std::cos(pose.heading), std::sin(pose.heading)};
  const float bound = float(parameters_.clampLogOdds);
  for (int cy = y0; cy <= y1; ++cy) {
    for (int cx = x0; cx <= x1; ++cx) {
      Vec2 d = cellCentre(cx, cy) - o;
      double dist = d.norm();
      if (dist < 1e-9 || dist > reach) continue;
      if (d.dot(axis) < cosHalf * dist) continue;  // outside the cone
      float& cell = logOdds_[index(cx, cy)];
      if (echo && std::abs(dist - reading) <= res)
        cell = std::min(bound, cell + float(parameters_.hitUpdate));
      else if (!echo || dist < reading - res)
        cell = std::max(-bound, cell + float(parameters_.passUpdate));
    }
  }
}

std::vector<Vec2> OccupancyGrid::planPath(const Vec2& from, const Vec2& to) const {
  int sx, sy, gx, gy;
  if (!cellOf(from, sx, sy) || !cellOf(to, gx, gy)) return {};
  // Grow the occupied cells by the inflation radius.
  const int reach = static_cast<int>(std::ceil(parameters_.inflation / parameters_.resolution));
  const double reach2 = std::pow(parameters_.inflation / parameters_.resolution, 2);
  std::vector<std::uint8_t> blocked(logOdds_.size(), 0);
  for (int cy = 0; cy < height_; ++cy) {
    for (int cx = 0; cx < width_; ++cx) {
      if (!occupied(cx, cy)) continue;
      for (int dy = -reach; dy <= reach; ++dy) {
        int y = cy + dy;
        if (y < 0 || y >= height_) continue;
        for (int dx = -reach; dx <= reach; ++dx) {
          int x = cx + dx;
          if (x < 0 || x >= width_ || dx * dx + dy * dy > reach2) continue;
          blocked[index(x, y)] = 1;
        }
      }
    }
  }
  if (blocked[index(gx, gy)]) return {};
  blocked[index(sx, sy)] = 0;

  const double diagonal = std::sqrt(2.0);
  auto heuristic = [&](int x, int y) {  // octile distance
    int dx = std::abs(x - gx), dy = std::abs(y - gy);
    return (dx + dy) + (diagonal - 2) * std::min(dx, dy);
  };
  const std::size_t n = logOdds_.size();
  std::vector<double> cost(n, std::numeric_limits<double>::infinity());
  std::vector<std::int32_t> cameFrom(n, -1);
  std::vector<std::uint8_t> closed(n, 0);
  using Entry = std::pair<double, std::int32_t>;  // f, cell
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
  std::size_t start = index(sx, sy), goal = index(gx, gy);
  cost[start] = 0;
  open.push({heuristic(sx, sy), static_cast<std::int32_t>(start)});
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!open.empty()) {
    auto [f, cell] = open.top();
    open.pop();
    if (closed[cell]) continue;
    closed[cell] = 1;
    if (static_cast<std::size_t>(cell) == goal) break;
    int x = cell % width_, y = cell / width_;
    for (int k = 0; k < 8; ++k) {
      int nx = x + kDx[k], ny = y + kDy[k];
      if (nx < 0 || ny < 0 || nx >= width_ || ny >= height_) continue;
      std::size_t next = index(nx, ny);
      if (blocked[next] || closed[next]) continue;
      // No corner cutting: a diagonal step needs both side cells free.
      if (k >= 4 && (blocked[index(x + kDx[k], y)] || blocked[index(x, y + kDy[k])])) continue;
      double c = cost[cell] + (k < 4 ? 1.0 : diagonal);
      if (c < cost[next]) {
        cost[next] = c;
        cameFrom[next] = cell;
        open.push({c + heuristic(nx, ny), static_cast<std::int32_t>(next)});
      }
    }
  }
  if (!closed[goal]) return {};
  std::vector<Vec2> path;
  for (std::int32_t c = static_cast<std::int32_t>(goal); c != -1; c = cameFrom[c])
    path.push_back(cellCentre(c % width_, c / width_));
  std::reverse(path.begin(), path.end());
  if (path.size() == 1) path.push_back(to);
  path.front() = from;
  path.back() = to;
  return path;
}

}  // namespace marie::runtime::hallway
