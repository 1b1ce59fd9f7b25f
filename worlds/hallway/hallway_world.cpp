// The hallway world: operations of the paper's modules (path planner, path
// driver, wall follower, turning, waiting, scanning, backing off, advancing)
// driven by the executor's ticks, over the robot, sonar and map models.
#include "worlds/hallway/hallway_world.hpp"
#include "worlds/hallway/parameters.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <random>

#include <marie/data.hpp>

namespace marie::worlds::hallway {

namespace {

constexpr Millis kPhysicsStepMs = 10;
constexpr Millis kCycleMs = 100;
// How far from the footprint the physics step looks for walls, so that steps
// that cannot reach one skip the contact test.
constexpr double kClearanceMargin = 0.5;
constexpr std::string_view kFlagNames[] = {"obstacle_near", "collided",  "wall_left",
                                           "wall_right",    "map_fresh", "room_to_turn",
                                           "near_path_end"};
enum FlagIndex {
  kObstacleNear,
  kCollided,
  kWallLeft,
  kWallRight,
  kMapFresh,
  kRoomToTurn,
  kNearPathEnd
};

double degrees(double d) {
  return d * kPi / 180;
}

constexpr std::string_view kOperationNames[] = {"plan_path", "replan", "drive_path", "follow_wall",
                                                "turn",      "stop",   "wait",       "scan",
                                                "back_off",  "advance"};

// The rear sensors guard backing off and nothing else.
bool isRear(int sensor) {
  return sensor == kRear || sensor == kRearLeft || sensor == kRearRight;
}

}  // namespace

const runtime::ModuleRoles& HallwayWorld::moduleRoles() {
  static const runtime::ModuleRoles roles = [] {
    auto name = [](Op op) { return std::string(kOperationNames[static_cast<int>(op)]); };
    runtime::ModuleRoles r;
    r.pathPlanners = {name(Op::PlanPath), name(Op::Replan)};
    r.drivers = {name(Op::DrivePath)};
    r.terminalFlags = {std::string(kFlagNames[kCollided])};
    return r;
  }();
  return roles;
}

std::array<SonarMount, kSensorCount> defaultSonarRing(const Footprint& f) {
  const double hw = f.halfWidth;
  return {{
      {{f.front, 0}, 0, true},
      {{f.front - 0.03, hw - 0.065}, degrees(35), true},
      {{f.front - 0.03, -(hw - 0.065)}, degrees(-35), true},
      {{0.30, hw}, degrees(90), true},
      {{0.30, -hw}, degrees(-90), true},
      {{-f.rear, 0}, degrees(180), true},
      {{-f.rear + 0.02, hw - 0.065}, degrees(145), true},
      {{-f.rear + 0.02, -(hw - 0.065)}, degrees(-145), true},
      {{0.55, hw}, degrees(90), false},
      {{0.0, hw}, degrees(90), false},
      {{0.55, -hw}, degrees(-90), false},
      {{0.0, -hw}, degrees(-90), false},
  }};
}

HallwayWorld::HallwayWorld(Map map, HallwayParameters parameters)
    : map_(std::move(map)),
      parameters_(parameters),
      ring_(defaultSonarRing(parameters.base.footprint)),
      base_(parameters.base, parameters.odometry, {}, {}),
      grid_(map_, parameters.grid),
      wideTracer_(parameters.wideBeam, parameters.acoustics),
      narrowTracer_(parameters.narrowBeam, parameters.acoustics),
      footprintRadius_(
          std::hypot(std::max(parameters.base.footprint.front, parameters.base.footprint.rear),
                     parameters.base.footprint.halfWidth)) {
  flagIds_.fill(ir::kNone);
  readings_.fill(parameters_.wideBeam.maxRange);
  previousReadings_ = readings_;
  const NamedPoint* start = map_.point("start");
  Pose p = start ? start->pose : Pose{};
  base_ = Base(parameters_.base, parameters_.odometry, p, p);
}

bool HallwayWorld::sensorFlag(std::string_view name) const {
  for (int i = 0; i < kFlagCount; ++i) {
    if (kFlagNames[i] == name) return flags_[i];
  }
  return false;
}

// --- set-up

void HallwayWorld::resetRun(const Pose& startPose, bool drawErrors) {
  OdometryErrors errors = parameters_.odometry;
  Pose truePose = startPose;
  if (drawErrors) {
    std::normal_distribution<double> unit(0.0, 1.0);
    errors.diameterRatio += parameters_.diameterRatioSigma * unit(*random_);
    errors.wheelbaseRatio += parameters_.wheelbaseRatioSigma * unit(*random_);
    truePose.x += parameters_.startPositionSigma * unit(*random_);
    truePose.y += parameters_.startPositionSigma * unit(*random_);
    truePose.heading = wrapAngle(truePose.heading + parameters_.startHeadingSigma * unit(*random_));
  }
  // The robot believes it stands exactly on the mark.
  base_ = Base(parameters_.base, errors, truePose, startPose);
  grid_.seed(map_);
  clock_ = 0;
  timers_.clear();
  motion_.reset();
  finished_.clear();
  changes_.clear();
  flags_.fill(false);
  obstacleCounts_.fill(0);
  clearCount_ = 0;
  activeSafety_ = parameters_.defaultSafety;
  path_.clear();
  pathProgress_ = 0;
  lastTarget_.clear();
  collided_ = false;
  collisionTime_ = -1;
  clearance_ = 0;  // unknown: the first step that moves tests for contact
  trajectory_.clear();
  echoes_.clear();
  // A first reading, so that the flags start true to the surroundings.
  for (TracedBeam& beam : traced_) beam.valid = false;
  readings_.fill(parameters_.wideBeam.maxRange);
  senseAll();
  previousReadings_ = readings_;
  obstacleCounts_.fill(parameters_.obstacleConfirmations - 1);
  updateFlags();
  trajectory_.push_back({clock_, base_.truePose(), base_.estimate()});
}

void HallwayWorld::bind(const ir::Program& program, Random& random) {
  program_ = &program;
  random_ = &random;
  flagIds_.fill(ir::kNone);
  for (ir::FlagId f = 0; f < program.flags.size(); ++f) {
    if (!program.flags[f].sensor) continue;
    for (int i = 0; i < kFlagCount; ++i) {
      if (program.str(program.flags[f].name) == kFlagNames[i]) flagIds_[i] = f;
    }
  }
  operationKinds_.assign(program.operations.size(), -1);
  for (ir::OperationId o = 0; o < program.operations.size(); ++o) {
    std::string_view name = program.str(program.operations[o].name);
    for (int k = 0; k < int(std::size(kOperationNames)); ++k) {
      if (kOperationNames[k] == name) operationKinds_[o] = k;
    }
  }
  const NamedPoint* start = map_.point("start");
  resetRun(start->pose, parameters_.drawRunErrors);
  changes_.clear();  // initialSensors reports the starting values
}

void HallwayWorld::beginRun(Random& random) {
  random_ = &random;
  resetRun(map_.point("start")->pose, parameters_.drawRunErrors);
  changes_.clear();
}

void HallwayWorld::place(const Pose& pose, Random& random) {
  random_ = &random;
  resetRun(pose, false);
  changes_.clear();
}

void HallwayWorld::initialSensors(std::vector<SensorChange>& out) {
  for (int i = 0; i < kFlagCount; ++i) {
    if (flagIds_[i] != ir::kNone) out.push_back({flagIds_[i], flags_[i], 0});
  }
}

// --- time

void HallwayWorld::advance(Millis now) {
  while (clock_ < now) {
    Millis step = std::min(kPhysicsStepMs - clock_ % kPhysicsStepMs, now - clock_);
    physicsStep(double(step) / 1000);
    clock_ += step;
    if (clock_ % kCycleMs == 0) cycle();
  }
}

void HallwayWorld::physicsStep(double dt) {
  if (collided_) return;
  Pose before = base_.step(dt, *random_);
  const Pose& p = base_.truePose();
  // A chair that did not move touches nothing new.
  if (p.x == before.x && p.y == before.y && p.heading == before.heading) return;
  const Footprint& f = parameters_.base.footprint;
  // Nor does one that has not moved as far as the clearance last measured:
  // no point of the footprint has gone farther than this.
  const double moved = (p.position() - clearanceFrom_.position()).norm() +
                       std::abs(p.heading - clearanceFrom_.heading) * footprintRadius_;
  if (moved < clearance_) return;
  // Contact is judged on the true pose against the true map.
  const double cosH = std::cos(p.heading), sinH = std::sin(p.heading);
  auto corner = [&](double ahead, double left) {
    return Vec2(p.x + cosH * ahead - sinH * left, p.y + sinH * ahead + cosH * left);
  };
  Vec2 c[4] = {corner(f.front, f.halfWidth), corner(-f.rear, f.halfWidth),
               corner(-f.rear, -f.halfWidth), corner(f.front, -f.halfWidth)};
  for (int i = 0; i < 4; ++i) {
    if (!map_.touches({c[i], c[(i + 1) % 4]})) continue;
    base_.restore(before);
    base_.stopNow();
    collided_ = true;
    collisionPoint_ = before.position();
    collisionTime_ = clock_ + Millis(dt * 1000);
    Millis at = clock_;
    clock_ = collisionTime_;  // the flag and the failure carry the contact's time
    setFlag(kCollided, true);
    finishMotion(false);
    clock_ = at;
    return;
  }
  clearanceFrom_ = p;
  clearance_ = map_.clearance(p, f, kClearanceMargin);
}

void HallwayWorld::cycle() {
  senseAll();
  updateFlags();
  // Planning timers that came due.
  for (std::size_t i = 0; i < timers_.size();) {
    if (timers_[i].due <= clock_) {
      Running r = timers_[i];
      timers_.erase(timers_.begin() + i);
      planTo(r);
    } else {
      ++i;
    }
  }
  control();
  trajectory_.push_back({clock_, base_.truePose(), base_.estimate()});
}

// --- sensing

void HallwayWorld::senseAll() {
  // The ring fires in groups: the front and the wall-following sensors
  // every cycle, the side wide beams every other one (a Polaroid ping to
  // 10.7 m takes 65 ms, so a ring cannot fire all at once), and the rear
  // ones, which only guard backing off, every other cycle while it does.
  const bool secondGroup = (clock_ / kCycleMs) % 2 == 0;
  const bool backingOff = motion_ && motion_->op == Op::BackOff;
  for (int s = 0; s < kSensorCount; ++s) {
    const SonarMount& m = ring_[s];
    bool everyCycle = s == kFront || s == kFrontLeft || s == kFrontRight || !m.wide;
    if (!everyCycle && !secondGroup) continue;
    if (isRear(s) && !backingOff) {
      readings_[s] = previousReadings_[s] = parameters_.wideBeam.maxRange;  // silent
      continue;
    }
    readSensor(s);
  }
}

void HallwayWorld::readSensor(int s) {
  const Pose& truth = base_.truePose();
  const SonarMount& m = ring_[s];
  const SonarSpec& spec = m.wide ? parameters_.wideBeam : parameters_.narrowBeam;
  Vec2 at = truth.toWorld(m.position);
  Pose sensorPose{at.x(), at.y(), truth.heading + m.direction};
  // The geometry of a beam from where the chair stood last time is the
  // same: only the noise is drawn again.
  TracedBeam& cached = traced_[s];
  if (!cached.valid || cached.from.x != truth.x || cached.from.y != truth.y ||
      cached.from.heading != truth.heading) {
    cached = {true, truth, (m.wide ? wideTracer_ : narrowTracer_).trace(map_, sensorPose)};
  }
  double r = noisyReading(cached.range, spec, parameters_.noise, *random_);
  previousReadings_[s] = readings_[s];
  readings_[s] = r;
  if (recordEchoes_) {
    Vec2 dir{std::cos(sensorPose.heading), std::sin(sensorPose.heading)};
    echoes_.push_back({clock_, s, at, at + r * dir, m.wide, r >= spec.maxRange});
  }
  // The rear sensors look where the robot has been: they guard backing off
  // but do not feed the map.
  if (m.wide && !isRear(s) && clock_ % parameters_.mapIntervalMs == 0) {
    // The map is built where the robot believes it is.
    const Pose& belief = base_.estimate();
    Vec2 bAt = belief.toWorld(m.position);
    grid_.integrate({bAt.x(), bAt.y(), belief.heading + m.direction}, spec.halfBeam, r,
                    spec.maxRange);
  }
}

// An echo could have come from anywhere on the beam's arc at the reading's
// range: the zone is broken when the axis or the arc's inner half, towards
// the chair's own path, lies inside it.
bool HallwayWorld::inSafetyZone(int sensor, double safety) const {
  const Footprint& f = parameters_.base.footprint;
  double r = readings_[sensor];
  if (r >= parameters_.wideBeam.maxRange) return false;
  const SonarMount& m = ring_[sensor];
  const double half = parameters_.wideBeam.halfBeam;
  for (double a : {m.direction, m.direction - std::copysign(half / 2, m.direction)}) {
    Vec2 p = m.position + r * Vec2(std::cos(a), std::sin(a));
    if (p.x() >= 0 && p.x() <= f.front + safety &&
        std::abs(p.y()) <= f.halfWidth + parameters_.safetyMargin)
      return true;
  }
  return false;
}

// Turning on the spot swings the long front of the chair sideways: the side
// it swings to needs the room of the front corners' circle.
bool HallwayWorld::turnBlocked(double turnDirection) const {
  const Footprint& f = parameters_.base.footprint;
  double swing = std::hypot(f.front, f.halfWidth) - f.halfWidth + parameters_.safetyMargin;
  int front = turnDirection > 0 ? kFrontLeft : kFrontRight;
  int side = turnDirection > 0 ? kLeft : kRight;
  return confirmedReading(front) < swing || confirmedReading(side) < swing;
}

// The farther of a sensor's last two readings: something is near only when
// two readings in a row say so (one short echo is noise).
double HallwayWorld::confirmedReading(int sensor) const {
  return std::max(readings_[sensor], previousReadings_[sensor]);
}

bool HallwayWorld::obstacleBehind() const {
  const Footprint& f = parameters_.base.footprint;
  for (int s : {kRear, kRearLeft, kRearRight}) {
    double r = confirmedReading(s);
    if (r >= parameters_.wideBeam.maxRange) continue;
    const SonarMount& m = ring_[s];
    Vec2 p = m.position + r * Vec2(std::cos(m.direction), std::sin(m.direction));
    if (p.x() >= -f.rear - parameters_.rearSafety &&
        std::abs(p.y()) <= f.halfWidth + parameters_.safetyMargin)
      return true;
  }
  return false;
}

void HallwayWorld::updateFlags() {
  // obstacle_near: one front sensor confirms an echo inside the safety zone
  // over consecutive cycles (a single spurious echo is not an obstacle).
  bool confirmed = false, any = false;
  for (int i = 0; i < 3; ++i) {
    bool in = inSafetyZone(kFront + i, activeSafety_);
    obstacleCounts_[i] = in ? obstacleCounts_[i] + 1 : 0;
    any = any || in;
    confirmed = confirmed || obstacleCounts_[i] >= parameters_.obstacleConfirmations;
  }
  clearCount_ = any ? 0 : clearCount_ + 1;
  if (confirmed)
    setFlag(kObstacleNear, true);
  else if (clearCount_ >= parameters_.obstacleReleases)
    setFlag(kObstacleNear, false);
  auto wallBeside = [&](int ahead, int behind) {
    double a = readings_[ahead], b = readings_[behind];
    return a < parameters_.wallRange && b < parameters_.wallRange &&
           std::abs(a - b) < parameters_.wallAgreement;
  };
  setFlag(kWallLeft, wallBeside(kLeftAhead, kLeftBehind));
  setFlag(kWallRight, wallBeside(kRightAhead, kRightBehind));
  if (flags_[kMapFresh] && base_.odometer() - scannedAt_ > parameters_.freshDistance)
    setFlag(kMapFresh, false);
  setFlag(kRoomToTurn, !turnBlocked(1));  // scans turn to the left
  setFlag(kNearPathEnd, !path_.empty() && (path_.back() - base_.estimate().position()).norm() <
                                              parameters_.nearPathEnd);
}

void HallwayWorld::setFlag(int flag, bool value) {
  if (flags_[flag] == value) return;
  flags_[flag] = value;
  if (flagIds_[flag] != ir::kNone) changes_.push_back({flagIds_[flag], value, clock_});
}

// --- operations

HallwayWorld::Running HallwayWorld::newOperation(OperationHandle handle, int kind,
                                                 Millis started) const {
  Running r{};
  r.handle = handle;
  r.op = static_cast<Op>(kind);
  r.started = started;
  r.tolerance = parameters_.goalTolerance;
  return r;
}

// One argument by parameter name, in SI units; `word` for enum values.
void HallwayWorld::setArgument(Running& r, std::string_view name, double number,
                               std::string_view word) const {
  if (name == "target")
    r.target = std::string(word);
  else if (name == "side")
    r.side = word == "left" ? 1 : -1;
  else if (name == "speed")
    r.speed = number;
  else if (name == "safety")
    r.safety = number;
  else if (name == "distance")
    r.distance = number;
  else if (name == "length")
    r.length = number;
  else if (name == "angle")
    r.angle = number;
  else if (name == "tolerance")
    r.tolerance = number;
  else if (name == "duration")
    r.due = r.started + Millis(std::llround(number * 1000));
}

OperationHandle HallwayWorld::startByName(std::string_view operation,
                                          const std::vector<Argument>& arguments, Millis now) {
  int kind = -1;
  for (int k = 0; k < int(std::size(kOperationNames)); ++k) {
    if (kOperationNames[k] == operation) kind = k;
  }
  if (kind < 0)
    throw WorldError("the hallway world has no operation `" + std::string(operation) + "`");
  Running r = newOperation(nextOwnHandle_++, kind, now);
  for (const auto& [name, value, word] : arguments) setArgument(r, name, value, word);
  beginOperation(r);
  return r.handle;
}

StartOutcome HallwayWorld::start(const OperationStart& s) {
  const ir::Program& program = *program_;
  const ir::Call& call = *s.call;
  int kind = call.operation < operationKinds_.size() ? operationKinds_[call.operation] : -1;
  if (kind < 0)
    throw WorldError("the hallway world has no operation `" +
                     std::string(program.str(program.operations[call.operation].name)) +
                     "`; it knows plan_path, replan, drive_path, follow_wall, turn, stop, wait, "
                     "scan, back_off and advance");
  Running r = newOperation(s.handle, kind, s.now);
  const ir::Operation& op = program.operations[call.operation];
  for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
    const ir::Parameter& parameter = program.parameters[op.firstParameter + i];
    const ir::Value& v = program.arguments[call.firstArgument + i];
    std::string_view enumValue;
    if (v.kind == ir::TypeKind::Enum && parameter.type.enumId != ir::kNone)
      enumValue = program.str(program.enums[parameter.type.enumId].values[v.enumValue]);
    double number = v.kind == ir::TypeKind::Int ? double(v.integer) : v.number;
    setArgument(r, program.str(parameter.name), number, enumValue);
  }
  beginOperation(r);
  return StartOutcome::Running;  // reported through finished()
}

