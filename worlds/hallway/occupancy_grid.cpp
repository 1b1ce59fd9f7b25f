// Occupancy-grid updates and A* search (docs/hallway.md, "Path planner").
#include "worlds/hallway/occupancy_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace marie::worlds::hallway {

OccupancyGrid::OccupancyGrid(const Map& map, const GridParameters& parameters)
    : parameters_(parameters), origin_(map.bounds.min) {
  double r = parameters.resolution;
  width_ = static_cast<int>(std::ceil((map.bounds.max.x() - map.bounds.min.x()) / r));
  height_ = static_cast<int>(std::ceil((map.bounds.max.y() - map.bounds.min.y()) / r));
  seed(map);
}

void OccupancyGrid::seed(const Map& map) {
  const double r = parameters_.resolution;
  logOdds_.assign(static_cast<std::size_t>(width_) * height_, float(parameters_.freePrior));
  pending_.clear();
  for (const Wall& wall : map.walls) {
    if (wall.obstacle) continue;
    const Segment& s = wall.segment;
    int steps = std::max(1, static_cast<int>(std::ceil((s.b - s.a).norm() / (r * 0.5))));
    for (int i = 0; i <= steps; ++i) {
      int cx, cy;
      if (cellOf(s.a + (s.b - s.a) * (double(i) / steps), cx, cy))
        logOdds_[index(cx, cy)] = float(parameters_.wallPrior);
    }
  }
}

bool OccupancyGrid::cellOf(const Vec2& p, int& cx, int& cy) const {
  cx = static_cast<int>(std::floor((p.x() - origin_.x()) / parameters_.resolution));
  cy = static_cast<int>(std::floor((p.y() - origin_.y()) / parameters_.resolution));
  return cx >= 0 && cy >= 0 && cx < width_ && cy < height_;
}

namespace {

// What the cone of a reading covers: how far it reaches, and whether it
// places an arc.
struct Cone {
  bool echo;     // the reading is near enough to place its arc
  double reach;  // metres from the sensor
};

Cone coneOf(double reading, const GridParameters& p) {
  bool echo = reading <= p.mapRange;  // too far to place the arc, but free before it
  return {echo, echo ? reading + p.resolution : p.mapRange};
}

}  // namespace

void OccupancyGrid::integrate(const Pose& pose, double halfBeam, double reading, double maxRange) {
  // A beam that heard nothing says nothing: the sound may have been mirrored
  // away by the very wall it should have found.
  if (reading >= maxRange) return;
  const double reach = coneOf(reading, parameters_).reach;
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
  CellBox cells;
  cellOf(bmin, cells.x0, cells.y0);
  cellOf(bmax, cells.x1, cells.y1);
  cells.x0 = std::max(cells.x0, 0);
  cells.y0 = std::max(cells.y0, 0);
  cells.x1 = std::min(cells.x1, width_ - 1);
  cells.y1 = std::min(cells.y1, height_ - 1);
  if (cells.x0 > cells.x1 || cells.y0 > cells.y1) return;  // off the grid
  pending_.push_back({pose, halfBeam, reading, cells, {}});
}

void OccupancyGrid::settle(const CellBox& window) const {
  std::size_t kept = 0;
  for (std::size_t i = 0; i < pending_.size(); ++i) {
    PendingReading& r = pending_[i];
    if (r.cells.meets(window)) {
      apply(r, window);
      if (window.covers(r.cells)) continue;  // integrated everywhere: dropped
      r.done.push_back(window);
    }
    if (kept != i) pending_[kept] = std::move(r);
    ++kept;
  }
  pending_.resize(kept);
}

