// Sonar beam tracing and noise (docs/hallway.md, "Sonar").
#include "worlds/hallway/sonar.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace marie::worlds::hallway {

namespace {

double degrees(double d) {
  return d * kPi / 180;
}

Vec2 mirror(const Vec2& direction, const Wall& wall) {
  Vec2 normal{-wall.unit.y(), wall.unit.x()};
  return direction - 2 * direction.dot(normal) * normal;
}

// The echo range of one ray if it comes back within `limit`, else a negative
// value (lost, or farther). `sineLimit` holds the sines of the materials'
// critical angles.
double traceRay(const Map& map, const Vec2& origin, const Vec2& direction, double limit,
                const std::array<double, kMaterialCount>& sineLimit) {
  auto first = map.castRay(origin, direction, limit);
  if (!first) return -1;
  const Wall& wall = map.walls[first->wall];
  // The sine of the incidence angle is the ray's component along the wall.
  if (std::abs(direction.dot(wall.unit)) <= sineLimit[int(wall.material)]) return first->range;
  // Specular: the sound goes on as from a mirror. It can only come back by
  // the same route, so the reading is the length of the whole route.
  Vec2 hitPoint = origin + first->range * direction;
  Vec2 bounced = mirror(direction, wall);
  double left = limit - first->range;
  if (left <= 0) return -1;
  auto second = map.castRay(hitPoint + 1e-6 * bounced, bounced, left);
  if (!second) return -1;
  const Wall& other = map.walls[second->wall];
  if (std::abs(bounced.dot(other.unit)) > sineLimit[int(other.material)]) return -1;
  return first->range + second->range;
}

}  // namespace

Acoustics defaultAcoustics() {
  Acoustics a{};
  a.criticalAngle[int(Material::Brick)] = degrees(40);
  a.criticalAngle[int(Material::Plaster)] = degrees(20);
  a.criticalAngle[int(Material::Wood)] = degrees(18);
  a.criticalAngle[int(Material::Glass)] = degrees(8);
  a.criticalAngle[int(Material::Metal)] = degrees(8);
  return a;
}

BeamTracer::BeamTracer(const SonarSpec& spec, const Acoustics& acoustics) : spec_(spec) {
  spec_.rays = std::clamp(spec.rays, 1, kMaxRays);
  for (int m = 0; m < kMaterialCount; ++m) sineLimit_[m] = std::sin(acoustics.criticalAngle[m]);
  firstOffset_ = spec_.rays == 1 ? 0 : -spec.halfBeam;
  double step = spec_.rays == 1 ? 0 : 2 * spec.halfBeam / (spec_.rays - 1);
  stepCos_ = std::cos(step);
  stepSin_ = std::sin(step);
}

double BeamTracer::trace(const Map& map, const Pose& pose) const {
  double best = spec_.maxRange;
  Vec2 origin = pose.position();
  // The fan's directions by rotating the first one step by step, then traced
  // from the axis outwards: the nearest echo so far bounds every later ray,
  // and the axis is the likeliest to find a near one.
  std::array<Vec2, kMaxRays> directions;
  const int rays = spec_.rays;
  directions[0] = {std::cos(pose.heading + firstOffset_), std::sin(pose.heading + firstOffset_)};
  for (int i = 1; i < rays; ++i) {
    const Vec2& d = directions[i - 1];
    directions[i] = {stepCos_ * d.x() - stepSin_ * d.y(), stepSin_ * d.x() + stepCos_ * d.y()};
  }
  const int middle = (rays - 1) / 2;
  for (int k = 0; k < rays; ++k) {
    const int i = middle + (k % 2 ? (k + 1) / 2 : -(k / 2));  // middle, +1, -1, +2, ...
    double r = traceRay(map, origin, directions[i], best, sineLimit_);
    if (r >= 0 && r < best) best = r;
  }
  return std::max(best, spec_.minRange);
}

double traceBeam(const Map& map, const Pose& pose, const SonarSpec& spec,
                 const Acoustics& acoustics) {
  return BeamTracer(spec, acoustics).trace(map, pose);
}

double noisyReading(double tracedRange, const SonarSpec& spec, const BeamNoise& noise,
                    Random& random) {
  double total = noise.hit + noise.shortReading + noise.maxReading + noise.random;
  double pick = drawUnit(random) * total;
  double reading;
  if (pick < noise.hit) {
    if (tracedRange >= spec.maxRange) return spec.maxRange;  // nothing came back
    std::normal_distribution<double> hit(tracedRange, spec.relativeError * tracedRange);
    reading = hit(random);
  } else if ((pick -= noise.hit) < noise.shortReading) {
    // An echo from something nearer than the surface (cross-talk, a person's
    // leg): exponential, truncated at the traced range.
    double limit = std::min(tracedRange, spec.maxRange);
    double u = drawUnit(random);
    reading = -std::log(1 - u * (1 - std::exp(-noise.shortRate * limit))) / noise.shortRate;
  } else if ((pick -= noise.shortReading) < noise.maxReading) {
    return spec.maxRange;  // the echo was missed
  } else {
    reading = drawUnit(random) * spec.maxRange;
  }
  return std::clamp(reading, spec.minRange, spec.maxRange);
}

}  // namespace marie::worlds::hallway
