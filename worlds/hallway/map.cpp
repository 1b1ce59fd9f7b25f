// Reading the map format and querying the map (ray casts, contact tests).
#include "worlds/hallway/map.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "diagnostics/file_read.hpp"
#include "worlds/world.hpp"

namespace marie::worlds::hallway {

namespace {

constexpr std::string_view kMaterialNames[kMaterialCount] = {"brick", "plaster", "wood", "glass",
                                                             "metal"};

[[noreturn]] void fail(const std::string& path, int line, const std::string& message) {
  throw WorldError(path + ":" + std::to_string(line) + ": " + message);
}

// The whitespace-separated words of a line, without its `#` comment.
std::vector<std::string> words(std::string_view line) {
  if (auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
  std::vector<std::string> out;
  std::istringstream in{std::string(line)};
  for (std::string word; in >> word;) out.push_back(word);
  return out;
}

class LineReader {
 public:
  LineReader(const std::vector<std::string>& words, const std::string& path, int line)
      : words_(words), path_(path), line_(line) {}

  [[noreturn]] void fail(const std::string& message) const { hallway::fail(path_, line_, message); }

  double number(std::size_t i, const char* what) const {
    if (i >= words_.size()) fail(std::string("missing ") + what + " after `" + words_[0] + "`");
    const std::string& w = words_[i];
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(w, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != w.size() || !std::isfinite(value))
      fail("expected a number for " + std::string(what) + ", found `" + w + "`");
    if (std::abs(value) > 1e4) fail(std::string(what) + " `" + w + "` is beyond 10 km");
    return value;
  }
  const std::string& word(std::size_t i, const char* what) const {
    if (i >= words_.size()) fail(std::string("missing ") + what + " after `" + words_[0] + "`");
    return words_[i];
  }
  Material material(std::size_t i) const {
    const std::string& w = word(i, "material");
    if (auto m = materialFromName(w)) return *m;
    fail("unknown material `" + w + "`; expected brick, plaster, wood, glass or metal");
  }
  Rect rect(std::size_t i) const {
    double x1 = number(i, "x1"), y1 = number(i + 1, "y1");
    double x2 = number(i + 2, "x2"), y2 = number(i + 3, "y2");
    if (x1 == x2 || y1 == y2) fail("a rectangle needs two distinct corners");
    return {{std::min(x1, x2), std::min(y1, y2)}, {std::max(x1, x2), std::max(y1, y2)}};
  }
  void expectCount(std::size_t n) const {
    if (words_.size() > n) fail("unexpected `" + words_[n] + "` at the end of `" + words_[0] + "`");
  }
  std::size_t size() const { return words_.size(); }

 private:
  const std::vector<std::string>& words_;
  const std::string& path_;
  int line_;
};

void addBox(Map& map, const Rect& r, Material material) {
  Vec2 c[4] = {r.min, {r.max.x(), r.min.y()}, r.max, {r.min.x(), r.max.y()}};
  for (int i = 0; i < 4; ++i) map.walls.push_back({{c[i], c[(i + 1) % 4]}, material, true});
}

void grow(Rect& bounds, const Vec2& p, bool& first) {
  if (first) {
    bounds = {p, p};
    first = false;
    return;
  }
  bounds.min = bounds.min.cwiseMin(p);
  bounds.max = bounds.max.cwiseMax(p);
}

}  // namespace

std::string_view materialName(Material material) {
  return kMaterialNames[static_cast<int>(material)];
}

std::optional<Material> materialFromName(std::string_view name) {
  for (int i = 0; i < kMaterialCount; ++i) {
    if (kMaterialNames[i] == name) return static_cast<Material>(i);
  }
  return std::nullopt;
}

const NamedPoint* Map::point(std::string_view name) const {
  for (const NamedPoint& p : points) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

std::string_view Map::regionOf(const Vec2& p) const {
  for (const Region& r : regions) {
    if (r.rect.contains(p)) return r.name;
  }
  return {};
}

int Map::Buckets::column(double x) const {
  return std::clamp(static_cast<int>(std::floor((x - origin.x()) / size)), 0, columns - 1);
}
int Map::Buckets::row(double y) const {
  return std::clamp(static_cast<int>(std::floor((y - origin.y()) / size)), 0, rows - 1);
}

void Map::Buckets::build(const std::vector<Wall>& all, const Rect& bounds, double bucketSize) {
  size = bucketSize;
  origin = bounds.min;
  columns = std::max(1, static_cast<int>(std::ceil((bounds.max.x() - bounds.min.x()) / size)));
  rows = std::max(1, static_cast<int>(std::ceil((bounds.max.y() - bounds.min.y()) / size)));
  std::vector<std::vector<std::uint32_t>> lists(static_cast<std::size_t>(columns) * rows);
  for (std::uint32_t w = 0; w < all.size(); ++w) {
    const Segment& s = all[w].segment;
    // Conservative: every bucket the segment's bounding box overlaps, tested
    // against the segment's distance to the bucket centre.
    int c0 = column(std::min(s.a.x(), s.b.x())), c1 = column(std::max(s.a.x(), s.b.x()));
    int r0 = row(std::min(s.a.y(), s.b.y())), r1 = row(std::max(s.a.y(), s.b.y()));
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        Vec2 centre{origin.x() + (c + 0.5) * size, origin.y() + (r + 0.5) * size};
        if (pointSegmentDistance(centre, s) <= size * 0.7072)
          lists[static_cast<std::size_t>(r) * columns + c].push_back(w);
      }
    }
  }
  start.assign(lists.size() + 1, 0);
  walls.clear();
  for (std::size_t b = 0; b < lists.size(); ++b) {
    start[b] = static_cast<std::uint32_t>(walls.size());
    walls.insert(walls.end(), lists[b].begin(), lists[b].end());
  }
  start[lists.size()] = static_cast<std::uint32_t>(walls.size());
}

void Map::index() {
  rayWalls_.clear();
  for (Wall& wall : walls) {
    const Vec2 edge = wall.segment.b - wall.segment.a;
    wall.unit = edge.normalized();
    rayWalls_.push_back({wall.segment.a.x(), wall.segment.a.y(), edge.x(), edge.y()});
  }
  rayBuckets_.build(walls, bounds, kRayBucket);
  contactBuckets_.build(walls, bounds, kContactBucket);
  visitMark_.assign(walls.size(), 0);
  query_ = 0;
}

void Map::beginQuery() const {
  if (++query_ == 0) {  // the counter wrapped: forget old marks
    std::fill(visitMark_.begin(), visitMark_.end(), 0);
    query_ = 1;
  }
}

std::optional<Map::Hit> Map::castRay(const Vec2& origin, const Vec2& direction,
                                     double maxRange) const {
  beginQuery();
  // The nearest hit so far, which also bounds the rest of the search.
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  double bestRange = maxRange;
  std::uint32_t bestWall = kNone;
  const double ox = origin.x(), oy = origin.y(), dx = direction.x(), dy = direction.y();
  // Walk the buckets along the ray (Amanatides-Woo traversal).
  const Buckets& grid = rayBuckets_;
  const double size = grid.size;
  Vec2 local = origin - grid.origin;
  int c = grid.column(origin.x()), r = grid.row(origin.y());
  int stepC = direction.x() > 0 ? 1 : -1, stepR = direction.y() > 0 ? 1 : -1;
  const double inf = std::numeric_limits<double>::infinity();
  // 1/|component|, infinite along an axis.
  const double inverseC = std::abs(direction.x()) < 1e-12 ? inf : 1 / std::abs(direction.x());
  const double inverseR = std::abs(direction.y()) < 1e-12 ? inf : 1 / std::abs(direction.y());
  // The distance to the first bucket boundary crossed, across columns and rows.
  auto firstCrossing = [&](double pos, int cell, int step, double inverse) {
    if (inverse == inf) return inf;
    return (step > 0 ? (cell + 1) * size - pos : pos - cell * size) * inverse;
  };
  double nextC = firstCrossing(local.x(), c, stepC, inverseC);
  double nextR = firstCrossing(local.y(), r, stepR, inverseR);
  const double deltaC = size * inverseC, deltaR = size * inverseR;
  while (true) {
    std::size_t b = static_cast<std::size_t>(r) * grid.columns + c;
    for (std::uint32_t i = grid.start[b]; i < grid.start[b + 1]; ++i) {
      std::uint32_t w = grid.walls[i];
      if (visitMark_[w] == query_) continue;
      visitMark_[w] = query_;
      const RayWall& s = rayWalls_[w];
      const double t = rayHit(ox, oy, dx, dy, s.ax, s.ay, s.ex, s.ey, bestRange);
      if (t < 0) continue;
      if (bestWall == kNone || t < bestRange) {
        bestRange = t;
        bestWall = w;
      }
    }
    double exit = std::min(nextC, nextR);
    if (bestWall != kNone && bestRange <= exit) break;
    if (exit > maxRange) break;
    if (nextC < nextR) {
      c += stepC;
      nextC += deltaC;
      if (c < 0 || c >= grid.columns) break;
    } else {
      r += stepR;
      nextR += deltaR;
      if (r < 0 || r >= grid.rows) break;
    }
  }
  if (bestWall == kNone) return std::nullopt;
  return Hit{bestRange, bestWall};
}

bool Map::touches(const Segment& s) const {
  const Buckets& grid = contactBuckets_;
  int c0 = grid.column(std::min(s.a.x(), s.b.x())), c1 = grid.column(std::max(s.a.x(), s.b.x()));
  int r0 = grid.row(std::min(s.a.y(), s.b.y())), r1 = grid.row(std::max(s.a.y(), s.b.y()));
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      std::size_t b = static_cast<std::size_t>(r) * grid.columns + c;
      for (std::uint32_t i = grid.start[b]; i < grid.start[b + 1]; ++i) {
        if (segmentsIntersect(s, walls[grid.walls[i]].segment)) return true;
      }
    }
  }
  return false;
}

