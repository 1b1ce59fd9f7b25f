// The `hallway` world: a 2D simulation of the paper's experiment (MARIE, a
// sonar-only wheelchair, driving through university hallways). Physics at
// 10 ms steps, sensors and controllers at 100 ms; docs/hallway.md has every
// model and parameter with its reason.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "runtime/observable.hpp"
#include "worlds/hallway/map.hpp"
#include "worlds/hallway/occupancy_grid.hpp"
#include "worlds/hallway/robot.hpp"
#include "worlds/hallway/sonar.hpp"
#include "worlds/world.hpp"

namespace marie::worlds::hallway {

struct SonarMount {
  Vec2 position;     // in the robot frame
  double direction;  // radians, from the robot's heading
  bool wide;         // wide beam (collision avoidance, map) or narrow (wall following)
};

// The sensor ring: 8 wide-beam sensors, then 4 narrow-beam ones.
enum Sensor : int {
  kFront,
  kFrontLeft,
  kFrontRight,
  kLeft,
  kRight,
  kRear,
  kRearLeft,
  kRearRight,
  kLeftAhead,
  kLeftBehind,
  kRightAhead,
  kRightBehind,
  kSensorCount
};
std::array<SonarMount, kSensorCount> defaultSonarRing(const Footprint& footprint);

struct HallwayParameters {
  BaseParameters base;
  OdometryErrors odometry;
  // Spread of the per-run draws (tyre pressure and load change them between
  // runs; the operator places the chair on the start mark by hand).
  bool drawRunErrors = true;
  double diameterRatioSigma = 0.0005;
  double wheelbaseRatioSigma = 0.003;
  double startPositionSigma = 0.03;            // m
  double startHeadingSigma = 0.3 * kPi / 180;  // rad

  Acoustics acoustics = defaultAcoustics();
  SonarSpec wideBeam{15 * kPi / 180, 5};
  SonarSpec narrowBeam{5 * kPi / 180, 3};
  BeamNoise noise;
  GridParameters grid;

  Millis mapIntervalMs = 200;     // the map task integrates readings at 5 Hz
  double planSeconds = 2.0;       // path planner computation on the 68030
  double lookAhead = 0.75;        // pure pursuit, m (docs/hallway.md, "Operations")
  double goalTolerance = 0.15;    // m, end of a path reached
  double defaultSafety = 0.5;     // m ahead of the front when no driver says
  double safetyMargin = 0.1;      // m beside the footprint the safety zone extends
  double rearSafety = 0.3;        // m behind, when backing off
  int obstacleConfirmations = 3;  // consecutive cycles with an echo in the zone
  int obstacleReleases = 3;       // consecutive cycles without one
  double wallRange = 1.5;         // m, a narrow pair this close sees a wall
  double wallAgreement = 0.25;    // m, the pair's readings agree within this
  double wallLostDistance = 2.0;  // m driven without a wall before the follower gives up
  double turnRate = 0.5;          // rad/s, turning and scanning on the spot
  double freshDistance = 0.5;     // m driven after a scan before the map counts as stale
  double backOffSpeed = 0.2;      // m/s
  double nearPathEnd = 1.0;       // m from the path's end (estimated) for near_path_end
};

struct TrajectorySample {
  Millis t;
  Pose truePose;
  Pose estimate;
};

// One reading, placed in the world from the true pose (for drawing).
struct Echo {
  Millis t;
  int sensor;
  Vec2 from;
  Vec2 to;  // the reading along the sensor's axis
  bool wide;
  bool maxRange;
};

class HallwayWorld : public World {
 public:
  explicit HallwayWorld(Map map, HallwayParameters parameters = {});
  // The world's observation refers back to it.
  HallwayWorld(const HallwayWorld&) = delete;
  HallwayWorld& operator=(const HallwayWorld&) = delete;

