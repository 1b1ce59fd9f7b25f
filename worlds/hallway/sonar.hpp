// The ultrasonic range sensors: a beam traced as a fan of rays with a
// per-material specular reflection model, and the beam-model noise mixture.
#pragma once

#include <array>

#include "worlds/hallway/map.hpp"
#include "worlds/world.hpp"

namespace marie::worlds::hallway {

// How a material returns sound: past its critical incidence angle (from the
// surface normal) it acts as a mirror and sends the echo elsewhere.
struct Acoustics {
  std::array<double, kMaterialCount> criticalAngle;  // radians, by Material
};
Acoustics defaultAcoustics();

inline constexpr int kMaxRays = 16;

struct SonarSpec {
  double halfBeam;  // radians
  int rays;         // the fan that stands for the beam, 1 to kMaxRays
  double minRange = 0.15;
  double maxRange = 10.7;
  double relativeError = 0.01;  // sigma of a hit, as a fraction of the range
};

// Probabilistic Robotics' beam model: weights of the four parts of a reading.
struct BeamNoise {
  double hit = 0.93;
  double shortReading = 0.03;
  double maxReading = 0.02;
  double random = 0.02;
  double shortRate = 1.0;  // 1/m, of the exponential short readings
};

// The range of the first echo that comes back to a sensor at `pose`, or
// spec.maxRange when none does. A ray that meets a surface within its critical
// angle echoes; past it the ray is mirrored once, and an echo from the second
// surface comes back along the same route, reading the whole path length.
double traceBeam(const Map& map, const Pose& pose, const SonarSpec& spec,
                 const Acoustics& acoustics);

// traceBeam for one sensor type, with the trigonometry that does not depend
// on the pose worked out once: a world traces thousands of beams a minute.
class BeamTracer {
 public:
  BeamTracer(const SonarSpec& spec, const Acoustics& acoustics);
  double trace(const Map& map, const Pose& pose) const;

 private:
  SonarSpec spec_;
  std::array<double, kMaterialCount> sineLimit_;  // sines of the critical angles
  double firstOffset_;                            // the fan's first ray, from the axis
  double stepCos_, stepSin_;                      // the rotation from one ray to the next
};

// A reading drawn from the beam model around the traced range.
double noisyReading(double tracedRange, const SonarSpec& spec, const BeamNoise& noise,
                    Random& random);

}  // namespace marie::worlds::hallway
