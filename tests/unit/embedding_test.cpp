// The public API of docs/embedding.md: a host-driven Mission runs exactly as
// `marie run` does, IR files read back into the same program, and every
// misuse is a clear exception rather than undefined behaviour.
#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <doctest/doctest.h>

#include <marie/marie.hpp>

#include "compiler/compile.hpp"
#include "ir/ir.hpp"
#include "runtime/executor.hpp"
#include "runtime/planner.hpp"
#include "worlds/scripted_world.hpp"
#include "worlds/worlds.hpp"

namespace {

namespace fs = std::filesystem;

const std::string kSourceDir = MARIE_SOURCE_DIR;

class JsonLines : public marie::TraceSink {
 public:
  void event(const marie::TraceEvent& e) override {
    text += marie::JsonTraceWriter::toJson(e);
    text += '\n';
  }
  std::string text;
};

marie::Program compiled(const std::string& source) {
  marie::CompileResult result = marie::compileSource(source, "/inline/embedding.plan");
  INFO(result.text);
  REQUIRE(result.program);
  return *result.program;
}

marie::Program compiledFile(const std::string& path) {
  marie::CompileResult result = marie::compileFile(path);
  INFO(result.text);
  REQUIRE(result.program);
  return *result.program;
}

// The trace of `marie run` with the default world (every operation succeeds
// at once, no sensor changes).
std::string defaultWorldTrace(const marie::Program& program, std::uint64_t seed) {
  std::unique_ptr<marie::runtime::World> world = marie::worlds::makeDefaultWorld();
  std::unique_ptr<marie::runtime::Planner> planner =
      marie::runtime::makePlanner("marie2001", program.ir());
  marie::runtime::RunOptions options;
  options.seed = seed;
  options.maxTimeMs = 60000;
  JsonLines trace;
  marie::runtime::runMission(program.ir(), *world, *planner, options, &trace);
  return trace.text;
}

// The same through the public API, with handlers that finish at once.
std::string hostTrace(const marie::Program& program, std::uint64_t seed) {
  marie::MissionOptions options;
  options.seed = seed;
  marie::Mission mission(program, options);
  JsonLines trace;
  mission.addTraceSink(trace);
  mission.bindEveryOperation(
      {[&mission](const marie::OperationCall& call) { mission.finishOperation(call.handle, true); },
       {}});
  mission.start(5000);  // host time is the host's: mission time starts at 0 anyway
  for (std::int64_t now = 5100; mission.running() && now <= 65000; now += 100) mission.tick(now);
  if (mission.running()) mission.stop("max_time");
  return trace.text;
}

}  // namespace

TEST_CASE("a host-driven mission traces what runMission traces") {
  for (const char* plan : {"examples/quickstart/delivery.plan", "examples/hallway/hallway.plan"}) {
    CAPTURE(plan);
    marie::Program program = compiledFile(kSourceDir + "/" + plan);
    for (std::uint64_t seed : {0u, 1u, 7u}) {
      CHECK(hostTrace(program, seed) == defaultWorldTrace(program, seed));
    }
  }
}

