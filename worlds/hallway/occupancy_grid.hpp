// The robot's occupancy grid (log-odds, seeded from the floor plan and
// updated from wide-beam readings) and the A* path planner over it.
#pragma once

#include <cstdint>
#include <vector>

#include "worlds/hallway/map.hpp"

namespace marie::worlds::hallway {

struct GridParameters {
  double resolution = 0.1;    // metres per cell
  double wallPrior = 2.0;     // log-odds of a cell on the floor plan's walls
  double freePrior = -0.5;    // log-odds elsewhere: free on the plan, but furniture moves
  double hitUpdate = 0.85;    // added on the arc of an echo
  double passUpdate = -0.4;   // added inside the cone before the echo
  double clampLogOdds = 2.0;  // bound, so that the map can change its mind
  double mapRange = 3.0;      // readings are trusted this far
  double inflation = 0.40;    // half the chair's width and most of a cell: 4 cells
  double goalSlack = 0.3;     // a covered goal moves to a free cell this near
};

class OccupancyGrid {
 public:
  OccupancyGrid() = default;
  // Seeded from the walls of the floor plan (not from obstacles: those the
  // robot has to find with its sonars).
  OccupancyGrid(const Map& map, const GridParameters& parameters);
  // Back to the floor plan of `map` (the one it was made from), every reading
  // forgotten; in place, so that a new run needs no new memory.
  void seed(const Map& map);

  // Integrates one reading of a sensor at `pose` with half beam width halfBeam:
  // free inside the cone up to the reading (at most mapRange), occupied on its
  // arc. A reading at maxRange (no echo) is ignored.
  //
  // The update is made when a cell under the cone is first looked at: most
  // readings fall where no later search looks. Every cell still receives
  // every reading that covers it, in the order they came.
  void integrate(const Pose& pose, double halfBeam, double reading, double maxRange);

  bool occupied(int cx, int cy) const { return logOdds(cx, cy) > 0; }
  double logOdds(int cx, int cy) const {
    if (!pending_.empty()) settleAll();
    return logOdds_[index(cx, cy)];
  }
  int width() const { return width_; }
  int height() const { return height_; }
  const GridParameters& parameters() const { return parameters_; }
  Vec2 origin() const { return origin_; }
  Vec2 cellCentre(int cx, int cy) const {
    return origin_ + Vec2((cx + 0.5) * parameters_.resolution, (cy + 0.5) * parameters_.resolution);
  }
  bool cellOf(const Vec2& p, int& cx, int& cy) const;

  // A* (8-connected, octile heuristic) over the occupied cells grown by the
  // inflation radius. The start cell is always usable (the robot stands
  // there); returns the path's cell centres from start to goal, empty when
  // there is no path.
  std::vector<Vec2> planPath(const Vec2& from, const Vec2& to) const;

  // Marks cells as occupied directly (tests).
  void setLogOdds(int cx, int cy, double value) {
    settleAll();
    logOdds_[index(cx, cy)] = value;
  }

 private:
  struct CellBox {
    int x0, y0, x1, y1;  // inclusive
    bool meets(const CellBox& o) const {
      return x0 <= o.x1 && o.x0 <= x1 && y0 <= o.y1 && o.y0 <= y1;
    }
    bool covers(const CellBox& o) const {
      return x0 <= o.x0 && o.x1 <= x1 && y0 <= o.y0 && o.y1 <= y1;
    }
    bool holds(int x, int y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
  };
  struct PendingReading {
    Pose pose;
    double halfBeam;
    double reading;
    CellBox cells;              // the cone's bounding box, within the grid
    std::vector<CellBox> done;  // windows it has been integrated in already
  };
  // Integrates the pending readings in the cells of `window`, in order.
  void settle(const CellBox& window) const;
  void settleAll() const { settle({0, 0, width_ - 1, height_ - 1}); }
  // One reading's update of the cells of `window` it covers, except those of
  // the windows it was integrated in before.
  void apply(const PendingReading& r, const CellBox& window) const;

  std::size_t index(int cx, int cy) const { return static_cast<std::size_t>(cy) * width_ + cx; }
  static constexpr double kSearchMargin = 3.0;  // metres around start and goal

  GridParameters parameters_;
  Vec2 origin_{0, 0};
  int width_ = 0, height_ = 0;
  // Updated lazily by settle(), from const readers too.
  mutable std::vector<float> logOdds_;
  mutable std::vector<PendingReading> pending_;
  // Scratch space of planPath, kept between calls.
  mutable std::vector<std::uint8_t> blocked_, closed_;
  mutable std::vector<double> cost_;
  mutable std::vector<std::int32_t> cameFrom_;
};

}  // namespace marie::worlds::hallway
