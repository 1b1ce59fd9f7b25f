// `marie experiment`'s parts: the Wilson interval against published values,
// the classification of hand-made traces (retry, step by step, useless picks,
// where a trial failed), and shards merged back into a single run's summary.
#include <doctest/doctest.h>

#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "compiler/compile.hpp"
#include "study/experiment.hpp"
#include "worlds/worlds.hpp"

namespace {

using namespace marie;
namespace ex = study::experiment;
using marie::EventKind;
using marie::TraceEvent;

// A folder under /tmp removed at the end of the test.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    char pattern[] = "/tmp/marie-experiment-XXXXXX";
    path = mkdtemp(pattern);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
    return (path / name).string();
  }
};

constexpr const char* kPlan = R"(
flags { path_found, at_end }
sensors { obstacle_near, collided }
enum place { p2 }
operation plan_path(target: place);
operation drive_path();
operation scan();

macro rescan {
  initial: !path_found;
  final: path_found;
  simple scan();
  simple plan_path(target: p2) { turn_on: path_found; }
}
macro drive_on {
  initial: path_found;
  final: at_end;
  simple drive_path() { during: !obstacle_near; turn_on: at_end; }
}
mission trip {
  during: !collided;
  final: at_end;
  max_replans: 2;
  simple plan_path(target: p2) { turn_on: path_found; }
  simple drive_path() { during: !obstacle_near; turn_on: at_end; }
}
)";

struct Compiled {
  TempDir dir;
  compiler::Compilation compilation;
  explicit Compiled(const char* text)
      : compilation(compiler::compileFile(dir.write("trip.plan", text))) {
    REQUIRE_MESSAGE(compilation.program.has_value(), "the test plan must compile");
  }
  const ir::Program& program() const { return *compilation.program; }
};

// The roles of kPlan's operations, named as the hallway world names its own.
ex::ClassifyOptions tripRoles() {
  ex::ClassifyOptions options;
  options.roles.pathPlanners = {"plan_path"};
  options.roles.drivers = {"drive_path"};
  options.roles.terminalFlags = {"collided"};
  return options;
}

// Builds traces event by event, as the executor would emit them.
struct TraceBuilder {
  std::vector<TraceEvent> events;
  TraceBuilder& node(EventKind kind, double t, const std::string& path,
                     const std::string& reason = "") {
    TraceEvent e;
    e.kind = kind;
    e.t = static_cast<marie::Millis>(t * 1000);
    e.node = path;
    e.reason = reason;
    events.push_back(e);
    return *this;
  }
  TraceBuilder& start(double t, const std::string& path) { return node(EventKind::Start, t, path); }
  TraceBuilder& ok(double t, const std::string& path) { return node(EventKind::Success, t, path); }
  TraceBuilder& fail(double t, const std::string& path, const std::string& reason) {
    return node(EventKind::Failure, t, path, reason);
  }
  TraceBuilder& flag(double t, const std::string& name, bool value, const std::string& by) {
    TraceEvent e;
    e.kind = EventKind::Flag;
    e.t = static_cast<marie::Millis>(t * 1000);
    e.flag = name;
    e.value = value;
    e.by = by;
    events.push_back(e);
    return *this;
  }
  TraceBuilder& replan(double t, const std::string& path, std::vector<std::string> goals,
                       const std::string& macro, const std::string& step = "goal") {
    TraceEvent e;
    e.kind = EventKind::Replan;
    e.t = static_cast<marie::Millis>(t * 1000);
    e.node = path;
    e.goals = std::move(goals);
    e.macro = macro;
    e.step = step;
    e.strategy = "marie2001";
    events.push_back(e);
    return *this;
  }
  TraceBuilder& mission(double t, bool success) {
    TraceEvent e;
    e.kind = EventKind::Mission;
    e.t = static_cast<marie::Millis>(t * 1000);
    e.success = success;
    events.push_back(e);
    return *this;
  }
  ex::TrialRecord classify(const ir::Program& program,
                           const ex::ClassifyOptions& options = tripRoles()) const {
    ex::PlanIndex index(program, options);
    ex::TrialObserver observer(index);
    for (const TraceEvent& e : events) observer.event(e);
    ex::TrialRecord record;
    observer.fill(record);
    return record;
  }
};

}  // namespace