void OccupancyGrid::apply(const PendingReading& r, const CellBox& window) const {
  const double res = parameters_.resolution;
  const auto [echo, reach] = coneOf(r.reading, parameters_);
  const Vec2 o = r.pose.position();
  const int x0 = std::max(r.cells.x0, window.x0), x1 = std::min(r.cells.x1, window.x1);
  const int y0 = std::max(r.cells.y0, window.y0), y1 = std::min(r.cells.y1, window.y1);
  // Squared distances and dot products only: this runs for every wide reading.
  const double cos2 = std::cos(r.halfBeam) * std::cos(r.halfBeam);
  const double ax = std::cos(r.pose.heading), ay = std::sin(r.pose.heading);
  const double reach2 = reach * reach;
  const double arcLow2 = echo ? std::pow(std::max(0.0, r.reading - res), 2) : reach2 + 1;
  const double arcHigh2 = echo ? std::pow(r.reading + res, 2) : reach2 + 1;
  const float hit = float(parameters_.hitUpdate), pass = float(parameters_.passUpdate);
  const float bound = float(parameters_.clampLogOdds);
  for (int cy = y0; cy <= y1; ++cy) {
    const double dy = origin_.y() + (cy + 0.5) * res - o.y();
    float* row = &logOdds_[index(0, cy)];
    for (int cx = x0; cx <= x1; ++cx) {
      const double dx = origin_.x() + (cx + 0.5) * res - o.x();
      const double d2 = dx * dx + dy * dy;
      if (d2 > reach2 || d2 < 1e-12) continue;
      const double along = dx * ax + dy * ay;
      if (along <= 0 || along * along < cos2 * d2) continue;  // outside the cone
      if (!r.done.empty() && std::any_of(r.done.begin(), r.done.end(),
                                         [&](const CellBox& b) { return b.holds(cx, cy); }))
        continue;  // updated by this reading before
      float& cell = row[cx];
      if (d2 >= arcLow2 && d2 <= arcHigh2)
        cell = std::min(bound, cell + hit);
      else if (d2 < arcLow2)
        cell = std::max(-bound, cell + pass);
    }
  }
}

