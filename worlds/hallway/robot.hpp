// The wheelchair base: differential-drive kinematics on the true pose and
// dead reckoning from the wheel encoders, which drifts (systematic wheel
// diameter and wheelbase errors, random slip).
#pragma once

#include <random>

#include "worlds/hallway/geometry.hpp"
#include "worlds/world.hpp"

namespace marie::worlds::hallway {

struct BaseParameters {
  double wheelbase = 0.56;        // m between the drive wheels (nominal)
  double maxSpeed = 0.6;          // m/s
  double maxTurnRate = 0.8;       // rad/s
  double acceleration = 0.5;      // m/s^2
  double turnAcceleration = 1.5;  // rad/s^2
  Footprint footprint;
};

// Dead-reckoning error model (Borenstein's UMBmark terms and the odometry
// motion model of Thrun, Burgard and Fox).
struct OdometryErrors {
  double diameterRatio = 1.0;   // E_d: right wheel diameter over left
  double wheelbaseRatio = 1.0;  // E_b: true wheelbase over the nominal one
  // Variances per unit of motion (the odometry motion model as a random walk).
  double alpha1 = 5e-5;  // rad^2 of heading per rad turned
  double alpha2 = 2e-5;  // rad^2 of heading per m driven
  double alpha3 = 1e-4;  // m^2 of distance per m driven
  double alpha4 = 1e-4;  // m^2 of distance per rad turned
};

class Base {
 public:
  Base(const BaseParameters& parameters, const OdometryErrors& errors, const Pose& truePose,
       const Pose& estimate);

  // Commands for the wheel controllers, limited by the base's capabilities.
  void command(double speed, double turnRate);
  void stopNow();  // a bumper hit: the wheels lock
  // One kinematic step of dt seconds; returns the pose before it, so that a
  // collision can put the robot back.
  Pose step(double dt, Random& random);
  void restore(const Pose& truePose) { true_ = truePose; }

  const Pose& truePose() const { return true_; }
  const Pose& estimate() const { return estimate_; }
  double speed() const { return speed_; }
  double turnRate() const { return turnRate_; }
  double odometer() const { return odometer_; }     // |distance| driven, by the encoders
  double headingTravel() const { return turned_; }  // |angle| turned, by the encoders
  const BaseParameters& parameters() const { return parameters_; }

 private:
  BaseParameters parameters_;
  OdometryErrors errors_;
  Pose true_, estimate_;
  double speed_ = 0, turnRate_ = 0;  // actual, after the acceleration limits
  double speedCommand_ = 0, turnCommand_ = 0;
  double odometer_ = 0, turned_ = 0;
  // One standard normal source for the slip: it draws its values in pairs.
  std::normal_distribution<double> slip_{0.0, 1.0};
};

}  // namespace marie::worlds::hallway
