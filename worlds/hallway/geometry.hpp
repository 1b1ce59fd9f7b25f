// Plane geometry of the hallway simulation: points, segments, rays and the
// robot's rectangular footprint. Metres and radians throughout.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <optional>

namespace marie::worlds::hallway {

using Vec2 = Eigen::Vector2d;

inline constexpr double kPi = 3.14159265358979323846;

// A pose: position and heading (radians, counter-clockwise from +x).
struct Pose {
  double x = 0;
  double y = 0;
  double heading = 0;
  Vec2 position() const { return {x, y}; }
  // A point given in this pose's frame, in the world frame.
  Vec2 toWorld(const Vec2& local) const {
    double c = std::cos(heading), s = std::sin(heading);
    return {x + c * local.x() - s * local.y(), y + s * local.x() + c * local.y()};
  }
  // A world point in this pose's frame.
  Vec2 toLocal(const Vec2& world) const {
    double c = std::cos(heading), s = std::sin(heading);
    double dx = world.x() - x, dy = world.y() - y;
    return {c * dx + s * dy, -s * dx + c * dy};
  }
};

// An angle in (-pi, pi].
inline double wrapAngle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a <= 0) a += 2 * kPi;
  return a - kPi;
}

inline double cross(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

struct Segment {
  Vec2 a;
  Vec2 b;
};

// raySegment on plain numbers (ray origin o and direction d, segment start a
// and edge e), for flat wall tables: the distance, or -1 for no hit.
inline double rayHit(double ox, double oy, double dx, double dy, double ax, double ay, double ex,
                     double ey, double maxRange) {
  const double denom = dx * ey - dy * ex;
  if (std::abs(denom) < 1e-12) return -1;  // parallel
  // The bounds are tested on the numerators, scaled to a positive
  // denominator: most tests miss, and then no division is needed.
  const double size = std::abs(denom);
  const double tx = denom < 0 ? ox - ax : ax - ox, ty = denom < 0 ? oy - ay : ay - oy;
  const double along = tx * ey - ty * ex;   // t * size, along the ray
  const double across = tx * dy - ty * dx;  // u * size, along the segment
  if (across < 0 || across > size || along <= 1e-9 * size || along > maxRange * size) return -1;
  return along / size;
}

// Distance along a ray (origin, unit direction) to the segment from `a` along
// `edge`, if the ray meets it within maxRange. A ray that starts on the
// segment's line does not hit it.
inline std::optional<double> raySegment(const Vec2& origin, const Vec2& direction, const Vec2& a,
                                        const Vec2& edge, double maxRange) {
  double t = rayHit(origin.x(), origin.y(), direction.x(), direction.y(), a.x(), a.y(), edge.x(),
                    edge.y(), maxRange);
  if (t < 0) return std::nullopt;
  return t;
}

inline std::optional<double> raySegment(const Vec2& origin, const Vec2& direction, const Segment& s,
                                        double maxRange) {
  return raySegment(origin, direction, s.a, s.b - s.a, maxRange);
}

// Whether two segments cross or touch.
inline bool segmentsIntersect(const Segment& p, const Segment& q) {
  Vec2 r = p.b - p.a, s = q.b - q.a;
  double denom = cross(r, s);
  Vec2 qp = q.a - p.a;
  if (std::abs(denom) < 1e-12) {
    if (std::abs(cross(qp, r)) > 1e-12) return false;  // parallel, apart
    double rr = r.squaredNorm();
    if (rr < 1e-18) return (q.a - p.a).norm() < 1e-9;
    double t0 = qp.dot(r) / rr, t1 = (q.b - p.a).dot(r) / rr;
    return std::max(t0, t1) >= 0 && std::min(t0, t1) <= 1;  // collinear overlap
  }
  double t = cross(qp, s) / denom, u = cross(qp, r) / denom;
  return t >= 0 && t <= 1 && u >= 0 && u <= 1;
}

// Shortest distance from a point to a segment.
inline double pointSegmentDistance(const Vec2& p, const Segment& s) {
  Vec2 edge = s.b - s.a;
  double len2 = edge.squaredNorm();
  double t = len2 > 0 ? std::clamp((p - s.a).dot(edge) / len2, 0.0, 1.0) : 0.0;
  return (s.a + t * edge - p).norm();
}

// An axis-aligned rectangle (a map region or an obstacle's bounds).
struct Rect {
  Vec2 min;
  Vec2 max;
  bool contains(const Vec2& p) const {
    return p.x() >= min.x() && p.x() <= max.x() && p.y() >= min.y() && p.y() <= max.y();
  }
};

// Distance from a segment to an axis-aligned box; 0 when they meet.
inline double segmentBoxDistance(const Segment& s, const Rect& box) {
  // Clip the segment against the box's slabs (Liang-Barsky): a part left
  // inside means they meet.
  const Vec2 d = s.b - s.a;
  double enter = 0, leave = 1;
  bool meets = true;
  for (int axis = 0; axis < 2 && meets; ++axis) {
    const double from = s.a[axis], step = d[axis];
    if (std::abs(step) < 1e-15) {
      meets = from >= box.min[axis] && from <= box.max[axis];
      continue;
    }
    double t0 = (box.min[axis] - from) / step, t1 = (box.max[axis] - from) / step;
    if (t0 > t1) std::swap(t0, t1);
    enter = std::max(enter, t0);
    leave = std::min(leave, t1);
    meets = enter <= leave;
  }
  if (meets) return 0;
  // Apart: the nearest pair has an end of the segment or a corner of the box.
  auto toBox = [&](const Vec2& p) { return (p - p.cwiseMax(box.min).cwiseMin(box.max)).norm(); };
  double best = std::min(toBox(s.a), toBox(s.b));
  for (const Vec2& corner :
       {box.min, box.max, Vec2(box.min.x(), box.max.y()), Vec2(box.max.x(), box.min.y())})
    best = std::min(best, pointSegmentDistance(corner, s));
  return best;
}

// The robot's footprint: a rectangle in its own frame (x forward, y left).
struct Footprint {
  double rear = 0.30;   // behind the drive axle
  double front = 0.75;  // ahead of it
  double halfWidth = 0.315;
};

}  // namespace marie::worlds::hallway
