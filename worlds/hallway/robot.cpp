// Wheelchair kinematics and odometry (docs/hallway.md, "Robot").
#include "worlds/hallway/robot.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace marie::worlds::hallway {

Base::Base(const BaseParameters& parameters, const OdometryErrors& errors, const Pose& truePose,
           const Pose& estimate)
    : parameters_(parameters), errors_(errors), true_(truePose), estimate_(estimate) {}

void Base::command(double speed, double turnRate) {
  speedCommand_ = std::clamp(speed, -parameters_.maxSpeed, parameters_.maxSpeed);
  turnCommand_ = std::clamp(turnRate, -parameters_.maxTurnRate, parameters_.maxTurnRate);
}

void Base::stopNow() {
  speedCommand_ = turnCommand_ = speed_ = turnRate_ = 0;
}

namespace {
double approach(double value, double target, double maxChange) {
  return value + std::clamp(target - value, -maxChange, maxChange);
}
// Moves a pose by a rotation, a translation and a second rotation.
void move(Pose& p, double rot1, double trans, double rot2) {
  p.x += trans * std::cos(p.heading + rot1);
  p.y += trans * std::sin(p.heading + rot1);
  p.heading = wrapAngle(p.heading + rot1 + rot2);
}
}  // namespace

Pose Base::step(double dt, Random& random) {
  Pose before = true_;
  speed_ = approach(speed_, speedCommand_, parameters_.acceleration * dt);
  turnRate_ = approach(turnRate_, turnCommand_, parameters_.turnAcceleration * dt);
  if (speed_ == 0 && turnRate_ == 0) return before;

  // The wheel controllers turn each wheel by the angle that, with the nominal
  // geometry, gives the commanded motion; the encoders count that angle.
  const double b = parameters_.wheelbase;
  double left = (speed_ - turnRate_ * b / 2) * dt;  // nominal wheel travel
  double right = (speed_ + turnRate_ * b / 2) * dt;

  // Dead reckoning believes the nominal geometry.
  double trans = (left + right) / 2, rot = (right - left) / b;
  move(estimate_, rot / 2, trans, rot / 2);
  odometer_ += std::abs(trans);
  turned_ += std::abs(rot);

  // The true wheels differ: diameters in the ratio E_d (mean diameter kept),
  // the contact points E_b times the nominal wheelbase apart.
  double ed = errors_.diameterRatio;
  double trueLeft = left * 2 / (ed + 1), trueRight = right * 2 * ed / (ed + 1);
  double trueTrans = (trueLeft + trueRight) / 2;
  double trueRot = (trueRight - trueLeft) / (b * errors_.wheelbaseRatio);
  // Slip: the odometry motion model's noise on the true motion, with
  // variances growing linearly with the motion (a random walk), so that the
  // drift does not depend on the step length.
  double r1 = trueRot / 2, r2 = trueRot / 2;
  auto noisy = [&](double mean, double variance) {
    if (variance <= 0) return mean;
    return mean + std::sqrt(variance) * slip_(random);
  };
  double at = std::abs(trueTrans);
  double nr1 = noisy(r1, errors_.alpha1 * std::abs(r1) + errors_.alpha2 * at / 2);
  double nt = noisy(trueTrans, errors_.alpha3 * at + errors_.alpha4 * std::abs(trueRot));
  double nr2 = noisy(r2, errors_.alpha1 * std::abs(r2) + errors_.alpha2 * at / 2);
  move(true_, nr1, nt, nr2);
  return before;
}

}  // namespace marie::worlds::hallway
