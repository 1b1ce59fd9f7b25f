// The execution rules of docs/runtime.md, one case each, with the plan
// inline and the trace asserted.
#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <vector>

#include "tests/unit/runtime_support.hpp"

using marie::testing::InlineOptions;
using marie::testing::runInline;

namespace {

std::vector<std::string> lines(std::initializer_list<const char*> items) {
  return {items.begin(), items.end()};
}

InlineOptions withWorld(const char* world, const char* planner = "first") {
  InlineOptions options;
  options.world = world;
  options.planner = planner;
  return options;
}

}  // namespace

TEST_CASE("an and node runs its successors in order") {
  auto run = runInline(R"(
    flags { a, b }
    operation op1(); operation op2();
    mission m { final: b; simple op1() { turn_on: a; } simple op2() { initial: a; turn_on: b; } }
  )");
  REQUIRE(run.compiled);
  CHECK(run.events == lines({"start m", "start m/op1", "success m/op1", "start m/op2",
                             "success m/op2", "success m", "mission success"}));
  CHECK(run.result.success);
}

TEST_CASE("a node whose final already holds is skipped without applying its turn lists") {
  auto run = runInline(R"(
    flags { ready = true, touched, done }
    operation prepare(); operation finish();
    mission m { final: done; simple prepare() { final: ready; turn_on: touched; } simple finish() { turn_on: done; } }
  )");
  REQUIRE(run.compiled);
  CHECK(run.events == lines({"start m", "skip m/prepare", "start m/finish", "success m/finish",
                             "success m", "mission success"}));
  CHECK(run.trace.back().flags[1] == std::pair<std::string, bool>{"touched", false});
}

TEST_CASE("an and successor whose initial does not hold stops the list") {
  auto run = runInline(R"(
    flags { a, b }
    operation op1(); operation op2(); operation op3();
    mission m { simple op1(); simple op2() { initial: a; } simple op3() { turn_on: b; } }
  )");
  REQUIRE(run.compiled);
  CHECK(run.events == lines({"start m", "start m/op1", "success m/op1", "failure m/op2 initial",
                             "failure m exhausted", "mission failure"}));
}

TEST_CASE("a node whose own during does not hold fails right after its start") {
  auto run = runInline(R"(
    sensors { obstacle }
    operation drive();
    mission m { simple drive() { during: !obstacle; } }
  )",
                       withWorld("world w { init: obstacle = true; }"));
  REQUIRE(run.compiled);
  CHECK(run.events == lines({"start m", "start m/drive", "failure m/drive during",
                             "failure m exhausted", "mission failure"}));
}

TEST_CASE("a leaf that completes without its final fails with final, turn lists applied") {
  auto run = runInline(R"(
    flags { moved, at_goal }
    operation drive();
    mission m { simple drive() { final: at_goal; turn_on: moved; } }
  )");
  REQUIRE(run.compiled);
  CHECK(run.events[2] == "failure m/drive final");
  CHECK(run.trace.back().flags[0] == std::pair<std::string, bool>{"moved", true});
}

TEST_CASE("a failed operation fails its leaf with operation") {
  auto run = runInline(R"(
    flags { done }
    operation op();
    mission m { simple op() { turn_on: done; } }
  )",
                       withWorld("world w { op -> fail; }"));
  REQUIRE(run.compiled);
  CHECK(run.events[2] == "failure m/op operation");
}

TEST_CASE("a timeout aborts the operation at the first tick past it") {
  auto run = runInline(R"(
    operation wait_door();
    mission m { simple wait_door() { timeout: 250 ms; } }
  )",
                       withWorld("world w { wait_door -> ok after 5 s; }"));
  REQUIRE(run.compiled);
  REQUIRE(run.trace.size() >= 3);
  CHECK(marie::testing::describe(run.trace[2], true) == "failure m/wait_door timeout @0.3");
}