bool HallwayWorld::beginOperation(Running r) {
  clock_ = std::max(clock_, r.started);
  if (r.op == Op::Wait && r.due < 0) r.due = r.started;  // no duration: done at once
  switch (r.op) {
    case Op::PlanPath:
      if (!map_.point(r.target))
        throw WorldError("the hallway map has no point `" + r.target + "` to plan a path to");
      lastTarget_ = r.target;
      r.due = r.started + Millis(std::llround(parameters_.planSeconds * 1000));
      timers_.push_back(r);
      return true;
    case Op::Replan:
      if (lastTarget_.empty()) {
        finish(r.handle, false);  // nowhere to replan to
        return false;
      }
      r.target = lastTarget_;
      r.due = r.started + Millis(std::llround(parameters_.planSeconds * 1000));
      timers_.push_back(r);
      return true;
    default:
      break;
  }
  // A motion operation takes the wheels from the one that had them.
  if (motion_) finishMotion(false);
  if (collided_ || (r.op == Op::DrivePath && path_.empty())) {
    finish(r.handle, false);
    return false;
  }
  r.startOdometer = base_.odometer();
  r.startHeading = base_.estimate().heading;
  if (r.op == Op::BackOff) {
    // The rear group wakes before the wheels turn: two pings each, so that
    // what is behind is confirmed as the back-off begins.
    for (int pass = 0; pass < 2; ++pass) {
      for (int s : {kRear, kRearLeft, kRearRight}) readSensor(s);
    }
  }
  motion_ = r;
  activeSafety_ = (r.op == Op::DrivePath || r.op == Op::FollowWall || r.op == Op::Advance)
                      ? r.safety
                      : parameters_.defaultSafety;
  control();  // the first command goes out at once; zero-length work ends here
  return true;
}

