// The hallway map: wall segments with their material, named points, named
// regions and obstacles, read from a small text format (docs/hallway.md), and
// a bucket index over the segments for fast ray casts and collision tests.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "worlds/hallway/geometry.hpp"

namespace marie::worlds::hallway {

enum class Material : std::uint8_t { Brick, Plaster, Wood, Glass, Metal };
inline constexpr int kMaterialCount = 5;

std::string_view materialName(Material material);
std::optional<Material> materialFromName(std::string_view name);

struct Wall {
  Segment segment;
  Material material;
  bool obstacle = false;  // an edge of an obstacle box rather than of a wall
  Vec2 unit{1, 0};        // along the segment, set by Map::index()
};

struct NamedPoint {
  std::string name;
  Pose pose;  // heading in radians; 0 when the file gives none
};

struct Region {
  std::string name;
  Rect rect;
};

struct Obstacle {
  std::string label;  // what it is (`extinguisher`, `column`, ...)
  Rect rect;
  Material material;
};

class Map {
 public:
  std::vector<Wall> walls;  // obstacle boxes contribute their four edges
  std::vector<NamedPoint> points;
  std::vector<Region> regions;
  std::vector<Obstacle> obstacles;
  Rect bounds{{0, 0}, {0, 0}};  // of every wall, point and region

  const NamedPoint* point(std::string_view name) const;
  // The name of the first region holding p, or empty.
  std::string_view regionOf(const Vec2& p) const;

  // Builds the bucket index; call after the walls are complete.
  void index();

  struct Hit {
    double range;
    std::uint32_t wall;
  };
  // The nearest wall a ray meets within maxRange.
  std::optional<Hit> castRay(const Vec2& origin, const Vec2& direction, double maxRange) const;
  // Whether a segment touches any wall.
  bool touches(const Segment& s) const;
  // The distance from the rectangle [-rear, front] x [-halfWidth, halfWidth]
  // of a robot at `pose` to the nearest wall, or `margin` when none is nearer.
  double clearance(const Pose& pose, const Footprint& footprint, double margin) const;

 private:
  // Walls by square bucket: every bucket lists the walls that pass within it.
  struct Buckets {
    double size = 1;  // metres per side
    Vec2 origin{0, 0};
    int columns = 0, rows = 0;
    std::vector<std::uint32_t> start;  // columns*rows+1 offsets into `walls`
    std::vector<std::uint32_t> walls;

    void build(const std::vector<Wall>& all, const Rect& bounds, double bucketSize);
    int column(double x) const;
    int row(double y) const;
  };
  // Long rays cross fewer buckets when they are large; the contact test, of
  // short segments, tests fewer walls when they are small.
  static constexpr double kRayBucket = 1.0;
  static constexpr double kContactBucket = 0.5;
  Buckets rayBuckets_, contactBuckets_;
  struct RayWall {
    double ax, ay, ex, ey;  // a wall's start and edge, packed for the ray cast
  };
  std::vector<RayWall> rayWalls_;
  mutable std::vector<std::uint32_t> visitMark_;  // per wall: the query that last tested it
  mutable std::uint32_t query_ = 0;
  void beginQuery() const;  // a new query_: every wall unvisited
};

// Parses a map; throws WorldError naming `path:line` on a malformed line.
Map parseMap(std::string_view text, const std::string& path);
// A map file larger than this is refused before it is read (docs/worlds.md):
// real maps are a few kilobytes, and the whole file is held in memory.
inline constexpr std::size_t kMaxMapBytes = std::size_t{64} << 20;

// Reads and parses a map file; throws WorldError when it cannot be read: it
// does not exist, is not a regular file (a FIFO, a device) or is larger
// than kMaxMapBytes.
Map loadMap(const std::string& path);

}  // namespace marie::worlds::hallway