TEST_CASE("an or node skips successors whose initial does not hold and retries after failure") {
  auto run = runInline(R"(
    flags { ready, done }
    operation try_a(); operation try_b(); operation try_c();
    mission m { final: done;
      or pick { final: done;
        simple try_a() { initial: ready; turn_on: done; }
        simple try_b() { turn_on: done; }
        simple try_c() { turn_on: done; } } }
  )",
                       withWorld("world w { try_b -> fail; }"));
  REQUIRE(run.compiled);
  CHECK(run.events ==
        lines({"start m", "start m/pick", "start m/pick/try_b", "failure m/pick/try_b operation",
               "start m/pick/try_c", "success m/pick/try_c", "success m/pick", "success m",
               "mission success"}));
}

TEST_CASE("max_retries bounds the successors an or node runs") {
  auto run = runInline(R"(
    flags { done }
    operation a(); operation b();
    mission m { or { max_retries: 1; simple a() { turn_on: done; } simple b() { turn_on: done; } } }
  )",
                       withWorld("world w { a -> fail; }"));
  REQUIRE(run.compiled);
  CHECK(run.events == lines({"start m", "start m/or", "start m/or/a", "failure m/or/a operation",
                             "failure m/or exhausted", "failure m exhausted", "mission failure"}));
}

TEST_CASE("action all fails when one successor fails and halts the others") {
  auto run = runInline(R"(
    operation drive(); operation watch();
    mission m { action go { elementary drive(); elementary watch(); } }
  )",
                       withWorld("world w { drive -> ok after 3 s; watch -> fail after 1 s; }"));
  REQUIRE(run.compiled);
  CHECK(run.events == lines({"start m", "start m/go", "start m/go/drive", "start m/go/watch",
                             "failure m/go/watch operation", "failure m/go/drive aborted",
                             "failure m/go exhausted", "failure m exhausted", "mission failure"}));
}

TEST_CASE("action any completes with the first success and halts the rest") {
  auto run =
      runInline(R"(
    flags { done }
    operation follow_wall(side: side, distance: length); operation watch();
    mission m { final: done;
      action move { concurrency: any; turn_on: done;
        elementary follow_wall(side: left, distance: 3 m); elementary watch(); } }
  )",
                withWorld("world w { follow_wall -> ok after 2 s; watch -> ok after 5 s; }"));
  REQUIRE(run.compiled);
  CHECK(run.events ==
        lines({"start m", "start m/move", "start m/move/follow_wall", "start m/move/watch",
               "success m/move/follow_wall", "failure m/move/watch aborted", "success m/move",
               "success m", "mission success"}));
}

TEST_CASE("action all starts nothing when one successor cannot start") {
  auto run = runInline(R"(
    flags { armed }
    operation drive(); operation fire();
    mission m { action act { elementary drive(); elementary fire() { initial: armed; } } }
  )");
  REQUIRE(run.compiled);
  CHECK(run.events == lines({"start m", "start m/act", "failure m/act/fire initial",
                             "failure m/act exhausted", "failure m exhausted", "mission failure"}));
}

TEST_CASE("a broken during fails the highest node after halting the nodes below it") {
  auto run = runInline(R"(
    sensors { low }
    operation drive();
    mission m { and patrol { during: !low; and leg { simple drive(); } } }
  )",
                       withWorld("world w { drive -> ok after 5 s; at 1 s: low = true; }"));
  REQUIRE(run.compiled);
  CHECK(run.events ==
        lines({"start m", "start m/patrol", "start m/patrol/leg", "start m/patrol/leg/drive",
               "failure m/patrol/leg/drive aborted", "failure m/patrol/leg aborted",
               "failure m/patrol during", "failure m exhausted", "mission failure"}));
}

TEST_CASE("flags a node turns off are checked against running during conditions after its event") {
  auto run = runInline(R"(
    flags { engine = true, parked }
    operation park(); operation drive();
    mission m { and trip { during: engine; simple park() { turn_off: engine; turn_on: parked; } simple drive(); } }
  )");
  REQUIRE(run.compiled);
  CHECK(run.events == lines({"start m", "start m/trip", "start m/trip/park", "success m/trip/park",
                             "failure m/trip during", "failure m exhausted", "mission failure"}));
}

