// `marie graph` on a hand-built program: every node is drawn with its
// conditions, edges keep the successor order, a trace colours the outcomes and
// adds the macro instances the planner inserted.
#include <doctest/doctest.h>

#include <string>

#include "study/graph.hpp"

namespace {

using namespace marie;

// mission m { final: b;  simple drive(speed: 0.5 m/s) { initial: a; turn_on: b; }
//             or pick { max_retries: 2; simple wait(); simple wait(); } }
// macro fix { final: a; simple wait() { turn_on: a; turn_off: b; } }
struct Fixture {
  ir::Program program;
  ir::NodeId mission, drive, pick, wait1, wait2, fix, fixWait;

  ir::NodeId add(ir::NodeKind kind, std::string_view name, ir::NodeId parent) {
    auto id = static_cast<ir::NodeId>(program.nodes.size());
    ir::Node node;
    node.kind = kind;
    node.name = program.intern(name);
    node.parent = parent;
    program.nodes.push_back(node);
    program.nodeSpans.push_back({});
    if (parent != ir::kNone) {
      ir::NodeId* link = &program.nodes[parent].firstChild;
      while (*link != ir::kNone) link = &program.nodes[*link].nextSibling;
      *link = id;
    }
    return id;
  }

  ir::CondId condition(std::vector<ir::FlagId> mustBeTrue, std::vector<ir::FlagId> mustBeFalse) {
    return program.addCondition(mustBeTrue, mustBeFalse);
  }

  Fixture() {
    for (auto [name, sensor] : {std::pair{"a", false}, {"b", false}, {"obstacle", true}}) {
      program.flags.push_back({program.intern(name), sensor, false, {}});
    }
    condition({}, {});
    ir::Parameter speed;
    speed.name = program.intern("speed");
    speed.type.kind = ir::TypeKind::Speed;
    program.parameters.push_back(speed);
    program.operations.push_back({program.intern("drive"), 0, 1, {}});
    program.operations.push_back({program.intern("wait"), 1, 0, {}});
    ir::Value half;
    half.kind = ir::TypeKind::Speed;
    half.number = 0.5;
    program.arguments.push_back(half);
    program.calls.push_back({0, 0});
    program.calls.push_back({1, 1});

    mission = add(ir::NodeKind::And, "m", ir::kNone);
    program.nodes[mission].final = condition({1}, {});
    drive = add(ir::NodeKind::Simple, "drive", mission);
    program.nodes[drive].call = 0;
    program.nodes[drive].initial = condition({0}, {2});
    program.nodes[drive].turns = condition({1}, {});
    pick = add(ir::NodeKind::Or, "pick", mission);
    program.nodes[pick].maxRetries = 2;
    wait1 = add(ir::NodeKind::Simple, "wait", pick);
    program.nodes[wait1].call = 1;
    wait2 = add(ir::NodeKind::Simple, "wait#2", pick);
    program.nodes[wait2].call = 1;
    program.mission = mission;

    fix = add(ir::NodeKind::And, "fix", ir::kNone);
    program.nodes[fix].final = condition({0}, {});
    fixWait = add(ir::NodeKind::Simple, "wait", fix);
    program.nodes[fixWait].call = 1;
    program.nodes[fixWait].turns = condition({0}, {1});
    program.macros.push_back({program.intern("fix"), fix, {}});
  }
};

// The attribute line of the drawn node whose tooltip (its path) is `path`.
std::string nodeLine(const std::string& dot, const std::string& path) {
  std::string needle = "tooltip=\"" + path + "\"";
  std::size_t at = dot.find(needle);
  if (at == std::string::npos) return {};
  std::size_t begin = dot.rfind('\n', at) + 1;
  return dot.substr(begin, dot.find('\n', at) - begin);
}

std::string nodeId(const std::string& dot, const std::string& path) {
  std::string line = nodeLine(dot, path);
  std::size_t begin = line.find_first_not_of(' ');
  if (begin == std::string::npos) return {};
  return line.substr(begin, line.find(' ', begin) - begin);
}

std::size_t countOf(const std::string& text, const std::string& what) {
  std::size_t count = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1))
    ++count;
  return count;
}

marie::TraceEvent event(marie::EventKind kind, double seconds, std::string node,
                        std::string detail = {}) {
  marie::TraceEvent e;
  e.kind = kind;
  e.t = static_cast<marie::Millis>(seconds * 1000);
  e.node = std::move(node);
  if (kind == marie::EventKind::Failure) e.reason = detail;
  if (kind == marie::EventKind::Replan) {
    e.macro = detail;
    e.step = "goal";
    e.goals = {"a"};
  }
  if (kind == marie::EventKind::ReplanFailed) e.why = detail;
  return e;
}

}  // namespace