TEST_CASE("experiment: the Wilson score interval matches published values") {
  ex::Interval none = ex::wilson95(0, 10);
  CHECK(none.low == doctest::Approx(0.0));
  CHECK(none.high == doctest::Approx(0.2775).epsilon(1e-3));
  ex::Interval eight = ex::wilson95(8, 10);
  CHECK(eight.low == doctest::Approx(0.4902).epsilon(1e-3));
  CHECK(eight.high == doctest::Approx(0.9433).epsilon(1e-3));
  ex::Interval seventy = ex::wilson95(700, 1000);
  CHECK(seventy.low == doctest::Approx(0.6709).epsilon(1e-3));
  CHECK(seventy.high == doctest::Approx(0.7276).epsilon(1e-3));
  ex::Interval all = ex::wilson95(1000, 1000);
  CHECK(all.low == doctest::Approx(0.99617).epsilon(1e-4));
  CHECK(all.high == doctest::Approx(1.0));
  ex::Interval empty = ex::wilson95(0, 0);
  CHECK(empty.low == 0.0);
  CHECK(empty.high == 1.0);
}

TEST_CASE("experiment: node paths resolve through macro instances to their operations") {
  Compiled c(kPlan);
  ex::PlanIndex index(c.program(), tripRoles());
  using Role = ex::PlanIndex::Role;
  CHECK(index.resolve("trip").role == Role::Composite);
  CHECK(index.resolve("trip/plan_path").role == Role::PathPlanner);
  CHECK_FALSE(index.resolve("trip/plan_path").inMacro);
  CHECK(index.resolve("trip/drive_path").role == Role::Driver);
  CHECK(index.resolve("trip/rescan#2/scan").role == Role::OtherLeaf);
  CHECK(index.resolve("trip/drive_on/drive_path").role == Role::Driver);
  CHECK(index.resolve("trip/drive_on/drive_path").inMacro);
  CHECK(index.resolve("trip/nowhere").role == Role::Unknown);
  CHECK(index.resolve("other/plan_path").role == Role::Unknown);
}

TEST_CASE("experiment: the world names the operations that play the paper's modules") {
  Compiled c(kPlan);
  using Role = ex::PlanIndex::Role;
  SourceManager sources;
  Diagnostics diags;
  std::unique_ptr<runtime::World> hallway =
      worlds::makeWorld("hallway", c.program(), sources, diags);
  REQUIRE(hallway);
  ex::ClassifyOptions named = ex::classifyOptionsFor(*hallway);
  CHECK(named.roles.pathPlanners == std::vector<std::string>{"plan_path", "replan"});
  CHECK(named.roles.drivers == std::vector<std::string>{"drive_path"});
  CHECK(named.roles.terminalFlags == std::vector<std::string>{"collided"});
  ex::PlanIndex index(c.program(), named);
  CHECK(index.resolve("trip/plan_path").role == Role::PathPlanner);
  CHECK(index.resolve("trip/drive_on/drive_path").role == Role::Driver);
  CHECK(index.terminal(*index.flag("collided")));

  // A world that shows nothing names no modules: every operation then plays
  // both, matched with itself, so plan_path failing and then succeeding
  // after the planner's macros is a retry all the same.
  ex::ClassifyOptions unnamed = ex::classifyOptionsFor(*worlds::makeDefaultWorld());
  CHECK(unnamed.roles.pathPlanners.empty());
  CHECK(unnamed.roles.drivers.empty());
  CHECK(unnamed.roles.terminalFlags.empty());
  ex::PlanIndex bare(c.program(), unnamed);
  CHECK(bare.resolve("trip/plan_path").role == Role::OtherLeaf);
  CHECK_FALSE(bare.terminal(*bare.flag("collided")));
  TraceBuilder trace;
  trace.start(0, "trip")
      .start(0, "trip/plan_path")
      .fail(1.5, "trip/plan_path", "operation")
      .replan(1.5, "trip", {"path_found"}, "rescan")
      .start(1.5, "trip/rescan")
      .start(1.5, "trip/rescan/plan_path")
      .flag(3.5, "path_found", true, "trip/rescan/plan_path")
      .ok(3.5, "trip/rescan/plan_path")
      .ok(3.5, "trip/rescan")
      .mission(3.5, false);
  CHECK(trace.classify(c.program(), named).retry);
  CHECK(trace.classify(c.program(), unnamed).retry);
}