void HallwayWorld::abort(OperationHandle handle, Millis now) {
  clock_ = std::max(clock_, now);
  std::erase_if(timers_, [&](const Running& r) { return r.handle == handle; });
  if (motion_ && motion_->handle == handle) {
    motion_.reset();
    base_.command(0, 0);
    activeSafety_ = parameters_.defaultSafety;
  }
}

void HallwayWorld::halt() {
  timers_.clear();
  motion_.reset();
  base_.command(0, 0);
}

void HallwayWorld::finish(OperationHandle handle, bool ok) {
  finished_.push_back({clock_, {handle, ok}});
}

void HallwayWorld::finishMotion(bool ok) {
  if (!motion_) return;
  OperationHandle h = motion_->handle;
  motion_.reset();
  base_.command(0, 0);
  activeSafety_ = parameters_.defaultSafety;
  finish(h, ok);
}

void HallwayWorld::planTo(Running& r) {
  const NamedPoint* goal = map_.point(r.target);
  path_ = grid_.planPath(base_.estimate().position(), goal->pose.position());
  pathProgress_ = 0;
  setFlag(kMapFresh, false);  // the fresh map has been used
  finish(r.handle, !path_.empty());
}

void HallwayWorld::sensorChanges(Millis now, std::vector<SensorChange>& out) {
  auto due = std::stable_partition(changes_.begin(), changes_.end(),
                                   [&](const SensorChange& c) { return c.at <= now; });
  out.insert(out.end(), changes_.begin(), due);
  changes_.erase(changes_.begin(), due);
}