  // --- World
  void bind(const ir::Program& program, Random& random) override;
  void initialSensors(std::vector<SensorChange>& out) override;
  void advance(Millis now) override;
  StartOutcome start(const OperationStart& start) override;
  void abort(OperationHandle handle, Millis now) override;
  void sensorChanges(Millis now, std::vector<SensorChange>& out) override;
  void finished(Millis now, std::vector<FinishedOperation>& out) override;
  void halt() override;
  runtime::Observable* observable() override { return &observation_; }

  // The operations of the paper's path planner and driving module, and the
  // flag after which nothing can be repaired (`collided`).
  static const runtime::ModuleRoles& moduleRoles();

  // --- for drawing, statistics and tests
  const Map& map() const { return map_; }
  const OccupancyGrid& grid() const { return grid_; }
  const HallwayParameters& parameters() const { return parameters_; }
  const std::vector<TrajectorySample>& trajectory() const { return trajectory_; }
  const std::vector<Echo>& echoes() const { return echoes_; }
  void recordEchoes(bool on) { recordEchoes_ = on; }
  std::string_view regionOf(const Vec2& p) const { return map_.regionOf(p); }
  const Pose& truePose() const { return base_.truePose(); }
  const Pose& estimatedPose() const { return base_.estimate(); }
  bool collided() const { return collided_; }
  Vec2 collisionPoint() const { return collisionPoint_; }  // the true position at the contact
  Millis collisionTime() const { return collisionTime_; }
  const std::vector<Vec2>& path() const { return path_; }
  double reading(int sensor) const { return readings_[sensor]; }
  bool sensorFlag(std::string_view name) const;
  Millis now() const { return clock_; }

  // Operations by name with SI arguments, for tests and tools that drive the
  // world without a program. Returns the handle; results come from finished().
  struct Argument {
    std::string name;
    double value = 0;       // SI
    std::string word = {};  // enum arguments: `hallway`, `right`
  };
  OperationHandle startByName(std::string_view operation, const std::vector<Argument>& arguments,
                              Millis now);
  // Starts a run at the map's `start` with the per-run draws, as bind() does,
  // without a program (tools and tests drive it through startByName()).
  void beginRun(Random& random);
  // Places the robot (true and estimated pose alike) without a program or any
  // draw, then takes a sensor reading. For tests.
  void place(const Pose& pose, Random& random);

 private:
  // What studies see of a run (runtime::Observable), in plain data: the
  // accessors above, converted.
  class Observation final : public runtime::Observable {
   public:
    explicit Observation(HallwayWorld& world) : world_(world) {}
    const runtime::ModuleRoles& roles() const override { return moduleRoles(); }
    const runtime::MapDrawing& map() const override;
    std::string_view regionOf(runtime::MapPoint p) const override;
    runtime::MapPoint truePosition() const override;
    std::optional<runtime::MapPoint> collision() const override;
    std::vector<runtime::PathSample> trajectory() const override;
    void recordEchoes(bool on) override { world_.recordEchoes(on); }
    std::vector<runtime::RangeEcho> echoes() const override;

   private:
    HallwayWorld& world_;
    mutable std::optional<runtime::MapDrawing> drawing_;  // made when first asked for
  };

  enum class Op : std::uint8_t {
    PlanPath,
    Replan,
    DrivePath,
    FollowWall,
    Turn,
    Stop,
    Wait,
    Scan,
    BackOff,
    Advance
  };
  struct Running {
    OperationHandle handle;
    Op op;
    Millis started;
    Millis due = -1;     // timers: when it ends
    std::string target;  // PlanPath
    double speed = 0.4, safety = 0.5, distance = 0.7, length = 1, angle = 0;
    double tolerance = 0;  // DrivePath: how near the end counts as there
    int side = -1;         // FollowWall: +1 left, -1 right
    double startOdometer = 0, startHeading = 0, turned = 0;
    double lostSince = -1;     // FollowWall: odometer when the wall was lost
    double wallDistance = -1;  // FollowWall: filtered distance to the wall
  };