// The quick start's world, written as host handlers that finish operations
// from the host's loop: the trace is the scripted world's, event for event.
TEST_CASE("host handlers in the host's loop give the scripted world's trace") {
  const std::string plan = kSourceDir + "/examples/quickstart/delivery.plan";
  marie::Program program = compiledFile(plan);

  std::string expected;
  {
    marie::compiler::Compilation compilation = marie::compiler::compileFile(plan);
    REQUIRE(compilation.program);
    marie::Diagnostics diags;
    std::unique_ptr<marie::runtime::World> world =
        marie::worlds::loadScriptedWorld(kSourceDir + "/examples/quickstart/delivery.world",
                                         *compilation.program, compilation.sources, diags);
    REQUIRE(world);
    auto planner = marie::runtime::makePlanner("marie2001", *compilation.program);
    JsonLines trace;
    marie::runtime::RunOptions options;
    marie::runtime::runMission(*compilation.program, *world, *planner, options, &trace);
    expected = trace.text;
  }

  marie::Mission mission(program);
  JsonLines trace;
  mission.addTraceSink(trace);
  struct Due {
    marie::OperationHandle handle;
    marie::Millis at;
    bool ok;
  };
  std::vector<Due> due;
  int routeRequests = 0;
  auto after = [&](marie::Millis ms, bool ok) {
    return marie::OperationHandlers{[&due, ms, ok](const marie::OperationCall& c) {
                                      due.push_back({c.handle, c.now + ms, ok});
                                    },
                                    [&due](marie::OperationHandle h, marie::Millis) {
                                      std::erase_if(due,
                                                    [h](const Due& d) { return d.handle == h; });
                                    }};
  };
  mission.bindOperation("plan_route",
                        {[&](const marie::OperationCall& c) {
                           due.push_back({c.handle, c.now + 1000, ++routeRequests > 1});
                         },
                         after(0, true).abort});
  mission.bindOperation("drive_route", after(8000, true));
  mission.bindOperation("wait", after(2000, true));
  mission.bindOperation("hand_over", after(1000, true));
  mission.setSensor("person_ahead", false);
  mission.start(0);
  for (marie::Millis now = 100; mission.running(); now += 100) {
    REQUIRE(now < 60000);
    if (now == 6000) mission.setSensor("person_ahead", true);
    if (now == 7500) mission.setSensor("person_ahead", false);
    for (Due& d : due) {
      if (d.handle != 0 && d.at <= now) {
        mission.finishOperation(d.handle, d.ok);
        d.handle = 0;
      }
    }
    mission.tick(now);
  }
  CHECK(trace.text == expected);
  REQUIRE(mission.outcome());
  CHECK(mission.outcome()->success);
  CHECK(mission.flag("delivered"));
}

TEST_CASE("sensors and finishings may be reported from another thread") {
  marie::Program program = compiled(R"(
    flags { done }
    sensors { go }
    operation work();
    mission m { final: done; simple work() { initial: go; turn_on: done; } }
  )");
  marie::Mission mission(program);
  std::atomic<marie::OperationHandle> started{0};
  mission.bindOperation("work", {[&](const marie::OperationCall& c) { started = c.handle; }, {}});
  mission.setSensor("go", true);
  mission.start(0);
  std::thread robot([&] {
    while (started == 0) std::this_thread::yield();
    mission.finishOperation(started, true);
  });
  for (marie::Millis now = 100; mission.running() && now < 10000000; now += 100) mission.tick(now);
  robot.join();
  REQUIRE(mission.outcome());
  CHECK(mission.outcome()->success);
}

TEST_CASE("an aborted operation's handler hears of it and its late finish is ignored") {
  marie::Program program = compiled(R"(
    flags { done }
    sensors { blocked }
    operation drive(); operation rest();
    mission m { final: done; simple drive() { during: !blocked; turn_on: done; } }
  )");
  marie::MissionOptions offline;
  offline.planner = "none";
  marie::Mission mission(program, offline);
  std::vector<std::string> log;
  marie::OperationHandle driving = 0;
  mission.bindOperation("drive", {[&](const marie::OperationCall& c) {
                                    driving = c.handle;
                                    log.push_back("start " + c.node);
                                  },
                                  [&](marie::OperationHandle h, marie::Millis now) {
                                    CHECK(h == driving);
                                    log.push_back("abort @" + std::to_string(now));
                                  }});
  mission.bindOperation("rest", {[](const marie::OperationCall&) {}, {}});
  mission.start(1000);
  mission.tick(1100);
  mission.setSensor("blocked", true);
  mission.finishOperation(driving, true);  // too late: the tick sees `blocked` first
  mission.tick(1200);
  CHECK(log == std::vector<std::string>{"start m/drive", "abort @200"});
  REQUIRE(mission.outcome());
  CHECK_FALSE(mission.outcome()->success);
  CHECK_FALSE(mission.flag("done"));
}