void HallwayWorld::finished(Millis now, std::vector<FinishedOperation>& out) {
  auto due = std::stable_partition(finished_.begin(), finished_.end(),
                                   [&](const auto& f) { return f.first <= now; });
  for (auto it = finished_.begin(); it != due; ++it) out.push_back(it->second);
  finished_.erase(finished_.begin(), due);
}

// --- controllers (every 100 ms, and once at the start of an operation)

void HallwayWorld::control() {
  if (!motion_) {
    base_.command(0, 0);
    return;
  }
  Running& r = *motion_;
  switch (r.op) {
    case Op::DrivePath:
      controlDrive(r);
      break;
    case Op::FollowWall:
      controlFollow(r);
      break;
    case Op::Turn:
      controlTurn(r);
      break;
    case Op::Scan:
      controlScan(r);
      break;
    case Op::BackOff:
      controlBackOff(r);
      break;
    case Op::Advance:
      controlAdvance(r);
      break;
    case Op::Stop:
      base_.command(0, 0);
      if (base_.speed() == 0 && base_.turnRate() == 0) finishMotion(true);
      break;
    case Op::Wait:
      base_.command(0, 0);
      if (r.due <= clock_) finishMotion(true);
      break;
    default:
      break;
  }
}

// Pure pursuit along the planned path, in the dead-reckoned frame.
void HallwayWorld::controlDrive(Running& r) {
  if (flags_[kObstacleNear]) {
    finishMotion(false);  // the safety distance is broken: stop where we are
    return;
  }
  const Pose& est = base_.estimate();
  Vec2 here = est.position();
  std::size_t end = std::min(path_.size(), pathProgress_ + 30);
  double best = (path_[pathProgress_] - here).norm();
  for (std::size_t i = pathProgress_ + 1; i < end; ++i) {
    double d = (path_[i] - here).norm();
    if (d < best) {
      best = d;
      pathProgress_ = i;
    }
  }
  double toEnd = (path_.back() - here).norm();
  if (toEnd < r.tolerance) {
    pathProgress_ = path_.size() - 1;
    finishMotion(true);
    return;
  }
  Vec2 target = path_.back();
  for (std::size_t i = pathProgress_; i < path_.size(); ++i) {
    if ((path_[i] - here).norm() >= parameters_.lookAhead) {
      target = path_[i];
      break;
    }
  }
  Vec2 local = est.toLocal(target);
  double bearing = std::atan2(local.y(), local.x());
  if (std::abs(bearing) > degrees(50)) {  // face the path first
    if (turnBlocked(bearing)) {
      finishMotion(false);
      return;
    }
    base_.command(0, std::copysign(parameters_.turnRate, bearing));
    return;
  }
  double curvature = 2 * local.y() / local.squaredNorm();
  double v = std::min(r.speed, std::max(0.1, std::sqrt(2 * parameters_.base.acceleration * toEnd)));
  double w = v * curvature;
  if (std::abs(w) > parameters_.base.maxTurnRate) {
    v = parameters_.base.maxTurnRate / std::abs(curvature);
    w = std::copysign(parameters_.base.maxTurnRate, curvature);
  }
  base_.command(v, w);
}