double Map::clearance(const Pose& pose, const Footprint& f, double margin) const {
  const Buckets& grid = contactBuckets_;
  const Rect box{{-f.rear, -f.halfWidth}, {f.front, f.halfWidth}};
  // The walls of the buckets within `margin` of the rectangle's bounding circle.
  const double reach = std::hypot(std::max(f.front, f.rear), f.halfWidth) + margin;
  int c0 = grid.column(pose.x - reach), c1 = grid.column(pose.x + reach);
  int r0 = grid.row(pose.y - reach), r1 = grid.row(pose.y + reach);
  beginQuery();
  const double cosH = std::cos(pose.heading), sinH = std::sin(pose.heading);
  auto local = [&](const Vec2& p) {
    const double dx = p.x() - pose.x, dy = p.y() - pose.y;
    return Vec2(cosH * dx + sinH * dy, -sinH * dx + cosH * dy);
  };
  double best = margin;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      std::size_t b = static_cast<std::size_t>(r) * grid.columns + c;
      for (std::uint32_t i = grid.start[b]; i < grid.start[b + 1]; ++i) {
        std::uint32_t w = grid.walls[i];
        if (visitMark_[w] == query_) continue;
        visitMark_[w] = query_;
        const Segment& s = walls[w].segment;
        best = std::min(best, segmentBoxDistance({local(s.a), local(s.b)}, box));
        if (best == 0) return 0;
      }
    }
  }
  return best;
}