TEST_CASE("operation calls carry their arguments in SI units") {
  marie::Program program = compiled(R"(
    enum gait { walk, run }
    operation follow(wall: side, pace: gait, distance: length, speed: speed = 0.3 m/s, label: string, n: int);
    mission m { simple follow(wall: right, pace: run, distance: 250 cm, label: "hall", n: 3); }
  )");
  marie::Mission mission(program);
  std::vector<marie::ArgumentValue> seen;
  mission.bindOperation("follow", {[&](const marie::OperationCall& c) {
                                     seen = c.arguments;
                                     CHECK(c.argument("nothing") == nullptr);
                                     mission.finishOperation(c.handle, true);
                                   },
                                   {}});
  mission.start(0);
  REQUIRE(seen.size() == 6);
  CHECK(seen[0].name == "wall");
  CHECK(seen[0].type == marie::ArgumentValue::Type::Enum);
  CHECK(seen[0].text == "right");
  CHECK(seen[1].text == "run");
  CHECK(seen[2].type == marie::ArgumentValue::Type::Length);
  CHECK(seen[2].number == doctest::Approx(2.5));
  CHECK(seen[3].number == doctest::Approx(0.3));
  CHECK(seen[4].text == "hall");
  CHECK(seen[5].integer == 3);
  CHECK(mission.outcome()->success);
}

TEST_CASE("a planner of the host's own chooses among the usable macros") {
  marie::Program program = compiled(R"(
    flags { a, b, done }
    operation op();
    macro via_a { final: done; simple op() { turn_on: a, done; } }
    macro via_b { final: done; simple op() { turn_on: b, done; } }
    mission m { final: done; }
  )");
  struct Last : marie::Planner {
    std::string name() const override { return "last"; }
    std::optional<std::string> choose(marie::PlanningProblem& problem) override {
      CHECK(problem.goals().size() == 1);
      CHECK(problem.goals()[0].flag == "done");
      CHECK_FALSE(problem.flag("done"));
      CHECK(problem.achievingMacros() == std::vector<std::string>{"via_a", "via_b"});
      return problem.usableMacros().back();
    }
  };
  marie::MissionOptions options;
  options.customPlanner = std::make_shared<Last>();
  marie::Mission mission(program, options);
  std::vector<marie::TraceEvent> replans;
  mission.onTrace([&](const marie::TraceEvent& e) {
    if (e.kind == marie::EventKind::Replan) replans.push_back(e);
  });
  mission.bindEveryOperation(
      {[&](const marie::OperationCall& c) { mission.finishOperation(c.handle, true); }, {}});
  mission.start(0);
  REQUIRE(replans.size() == 1);
  CHECK(replans[0].macro == "via_b");
  CHECK(replans[0].step == "host");
  CHECK(replans[0].strategy == "last");
  CHECK(mission.flag("b"));
  CHECK(mission.outcome()->success);

  struct Wrong : marie::Planner {
    std::string name() const override { return "wrong"; }
    std::optional<std::string> choose(marie::PlanningProblem&) override { return "via_c"; }
  };
  options.customPlanner = std::make_shared<Wrong>();
  marie::Mission misled(program, options);
  misled.bindEveryOperation({[](const marie::OperationCall&) {}, {}});
  CHECK_THROWS_WITH_AS(misled.start(0),
                       "planner `wrong` chose `via_c`, which is not among the macros usable now",
                       std::logic_error);
}