TEST_CASE("graph: every node is drawn with its kind, call, conditions and turn lists") {
  Fixture f;
  std::string dot = study::planGraph(f.program).dot;
  CHECK(dot.starts_with("digraph marie {"));
  CHECK(dot.find("subgraph cluster_mission") != std::string::npos);
  CHECK(dot.find("label=\"mission m\"") != std::string::npos);
  CHECK(dot.find("label=\"macro fix\"") != std::string::npos);

  std::string drive = nodeLine(dot, "m/drive");
  CHECK(drive.find("label=\"drive\\nsimple\\ndrive(speed: 0.5 m/s)\\ninitial: a, !obstacle\\n"
                   "turn_on: b\"") != std::string::npos);
  CHECK(nodeLine(dot, "m").find("final: b") != std::string::npos);
  CHECK(nodeLine(dot, "m/pick").find("or\\nmax_retries: 2") != std::string::npos);
  CHECK(nodeLine(dot, "m/pick/wait").find("wait()") != std::string::npos);
  CHECK(nodeLine(dot, "m/pick/wait#2").find("label=\"wait#2") != std::string::npos);
  CHECK(nodeLine(dot, "macro fix/wait").find("turn_on: a\\nturn_off: b") != std::string::npos);
  // Without a trace nothing has run.
  CHECK(countOf(dot, "fillcolor=white") == 7);
  CHECK(countOf(dot, "fillcolor=palegreen") == 0);
}

TEST_CASE("graph: the planner bounds are drawn where given") {
  Fixture f;
  f.program.nodes[f.pick].replanOff = true;
  f.program.macroLists.push_back({0});
  f.program.nodes[f.mission].macroList = 0;
  std::string dot = study::planGraph(f.program).dot;
  CHECK(nodeLine(dot, "m/pick").find("max_retries: 2\\nreplan: off") != std::string::npos);
  CHECK(nodeLine(dot, "m").find("final: b\\nmacros: fix") != std::string::npos);
  CHECK(nodeLine(dot, "m/drive").find("replan") == std::string::npos);
}

TEST_CASE("graph: edges run from parent to successor in the successors' order") {
  Fixture f;
  std::string dot = study::planGraph(f.program).dot;
  CHECK(dot.find("ordering=out") != std::string::npos);
  std::string m = nodeId(dot, "m");
  std::string pick = nodeId(dot, "m/pick");
  std::size_t first = dot.find(m + " -> " + nodeId(dot, "m/drive") + ";");
  std::size_t second = dot.find(m + " -> " + pick + ";");
  REQUIRE(first != std::string::npos);
  REQUIRE(second != std::string::npos);
  CHECK(first < second);
  std::size_t wait1 = dot.find(pick + " -> " + nodeId(dot, "m/pick/wait") + ";");
  std::size_t wait2 = dot.find(pick + " -> " + nodeId(dot, "m/pick/wait#2") + ";");
  REQUIRE(wait1 != std::string::npos);
  REQUIRE(wait2 != std::string::npos);
  CHECK(wait1 < wait2);
  CHECK(dot.find(nodeId(dot, "macro fix") + " -> " + nodeId(dot, "macro fix/wait") + ";") !=
        std::string::npos);
  CHECK(countOf(dot, " -> ") == 5);
}

