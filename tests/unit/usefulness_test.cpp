// The one rule for useful picks (study/usefulness.hpp) on hand-written
// traces: the same verdict for the same instance whichever strategy and step
// inserted it, preconditions of later useful picks, and what does not count.
#include <doctest/doctest.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "compiler/compile.hpp"
#include "study/usefulness.hpp"

namespace {

using namespace marie;
namespace use = study::usefulness;

constexpr const char* kPlan = R"(
flags { path_found, at_end }
sensors { obstacle_near, map_fresh }
operation plan_path();
operation replan();
operation drive_path();
operation scan();
operation wait(duration: duration);

macro refresh {
  initial: !map_fresh, !path_found;
  final: map_fresh;
  simple scan();
}
macro pause {
  initial: !path_found;
  simple wait(duration: 1 s);
}
macro find_path {
  initial: map_fresh, !path_found;
  final: path_found;
  simple replan() { turn_on: path_found; }
}
macro drive_on {
  initial: path_found, !obstacle_near;
  final: at_end;
  simple drive_path() { during: !obstacle_near; turn_on: at_end; }
}
mission trip {
  final: at_end;
  and leg {
    final: at_end;
    simple plan_path() { turn_on: path_found; }
  }
}
)";

struct Compiled {
  std::filesystem::path dir;
  compiler::Compilation compilation;
  Compiled() : compilation(compile()) {
    REQUIRE_MESSAGE(compilation.program.has_value(), "the test plan must compile");
  }
  ~Compiled() { std::filesystem::remove_all(dir); }
  compiler::Compilation compile() {
    char pattern[] = "/tmp/marie-usefulness-XXXXXX";
    dir = mkdtemp(pattern);
    std::ofstream(dir / "trip.plan") << kPlan;
    return compiler::compileFile((dir / "trip.plan").string());
  }
  const ir::Program& program() const { return *compilation.program; }
};

struct Trace {
  std::string strategy = "marie2001";
  std::vector<TraceEvent> events;
  Trace& node(EventKind kind, double t, const std::string& path, const std::string& reason = "") {
    TraceEvent e;
    e.kind = kind;
    e.t = static_cast<Millis>(t * 1000);
    e.node = path;
    e.reason = reason;
    events.push_back(e);
    return *this;
  }
  Trace& start(double t, const std::string& path) { return node(EventKind::Start, t, path); }
  Trace& ok(double t, const std::string& path) { return node(EventKind::Success, t, path); }
  Trace& fail(double t, const std::string& path, const std::string& reason) {
    return node(EventKind::Failure, t, path, reason);
  }
  Trace& flag(double t, const std::string& name, bool value) {
    TraceEvent e;
    e.kind = EventKind::Flag;
    e.t = static_cast<Millis>(t * 1000);
    e.flag = name;
    e.value = value;
    e.by = "world";
    events.push_back(e);
    return *this;
  }
  Trace& replan(double t, const std::string& path, const std::string& macro,
                const std::string& step) {
    TraceEvent e;
    e.kind = EventKind::Replan;
    e.t = static_cast<Millis>(t * 1000);
    e.node = path;
    e.goals = {"at_end"};
    e.macro = macro;
    e.step = step;
    e.strategy = strategy;
    events.push_back(e);
    return *this;
  }
  // Runs `macro` as the next instance under trip/leg from `from` to `to`,
  // raising `raises` (if any) just before it ends.
  Trace& instance(double from, double to, const std::string& macro, const std::string& step,
                  const std::string& raises = "", bool ok = true) {
    replan(from, "trip/leg", macro, step);
    start(from, "trip/leg/" + macro);
    if (!raises.empty()) flag(to, raises, true);
    return ok ? this->ok(to, "trip/leg/" + macro) : fail(to, "trip/leg/" + macro, "exhausted");
  }
  std::vector<bool> usefulness(const ir::Program& program) const {
    use::Rules rules(program);
    use::Judge judge(rules);
    for (const TraceEvent& e : events) judge.event(e);
    std::vector<bool> useful;
    for (const use::Verdict& v : judge.verdicts()) useful.push_back(v.useful);
    return useful;
  }
};

}  // namespace