TEST_CASE("the planner regresses one step through a precondition, then reaches the goal") {
  auto run = runInline(R"(
    flags { path_found, at_goal }
    operation plan_path(); operation drive();
    macro drive_there { initial: path_found; final: at_goal; simple drive() { turn_on: at_goal; } }
    macro find_path { final: path_found; simple plan_path() { turn_on: path_found; } }
    mission m { final: at_goal; }
  )");
  REQUIRE(run.compiled);
  CHECK(run.events[1] == "replan m find_path regression");
  CHECK(run.events[6] == "replan m drive_there goal");
  CHECK(run.result.success);
  CHECK(run.result.replans == 2);
}

TEST_CASE("without an on-line planner a stopped list fails the mission") {
  InlineOptions options = withWorld("world w { plan_path -> fail, ok; }", "none");
  auto run = runInline(R"(
    flags { path_found, at_goal }
    operation plan_path(); operation drive();
    macro find_path { final: path_found; simple plan_path() { turn_on: path_found; } }
    mission m { final: at_goal; simple plan_path() { turn_on: path_found; } simple drive() { initial: path_found; turn_on: at_goal; } }
  )",
                       options);
  REQUIRE(run.compiled);
  CHECK(run.events ==
        lines({"start m", "start m/plan_path", "failure m/plan_path operation",
               "replan_failed m no_macro", "failure m exhausted", "mission failure"}));
}

TEST_CASE("instances of one macro are numbered among their siblings, and budgets hold") {
  InlineOptions options;
  options.run.maxReplans = 3;
  auto run = runInline(R"(
    flags { warm, at_goal }
    sensors { door }
    operation warm_up(); operation drive();
    macro look { simple warm_up() { turn_on: warm; } }
    macro go { initial: door; final: at_goal; simple drive() { turn_on: at_goal; } }
    mission m { final: at_goal; }
  )",
                       options);
  REQUIRE(run.compiled);
  CHECK(run.events[1] == "replan m look random");
  CHECK(run.events[2] == "start m/look");
  CHECK(run.events[7] == "start m/look#2");
  CHECK(run.events[12] == "start m/look#3");
  CHECK(run.events[16] == "replan_failed m budget");
  CHECK(run.result.replans == 3);
}

TEST_CASE("the same program, world and seed give the same trace byte for byte") {
  const char* plan = R"(
    flags { a, b, done }
    operation x(); operation y();
    macro ma { final: a; simple x() { turn_on: a; } }
    macro mb { final: b; simple y() { turn_on: b; } }
    macro mc { initial: a, b; final: done; simple x() { turn_on: done; } }
    mission m { final: done; }
  )";
  InlineOptions options =
      withWorld("world w { x -> ok after 1 s @ 0.5 | fail after 2 s; y -> ok; }", "marie2001");
  options.run.seed = 42;
  options.run.maxReplans = 20;
  auto first = runInline(plan, options);
  auto second = runInline(plan, options);
  REQUIRE(first.compiled);
  CHECK(first.json == second.json);
  CHECK(!first.json.empty());
  options.run.seed = 43;
  auto other = runInline(plan, options);
  bool anyDifferent = false;
  for (std::uint64_t seed = 43; seed < 60 && !anyDifferent; ++seed) {
    options.run.seed = seed;
    anyDifferent = runInline(plan, options).json != first.json;
  }
  CHECK(anyDifferent);
}

TEST_CASE("an interrupt halts the running nodes and reports why") {
  marie::runtime::Interrupt stop;
  stop.request(SIGINT);
  InlineOptions options = withWorld("world w { crawl -> ok after 60 s; }");
  options.run.interrupt = &stop;
  auto run = runInline(R"(
    operation crawl();
    mission m { simple crawl(); }
  )",
                       options);
  REQUIRE(run.compiled);
  CHECK(run.events == lines({"start m", "start m/crawl", "failure m/crawl aborted",
                             "failure m aborted", "mission failure"}));
  CHECK(run.result.reason == "interrupted");
  CHECK(run.trace.back().reason == "interrupted");
}