TEST_CASE("experiment: a path found after the planner's macros is a retry") {
  Compiled c(kPlan);
  TraceBuilder trace;
  trace.start(0, "trip")
      .start(0, "trip/plan_path")
      .fail(1.5, "trip/plan_path", "operation")
      .replan(1.5, "trip", {"at_end"}, "drive_on")  // not allowed in reality: a useless pick here
      .fail(1.5, "trip/drive_on", "initial")
      .replan(1.5, "trip", {"at_end"}, "rescan")
      .start(1.5, "trip/rescan")
      .start(1.5, "trip/rescan/scan")
      .ok(6.5, "trip/rescan/scan")
      .start(6.5, "trip/rescan/plan_path")
      .flag(8.0, "path_found", true, "trip/rescan/plan_path")
      .ok(8.0, "trip/rescan/plan_path")
      .ok(8.0, "trip/rescan")
      .replan(8.0, "trip", {"at_end"}, "drive_on")
      .start(8.0, "trip/drive_on#2")
      .start(8.0, "trip/drive_on#2/drive_path")
      .flag(90.0, "at_end", true, "trip/drive_on#2/drive_path")
      .ok(90.0, "trip/drive_on#2/drive_path")
      .ok(90.0, "trip/drive_on#2")
      .ok(90.0, "trip")
      .mission(90.0, true);
  ex::TrialRecord r = trace.classify(c.program());
  CHECK(r.success);
  CHECK(r.retry);
  CHECK_FALSE(r.stepByStep);
  CHECK(r.picks == 3);
  // drive_on failed at once: useless. rescan ended without at_end but made
  // path_found true for the drive_on that reached it: useful.
  CHECK(r.uselessPicks == 1);
  CHECK(r.uselessTimeMs == 0);
  CHECK(r.missionTimeMs == 90000);
  CHECK(r.failureNode.empty());
}

TEST_CASE("experiment: a driver interrupted by its during and finished by macros is step by step") {
  Compiled c(kPlan);
  TraceBuilder trace;
  trace.start(0, "trip")
      .start(0, "trip/plan_path")
      .flag(1.5, "path_found", true, "trip/plan_path")
      .ok(1.5, "trip/plan_path")
      .start(1.5, "trip/drive_path")
      .flag(40, "obstacle_near", true, "world")
      .fail(40, "trip/drive_path", "during")
      .replan(40, "trip", {"at_end"}, "drive_on")
      .start(40, "trip/drive_on")
      .fail(40, "trip/drive_on", "during")
      .flag(42, "obstacle_near", false, "world")
      .replan(42, "trip", {"at_end"}, "drive_on")
      .start(42, "trip/drive_on#2")
      .start(42, "trip/drive_on#2/drive_path")
      .flag(100, "at_end", true, "trip/drive_on#2/drive_path")
      .ok(100, "trip/drive_on#2/drive_path")
      .ok(100, "trip/drive_on#2")
      .ok(100, "trip")
      .mission(100, true);
  ex::TrialRecord r = trace.classify(c.program());
  CHECK(r.success);
  CHECK(r.stepByStep);
  CHECK_FALSE(r.retry);
  CHECK(r.picks == 2);
  CHECK(r.uselessPicks == 1);
  CHECK(r.uselessTimeMs == 0);
}