// Holds a distance to the wall on one side from its two narrow sonars,
// rejecting readings that jump into door recesses.
void HallwayWorld::controlFollow(Running& r) {
  if (flags_[kObstacleNear]) {
    finishMotion(false);
    return;
  }
  if (base_.odometer() - r.startOdometer >= r.length) {
    finishMotion(true);
    return;
  }
  const double hw = parameters_.base.footprint.halfWidth;
  int aheadSensor = r.side > 0 ? kLeftAhead : kRightAhead;
  int behindSensor = r.side > 0 ? kLeftBehind : kRightBehind;
  double spacing = ring_[aheadSensor].position.x() - ring_[behindSensor].position.x();
  double a = readings_[aheadSensor], b = readings_[behindSensor];
  auto valid = [&](double reading) {
    if (reading > parameters_.wallLostDistance) return false;
    return r.wallDistance < 0 || std::abs(reading - r.wallDistance) < 0.3;
  };
  bool va = valid(a), vb = valid(b);
  double w = 0;
  if (va || vb) {
    double raw = va && vb ? (a + b) / 2 : (va ? a : b);
    r.wallDistance = r.wallDistance < 0 ? raw : 0.7 * r.wallDistance + 0.3 * raw;
    double angle = va && vb ? std::atan2(b - a, spacing) : 0.0;  // > 0: nose towards the wall
    double d = (raw + hw) * std::cos(angle);
    w = r.side * (1.0 * (d - r.distance) - 1.5 * angle);
    w = std::clamp(w, -0.4, 0.4);
    r.lostSince = -1;
  } else {
    if (r.lostSince < 0) r.lostSince = base_.odometer();
    if (base_.odometer() - r.lostSince > parameters_.wallLostDistance) {
      finishMotion(false);  // no wall to follow
      return;
    }
  }
  double v = r.speed * (1 - std::min(0.5, std::abs(w)));
  base_.command(v, w);
}