TEST_CASE("stop() halts what runs and ends the mission with the host's reason") {
  marie::Program program = compiled(R"(
    flags { done }
    operation work();
    mission m { final: done; simple work() { turn_on: done; } }
  )");
  marie::Mission mission(program);
  int aborted = 0;
  mission.bindOperation("work", {[](const marie::OperationCall&) {},
                                 [&](marie::OperationHandle, marie::Millis) { ++aborted; }});
  JsonLines trace;
  mission.addTraceSink(trace);
  mission.start(0);
  mission.tick(100);
  mission.stop("operator");
  CHECK(aborted == 1);
  REQUIRE(mission.outcome());
  CHECK(mission.outcome()->reason == "operator");
  CHECK_FALSE(mission.running());
  CHECK(trace.text.find(R"("event":"mission","outcome":"failure")") != std::string::npos);
  CHECK(trace.text.find(R"("reason":"operator")") != std::string::npos);
  mission.tick(200);  // nothing happens once it has ended
  CHECK(mission.missionTime() == 100);
}

TEST_CASE("misuse of a mission is an exception that says what is wrong") {
  marie::Program program = compiled(R"(
    flags { done }
    sensors { s }
    operation work(); operation spare();
    mission m { final: done; simple work() { turn_on: done; } }
  )");
  marie::Mission mission(program);
  CHECK_THROWS_WITH_AS(mission.bindOperation("walk", {[](const marie::OperationCall&) {}, {}}),
                       "the program declares no operation `walk`", std::invalid_argument);
  CHECK_THROWS_AS(mission.bindOperation("work", {}), std::invalid_argument);
  CHECK_THROWS_WITH_AS(mission.setSensor("done", true),
                       "`done` is not a sensor flag of the program", std::invalid_argument);
  CHECK_THROWS_WITH_AS(mission.tick(0), "tick() before start()", std::logic_error);
  // `spare` is called by no tree, so it needs no handler.
  CHECK_THROWS_WITH_AS(mission.start(0), "no handler for the operations `work`", std::logic_error);
  mission.bindOperation("work", {[](const marie::OperationCall&) {}, {}});
  mission.start(1000);
  CHECK_THROWS_AS(mission.start(1000), std::logic_error);
  mission.tick(1500);
  CHECK_THROWS_WITH_AS(mission.tick(1400), "tick() with a time earlier than the last one",
                       std::logic_error);
  CHECK_THROWS_AS(mission.flag("nothing"), std::invalid_argument);

  marie::CompileResult library = marie::compileSource("flags { a }\n", "/inline/lib.macro");
  REQUIRE(library.program);
  CHECK_THROWS_AS(marie::Mission(*library.program), std::invalid_argument);
  marie::MissionOptions unknown;
  unknown.planner = "best";
  CHECK_THROWS_AS(marie::Mission(program, unknown), std::invalid_argument);
}

TEST_CASE("compiling from a string gives diagnostics with their places") {
  marie::CompileResult result = marie::compileSource(R"(flags { a }
mission m {
  final: b;
}
)",
                                                     "/inline/broken.plan");
  CHECK_FALSE(result.ok());
  REQUIRE(result.errors >= 1);
  auto error =
      std::find_if(result.diagnostics.begin(), result.diagnostics.end(),
                   [](const auto& d) { return d.level == marie::DiagnosticMessage::Level::Error; });
  REQUIRE(error != result.diagnostics.end());
  const marie::DiagnosticMessage& first = *error;
  CHECK(first.level == marie::DiagnosticMessage::Level::Error);
  CHECK(first.file == "/inline/broken.plan");
  CHECK(first.line == 3);
  CHECK(first.column == 10);
  CHECK(first.message.find("`b`") != std::string::npos);
  CHECK(result.text.find("/inline/broken.plan:3:10: error:") != std::string::npos);
}