TEST_CASE("usefulness: the same instance gets the same verdict whichever strategy and step") {
  Compiled c;
  // refresh, find_path and drive_on in a chain to the node's goal; the
  // steps are those each strategy would name, and must not matter.
  struct Source {
    const char* strategy;
    std::vector<const char*> steps;
  };
  std::vector<Source> sources = {{"marie2001", {"random", "regression", "goal"}},
                                 {"regress", {"regression", "regression", "goal"}},
                                 {"first", {"random", "random", "random"}},
                                 {"remote:127.0.0.1:7411", {"remote", "remote", "remote"}}};
  for (const Source& source : sources) {
    CAPTURE(source.strategy);
    for (bool reaches : {true, false}) {
      Trace trace;
      trace.strategy = source.strategy;
      trace.start(0, "trip").start(0, "trip/leg").start(0, "trip/leg/plan_path");
      trace.fail(2, "trip/leg/plan_path", "operation");
      trace.instance(2, 4, "pause", source.steps[0]);
      trace.instance(4, 16, "refresh", source.steps[0], "map_fresh");
      trace.instance(16, 18, "find_path", source.steps[1], "path_found");
      trace.instance(18, 60, "drive_on", source.steps[2], reaches ? "at_end" : "", reaches);
      std::vector<bool> useful = trace.usefulness(c.program());
      // pause made nothing true; the chain is useful when it reached the goal.
      CHECK(useful == std::vector<bool>{false, reaches, reaches, reaches});
    }
  }
}

TEST_CASE("usefulness: a precondition counts only while it stays as the pick left it") {
  Compiled c;
  Trace trace;
  trace.start(0, "trip").start(0, "trip/leg");
  trace.instance(2, 14, "refresh", "random", "map_fresh");
  // The map went stale and fresh again by something else before find_path.
  trace.flag(15, "map_fresh", false).flag(15.5, "map_fresh", true);
  trace.instance(16, 18, "find_path", "regression", "path_found");
  trace.instance(18, 60, "drive_on", "goal", "at_end");
  CHECK(trace.usefulness(c.program()) == std::vector<bool>{false, true, true});
}

TEST_CASE("usefulness: only later useful picks at the same node lend their usefulness") {
  Compiled c;
  SUBCASE("a later pick that is useless itself") {
    Trace trace;
    trace.start(0, "trip").start(0, "trip/leg");
    trace.instance(2, 14, "refresh", "random", "map_fresh");
    trace.instance(14, 16, "find_path", "regression", "", false);  // no path
    trace.fail(16, "trip/leg", "exhausted");
    CHECK(trace.usefulness(c.program()) == std::vector<bool>{false, false});
  }
  for (bool sameNode : {true, false}) {
    CAPTURE(sameNode);
    // find_path makes path_found true; drive_on, which needs it, reaches the
    // goal under the same node or under the mission.
    Trace trace;
    trace.start(0, "trip").start(0, "trip/leg").flag(1, "map_fresh", true);
    trace.instance(2, 4, "find_path", "regression", "path_found");
    std::string node = sameNode ? "trip/leg" : "trip";
    trace.replan(4, node, "drive_on", "goal").start(4, node + "/drive_on");
    trace.flag(40, "at_end", true).ok(40, node + "/drive_on");
    CHECK(trace.usefulness(c.program()) == std::vector<bool>{sameNode, true});
  }
  SUBCASE("an instance still running when the trace ends is judged as it stands") {
    Trace trace;
    trace.start(0, "trip").start(0, "trip/leg");
    trace.replan(2, "trip/leg", "drive_on", "goal").start(2, "trip/leg/drive_on");
    trace.flag(30, "at_end", true);
    CHECK(trace.usefulness(c.program()) == std::vector<bool>{true});
  }
}

TEST_CASE("usefulness: undoing a guard of a later pick prepares nothing") {
  Compiled c;
  // The first find_path uses up the fresh map and fails; that makes
  // `!map_fresh`, the guard of refresh, true, but no macro is for
  // `!map_fresh`: the failed attempt gets no credit from the chain after it.
  Trace trace;
  trace.start(0, "trip").start(0, "trip/leg").flag(1, "map_fresh", true);
  trace.replan(2, "trip/leg", "find_path", "regression").start(2, "trip/leg/find_path");
  trace.flag(3, "map_fresh", false).fail(4, "trip/leg/find_path", "exhausted");
  trace.instance(4, 16, "refresh", "random", "map_fresh");
  trace.instance(16, 18, "find_path", "regression", "path_found");
  trace.instance(18, 60, "drive_on", "goal", "at_end");
  CHECK(trace.usefulness(c.program()) == std::vector<bool>{false, true, true, true});
}