TEST_CASE("experiment: in a world that names no modules, each operation is matched with itself") {
  Compiled c(kPlan);
  // The retry trace above: plan_path failed, a replan, plan_path succeeded.
  TraceBuilder retry;
  retry.start(0, "trip")
      .fail(1.5, "trip/plan_path", "operation")
      .replan(1.5, "trip", {"at_end"}, "rescan")
      .start(1.5, "trip/rescan")
      .ok(6.5, "trip/rescan/scan")
      .flag(8.0, "path_found", true, "trip/rescan/plan_path")
      .ok(8.0, "trip/rescan/plan_path")
      .ok(8.0, "trip/rescan")
      .replan(8.0, "trip", {"at_end"}, "drive_on")
      .start(8.0, "trip/drive_on")
      .flag(90.0, "at_end", true, "trip/drive_on/drive_path")
      .ok(90.0, "trip/drive_on/drive_path")
      .ok(90.0, "trip/drive_on")
      .mission(90.0, true);
  ex::TrialRecord r = retry.classify(c.program(), ex::ClassifyOptions{});
  CHECK(r.retry);
  CHECK_FALSE(r.stepByStep);
  // Per macro: inserted, and the useless ones. rescan did not reach at_end,
  // but it made true path_found, the initial of drive_on, which did: useful.
  REQUIRE(r.macros.size() == 2);
  CHECK(r.macros["rescan"].inserted == 1);
  CHECK(r.macros["rescan"].useless == 0);
  CHECK(r.macros["drive_on"].inserted == 1);
  CHECK(r.macros["drive_on"].useless == 0);

  // Another operation succeeding after the replan is no retry of plan_path.
  TraceBuilder other;
  other.start(0, "trip")
      .fail(1.5, "trip/plan_path", "operation")
      .replan(1.5, "trip", {"at_end"}, "drive_on")
      .start(1.5, "trip/drive_on")
      .flag(90.0, "at_end", true, "trip/drive_on/drive_path")
      .ok(90.0, "trip/drive_on/drive_path")
      .ok(90.0, "trip/drive_on")
      .mission(90.0, true);
  CHECK_FALSE(other.classify(c.program(), ex::ClassifyOptions{}).retry);
  CHECK_FALSE(other.classify(c.program(), ex::ClassifyOptions{}).stepByStep);

  // A leaf stopped by its during and finished inside a macro: step by step.
  TraceBuilder step;
  step.start(0, "trip")
      .flag(1.5, "path_found", true, "trip/plan_path")
      .ok(1.5, "trip/plan_path")
      .flag(40, "obstacle_near", true, "world")
      .fail(40, "trip/drive_path", "during")
      .flag(42, "obstacle_near", false, "world")
      .replan(42, "trip", {"at_end"}, "drive_on")
      .start(42, "trip/drive_on")
      .flag(100, "at_end", true, "trip/drive_on/drive_path")
      .ok(100, "trip/drive_on/drive_path")
      .ok(100, "trip/drive_on")
      .mission(100, true);
  ex::TrialRecord s = step.classify(c.program(), ex::ClassifyOptions{});
  CHECK(s.stepByStep);
  CHECK_FALSE(s.retry);
}

TEST_CASE("experiment: a summary counts failures by node and reason and each macro's part") {
  std::vector<ex::TrialRecord> records(3);
  records[0].success = true;
  records[0].macros["rescan"] = {2, 1};
  records[1].failureNode = "trip/plan_path";
  records[1].failureReason = "operation";
  records[1].macros["rescan"] = {1, 1};
  records[1].macros["drive_on"] = {1, 0};
  records[2].failureNode = "trip/plan_path";
  records[2].failureReason = "initial";
  for (std::uint64_t i = 0; i < 3; ++i) {
    records[i].strategy = "marie2001";
    records[i].index = i;
  }
  std::vector<ex::StrategySummary> s = ex::summarize({"marie2001"}, records);
  REQUIRE(s.size() == 1);
  CHECK(s[0].failuresByNode["trip/plan_path"]["operation"] == 1);
  CHECK(s[0].failuresByNode["trip/plan_path"]["initial"] == 1);
  CHECK(s[0].macros["rescan"].inserted == 3);
  CHECK(s[0].macros["rescan"].useless == 2);
  CHECK(s[0].macros["rescan"].inSuccesses == 1);
  CHECK(s[0].macros["drive_on"].inSuccesses == 0);
  nlohmann::ordered_json j = ex::summaryJson(s)["strategies"]["marie2001"];
  CHECK(j["macros"]["rescan"] ==
        nlohmann::ordered_json({{"inserted", 3}, {"useless", 2}, {"in_successes", 1}}));
  CHECK(j["failures_by_node"]["trip/plan_path"]["initial"] == 1);
  // No world showed these runs: no collisions or regions.
  CHECK_FALSE(j.contains("collisions"));
  CHECK_FALSE(j.contains("failures_by_region"));
}