// Adds what the chair turned since the last cycle, by odometry, to r.turned.
void HallwayWorld::trackTurn(Running& r) {
  double heading = base_.estimate().heading;
  r.turned += wrapAngle(heading - r.startHeading);
  r.startHeading = heading;
}

// The sonars have looked again: the map counts as fresh until the chair drives on.
void HallwayWorld::mapRefreshed() {
  setFlag(kMapFresh, true);
  scannedAt_ = base_.odometer();
}

void HallwayWorld::controlTurn(Running& r) {
  trackTurn(r);
  double remaining = r.angle - r.turned;
  if (std::abs(remaining) < degrees(1)) {
    finishMotion(true);
    return;
  }
  if (turnBlocked(remaining)) {
    finishMotion(false);
    return;
  }
  double rate = std::min(parameters_.turnRate, std::max(0.15, 1.5 * std::abs(remaining)));
  base_.command(0, std::copysign(rate, remaining));
}

// A full turn on the spot while the sonars map the surroundings.
void HallwayWorld::controlScan(Running& r) {
  trackTurn(r);
  double remaining = 2 * kPi - r.turned;
  if (remaining < degrees(1)) {
    mapRefreshed();
    finishMotion(true);
    return;
  }
  if (turnBlocked(1)) {
    finishMotion(false);
    return;
  }
  double rate = std::min(parameters_.turnRate, std::max(0.15, 1.5 * remaining));
  base_.command(0, rate);
}

