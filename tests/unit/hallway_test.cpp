// The hallway world: geometry, the sonar model, dead reckoning, A*, the path
// driver, the wall follower, the map format and the World interface.
#include <doctest/doctest.h>

#include <chrono>
#include <cmath>
#include <random>

#include "compiler/compile.hpp"
#include "runtime/executor.hpp"
#include "runtime/planner.hpp"
#include "worlds/hallway/hallway_world.hpp"
#include "worlds/hallway/parameters.hpp"

namespace marie::worlds::hallway {
namespace {

double degrees(double d) {
  return d * kPi / 180;
}

// A 30 m x 4 m corridor of brick along x, open inside.
constexpr const char* kCorridor = R"(
wall brick -1 -2  30 -2  30 2  -1 2  -1 -2
point start 0 0 0
point goal  6 0 0
point far   20 0 0
region inside -1 -2 30 2
)";

HallwayParameters exact() {
  HallwayParameters p;
  p.drawRunErrors = false;
  return p;
}

// Runs the world tick by tick until `handle` finishes or `limit` passes.
std::optional<bool> runUntil(HallwayWorld& world, OperationHandle handle, Millis limit) {
  std::vector<FinishedOperation> done;
  world.finished(world.now(), done);
  for (Millis t = world.now();; t += 100) {
    for (const FinishedOperation& f : done) {
      if (f.handle == handle) return f.ok;
    }
    if (t > limit) return std::nullopt;
    world.advance(t + 100);
    done.clear();
    world.finished(t + 100, done);
  }
}

TEST_CASE("hallway parameters: set by name, in their units and ranges") {
  HallwayParameters p;
  applyParameters(p, {{"look_ahead", "0.6"},
                      {"obstacle_growth", "0.3"},
                      {"wide_beam", "10"},
                      {"sonar_random_share", "0.1"},
                      {"obstacle_confirmations", "4"}});
  CHECK(p.lookAhead == 0.6);
  CHECK(p.grid.inflation == 0.3);
  CHECK(p.wideBeam.halfBeam == doctest::Approx(10 * kPi / 180));
  CHECK(p.noise.random == 0.1);
  CHECK(p.noise.hit == doctest::Approx(1 - 0.03 - 0.02 - 0.1));  // the rest are true echoes
  CHECK(p.obstacleConfirmations == 4);
  // Every listed default is the model's own.
  HallwayParameters defaults;
  for (const NamedParameter& n : namedParameters()) {
    HallwayParameters copy;
    n.set(copy, n.get(defaults));
    CHECK_MESSAGE(n.get(copy) == doctest::Approx(n.get(defaults)), n.name);
    CHECK(n.low <= n.get(defaults));
    CHECK(n.get(defaults) <= n.high);
  }
  auto refused = [](std::vector<std::pair<std::string, std::string>> values) {
    HallwayParameters q;
    try {
      applyParameters(q, values);
    } catch (const WorldError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(refused({{"wheels", "3"}}).find("no parameter `wheels`") != std::string::npos);
  CHECK(refused({{"look_ahead", "far"}}).find("expects a number") != std::string::npos);
  CHECK(refused({{"look_ahead", "0.6m"}}).find("expects a number") != std::string::npos);
  CHECK(refused({{"look_ahead", "50"}}).find("0.1 to 5 m") != std::string::npos);
  CHECK(refused({{"obstacle_confirmations", "2.5"}}).find("whole number") != std::string::npos);
  CHECK(
      refused({{"sonar_random_share", "0.6"}, {"sonar_short_share", "0.6"}}).find("more than 1") !=
      std::string::npos);
}

TEST_CASE("hallway geometry: rays meet segments, regions hold points") {
  Segment wall{{2, -1}, {2, 1}};
  auto hit = raySegment({0, 0}, {1, 0}, wall, 10);
  REQUIRE(hit);
  CHECK(*hit == doctest::Approx(2.0));
  CHECK_FALSE(raySegment({0, 0}, {-1, 0}, wall, 10));  // pointing away
  CHECK_FALSE(raySegment({0, 0}, {1, 0}, wall, 1.5));  // out of range
  CHECK_FALSE(raySegment({0, 2}, {1, 0}, wall, 10));   // passes above its end
  auto slanted = raySegment({0, 0}, Vec2(1, 1).normalized(), {{1, 0}, {1, 3}}, 10);
  REQUIRE(slanted);
  CHECK(*slanted == doctest::Approx(std::sqrt(2.0)));
  CHECK(segmentsIntersect({{0, 0}, {2, 2}}, {{0, 2}, {2, 0}}));
  CHECK_FALSE(segmentsIntersect({{0, 0}, {1, 0}}, {{0, 1}, {1, 1}}));
  CHECK(wrapAngle(degrees(270)) == doctest::Approx(degrees(-90)));

  Map map = parseMap(kCorridor, "corridor.map");
  CHECK(map.regionOf({5, 0}) == "inside");
  CHECK(map.regionOf({40, 0}).empty());
  auto cast = map.castRay({0, 0}, {1, 0}, 50);
  REQUIRE(cast);
  CHECK(cast->range == doctest::Approx(30.0));
  CHECK(map.touches({{29, 0}, {31, 0}}));
  CHECK_FALSE(map.touches({{1, 0}, {2, 0}}));
}

TEST_CASE("hallway clearance: the footprint's distance to the nearest wall") {
  const Rect box{{-1, -1}, {1, 1}};
  CHECK(segmentBoxDistance({{3, -5}, {3, 5}}, box) == doctest::Approx(2.0));  // beside
  CHECK(segmentBoxDistance({{2, 3}, {5, 3}}, box) == doctest::Approx(std::hypot(1.0, 2.0)));
  CHECK(segmentBoxDistance({{-3, 0}, {3, 0}}, box) == 0);     // across
  CHECK(segmentBoxDistance({{0, 0}, {0.5, 0.5}}, box) == 0);  // inside
  CHECK(segmentBoxDistance({{0, 3}, {3, 0}}, box) == doctest::Approx(0.5 * std::sqrt(2.0)));

  // The corridor's walls are 2 m either side of its axis; the chair's
  // footprint is 0.315 m either side of its own.
  Map map = parseMap(kCorridor, "corridor.map");
  Footprint f;
  CHECK(map.clearance({5, 0, 0}, f, 10) == doctest::Approx(2 - f.halfWidth));
  CHECK(map.clearance({5, 0, 0}, f, 0.5) == doctest::Approx(0.5));  // nothing within the margin
  CHECK(map.clearance({5, 0, kPi / 2}, f, 10) == doctest::Approx(2 - f.front));
  CHECK(map.clearance({29.5, 0, 0}, f, 10) == 0);  // its front is through the end wall
}

TEST_CASE("hallway map format: errors name the file and line") {
  auto message = [](const char* text) {
    try {
      parseMap(text, "bad.map");
    } catch (const WorldError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(message("wall brick 0 0 1 0\npoint start 0 0\nwall marble 0 0 1 1\n") ==
        "bad.map:3: unknown material `marble`; expected brick, plaster, wood, glass or metal");
  CHECK(message("wall brick 0 0 1\npoint start 0 0\n") ==
        "bad.map:1: a wall needs a material and at least two points");
  CHECK(message("wall brick 0 0 1 0\npoint start 0 zero\n") ==
        "bad.map:2: expected a number for y, found `zero`");
  CHECK(message("wall brick 0 0 1 0\n\ndoor 1 2\n") ==
        "bad.map:3: unknown entry `door`; expected wall, obstacle, point or region");
  CHECK(message("wall brick 0 0 1 0\npoint goal 0 0\n") ==
        "bad.map:3: the map has no `start` point");
  CHECK(message("wall brick 0 0 1 0\npoint start 0 0\npoint start 1 1\n") ==
        "bad.map:3: point `start` is defined twice");
  CHECK_THROWS_AS(loadMap("/nonexistent/course.map"), WorldError);
}

TEST_CASE("the default course parses and has the paper's places") {
  Map map = loadMap(defaultMapPath());
  for (const char* name : {"start", "hallway", "hall", "p2b", "p2", "p2br"})
    CHECK_MESSAGE(map.point(name) != nullptr, name);
  CHECK(map.regionOf(map.point("start")->pose.position()) == "start_room");
  CHECK(map.regionOf(map.point("p2")->pose.position()) == "hall");
  CHECK(map.regionOf({1.55, 0.5}) == "first_turn");
  bool metal = false;
  for (const Wall& w : map.walls) metal = metal || w.material == Material::Metal;
  CHECK(metal);
}

TEST_CASE("sonar: an echo at normal incidence on brick, none past the critical angle on metal") {
  const SonarSpec narrow{degrees(5), 3};
  Map brick = parseMap("wall brick 2 -3 2 3\npoint start 0 0\n", "brick.map");
  CHECK(traceBeam(brick, {0, 0, 0}, narrow, defaultAcoustics()) ==
        doctest::Approx(2.0).epsilon(0.01));
  // Rough brick still answers at 30 degrees.
  CHECK(traceBeam(brick, {0, 0, degrees(30)}, narrow, defaultAcoustics()) < 3.0);

  Map metal = parseMap("wall metal 2 -3 2 3\npoint start 0 0\n", "metal.map");
  CHECK(traceBeam(metal, {0, 0, 0}, narrow, defaultAcoustics()) ==
        doctest::Approx(2.0).epsilon(0.01));
  // At 30 degrees the metal mirrors the sound away: nothing comes back.
  CHECK(traceBeam(metal, {0, 0, degrees(30)}, narrow, defaultAcoustics()) == narrow.maxRange);

  // A mirrored ray that finds a rough wall comes back by the longer route.
  Map corner = parseMap("wall metal 2 -3 2 3\nwall brick -3 2 3 2\npoint start 0 0\n", "c.map");
  SonarSpec one{0, 1};
  double multipath = traceBeam(corner, {0, 0, degrees(30)}, one, defaultAcoustics());
  double direct = 2 / std::cos(degrees(30));
  CHECK(multipath > direct + 0.5);

  // The noise model keeps readings in range and around the traced distance.
  Random random(7);
  double sum = 0;
  int hits = 0;
  for (int i = 0; i < 1000; ++i) {
    double r = noisyReading(2.0, narrow, BeamNoise{}, random);
    CHECK(r >= narrow.minRange);
    CHECK(r <= narrow.maxRange);
    if (std::abs(r - 2.0) < 0.1) {
      sum += r;
      ++hits;
    }
  }
  CHECK(hits > 850);
  CHECK(sum / hits == doctest::Approx(2.0).epsilon(0.01));
}

TEST_CASE("odometry: the estimate drifts from the true pose by decimetres over 15 m") {
  OdometryErrors errors;
  errors.diameterRatio = 1.002;
  errors.wheelbaseRatio = 1.01;
  Base base(BaseParameters{}, errors, {0, 0, 0}, {0, 0, 0});
  Random random(11);
  base.command(0.5, 0);
  while (base.odometer() < 15) base.step(0.01, random);
  double apart = (base.truePose().position() - base.estimate().position()).norm();
  CHECK(base.estimate().x == doctest::Approx(15).epsilon(0.01));
  CHECK(apart > 0.1);
  CHECK(apart < 1.0);
  // With perfect wheels and no slip the estimate is the truth.
  OdometryErrors perfect{1, 1, 0, 0, 0, 0};
  Base ideal(BaseParameters{}, perfect, {0, 0, 0}, {0, 0, 0});
  ideal.command(0.5, 0.2);
  for (int i = 0; i < 2000; ++i) ideal.step(0.01, random);
  CHECK((ideal.truePose().position() - ideal.estimate().position()).norm() < 1e-9);
}

TEST_CASE("A*: a path across an open grid, none through a wall") {
  Map map = parseMap(kCorridor, "corridor.map");
  OccupancyGrid grid(map, GridParameters{});
  auto path = grid.planPath({0, 0}, {6, 1});
  REQUIRE(path.size() >= 2);
  CHECK((path.front() - Vec2(0, 0)).norm() < 1e-9);
  CHECK((path.back() - Vec2(6, 1)).norm() < 1e-9);
  double length = 0;
  for (std::size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  CHECK(length < 6.5);  // close to the straight line of 6.08 m

  // A goal the inflated wall just covers moves to the nearest free cell.
  auto near = grid.planPath({0, 0}, {6, 1.72});
  REQUIRE(near.size() >= 2);
  CHECK((near.back() - Vec2(6, 1.72)).norm() <= 0.3);
  CHECK(near.back().y() < 1.6);  // outside the 0.45 m inflation of the wall at y = 2

  // A wall across the corridor, sensed into the grid.
  int x0, y0;
  grid.cellOf({3, 0}, x0, y0);
  for (int y = 0; y < grid.height(); ++y) grid.setLogOdds(x0, y, 2.0);
  CHECK(grid.planPath({0, 0}, {6, 1}).empty());
  // A goal inside the inflated walls cannot be reached either.
  CHECK(grid.planPath({0, 0}, {0, 1.9}).empty());
}

TEST_CASE("occupancy grid: readings integrated when looked at give the grid of integrating each") {
  // The same readings into two grids: one is read after every reading (so
  // each is integrated at once), the other only searched in a window now and
  // then and read at the end. Cells covered by many readings, in both orders
  // of the clamp, must come out the same.
  Map map = parseMap(kCorridor, "corridor.map");
  OccupancyGrid eager(map, GridParameters{}), lazy(map, GridParameters{});
  Random random(11);
  std::uniform_real_distribution<double> x(0, 12), y(-1.8, 1.8), heading(-kPi, kPi),
      range(0.2, 4.0);
  for (int i = 0; i < 400; ++i) {
    Pose sensor{x(random), y(random), heading(random)};
    double reading = i % 7 == 0 ? 10.7 : range(random);  // some heard nothing
    eager.integrate(sensor, 15 * kPi / 180, reading, 10.7);
    lazy.integrate(sensor, 15 * kPi / 180, reading, 10.7);
    (void)eager.logOdds(0, 0);  // reads the grid, so integrates the reading
    if (i % 50 == 49) {         // a search reads only around its start and goal
      Vec2 from{x(random), 0}, to{x(random), 0};
      CHECK(eager.planPath(from, to) == lazy.planPath(from, to));
    }
  }
  int differing = 0;
  for (int cy = 0; cy < eager.height(); ++cy) {
    for (int cx = 0; cx < eager.width(); ++cx)
      differing += eager.logOdds(cx, cy) != lazy.logOdds(cx, cy);
  }
  CHECK(differing == 0);
}

TEST_CASE("the path driver reaches its goal; it stops for an obstacle inside its safety distance") {
  HallwayWorld world(parseMap(kCorridor, "corridor.map"), exact());
  Random random(3);
  world.place({0, 0, 0}, random);
  OperationHandle plan = world.startByName("plan_path", {{"target", 0, "goal"}}, 0);
  REQUIRE(runUntil(world, plan, 5000) == true);
  OperationHandle drive =
      world.startByName("drive_path", {{"speed", 0.4}, {"safety", 0.5}}, world.now());
  REQUIRE(runUntil(world, drive, 40000) == true);
  CHECK((world.estimatedPose().position() - Vec2(6, 0)).norm() < 0.2);
  CHECK((world.truePose().position() - Vec2(6, 0)).norm() < 0.3);
  CHECK_FALSE(world.collided());

  // With a tolerance of 1 m the driver is done a metre before the end.
  plan = world.startByName("plan_path", {{"target", 0, "far"}}, world.now());
  REQUIRE(runUntil(world, plan, world.now() + 5000) == true);
  drive = world.startByName("drive_path", {{"tolerance", 1.0}}, world.now());
  REQUIRE(runUntil(world, drive, world.now() + 60000) == true);
  CHECK(world.estimatedPose().x == doctest::Approx(19.0).epsilon(0.01));

  // A box stands 8 m ahead: beyond the map's range when the path is planned,
  // so the path runs through it and the driver must stop short of it.
  std::string blocked = std::string(kCorridor) + "obstacle crate wood 8 -1.5 8.4 1.5\n";
  HallwayWorld boxed(parseMap(blocked, "blocked.map"), exact());
  boxed.place({0, 0, 0}, random);
  plan = boxed.startByName("plan_path", {{"target", 0, "far"}}, 0);
  REQUIRE(runUntil(boxed, plan, 5000) == true);
  drive = boxed.startByName("drive_path", {{"speed", 0.4}, {"safety", 0.5}}, boxed.now());
  CHECK(runUntil(boxed, drive, 60000) == false);
  CHECK(boxed.sensorFlag("obstacle_near"));
  CHECK_FALSE(boxed.collided());
  double front = boxed.truePose().x + boxed.parameters().base.footprint.front;
  CHECK(front < 8.0);
  CHECK(front > 7.2);
}

TEST_CASE("the wall follower holds its distance") {
  HallwayWorld world(parseMap(kCorridor, "corridor.map"), exact());
  Random random(5);
  world.place({0, -0.9, degrees(5)}, random);  // 1.1 m from the right wall, nose off by 5 degrees
  OperationHandle follow = world.startByName(
      "follow_wall", {{"side", 0, "right"}, {"distance", 0.8}, {"length", 12}, {"speed", 0.5}}, 0);
  REQUIRE(runUntil(world, follow, 60000) == true);
  double wallDistance = world.truePose().y + 2;
  CHECK(wallDistance == doctest::Approx(0.8).epsilon(0.1));
  CHECK(std::abs(world.truePose().heading) < degrees(5));
  CHECK(world.truePose().x > 11);
  CHECK(world.sensorFlag("wall_right"));
  CHECK_FALSE(world.sensorFlag("wall_left"));
}

TEST_CASE("turning, scanning and backing off") {
  HallwayWorld world(parseMap(kCorridor, "corridor.map"), exact());
  Random random(9);
  world.place({5, 0, 0}, random);
  CHECK_FALSE(world.sensorFlag("map_fresh"));
  // Backing off along the corridor: 6 m of free floor behind.
  OperationHandle back = world.startByName("back_off", {{"distance", 0.4}}, world.now());
  REQUIRE(runUntil(world, back, 10000) == true);
  CHECK(world.estimatedPose().x == doctest::Approx(4.6).epsilon(0.02));
  OperationHandle turn = world.startByName("turn", {{"angle", degrees(90)}}, 0);
  REQUIRE(runUntil(world, turn, 10000) == true);
  CHECK(world.estimatedPose().heading == doctest::Approx(degrees(90)).epsilon(0.05));
  OperationHandle scan = world.startByName("scan", {}, world.now());
  REQUIRE(runUntil(world, scan, 30000) == true);
  CHECK(world.sensorFlag("map_fresh"));
  // Without a path the driver fails at once; so does replanning without a target.
  OperationHandle drive = world.startByName("drive_path", {}, world.now());
  CHECK(runUntil(world, drive, 0) == false);
  OperationHandle replan = world.startByName("replan", {}, world.now());
  CHECK(runUntil(world, replan, 0) == false);
  CHECK_THROWS_AS(world.startByName("fly", {}, world.now()), WorldError);
}

TEST_CASE("the rear sonars wake for a back-off and stop it short of a wall") {
  HallwayWorld world(parseMap(kCorridor, "corridor.map"), exact());
  Random random(13);
  world.place({1.0, 0, 0}, random);  // the corridor's end wall 1.7 m behind the chair
  for (Millis t = 100; t <= 300; t += 100) world.advance(t);
  const double silent = world.parameters().wideBeam.maxRange;
  CHECK(world.reading(kRear) == silent);  // silent while no back-off runs
  CHECK(world.reading(kLeft) < silent);   // the side ones do
  OperationHandle back = world.startByName("back_off", {{"distance", 3.0}}, world.now());
  CHECK(world.reading(kRear) == doctest::Approx(1.7).epsilon(0.05));  // pinged as it starts
  CHECK(runUntil(world, back, 30000) == false);                       // stopped by what is behind
  CHECK_FALSE(world.collided());
  const double rearEdge = world.truePose().x - world.parameters().base.footprint.rear;
  CHECK(rearEdge > -1.0);
  CHECK(rearEdge < -1.0 + 0.5);
}

TEST_CASE("advancing refreshes the map; a chair next to a wall has no room to turn") {
  HallwayWorld world(parseMap(kCorridor, "corridor.map"), exact());
  Random random(11);
  world.place({2, 0, 0}, random);
  CHECK(world.sensorFlag("room_to_turn"));  // 2 m of floor on either side
  CHECK_FALSE(world.sensorFlag("map_fresh"));
  OperationHandle advance = world.startByName("advance", {{"distance", 1.0}}, world.now());
  REQUIRE(runUntil(world, advance, 20000) == true);
  CHECK(world.estimatedPose().x == doctest::Approx(3.0).epsilon(0.02));
  CHECK(std::abs(world.estimatedPose().y) < 0.02);
  CHECK(world.sensorFlag("map_fresh"));

  // 0.45 m from the left wall the front corners' circle (0.81 m) does not
  // fit: a scan, which turns to the left, stops at once without touching it.
  HallwayWorld tight(parseMap(kCorridor, "corridor.map"), exact());
  tight.place({5, 2 - 0.315 - 0.45, 0}, random);
  for (Millis t = 100; t <= 300; t += 100) tight.advance(t);
  CHECK_FALSE(tight.sensorFlag("room_to_turn"));
  OperationHandle scan = tight.startByName("scan", {}, tight.now());
  CHECK(runUntil(tight, scan, 20000) == false);
  CHECK_FALSE(tight.collided());
  CHECK(std::abs(tight.truePose().heading) < degrees(10));
}

// What studies see of a run, through World::observable(): the hallway's own
// accessors in plain points, its map as a drawing, and its modules' roles.
TEST_CASE("the hallway world shows its map and its run through World::observable()") {
  std::string boxed = std::string(kCorridor) + "obstacle crate wood 10 -0.5 10.4 0.5\n";
  HallwayWorld world(parseMap(boxed, "boxed.map"), exact());
  runtime::Observable* seen = static_cast<World&>(world).observable();
  REQUIRE(seen != nullptr);
  CHECK(seen->roles().pathPlanners == std::vector<std::string>{"plan_path", "replan"});
  CHECK(seen->roles().drivers == std::vector<std::string>{"drive_path"});
  CHECK(seen->roles().terminalFlags == std::vector<std::string>{"collided"});

  const runtime::MapDrawing& map = seen->map();
  REQUIRE(map.styles.size() == std::size_t(kMaterialCount));
  CHECK(map.styles[0].name == "brick");
  CHECK(map.bounds.min.x == world.map().bounds.min.x());
  CHECK(map.bounds.max.y == world.map().bounds.max.y());
  REQUIRE(map.lines.size() == 4);  // the corridor's walls; the crate's edges are its block
  CHECK(map.styles[map.lines[0].style].name == "brick");
  REQUIRE(map.blocks.size() == 1);
  CHECK(map.blocks[0].label == "crate");
  CHECK(map.styles[map.blocks[0].style].name == "wood");
  CHECK(map.blocks[0].rect.max.x == doctest::Approx(10.4));
  REQUIRE(map.areas.size() == 1);
  CHECK(map.areas[0].name == "inside");
  REQUIRE(map.places.size() == 3);
  CHECK(map.places[0].name == "start");
  CHECK(map.places[0].start);
  CHECK_FALSE(map.places[1].start);
  CHECK(map.places[2].at.x == 20);
  CHECK(seen->regionOf({5, 0}) == "inside");
  CHECK(seen->regionOf({40, 0}).empty());

  // Straight into the crate with no safety distance: it stops at the contact.
  Random random(7);
  world.place({8, 0, 0}, random);
  seen->recordEchoes(true);
  CHECK_FALSE(seen->collision());
  OperationHandle advance =
      world.startByName("advance", {{"distance", 3.0}, {"speed", 0.3}, {"safety", 0.0}}, 0);
  CHECK(runUntil(world, advance, 30000) == false);
  REQUIRE(world.collided());
  REQUIRE(seen->collision());
  CHECK(seen->collision()->x == world.collisionPoint().x());
  CHECK(seen->collision()->y == world.collisionPoint().y());
  CHECK(seen->truePosition().x == world.truePose().x);

  std::vector<runtime::PathSample> samples = seen->trajectory();
  REQUIRE(samples.size() == world.trajectory().size());
  REQUIRE(samples.size() > 2);
  CHECK(samples.back().t == world.trajectory().back().t);
  CHECK(samples.back().truth.x == world.trajectory().back().truePose.x);
  CHECK(samples.back().estimate.y == world.trajectory().back().estimate.y);

  std::vector<runtime::RangeEcho> echoes = seen->echoes();
  REQUIRE(echoes.size() == world.echoes().size());
  REQUIRE_FALSE(echoes.empty());
  CHECK(echoes.back().to.x == world.echoes().back().to.x());
  CHECK(echoes.back().wide == world.echoes().back().wide);
}

// The World interface with a compiled program: the calls' arguments arrive
// by parameter name, sensor flags by their declared ids.
TEST_CASE("the hallway world behind the World interface") {
  compiler::CompileOptions options;
  options.stdlibDir = std::string(MARIE_SOURCE_DIR) + "/stdlib_macros";
  options.overlays["test.plan"] = R"(
import "hallway.macro";
mission m {
  final: path_found;
  simple plan_path(target: hallway) { turn_on: path_found; }
}
)";
  compiler::Compilation compiled = compiler::compileFile("test.plan", options);
  REQUIRE(compiled.program);
  const ir::Program& program = *compiled.program;

  std::unique_ptr<World> world = makeHallwayWorld("");
  Random random(1);
  world->bind(program, random);
  std::vector<SensorChange> initial;
  world->initialSensors(initial);
  // obstacle_near, collided, wall_left, wall_right, map_fresh, near_path_end
  // (room_to_turn is not declared by the stdlib, so it is not reported)
  CHECK(initial.size() == 6);
  for (const SensorChange& c : initial) CHECK(program.flags[c.flag].sensor);

  ir::NodeId leaf = program.nodes[program.mission].firstChild;
  const ir::Call& call = program.calls[program.nodes[leaf].call];
  world->start({42, leaf, &call, 0});
  std::vector<FinishedOperation> done;
  Millis t = 0;
  while (done.empty() && t < 10000) {
    t += 100;
    world->advance(t);
    std::vector<SensorChange> changes;
    world->sensorChanges(t, changes);
    for (const SensorChange& c : changes) CHECK(c.at <= t);
    world->finished(t, done);
  }
  REQUIRE(done.size() == 1);
  CHECK(done[0].handle == 42);
  CHECK(t == 2000);  // the path planner takes its two seconds
  auto* hallway = dynamic_cast<HallwayWorld*>(world.get());
  REQUIRE(hallway);
  CHECK(done[0].ok == !hallway->path().empty());
  CHECK(hallway->trajectory().size() == 21);  // the first reading and one every 100 ms
  world->halt();
}

// The course's mission, run whole: the same seed gives the same run.
TEST_CASE("the example mission is reproducible") {
  compiler::CompileOptions options;
  options.stdlibDir = std::string(MARIE_SOURCE_DIR) + "/stdlib_macros";
  compiler::Compilation compiled = compiler::compileFile(
      std::string(MARIE_SOURCE_DIR) + "/examples/hallway/hallway.plan", options);
  REQUIRE(compiled.program);
  auto once = [&](std::uint64_t seed) {
    std::unique_ptr<World> world = makeHallwayWorld("");
    std::unique_ptr<runtime::Planner> planner =
        runtime::makePlanner("marie2001", *compiled.program);
    runtime::RunOptions run;
    run.seed = seed;
    run.maxTimeMs = 300000;
    runtime::RunResult result =
        runtime::runMission(*compiled.program, *world, *planner, run, nullptr);
    auto* hallway = dynamic_cast<HallwayWorld*>(world.get());
    return std::make_tuple(result.success, result.endTimeMs, result.replans, hallway->truePose().x,
                           hallway->truePose().y);
  };
  auto first = once(4);
  CHECK(first == once(4));
  CHECK(std::get<1>(first) > 20000);  // a real drive, not a shortcut
  // The outcomes `marie run examples/hallway/hallway.plan --world hallway
  // --seed N` shows; a change to the models or the stdlib that moves them
  // has to say so here.
  auto [arrived, endMs, replans, x, y] = once(1);
  CHECK(arrived);
  CHECK(endMs == 93600);
  CHECK(replans == 6);
  CHECK(x > 19);  // at p2, in the hall
  auto [arrived2, endMs2, replans2, x2, y2] = once(19);
  CHECK_FALSE(arrived2);  // lost in the first turn
  CHECK(endMs2 == 15500);
  CHECK(y2 < 1);
}

}  // namespace
}  // namespace marie::worlds::hallway