TEST_CASE("an interrupt by SIGTERM, SIGHUP or SIGPIPE names the signal in the mission event") {
  const std::pair<int, const char*> cases[] = {
      {SIGTERM, "terminated"}, {SIGHUP, "hangup"}, {SIGPIPE, "broken_pipe"}};
  for (const auto& [number, reason] : cases) {
    CAPTURE(reason);
    marie::runtime::Interrupt stop;
    stop.request(number);
    stop.request(SIGINT);  // a second request keeps the first one's reason
    CHECK(stop.forced());
    InlineOptions options = withWorld("world w { crawl -> ok after 60 s; }");
    options.run.interrupt = &stop;
    auto run = runInline(R"(
      operation crawl();
      mission m { simple crawl(); }
    )",
                         options);
    REQUIRE(run.compiled);
    CHECK(run.events == lines({"start m", "start m/crawl", "failure m/crawl aborted",
                               "failure m aborted", "mission failure"}));
    CHECK(run.result.reason == reason);
    CHECK(run.trace.back().reason == reason);
  }
}

namespace {

// Operations never finish; sensor `s` turns true at 1 s. Records the aborts.
class AbortRecorder : public marie::runtime::World {
 public:
  void bind(const marie::ir::Program&, marie::runtime::Random&) override {}
  void initialSensors(std::vector<marie::runtime::SensorChange>&) override {}
  void advance(marie::Millis) override {}
  marie::runtime::StartOutcome start(const marie::runtime::OperationStart& start) override {
    started.push_back(start.handle);
    return marie::runtime::StartOutcome::Running;
  }
  void abort(marie::runtime::OperationHandle handle, marie::Millis) override {
    aborted.push_back(handle);
  }
  void sensorChanges(marie::Millis now, std::vector<marie::runtime::SensorChange>& out) override {
    if (now >= 1000 && !sent) {
      out.push_back({0, true, now});
      sent = true;
    }
  }
  void finished(marie::Millis, std::vector<marie::runtime::FinishedOperation>&) override {}
  void halt() override {}
  std::vector<marie::runtime::OperationHandle> started, aborted;
  bool sent = false;
};

}  // namespace

TEST_CASE("a leaf that fails on its own during has its operation aborted in the world") {
  auto compilation = marie::testing::compileInline(R"(
    sensors { s }
    operation drive(); operation wait();
    mission m { simple drive() { during: !s; } simple wait() { timeout: 1 s; } }
  )");
  REQUIRE(compilation);
  AbortRecorder world;
  auto planner = marie::runtime::makePlanner("none", *compilation->program);
  marie::runtime::RunOptions options;
  marie::runtime::runMission(*compilation->program, world, *planner, options, nullptr);
  REQUIRE(world.started.size() == 1);
  CHECK(world.aborted == world.started);
}

TEST_CASE("runMission calls its tick hook before each tick, with the time of the last") {
  struct RecordingHook : marie::runtime::TickHook {
    std::vector<marie::Millis> seen;
    std::chrono::steady_clock::duration betweenTicks(marie::Millis now) override {
      seen.push_back(now);
      return {};
    }
  } hook;
  InlineOptions options;
  options.world = "world w {\n  op -> ok after 300 ms;\n}\n";
  options.run.tickHook = &hook;
  auto run = runInline("operation op();\nmission m { simple op(); }\n", options);
  REQUIRE(run.compiled);
  CHECK(run.result.success);
  CHECK(hook.seen == std::vector<marie::Millis>{0, 100, 200});
}

namespace {

// The program with its nodes renumbered last to first, as an IR read from a
// file may number them; every tree and sibling order stays the same.
marie::ir::Program renumberedBackwards(const marie::ir::Program& program) {
  using marie::ir::kNone;
  using marie::ir::NodeId;
  marie::ir::Program out = program;
  const auto count = static_cast<NodeId>(program.nodes.size());
  auto moved = [&](NodeId n) { return n == kNone ? kNone : count - 1 - n; };
  for (NodeId n = 0; n < count; ++n) {
    marie::ir::Node node = program.nodes[n];
    node.parent = moved(node.parent);
    node.firstChild = moved(node.firstChild);
    node.nextSibling = moved(node.nextSibling);
    out.nodes[moved(n)] = node;
    out.nodeSpans[moved(n)] = program.nodeSpans[n];
  }
  out.mission = moved(program.mission);
  for (marie::ir::Macro& macro : out.macros) macro.root = moved(macro.root);
  return out;
}

struct EventLines : marie::TraceSink {
  void event(const marie::TraceEvent& e) override {
    if (e.kind != marie::EventKind::Flag) lines.push_back(marie::testing::describe(e));
  }
  void flush() override {}
  std::vector<std::string> lines;
};

}  // namespace