std::vector<Vec2> OccupancyGrid::planPath(const Vec2& from, const Vec2& to) const {
  int sx, sy, gx, gy;
  if (!cellOf(from, sx, sy) || !cellOf(to, gx, gy)) return {};
  // Search a window around start and goal: a path that leaves it by more
  // than a few metres is no path the driver should take.
  const int margin = static_cast<int>(std::ceil(kSearchMargin / parameters_.resolution));
  const int wx0 = std::max(0, std::min(sx, gx) - margin),
            wy0 = std::max(0, std::min(sy, gy) - margin);
  const int wx1 = std::min(width_ - 1, std::max(sx, gx) + margin);
  const int wy1 = std::min(height_ - 1, std::max(sy, gy) + margin);
  const int w = wx1 - wx0 + 1, h = wy1 - wy0 + 1;
  auto local = [&](int x, int y) { return static_cast<std::size_t>(y - wy0) * w + (x - wx0); };

  // Grow the occupied cells by the inflation radius (from just outside the
  // window too, so that walls at its edge still count).
  const int reach = static_cast<int>(std::ceil(parameters_.inflation / parameters_.resolution));
  const double reach2 = std::pow(parameters_.inflation / parameters_.resolution, 2);
  // The disc, row by row: how far it reaches either side at each offset.
  std::vector<int> halfSpan(2 * reach + 1);
  for (int dy = -reach; dy <= reach; ++dy) {
    int dx = 0;
    while (dx < reach && (dx + 1) * (dx + 1) + dy * dy <= reach2) ++dx;
    halfSpan[dy + reach] = dy * dy <= reach2 ? dx : -1;
  }
  const CellBox read{std::max(0, wx0 - reach), std::max(0, wy0 - reach),
                     std::min(width_ - 1, wx1 + reach), std::min(height_ - 1, wy1 + reach)};
  settle(read);
  blocked_.assign(static_cast<std::size_t>(w) * h, 0);
  for (int cy = read.y0; cy <= read.y1; ++cy) {
    for (int cx = read.x0; cx <= read.x1; ++cx) {
      if (logOdds_[index(cx, cy)] <= 0) continue;
      for (int y = std::max(wy0, cy - reach); y <= std::min(wy1, cy + reach); ++y) {
        const int half = halfSpan[y - cy + reach];
        const int x0 = std::max(wx0, cx - half), x1 = std::min(wx1, cx + half);
        if (x0 <= x1) std::fill(&blocked_[local(x0, y)], &blocked_[local(x1, y)] + 1, 1);
      }
    }
  }
  blocked_[local(sx, sy)] = 0;
  // A goal the inflated map covers (an echo arc next to it, an estimate a
  // little off) is replaced by the nearest free cell within goalSlack.
  bool goalMoved = false;
  if (blocked_[local(gx, gy)]) {
    const int slack = static_cast<int>(std::floor(parameters_.goalSlack / parameters_.resolution));
    int bestX = -1, bestY = -1, bestD2 = slack * slack + 1;
    for (int y = std::max(wy0, gy - slack); y <= std::min(wy1, gy + slack); ++y) {
      for (int x = std::max(wx0, gx - slack); x <= std::min(wx1, gx + slack); ++x) {
        int d2 = (x - gx) * (x - gx) + (y - gy) * (y - gy);
        if (d2 < bestD2 && !blocked_[local(x, y)]) {
          bestD2 = d2;
          bestX = x;
          bestY = y;
        }
      }
    }
    if (bestX < 0) return {};
    gx = bestX;
    gy = bestY;
    goalMoved = true;
  }

  const double diagonal = std::sqrt(2.0);
  auto heuristic = [&](int x, int y) {  // octile distance
    int dx = std::abs(x - gx), dy = std::abs(y - gy);
    return (dx + dy) + (diagonal - 2) * std::min(dx, dy);
  };
  const std::size_t n = blocked_.size();
  cost_.assign(n, std::numeric_limits<double>::infinity());
  cameFrom_.assign(n, -1);
  closed_.assign(n, 0);
  using Entry = std::pair<double, std::int32_t>;  // f, cell in the window
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
  const std::size_t start = local(sx, sy), goal = local(gx, gy);
  cost_[start] = 0;
  open.push({heuristic(sx, sy), static_cast<std::int32_t>(start)});
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!open.empty()) {
    auto [f, cell] = open.top();
    open.pop();
    if (closed_[cell]) continue;
    closed_[cell] = 1;
    if (static_cast<std::size_t>(cell) == goal) break;
    int x = wx0 + cell % w, y = wy0 + cell / w;
    for (int k = 0; k < 8; ++k) {
      int nx = x + kDx[k], ny = y + kDy[k];
      if (nx < wx0 || ny < wy0 || nx > wx1 || ny > wy1) continue;
      std::size_t next = local(nx, ny);
      if (blocked_[next] || closed_[next]) continue;
      // No corner cutting: a diagonal step needs both side cells free.
      if (k >= 4 && (blocked_[local(nx, y)] || blocked_[local(x, ny)])) continue;
      double c = cost_[cell] + (k < 4 ? 1.0 : diagonal);
      if (c < cost_[next]) {
        cost_[next] = c;
        cameFrom_[next] = cell;
        open.push({c + heuristic(nx, ny), static_cast<std::int32_t>(next)});
      }
    }
  }
  if (!closed_[goal]) return {};
  std::vector<Vec2> path;
  for (std::int32_t c = static_cast<std::int32_t>(goal); c != -1; c = cameFrom_[c])
    path.push_back(cellCentre(wx0 + c % w, wy0 + c / w));
  std::reverse(path.begin(), path.end());
  if (path.size() == 1) path.push_back(goalMoved ? path.front() : to);
  path.front() = from;
  if (!goalMoved) path.back() = to;
  return path;
}

}  // namespace marie::worlds::hallway