TEST_CASE("experiment: a sweep's points are the cartesian product, the last parameter fastest") {
  ex::Sweep sweep;
  sweep.parameters.push_back(ex::parseSetting("look_ahead=0.6,0.75,0.9"));
  sweep.parameters.push_back(ex::parseSetting("obstacle_growth=0.3,0.4"));
  CHECK(sweep.points() == 6);
  using Values = std::vector<std::pair<std::string, std::string>>;
  CHECK(sweep.point(0) == Values{{"look_ahead", "0.6"}, {"obstacle_growth", "0.3"}});
  CHECK(sweep.point(1) == Values{{"look_ahead", "0.6"}, {"obstacle_growth", "0.4"}});
  CHECK(sweep.point(5) == Values{{"look_ahead", "0.9"}, {"obstacle_growth", "0.4"}});
  CHECK_THROWS_WITH_AS(ex::parseSetting("look_ahead"), doctest::Contains("NAME=V1,V2"),
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(ex::parseSetting("look_ahead=0.6,,0.7"), doctest::Contains("empty value"),
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(ex::parseSetting("look_ahead=0.6,0.6"), doctest::Contains("twice"),
                       std::invalid_argument);
}

TEST_CASE("experiment: a driver that ends by itself after a plain re-run is not step by step") {
  Compiled c(kPlan);
  TraceBuilder trace;
  // The driver fails for want of a path (an operation failure), not its during.
  trace.start(0, "trip")
      .start(0, "trip/plan_path")
      .flag(1.5, "path_found", true, "trip/plan_path")
      .ok(1.5, "trip/plan_path")
      .start(1.5, "trip/drive_path")
      .fail(1.5, "trip/drive_path", "operation")
      .replan(1.5, "trip", {"at_end"}, "drive_on")
      .start(1.5, "trip/drive_on")
      .start(1.5, "trip/drive_on/drive_path")
      .flag(80, "at_end", true, "trip/drive_on/drive_path")
      .ok(80, "trip/drive_on/drive_path")
      .ok(80, "trip/drive_on")
      .ok(80, "trip")
      .mission(80, true);
  ex::TrialRecord r = trace.classify(c.program());
  CHECK_FALSE(r.stepByStep);
  CHECK_FALSE(r.retry);
  CHECK(r.uselessPicks == 0);
}

TEST_CASE("experiment: a pick is judged by one rule whichever step chose it") {
  Compiled c(kPlan);
  // The path planner fails; rescan reaches path_found, a precondition of
  // drive_on, which then ends the trip: both picks are useful, whether rescan
  // came from the regression step or the random one.
  auto trial = [&](const std::string& step, bool driveReachesEnd) {
    TraceBuilder trace;
    trace.start(0, "trip")
        .start(0, "trip/plan_path")
        .fail(2, "trip/plan_path", "operation")
        .replan(2, "trip", {"at_end"}, "rescan", step)
        .start(2, "trip/rescan")
        .start(2, "trip/rescan/scan")
        .ok(6, "trip/rescan/scan")
        .start(6, "trip/rescan/plan_path")
        .flag(8, "path_found", true, "trip/rescan/plan_path")
        .ok(8, "trip/rescan/plan_path")
        .ok(8, "trip/rescan")
        .replan(8, "trip", {"at_end"}, "drive_on")
        .start(8, "trip/drive_on")
        .start(8, "trip/drive_on/drive_path");
    if (driveReachesEnd) {
      trace.flag(60, "at_end", true, "trip/drive_on/drive_path")
          .ok(60, "trip/drive_on/drive_path")
          .ok(60, "trip/drive_on")
          .ok(60, "trip")
          .mission(60, true);
    } else {
      trace.fail(60, "trip/drive_on/drive_path", "during")
          .fail(60, "trip/drive_on", "exhausted")
          .fail(60, "trip", "exhausted")
          .mission(60, false);
    }
    return trace.classify(c.program());
  };
  for (const char* step : {"regression", "random", "goal"}) {
    CAPTURE(step);
    ex::TrialRecord reached = trial(step, true);
    CHECK(reached.picks == 2);
    CHECK(reached.uselessPicks == 0);
    CHECK(reached.uselessTimeMs == 0);
    // The drive that rescan made possible fails: rescan served nothing either.
    ex::TrialRecord stopped = trial(step, false);
    CHECK(stopped.uselessPicks == 2);
    CHECK(stopped.uselessTimeMs == 58000);
    CHECK(stopped.randomPicks == (std::string(step) == "random" ? 1 : 0));
    CHECK(stopped.uselessRandomPicks == stopped.randomPicks);
  }
}

TEST_CASE("experiment: two strategies' picks pair by trial, node and occurrence") {
  auto record = [](const std::string& strategy, std::uint64_t trial,
                   std::vector<std::pair<std::string, std::string>> choices) {
    ex::TrialRecord r;
    r.strategy = strategy;
    r.index = trial;
    r.picks = static_cast<int>(choices.size());
    r.choices = std::move(choices);
    return r;
  };
  std::vector<ex::TrialRecord> records = {
      record("a", 0, {{"m/go", "x"}, {"m/go", "y"}, {"m/back", "z"}}),
      record("b", 0, {{"m/go", "x"}, {"m/go", "w"}, {"m/other", "z"}}),
      record("a", 1, {{"m/go", "x"}}),
      record("b", 1, {}),
      record("b", 2, {{"m/go", "x"}}),  // a has no trial 2
  };
  std::vector<ex::StrategySummary> s = ex::summarize({"a", "b"}, records);
  REQUIRE(s.size() == 2);
  REQUIRE(s[0].choosingDifferently.size() == 1);
  const auto& ab = s[0].choosingDifferently[0];
  CHECK(ab.other == "b");
  CHECK(ab.pairedPicks == 2);  // m/go's first and second picks of trial 0
  CHECK(ab.differentPicks == 1);
  CHECK(ab.share == doctest::Approx(0.5));
  const auto& ba = s[1].choosingDifferently[0];
  CHECK(ba.other == "a");
  CHECK(ba.pairedPicks == 2);
  CHECK(ba.differentPicks == 1);
}

TEST_CASE("experiment: a failed trial names the first leaf failure since the plan last went on") {
  Compiled c(kPlan);
  SUBCASE("successes inside macros that reach none of their goals repair nothing") {
    TraceBuilder trace;
    trace.start(0, "trip")
        .start(0, "trip/plan_path")
        .fail(1.5, "trip/plan_path", "operation")
        .replan(1.5, "trip", {"at_end"}, "rescan")
        .start(1.5, "trip/rescan")
        .start(1.5, "trip/rescan/scan")
        .ok(6, "trip/rescan/scan")
        .start(6, "trip/rescan/plan_path")
        .flag(7.5, "path_found", true, "trip/rescan/plan_path")
        .ok(7.5, "trip/rescan/plan_path")
        .ok(7.5, "trip/rescan")
        .replan(7.5, "trip", {"at_end"}, "drive_on")
        .start(7.5, "trip/drive_on")
        .start(7.5, "trip/drive_on/drive_path")
        .fail(30, "trip/drive_on/drive_path", "operation")
        .fail(30, "trip/drive_on", "exhausted")
        .fail(30, "trip", "exhausted")
        .mission(30, false);
    ex::TrialRecord r = trace.classify(c.program());
    CHECK_FALSE(r.success);
    CHECK(r.failureNode == "trip/plan_path");
    CHECK(r.failureReason == "operation");
    // Classes are kept for failed trials too; the summary counts them for successes only.
    CHECK(r.retry);
    CHECK(r.uselessPicks == 2);
  }
  SUBCASE("a success of the skeleton ends an earlier failure") {
    TraceBuilder trace;
    trace.start(0, "trip")
        .start(0, "trip/plan_path")
        .flag(1.5, "path_found", true, "trip/plan_path")
        .ok(1.5, "trip/plan_path")
        .start(1.5, "trip/drive_path")
        .fail(20, "trip/drive_path", "operation")
        .replan(20, "trip", {"at_end"}, "drive_on")
        .start(20, "trip/drive_on")
        .start(20, "trip/drive_on/drive_path")
        .fail(25, "trip/drive_on/drive_path", "during")
        .fail(25, "trip/drive_on", "exhausted")
        .fail(25, "trip", "exhausted")
        .mission(25, false);
    ex::TrialRecord r = trace.classify(c.program());
    CHECK(r.failureNode == "trip/drive_path");
    CHECK(r.failureReason == "operation");
  }
  SUBCASE("after a collision, later successes repair nothing") {
    TraceBuilder trace;
    trace.start(0, "trip")
        .start(0, "trip/plan_path")
        .flag(1.5, "path_found", true, "trip/plan_path")
        .ok(1.5, "trip/plan_path")
        .start(1.5, "trip/drive_path")
        .flag(12, "collided", true, "world")
        .fail(12, "trip/drive_path", "aborted")
        .fail(12, "trip", "during")
        .mission(12, false);
    ex::TrialRecord r = trace.classify(c.program());
    CHECK(r.failureNode == "trip/drive_path");
    CHECK(r.failureReason == "aborted");
  }
  SUBCASE("no leaf failed: the node whose replan failed") {
    TraceBuilder trace;
    trace.start(0, "trip").start(0, "trip/plan_path").ok(1, "trip/plan_path");
    trace.start(1, "trip/drive_path").ok(2, "trip/drive_path");
    TraceEvent failed;
    failed.kind = EventKind::ReplanFailed;
    failed.t = 2000;
    failed.node = "trip";
    failed.goals = {"at_end"};
    failed.why = "no_macro";
    trace.events.push_back(failed);
    trace.fail(2, "trip", "exhausted").mission(2, false);
    ex::TrialRecord r = trace.classify(c.program());
    CHECK(r.failureNode == "trip");
    CHECK(r.failureReason == "no_macro");
  }
}

TEST_CASE("experiment: polylines are simplified within their tolerance") {
  std::vector<ex::Point> line;
  for (int i = 0; i <= 100; ++i) line.push_back({static_cast<float>(i) * 0.1f, 0.001f * (i % 2)});
  line.push_back({10, 5});
  std::vector<ex::Point> kept = ex::simplify(line, 0.01);
  REQUIRE(kept.size() == 3);
  CHECK(kept[1].x == doctest::Approx(10.0));
  CHECK(kept[2].y == doctest::Approx(5.0));
}

TEST_CASE("experiment: shards merged give the summary of a single run") {
  Compiled c(kPlan);
  // A world whose outcomes are drawn from the run's generator: trials differ.
  std::string worldPath = c.dir.write("random.world", R"(
world random_trip {
  plan_path -> ok after 1 s @ 0.6 | fail after 1 s;
  scan -> ok after 2 s;
  drive_path -> ok after 20 s @ 0.3 | fail after 5 s;
}
)");
  const ir::Program& program = c.program();
  ex::WorldFactory makeWorld = [&](const ex::TrialSpec&) -> std::unique_ptr<runtime::World> {
    SourceManager sources;
    Diagnostics diags;
    return worlds::makeWorld(worldPath, program, sources, diags);
  };
  ex::PlanIndex index(program, ex::classifyOptionsFor(*makeWorld(ex::TrialSpec{})));
  const std::vector<std::string> strategies{"marie2001", "regress"};
  constexpr std::uint64_t kTrials = 24, kSeed = 7;
  auto run = [&](std::uint64_t k, std::uint64_t n) {
    std::vector<ex::TrialRecord> records;
    for (std::uint64_t i = k - 1; i < kTrials; i += n) {
      for (const std::string& s : strategies) {
        ex::TrialSpec spec;
        spec.strategy = s;
        spec.index = i;
        spec.experimentSeed = kSeed;
        spec.maxTimeMs = 300000;
        records.push_back(ex::runTrial(program, index, makeWorld, spec));
      }
    }
    return records;
  };
  auto withoutTimes = [](nlohmann::ordered_json j) {
    for (auto& [name, s] : j["strategies"].items()) {
      s.erase("planner_time_s");
      s.erase("wall_time_s");
    }
    return j;
  };

  std::vector<ex::TrialRecord> single = run(1, 1);
  nlohmann::ordered_json expected =
      withoutTimes(ex::summaryJson(ex::summarize(strategies, single)));
  // The world's randomness shows: some trials succeed, some fail.
  CHECK(expected["strategies"]["marie2001"]["successes"].get<int>() > 0);
  CHECK(expected["strategies"]["marie2001"]["failures"].get<int>() > 0);

  std::vector<ex::Shard> shards;
  for (std::uint64_t k : {3, 1, 2}) {  // in any order
    ex::ExperimentHeader header{"trip.plan", worldPath, strategies, kSeed, kTrials,        300000,
                                100,         100,       k,          3,     "fnv1a64:trip", {}};
    std::string text = ex::shardJson(header, run(k, 3)).dump();
    shards.push_back(ex::parseShard(nlohmann::json::parse(text)));
  }
  ex::Merged merged = ex::merge(shards);
  CHECK(merged.missingShards.empty());
  CHECK(merged.records.size() == single.size());
  CHECK(withoutTimes(ex::summaryJson(ex::summarize(strategies, merged.records))) == expected);

  SUBCASE("a shard given twice is refused") {
    std::vector<ex::Shard> twice{shards[0], shards[0]};
    CHECK_THROWS_WITH_AS(ex::merge(twice), doctest::Contains("given twice"), std::runtime_error);
  }
  SUBCASE("shards of another experiment are refused") {
    std::vector<ex::Shard> mixed{shards[0], shards[1]};
    mixed[1].header.seed = kSeed + 1;
    CHECK_THROWS_WITH_AS(ex::merge(mixed), doctest::Contains("seed"), std::runtime_error);
  }
  SUBCASE("shards of an edited plan are refused, naming both files") {
    std::vector<ex::Shard> edited{shards[0], shards[1]};
    edited[0].file = "a.json";
    edited[1].file = "b.json";
    edited[1].header.planDigest = "fnv1a64:edited";
    CHECK_THROWS_WITH_AS(ex::merge(edited),
                         doctest::Contains("a.json and b.json ran different plans"),
                         std::runtime_error);
  }
  SUBCASE("a shard without one of its trials is refused") {
    std::vector<ex::Shard> partial{shards[0], shards[1]};
    partial[0].file = "a.json";
    partial[0].records.pop_back();
    CHECK_THROWS_WITH_AS(ex::merge(partial), doctest::Contains("is missing from a.json"),
                         std::runtime_error);
  }
  SUBCASE("a missing shard is reported") {
    std::vector<ex::Shard> two{shards[0], shards[1]};
    CHECK(ex::merge(two).missingShards == std::vector<std::uint64_t>{2});
  }
}

TEST_CASE("experiment: a trial's seed depends on the experiment's seed and the trial only") {
  CHECK(ex::trialSeed(0, 0) == ex::trialSeed(0, 0));
  CHECK(ex::trialSeed(0, 0) != ex::trialSeed(0, 1));
  CHECK(ex::trialSeed(0, 1) != ex::trialSeed(1, 0));
  CHECK(ex::trialSeed(5, 3) != ex::trialSeed(3, 5));
}