TEST_CASE("nodes that fail together fail in tree order, however the IR numbers them") {
  auto compilation = marie::testing::compileInline(R"(
    sensors { s }
    operation op();
    mission m { action both { elementary op() { during: !s; } elementary op() { during: !s; } } }
  )");
  REQUIRE(compilation);
  const std::vector<std::string> expected =
      lines({"start m", "start m/both", "start m/both/op", "start m/both/op#2",
             "failure m/both/op during", "failure m/both/op#2 aborted", "failure m/both exhausted",
             "failure m exhausted", "mission failure"});
  marie::ir::Program backwards = renumberedBackwards(*compilation->program);
  for (const marie::ir::Program* program : {&*compilation->program, &backwards}) {
    AbortRecorder world;
    auto planner = marie::runtime::makePlanner("none", *program);
    EventLines trace;
    marie::runtime::runMission(*program, world, *planner, {}, &trace);
    CHECK(trace.lines == expected);
  }
}

TEST_CASE("a world that answers from start gives the run it gives through finished()") {
  struct Case {
    const char* plan;
    const char* world;
  };
  const Case cases[] = {
      // e1 finishes as it starts; e2's start sets s at once, so that the
      // world has more to report: e1's during breaks before e1 completes.
      {R"(sensors { s }
          operation e(); operation e2();
          mission m { action both {
            elementary e() { during: !s; } elementary e2(); elementary e(); } })",
       "world w { on e2 + 0 s: s = true; }"},
      // Several finish as they start in one round, in the order they started.
      {R"(flags { a, b }
          operation e1(); operation e2(); operation e3();
          mission m { action all_three { elementary e1() { turn_on: a; }
            elementary e2() { during: !a; } elementary e3() { turn_on: b; } } })",
       ""},
      // Zero-time operations one after another, and a timeout of 0 s (tests/cases/62).
      {R"(operation op1(); operation op2(); operation op3();
          mission m { simple op1(); simple op2() { timeout: 0 s; } simple op3(); })",
       ""},
      // The mission ends while a change of op2's start is pending (tests/cases/63).
      {R"(sensors { s }
          operation op1(); operation op2();
          mission m { action any { elementary op1(); elementary op2(); } })",
       "world w { on op2 + 0 s: s = true; }"},
      // Failures, retries, durations and flags turned between.
      {R"(flags { a, b, done }
          sensors { s }
          operation op1(); operation op2(); operation op3();
          mission m { final: done;
            or pick { max_retries: 3;
              and { simple op1() { turn_on: a; } simple op2() { during: !s; turn_on: b; } }
              and { simple op3() { turn_off: a; } simple op1() { initial: !a; turn_on: done; } } } })",
       "world w { op1 -> ok, fail, ok; op2 -> ok after 200 ms; at 100 ms: s = true; "
       "at 300 ms: s = false; }"},
  };
  for (const Case& c : cases) {
    InlineOptions early = withWorld(c.world, "none");
    InlineOptions later = early;
    later.answersFromStart = false;
    auto answered = runInline(c.plan, early);
    auto reported = runInline(c.plan, later);
    INFO(c.plan, "\n", answered.diagnostics);
    REQUIRE(answered.compiled);
    CHECK(answered.json == reported.json);
    CHECK(answered.result.success == reported.result.success);
    CHECK(answered.result.endTimeMs == reported.result.endTimeMs);
  }
  // The first case's point: e fails on its during, though it had finished.
  auto run = runInline(cases[0].plan, withWorld(cases[0].world, "none"));
  CHECK(std::find(run.events.begin(), run.events.end(), "failure m/both/e during") !=
        run.events.end());
}