TEST_CASE("the IR written by `marie compile --emit ir` reads back into the same program") {
  std::vector<std::string> plans;
  for (const char* folder : {"examples", "stdlib_macros", "tests/cases"}) {
    for (const auto& entry : fs::recursive_directory_iterator(kSourceDir + "/" + folder)) {
      const std::string ext = entry.path().extension().string();
      if (entry.is_regular_file() && (ext == ".plan" || ext == ".macro"))
        plans.push_back(entry.path().string());
    }
  }
  REQUIRE(plans.size() > 20);
  int programs = 0;
  for (const std::string& plan : plans) {
    CAPTURE(plan);
    marie::CompileResult result = marie::compileFile(plan);
    if (!result.program) continue;  // the check cases that must not compile
    ++programs;
    const std::string ir = result.program->irJson();
    marie::ProgramLoad load = marie::readProgramIr(ir);
    INFO(load.error);
    REQUIRE(load.program);
    CHECK(load.program->irJson() == ir);
    if (load.program->hasMission()) {
      CHECK(defaultWorldTrace(*load.program, 3) == defaultWorldTrace(*result.program, 3));
    }
  }
  CHECK(programs > 20);
}

TEST_CASE("a damaged IR file is an error that says where, never a crash") {
  marie::Program program = compiledFile(kSourceDir + "/examples/quickstart/delivery.plan");
  const std::string ir = program.irJson();
  auto damaged = [&](const std::string& from, const std::string& to) {
    std::string text = ir;
    const auto at = text.find(from);
    REQUIRE(at != std::string::npos);
    text.replace(at, from.size(), to);
    return marie::readProgramIr(text).error;
  };
  CHECK(marie::readProgramIr(ir.substr(0, ir.size() / 2)).error.starts_with("not valid JSON"));
  CHECK(marie::readProgramIr("[]").error == "the document is not a JSON object");
  CHECK(marie::readProgramIr(R"({"flags": [8888888888888888888888888888888E8888888888888888]})")
            .error == "not valid JSON: a number is out of range");
  CHECK(damaged(R"("mission": 0)", R"("mission": 99)") ==
        "mission is out of range [0, " + std::to_string(program.nodeCount() - 1) + "]");
  CHECK(damaged(R"("parent": null)", R"("parent": 1)").find("nodes[0]") != std::string::npos);
  CHECK(damaged(R"("kind": "and")", R"("kind": "sequence")") ==
        "nodes[0]: unknown node kind `sequence`");
  CHECK(damaged(R"("name": "route_planned")", R"("name": "route")")
            .ends_with("unknown flag `route_planned`"));
  CHECK(damaged(R"("type": "string")", R"("type": "text")") ==
        "operations[0].parameters[0]: unknown type `text`");
  CHECK(damaged(R"("to": "room 2")", R"("to": 2)") == "nodes[1].call.arguments.to is not a string");
  CHECK(damaged(R"("timeout_ms": null)", R"("timeout_ms": -5)").find("out of range") !=
        std::string::npos);
  CHECK(marie::loadProgramIr("/nonexistent/plan.json").error ==
        "cannot read `/nonexistent/plan.json`");

  // Cycles in the parent links and deep nesting are refused, not followed.
  std::string cyclic = R"({"flags": [], "enums": [], "operations": [], "mission": null,
    "nodes": [
      {"id": 0, "path": "a", "kind": "and", "parent": 1, "children": [1], "initial": [],
       "during": [], "final": [], "turn_on": [], "turn_off": [], "max_replans": 4},
      {"id": 1, "path": "b", "kind": "and", "parent": 0, "children": [0], "initial": [],
       "during": [], "final": [], "turn_on": [], "turn_off": [], "max_replans": 4}],
    "macros": []})";
  CHECK(marie::readProgramIr(cyclic).error.find("cycle") != std::string::npos);
}

TEST_CASE("the data folder holds the standard macros") {
  const std::string data = marie::dataDirectory();
  REQUIRE_FALSE(data.empty());
  CHECK(fs::is_regular_file(data + "/stdlib_macros/hallway.macro"));
  CHECK(fs::is_regular_file(data + "/examples/hallway/course.map"));
  CHECK(std::string(marie::kVersion) == MARIE_VERSION_STRING);
}
