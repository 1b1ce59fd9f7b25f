// The hallway world as studies and pictures see it (runtime::Observable): its
// map drawn with a colour per wall material, and the run's state in plain
// points.
#include <string_view>

#include "worlds/hallway/hallway_world.hpp"

namespace marie::worlds::hallway {
namespace {

std::string_view materialColour(Material m) {
  switch (m) {
    case Material::Brick:
      return "#b5562f";
    case Material::Plaster:
      return "#9a9a9a";
    case Material::Wood:
      return "#8b5a2b";
    case Material::Glass:
      return "#3fa7d6";
    case Material::Metal:
      return "#1d2f6f";
  }
  return "#000";
}

runtime::MapPoint point(const Vec2& v) {
  return {v.x(), v.y()};
}

runtime::MapRect rect(const Rect& r) {
  return {point(r.min), point(r.max)};
}

// One style per material, in the order of the enum, so that a material's
// style is its number.
runtime::MapDrawing drawingOf(const Map& map) {
  runtime::MapDrawing d;
  d.bounds = rect(map.bounds);
  for (int m = 0; m < kMaterialCount; ++m) {
    auto material = static_cast<Material>(m);
    d.styles.push_back(
        {std::string(materialName(material)), std::string(materialColour(material))});
  }
  for (const Region& r : map.regions) d.areas.push_back({r.name, rect(r.rect)});
  for (const Obstacle& o : map.obstacles)
    d.blocks.push_back({o.label, rect(o.rect), static_cast<std::size_t>(o.material)});
  for (const Wall& w : map.walls) {
    if (w.obstacle) continue;  // an edge of a block
    d.lines.push_back(
        {point(w.segment.a), point(w.segment.b), static_cast<std::size_t>(w.material)});
  }
  for (const NamedPoint& p : map.points)
    d.places.push_back({p.name, {p.pose.x, p.pose.y}, p.name == "start"});
  return d;
}

}  // namespace

const runtime::MapDrawing& HallwayWorld::Observation::map() const {
  if (!drawing_) drawing_ = drawingOf(world_.map());
  return *drawing_;
}

std::string_view HallwayWorld::Observation::regionOf(runtime::MapPoint p) const {
  return world_.regionOf(Vec2(p.x, p.y));
}

runtime::MapPoint HallwayWorld::Observation::truePosition() const {
  return {world_.truePose().x, world_.truePose().y};
}

std::optional<runtime::MapPoint> HallwayWorld::Observation::collision() const {
  if (!world_.collided()) return std::nullopt;
  return point(world_.collisionPoint());
}

std::vector<runtime::PathSample> HallwayWorld::Observation::trajectory() const {
  std::vector<runtime::PathSample> samples;
  samples.reserve(world_.trajectory().size());
  for (const TrajectorySample& s : world_.trajectory())
    samples.push_back({s.t, {s.truePose.x, s.truePose.y}, {s.estimate.x, s.estimate.y}});
  return samples;
}

std::vector<runtime::RangeEcho> HallwayWorld::Observation::echoes() const {
  std::vector<runtime::RangeEcho> echoes;
  echoes.reserve(world_.echoes().size());
  for (const Echo& e : world_.echoes())
    echoes.push_back({e.t, point(e.from), point(e.to), e.wide, e.maxRange});
  return echoes;
}

}  // namespace marie::worlds::hallway