Map parseMap(std::string_view text, const std::string& path) {
  Map map;
  bool first = true;
  int lineNumber = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++lineNumber;
    std::vector<std::string> w = words(line);
    if (w.empty()) continue;
    LineReader in(w, path, lineNumber);
    const std::string& keyword = w[0];
    if (keyword == "wall") {
      // wall MATERIAL x1 y1 x2 y2 [x3 y3 ...]: a polyline of segments
      Material material = in.material(1);
      if (in.size() < 6) in.fail("a wall needs a material and at least two points");
      if ((in.size() - 2) % 2 != 0) in.fail("a wall's coordinates come in x y pairs");
      Vec2 previous{in.number(2, "x"), in.number(3, "y")};
      grow(map.bounds, previous, first);
      for (std::size_t i = 4; i + 1 < in.size(); i += 2) {
        Vec2 next{in.number(i, "x"), in.number(i + 1, "y")};
        if ((next - previous).norm() < 1e-6) in.fail("a wall segment of zero length");
        map.walls.push_back({{previous, next}, material, false});
        grow(map.bounds, next, first);
        previous = next;
      }
    } else if (keyword == "obstacle") {
      // obstacle LABEL MATERIAL x1 y1 x2 y2: a box standing in the way
      const std::string& label = in.word(1, "label");
      Material material = in.material(2);
      Rect r = in.rect(3);
      in.expectCount(7);
      map.obstacles.push_back({label, r, material});
      addBox(map, r, material);
      grow(map.bounds, r.min, first);
      grow(map.bounds, r.max, first);
    } else if (keyword == "point") {
      // point NAME x y [heading in degrees]
      const std::string& name = in.word(1, "name");
      if (map.point(name)) in.fail("point `" + name + "` is defined twice");
      Pose pose{in.number(2, "x"), in.number(3, "y"), 0};
      if (in.size() > 4) pose.heading = wrapAngle(in.number(4, "heading") * kPi / 180);
      in.expectCount(5);
      map.points.push_back({name, pose});
      grow(map.bounds, pose.position(), first);
    } else if (keyword == "region") {
      // region NAME x1 y1 x2 y2
      const std::string& name = in.word(1, "name");
      Rect r = in.rect(2);
      in.expectCount(6);
      map.regions.push_back({name, r});
      grow(map.bounds, r.min, first);
      grow(map.bounds, r.max, first);
    } else {
      in.fail("unknown entry `" + keyword + "`; expected wall, obstacle, point or region");
    }
  }
  if (map.walls.empty()) throw WorldError(path + ":1: the map has no walls");
  if (!map.point("start"))
    throw WorldError(path + ":" + std::to_string(lineNumber) + ": the map has no `start` point");
  // A margin so that rays leaving the outermost walls end inside the index.
  map.bounds.min -= Vec2(1, 1);
  map.bounds.max += Vec2(1, 1);
  map.index();
  return map;
}

Map loadMap(const std::string& path) {
  FileRead file = readBoundedFile(path, kMaxMapBytes);
  switch (file.status) {
    case FileRead::Status::Ok:
      return parseMap(file.text, path);
    case FileRead::Status::NotRegular:
      throw WorldError("the hallway map `" + path + "` is not a regular file");
    case FileRead::Status::TooLarge:
      throw WorldError("the hallway map `" + path + "` is larger than the limit of " +
                       describeByteLimit(kMaxMapBytes));
    default:
      throw WorldError("cannot read the hallway map `" + path + "`: " + file.why(kMaxMapBytes));
  }
}

}  // namespace marie::worlds::hallway