void HallwayWorld::controlBackOff(Running& r) {
  if (obstacleBehind()) {
    finishMotion(false);
    return;
  }
  if (base_.odometer() - r.startOdometer >= r.distance) {
    finishMotion(true);
    return;
  }
  base_.command(-parameters_.backOffSpeed, 0);
}

// Straight ahead on the dead-reckoned heading it started with, for a
// distance; stops short of anything inside the safety distance.
void HallwayWorld::controlAdvance(Running& r) {
  if (flags_[kObstacleNear]) {
    finishMotion(false);
    return;
  }
  double left = r.distance - (base_.odometer() - r.startOdometer);
  if (left <= 0.01) {
    mapRefreshed();  // the sonars have looked from nearer
    finishMotion(true);
    return;
  }
  double error = wrapAngle(r.startHeading - base_.estimate().heading);
  double v = std::min(r.speed, std::max(0.1, std::sqrt(2 * parameters_.base.acceleration * left)));
  base_.command(v, std::clamp(2.0 * error, -0.3, 0.3));
}

// --- construction

std::string defaultMapPath() {
  const std::string data = dataDirectory();
  return data.empty() ? std::string("course.map") : data + "/examples/hallway/course.map";
}

namespace {

// An experiment makes a world per trial: each map file is read and indexed
// once, and again only when it has changed since.
Map cachedMap(const std::string& path) {
  namespace fs = std::filesystem;
  static std::mutex mutex;
  static std::map<std::string, std::pair<fs::file_time_type, Map>, std::less<>> maps;
  std::error_code error;
  const fs::file_time_type written = fs::last_write_time(path, error);
  std::lock_guard lock(mutex);
  if (!error) {
    auto found = maps.find(path);
    if (found != maps.end() && found->second.first == written) return found->second.second;
  }
  Map map = loadMap(path);
  if (!error) maps.insert_or_assign(path, std::pair{written, map});
  return map;
}

}  // namespace

std::unique_ptr<HallwayWorld> makeHallway(const std::string& mapPath,
                                          const HallwayParameters& parameters) {
  return std::make_unique<HallwayWorld>(cachedMap(mapPath.empty() ? defaultMapPath() : mapPath),
                                        parameters);
}

}  // namespace marie::worlds::hallway

namespace marie::worlds {
std::unique_ptr<World> makeHallwayWorld(
    const std::string& mapPath,
    const std::vector<std::pair<std::string, std::string>>& parameters) {
  hallway::HallwayParameters model;
  hallway::applyParameters(model, parameters);
  return hallway::makeHallway(mapPath, model);
}
}  // namespace marie::worlds
