// What a simulated world shows of a run beyond its sensor flags: the roles of
// its operations, its map as a picture, the robot's true path, collisions and
// readings. An optional capability of World (World::observable()), in plain
// data, so that studies and pictures of runs (docs/experiment.md) need none
// of a world's own types.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/trace.hpp"  // Millis

namespace marie::runtime {

// A point of the world's plane, in metres (x east, y north).
struct MapPoint {
  double x = 0;
  double y = 0;
};

// An axis-aligned rectangle, in metres.
struct MapRect {
  MapPoint min;
  MapPoint max;
};

// Which of a world's operations and flags play the parts a trial is
// classified by (docs/experiment.md, "What a trial records"), by name.
struct ModuleRoles {
  std::vector<std::string> pathPlanners;   // plan a path; fail when there is none
  std::vector<std::string> drivers;        // drive along the planned path
  std::vector<std::string> terminalFlags;  // sensors after whose rise nothing repairs the run
};

// A world's map as a picture, drawn in this order: areas, blocks, lines, places.
struct MapDrawing {
  // What a line or block is made of, with its colour: the legend, in order.
  struct Style {
    std::string name;
    std::string colour;  // a CSS colour
  };
  struct Area {  // a named region, drawn dashed
    std::string name;
    MapRect rect;
  };
  struct Block {  // a filled box: an obstacle
    std::string label;
    MapRect rect;
    std::size_t style = 0;  // index into `styles`
  };
  struct Line {  // a wall
    MapPoint a, b;
    std::size_t style = 0;
  };
  struct Place {  // a named point
    std::string name;
    MapPoint at;
    bool start = false;  // where runs begin
  };
  MapRect bounds;  // holds everything drawn
  std::vector<Style> styles;
  std::vector<Area> areas;
  std::vector<Block> blocks;
  std::vector<Line> lines;
  std::vector<Place> places;
};

// The robot's position at one time: where it was and where it believed it was.
struct PathSample {
  Millis t = 0;
  MapPoint truth;
  MapPoint estimate;  // dead-reckoned
};

// One range reading, placed in the world from the true pose.
struct RangeEcho {
  Millis t = 0;
  MapPoint from;          // the sensor
  MapPoint to;            // where the reading ended along the sensor's axis
  bool wide = false;      // a wide beam (obstacles, the map) or a narrow one (walls)
  bool maxRange = false;  // nothing answered within the sensor's range
};

// Returned by World::observable(); owned by the world and valid while it is.
class Observable {
 public:
  virtual ~Observable() = default;

  virtual const ModuleRoles& roles() const = 0;
  virtual const MapDrawing& map() const = 0;
  // The name of the first region of the map holding `p`, or empty.
  virtual std::string_view regionOf(MapPoint p) const = 0;

  // The run so far.
  virtual MapPoint truePosition() const = 0;
  // The robot's true position when it first touched a wall or an obstacle.
  virtual std::optional<MapPoint> collision() const = 0;
  // Sampled at the world's sensor cycle, from the start, in time order.
  virtual std::vector<PathSample> trajectory() const = 0;
  // Range readings are kept only once asked for, since a run has many.
  virtual void recordEchoes(bool on) = 0;
  virtual std::vector<RangeEcho> echoes() const = 0;
};

}  // namespace marie::runtime