  void resetRun(const Pose& startPose, bool drawErrors);
  void physicsStep(double dt);
  void cycle();
  void senseAll();
  void readSensor(int sensor);  // one ping: trace, noise, and the map when it feeds it
  void updateFlags();
  void control();
  void controlDrive(Running& r);
  void controlFollow(Running& r);
  void controlTurn(Running& r);
  void controlScan(Running& r);
  void controlBackOff(Running& r);
  void controlAdvance(Running& r);
  void trackTurn(Running& r);
  void mapRefreshed();
  void finish(OperationHandle handle, bool ok);
  void finishMotion(bool ok);
  bool inSafetyZone(int sensor, double safety) const;
  bool obstacleBehind() const;
  bool turnBlocked(double turnDirection) const;
  double confirmedReading(int sensor) const;
  Running newOperation(OperationHandle handle, int kind, Millis started) const;
  void setArgument(Running& r, std::string_view name, double number, std::string_view word) const;
  bool beginOperation(Running r);
  void setFlag(int flag, bool value);
  void planTo(Running& r);

  Map map_;
  HallwayParameters parameters_;
  std::array<SonarMount, kSensorCount> ring_;
  Base base_;
  OccupancyGrid grid_;
  Random* random_ = nullptr;
  Random ownRandom_;  // used by place() and startByName() when no program is bound
  const ir::Program* program_ = nullptr;

  Millis clock_ = 0;
  std::array<double, kSensorCount> readings_{};
  std::array<double, kSensorCount> previousReadings_{};  // each sensor's reading before
  struct TracedBeam {
    bool valid = false;
    Pose from;         // the chair's true pose it was traced from
    double range = 0;  // before the noise
  };
  std::array<TracedBeam, kSensorCount> traced_{};
  BeamTracer wideTracer_, narrowTracer_;
  std::vector<Running> timers_;    // planning, at most a few
  std::optional<Running> motion_;  // the one operation that has the wheels
  std::vector<std::pair<Millis, FinishedOperation>> finished_;
  std::vector<SensorChange> changes_;
  OperationHandle nextOwnHandle_ = 1ull << 62;

  // Sensor flags: obstacle_near, collided, wall_left, wall_right, map_fresh,
  // room_to_turn, near_path_end.
  static constexpr int kFlagCount = 7;
  std::array<bool, kFlagCount> flags_{};
  std::array<ir::FlagId, kFlagCount> flagIds_;
  std::array<int, 3> obstacleCounts_{};  // front, front left, front right
  int clearCount_ = 0;
  double activeSafety_ = 0.5;
  double scannedAt_ = 0;  // odometer at the end of the last scan

  std::vector<Vec2> path_;
  std::size_t pathProgress_ = 0;
  std::string lastTarget_;

  bool collided_ = false;
  Vec2 collisionPoint_{0, 0};
  // The footprint was this far from every wall at clearanceFrom_ (true pose).
  double clearance_ = 0;
  Pose clearanceFrom_;
  double footprintRadius_;  // the farthest point of the footprint from the axle
  Millis collisionTime_ = -1;

  std::vector<TrajectorySample> trajectory_;
  std::vector<Echo> echoes_;
  bool recordEchoes_ = false;

  // By ir::OperationId: which operation, and its parameters' names.
  std::vector<int> operationKinds_;

  Observation observation_{*this};
};

// The default course, examples/hallway/course.map, from the installed tree
// (../share/marie next to the binary) or else the source tree.
std::string defaultMapPath();

// The hallway world on a map file (the default course for an empty path).
// Throws WorldError for a map that cannot be read or parsed, naming file:line.
std::unique_ptr<HallwayWorld> makeHallway(const std::string& mapPath,
                                          const HallwayParameters& parameters = {});

}  // namespace marie::worlds::hallway

namespace marie::worlds {
// The world factory's entry point: a hallway::HallwayWorld behind the World
// interface; its runs are seen through World::observable(). `parameters` are
// the model's by name (hallway/parameters.hpp); a name it does not have or a
// value out of its range throws WorldError.
std::unique_ptr<World> makeHallwayWorld(
    const std::string& mapPath,
    const std::vector<std::pair<std::string, std::string>>& parameters = {});
}  // namespace marie::worlds