TEST_CASE("graph: a trace colours outcomes and draws the inserted macro instances") {
  using marie::EventKind;
  Fixture f;
  std::vector<marie::TraceEvent> trace{
      event(EventKind::Start, 0, "m"),
      event(EventKind::Failure, 0, "m/drive", "initial"),
      event(EventKind::Replan, 0, "m", "fix"),
      event(EventKind::Start, 0, "m/fix"),
      event(EventKind::Start, 0, "m/fix/wait"),
      event(EventKind::Success, 1.5, "m/fix/wait"),
      event(EventKind::Success, 1.5, "m/fix"),
      event(EventKind::Replan, 1.5, "m", "fix"),
      event(EventKind::Skip, 1.5, "m/fix#2"),
      event(EventKind::ReplanFailed, 1.5, "m", "budget"),
      event(EventKind::Failure, 1.5, "m", "exhausted"),
  };
  study::PlanGraph graph = study::planGraph(f.program, &trace);
  const std::string& dot = graph.dot;
  CHECK(graph.unknownNodes.empty());

  CHECK(nodeLine(dot, "m/fix/wait").find("fillcolor=palegreen") != std::string::npos);
  CHECK(nodeLine(dot, "m/fix/wait").find("success at 1.5 s") != std::string::npos);
  std::string drive = nodeLine(dot, "m/drive");
  CHECK(drive.find("fillcolor=lightcoral") != std::string::npos);
  CHECK(drive.find("failure: initial at 0 s") != std::string::npos);
  CHECK(nodeLine(dot, "m/fix#2").find("fillcolor=lightgrey") != std::string::npos);
  CHECK(nodeLine(dot, "m/fix#2/wait").find("fillcolor=white") != std::string::npos);
  CHECK(nodeLine(dot, "m/pick").find("fillcolor=white") != std::string::npos);
  std::string root = nodeLine(dot, "m");
  CHECK(root.find("failure: exhausted") != std::string::npos);
  CHECK(root.find("replan failed: budget") != std::string::npos);

  // Both instances hang under m after its own successors, drawn with dashes.
  std::string m = nodeId(dot, "m");
  std::size_t pickEdge = dot.find(m + " -> " + nodeId(dot, "m/pick") + ";");
  std::size_t firstInstance = dot.find(m + " -> " + nodeId(dot, "m/fix") + " [style=dashed");
  std::size_t secondInstance = dot.find(m + " -> " + nodeId(dot, "m/fix#2") + " [style=dashed");
  REQUIRE(firstInstance != std::string::npos);
  REQUIRE(secondInstance != std::string::npos);
  CHECK(pickEdge < firstInstance);
  CHECK(firstInstance < secondInstance);
  CHECK(dot.find("label=\"replan (goal) for a\"") != std::string::npos);
  CHECK(nodeLine(dot, "m/fix").find("macro instance") != std::string::npos);
  // The library macro itself is still drawn, untouched by the run.
  CHECK(nodeLine(dot, "macro fix/wait").find("fillcolor=white") != std::string::npos);
  CHECK(dot.find("label=\"mission failure") == std::string::npos);
}

TEST_CASE("graph: a trace of another plan is reported, not drawn") {
  using marie::EventKind;
  Fixture f;
  std::vector<marie::TraceEvent> trace{event(EventKind::Start, 0, "other/node"),
                                       event(EventKind::Replan, 0, "m", "no_such_macro")};
  study::PlanGraph graph = study::planGraph(f.program, &trace);
  REQUIRE(graph.unknownNodes.size() == 2);
  CHECK(graph.unknownNodes[0] == "other/node");
  CHECK(graph.unknownNodes[1].find("no_such_macro") != std::string::npos);
}

TEST_CASE("graph: traces are read from JSON lines, with the line of a bad one") {
  std::string text =
      "{\"t\":0.0,\"event\":\"start\",\"node\":\"m\"}\n"
      "\n"
      "{\"t\":0.2,\"event\":\"replan\",\"node\":\"m\",\"goals\":[\"a\"],\"macro\":\"fix\","
      "\"step\":\"goal\",\"strategy\":\"marie2001\"}\n"
      "{\"t\":0.3,\"event\":\"failure\",\"node\":\"m/fix\",\"reason\":\"during\"}\n"
      "{\"t\":0.3,\"event\":\"mission\",\"outcome\":\"failure\",\"flags\":{\"a\":false},"
      "\"replans\":1}\n";
  std::vector<marie::TraceEvent> events = study::parseTraceJsonLines(text);
  REQUIRE(events.size() == 4);
  CHECK(events[1].kind == marie::EventKind::Replan);
  CHECK(events[1].t == 200);
  CHECK(events[1].macro == "fix");
  CHECK(events[2].reason == "during");
  CHECK(events[3].replans == 1);

  Fixture f;
  std::string dot = study::planGraph(f.program, &events).dot;
  CHECK(dot.find("label=\"mission failure, 1 replan\"") != std::string::npos);
  CHECK(nodeLine(dot, "m/fix").find("failure: during at 0.3 s") != std::string::npos);

  try {
    study::parseTraceJsonLines("{\"t\":0,\"event\":\"start\",\"node\":\"m\"}\nnot json\n");
    FAIL("a bad line must throw");
  } catch (const study::TraceReadError& e) {
    CHECK(e.line == 2);
  }
  CHECK_THROWS_AS(study::parseTraceJsonLines("{\"t\":0,\"event\":\"teleport\",\"node\":\"m\"}"),
                  study::TraceReadError);
  CHECK_THROWS_AS(study::parseTraceJsonLines("{\"t\":0,\"event\":\"start\"}"),
                  study::TraceReadError);
}
