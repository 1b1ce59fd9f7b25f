// The planner's explanation (docs/runtime.md, "The trace"): the candidates
// each step chose among, the literal a pick is for and the macro a
// regression pick regresses from; what was missing when no macro was found;
// the trace fields the executor fills from them; the reason line of the live
// view; the same over the planner service and from a host's planner.
#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <doctest/doctest.h>
#include <marie/compiler.hpp>
#include <marie/mission.hpp>
#include <marie/planner.hpp>

#include "driver/live_view.hpp"
#include "remote/remote_planner.hpp"
#include "runtime/planner.hpp"
#include "tests/unit/runtime_support.hpp"

using namespace marie;
using runtime::Goal;
using runtime::PlanRequest;
using runtime::PlanStep;

namespace {

// drive_there and teleport achieve at_goal; drive_there needs path_found,
// which find_path (needing have_map) and guess_path achieve; teleport and
// guess_path need luck, which nothing achieves.
constexpr const char* kLibrary = R"(
  flags { have_map, path_found, at_goal, tidy, luck }
  sensors { obstacle }
  operation op();
  macro drive_there { initial: path_found; during: !obstacle; final: at_goal; simple op() { turn_on: at_goal; } }
  macro teleport { initial: luck; final: at_goal; simple op() { turn_on: at_goal; } }
  macro find_path { initial: have_map; final: path_found; simple op() { turn_on: path_found; } }
  macro guess_path { initial: luck; final: path_found; simple op() { turn_on: path_found; } }
  macro make_map { final: have_map; simple op() { turn_on: have_map; } }
  macro tidy_up { final: tidy; simple op() { turn_on: tidy; } }
  macro loiter { simple op(); }
  mission m { final: at_goal; }
)";

struct Fixture {
  std::shared_ptr<compiler::Compilation> compilation = testing::compileInline(kLibrary);
  const ir::Program& program = *compilation->program;
  std::vector<std::uint64_t> status = std::vector<std::uint64_t>(program.flagWords, 0);
  std::vector<std::uint64_t> none = std::vector<std::uint64_t>(program.flagWords, 0);

  ir::FlagId flag(std::string_view name) const {
    for (ir::FlagId f = 0; f < program.flags.size(); ++f)
      if (program.str(program.flags[f].name) == name) return f;
    FAIL("no flag " << name);
    return 0;
  }
  ir::MacroId macro(std::string_view name) const {
    for (ir::MacroId m = 0; m < program.macros.size(); ++m)
      if (program.str(program.macros[m].name) == name) return m;
    FAIL("no macro " << name);
    return 0;
  }
  Goal goal(std::string_view name, bool value = true) const { return {flag(name), value}; }
  void set(std::string_view name) {
    ir::FlagId f = flag(name);
    status[f / 64] |= std::uint64_t{1} << (f % 64);
  }
  PlanRequest request(std::vector<Goal> goals) const {
    PlanRequest r;
    r.status = status.data();
    r.duringMustTrue = none.data();
    r.duringMustFalse = none.data();
    r.goals = std::move(goals);
    r.excluded.assign(program.macros.size(), false);
    return r;
  }
  std::vector<std::string> names(const std::vector<ir::MacroId>& macros) const {
    std::vector<std::string> out;
    for (ir::MacroId m : macros) out.emplace_back(program.str(program.macros[m].name));
    return out;
  }
  std::string name(ir::MacroId m) const {
    return m == runtime::kNoMacro ? "(none)" : std::string(program.str(program.macros[m].name));
  }
  std::string literal(const std::optional<Goal>& g) const {
    if (!g) return "(none)";
    std::string text = g->value ? "" : "!";
    return text.append(program.str(program.flags[g->flag].name));
  }
  runtime::PlanChoice choose(const std::string& strategy, const PlanRequest& r,
                             std::uint64_t seed = 0) const {
    auto planner = runtime::makePlanner(strategy, program);
    runtime::Random random(seed);
    auto choice = planner->choose(r, random);
    REQUIRE(choice);
    return *choice;
  }
};

using Names = std::vector<std::string>;

}  // namespace

TEST_CASE("explain: the goal step names the usable achievers and the goal the pick achieves") {
  Fixture f;
  f.set("path_found");
  // teleport achieves at_goal too but is not usable; tidy_up achieves the other goal.
  for (const char* strategy : {"first", "marie2001", "regress"}) {
    INFO(strategy);
    for (std::uint64_t seed = 0; seed < 8; ++seed) {
      runtime::PlanChoice choice =
          f.choose(strategy, f.request({f.goal("at_goal"), f.goal("tidy")}), seed);
      CHECK(choice.step == PlanStep::Goal);
      CHECK(f.names(choice.explanation.candidates) == Names{"drive_there", "tidy_up"});
      CHECK(f.literal(choice.explanation.forLiteral) ==
            (f.name(choice.macro) == "drive_there" ? "at_goal" : "tidy"));
      CHECK(choice.explanation.from == runtime::kNoMacro);
    }
  }
}

TEST_CASE("explain: a regression pick names the precondition it is for and whose it is") {
  Fixture f;
  f.set("have_map");
  // drive_there lacks path_found; teleport lacks luck, which nothing achieves.
  for (const char* strategy : {"first", "marie2001"}) {
    INFO(strategy);
    runtime::PlanChoice choice = f.choose(strategy, f.request({f.goal("at_goal")}));
    CHECK(choice.step == PlanStep::Regression);
    CHECK(f.name(choice.macro) == "find_path");
    CHECK(f.names(choice.explanation.candidates) == Names{"find_path"});
    CHECK(f.literal(choice.explanation.forLiteral) == "path_found");
    CHECK(f.name(choice.explanation.from) == "drive_there");
  }
  runtime::PlanChoice choice = f.choose("regress", f.request({f.goal("at_goal")}));
  CHECK(choice.step == PlanStep::Regression);
  CHECK(f.names(choice.explanation.candidates) == Names{"find_path"});
  CHECK(f.literal(choice.explanation.forLiteral) == "path_found");
  CHECK(f.name(choice.explanation.from) == "drive_there");
}

TEST_CASE("explain: regress two levels down names the macro one level up") {
  Fixture f;
  // Nothing holds: at_goal <- drive_there needs path_found <- find_path needs have_map <- make_map.
  runtime::PlanChoice choice = f.choose("regress", f.request({f.goal("at_goal")}));
  CHECK(f.name(choice.macro) == "make_map");
  CHECK(choice.step == PlanStep::Regression);
  CHECK(f.names(choice.explanation.candidates) == Names{"make_map"});
  CHECK(f.literal(choice.explanation.forLiteral) == "have_map");
  CHECK(f.name(choice.explanation.from) == "find_path");
}

TEST_CASE("explain: the random step names every usable macro it drew from") {
  Fixture f;
  runtime::PlanChoice choice = f.choose("first", f.request({f.goal("at_goal")}));
  CHECK(choice.step == PlanStep::Random);
  CHECK(f.names(choice.explanation.candidates) == Names{"make_map", "tidy_up", "loiter"});
  CHECK_FALSE(choice.explanation.forLiteral);
  CHECK(choice.explanation.from == runtime::kNoMacro);
  PlanRequest r = f.request({f.goal("at_goal")});
  r.excluded[f.macro("tidy_up")] = true;
  CHECK(f.names(f.choose("marie2001", r).explanation.candidates) == Names{"make_map", "loiter"});
}

TEST_CASE("explain: with no macro, what was missing") {
  Fixture f;
  runtime::MacroLibrary library(f.program);
  PlanRequest r = f.request({f.goal("at_goal"), f.goal("luck")});
  r.excluded[f.macro("drive_there")] = true;
  std::vector<std::uint64_t> mustFalse(f.program.flagWords, 0);
  f.set("obstacle");
  ir::FlagId obstacle = f.flag("obstacle");
  mustFalse[obstacle / 64] |= std::uint64_t{1} << (obstacle % 64);
  r.duringMustFalse = mustFalse.data();
  runtime::NoChoiceExplanation missing = runtime::explainNoChoice(library, r);
  std::vector<std::string> context, unachievable;
  for (const Goal& g : missing.context) context.push_back(f.literal(g));
  for (const Goal& g : missing.unachievable) unachievable.push_back(f.literal(g));
  CHECK(context == Names{"!obstacle"});
  CHECK(unachievable == Names{"luck"});
  CHECK(f.names(missing.excluded) == Names{"drive_there"});
  REQUIRE(missing.blocked.size() == 1);
  CHECK(f.name(missing.blocked[0].macro) == "teleport");
  std::vector<std::string> unmet;
  for (const Goal& g : missing.blocked[0].unmet) unmet.push_back(f.literal(g));
  CHECK(unmet == Names{"luck"});

  // The planners say it after a choice that found nothing; `none` says nothing.
  runtime::Random random(0);
  auto planner = runtime::makePlanner("marie2001", f.program);
  CHECK_FALSE(planner->choose(r, random));
  REQUIRE(planner->explainNoChoice(r));
  CHECK(planner->explainNoChoice(r)->unachievable.size() == 1);
  CHECK_FALSE(runtime::makePlanner("none", f.program)->explainNoChoice(r));
}

TEST_CASE("explain: the closest blocked achievers come first, at most three") {
  auto compilation = testing::compileInline(R"(
    flags { goal, a, b, c, d }
    operation op();
    macro far { initial: a, b, c; final: goal; simple op() { turn_on: goal; } }
    macro near { initial: d; final: goal; simple op() { turn_on: goal; } }
    macro middle { initial: a, b; final: goal; simple op() { turn_on: goal; } }
    macro farther { initial: a, b, c, d; final: goal; simple op() { turn_on: goal; } }
    macro other { initial: c; final: goal; simple op() { turn_on: goal; } }
    mission m { final: goal; }
  )");
  REQUIRE(compilation);
  const ir::Program& program = *compilation->program;
  std::vector<std::uint64_t> status(program.flagWords, 0), none(program.flagWords, 0);
  PlanRequest r;
  r.status = status.data();
  r.duringMustTrue = none.data();
  r.duringMustFalse = none.data();
  r.goals = {{0, true}};
  r.excluded.assign(program.macros.size(), false);
  runtime::MacroLibrary library(program);
  runtime::NoChoiceExplanation missing = runtime::explainNoChoice(library, r);
  std::vector<std::string> blocked;
  for (const runtime::BlockedMacro& b : missing.blocked)
    blocked.emplace_back(program.str(program.macros[b.macro].name));
  CHECK(blocked == Names{"near", "other", "middle"});
}

namespace {

// The replan and replan_failed events of a run, as JSON lines.
std::vector<std::string> replanLines(const testing::InlineRun& run) {
  std::vector<std::string> lines;
  for (const marie::TraceEvent& e : run.trace) {
    if (e.kind == marie::EventKind::Replan || e.kind == marie::EventKind::ReplanFailed)
      lines.push_back(marie::JsonTraceWriter::toJson(e));
  }
  return lines;
}

}  // namespace

TEST_CASE("explain: the executor writes the explanation into the replan events") {
  testing::InlineOptions options;
  options.planner = "first";
  testing::InlineRun run = testing::runInline(R"(
    flags { have_map, path_found, at_goal }
    operation op();
    macro drive_there { initial: path_found; final: at_goal; simple op() { turn_on: at_goal; } }
    macro find_path { initial: have_map; final: path_found; simple op() { turn_on: path_found; } }
    macro make_map { final: have_map; simple op() { turn_on: have_map; } }
    mission m { final: at_goal; }
  )",
                                              options);
  REQUIRE(run.compiled);
  std::vector<std::string> lines = replanLines(run);
  REQUIRE(lines.size() == 3);
  CHECK(
      lines[0] ==
      R"({"t":0.0,"event":"replan","node":"m","goals":["at_goal"],"macro":"make_map","step":"random","strategy":"first","candidates":["make_map"]})");
  CHECK(
      lines[1] ==
      R"({"t":0.0,"event":"replan","node":"m","goals":["at_goal"],"macro":"find_path","step":"regression","strategy":"first","candidates":["find_path"],"for":"path_found","from":"drive_there"})");
  CHECK(
      lines[2] ==
      R"({"t":0.0,"event":"replan","node":"m","goals":["at_goal"],"macro":"drive_there","step":"goal","strategy":"first","candidates":["drive_there"],"for":"at_goal"})");
}

TEST_CASE("explain: replan_failed says which budget, or what no macro had") {
  const char* plan = R"(
    flags { door_open, at_goal }
    operation op();
    macro go_through { initial: door_open; final: at_goal; simple op() { turn_on: at_goal; } }
    mission m { final: at_goal; max_replans: 0; }
  )";
  testing::InlineRun budget = testing::runInline(plan);
  REQUIRE(budget.compiled);
  CHECK(
      replanLines(budget) ==
      std::vector<std::string>{
          R"({"t":0.0,"event":"replan_failed","node":"m","goals":["at_goal"],"why":"budget","budget":"node","limit":0})"});

  testing::InlineOptions options;
  options.run.maxReplans = 0;
  std::string unbounded = plan;
  unbounded.replace(unbounded.find(" max_replans: 0;"), 16, "");
  testing::InlineRun mission = testing::runInline(unbounded, options);
  CHECK(
      replanLines(mission) ==
      std::vector<std::string>{
          R"({"t":0.0,"event":"replan_failed","node":"m","goals":["at_goal"],"why":"budget","budget":"mission","limit":0})"});

  testing::InlineRun none = testing::runInline(unbounded);
  CHECK(
      replanLines(none) ==
      std::vector<std::string>{
          R"({"t":0.0,"event":"replan_failed","node":"m","goals":["at_goal"],"why":"no_macro","blocked":[{"macro":"go_through","unmet":["door_open"]}]})"});
}

TEST_CASE("explain: the live view's reason line") {
  marie::TraceEvent e;
  e.kind = marie::EventKind::Replan;
  e.node = "deliver/go";
  e.macro = "replan_path";
  e.step = "goal";
  e.strategy = "marie2001";
  e.candidates = {"replan_path", "wait", "ask"};
  e.forLiteral = "at_goal";
  CHECK(driver::LiveView::reason(e) ==
        "deliver/go: inserted replan_path (goal at_goal; drawn from 3 candidates: replan_path, "
        "wait, ask)");
  e.strategy = "first";
  e.step = "regression";
  e.forLiteral = "door_open";
  e.from = "go_through";
  e.candidates = {"replan_path"};
  CHECK(driver::LiveView::reason(e) ==
        "deliver/go: inserted replan_path (precondition door_open of go_through; the only "
        "candidate)");
  e.step = "random";
  e.candidates = {"a", "b", "c", "d", "e", "f"};
  e.moreCandidates = 10;
  CHECK(driver::LiveView::reason(e) ==
        "deliver/go: inserted replan_path (random: no usable macro achieves a goal or an unmet "
        "precondition; the first of 16 usable macros: a, b, c, d, e and 11 more)");
  e.candidates.clear();
  e.moreCandidates = 0;
  e.step = "host";
  CHECK(driver::LiveView::reason(e) ==
        "deliver/go: inserted replan_path (host step; the planner gave no reason)");

  marie::TraceEvent failed;
  failed.kind = marie::EventKind::ReplanFailed;
  failed.node = "deliver/go";
  failed.why = "no_macro";
  failed.unachievable = {"luck"};
  failed.blocked = {{"go_through", {"door_open", "!locked"}}};
  failed.excluded = {"replan_path"};
  CHECK(driver::LiveView::reason(failed) ==
        "deliver/go: no macro: no macro achieves luck; go_through needs door_open, !locked; "
        "replan_path already runs above");
  failed = {};
  failed.kind = marie::EventKind::ReplanFailed;
  failed.node = "m";
  failed.why = "budget";
  failed.budget = "mission";
  failed.limit = 100;
  CHECK(driver::LiveView::reason(failed) == "m: the mission's replan budget (100) is used up");
}

namespace {

// `servePlanner` on a free loopback port, on a thread, for the life of the object.
struct Serving {
  Serving(const ir::Program& program, runtime::Planner& planner) {
    options.port = 0;
    options.stop = &stop;
    options.context = &port;
    options.onListening = [](int bound, void* context) {
      static_cast<std::atomic<int>*>(context)->store(bound);
    };
    thread = std::thread(
        [&program, &planner, this] { remote::servePlanner(program, planner, options); });
    while (port.load() == 0) std::this_thread::yield();
  }
  ~Serving() {
    stop = true;
    thread.join();
  }
  std::string address() const { return "127.0.0.1:" + std::to_string(port.load()); }

  std::atomic<bool> stop{false};
  std::atomic<int> port{0};
  remote::PlannerServerOptions options;
  std::thread thread;
};

}  // namespace

TEST_CASE("explain: the planner service's answer carries the explanation") {
  Fixture f;
  f.set("have_map");
  PlanRequest r = f.request({f.goal("at_goal")});
  auto first = runtime::makePlanner("first", f.program);
  runtime::Random random(0);
  std::string answer =
      remote::answerRequest(f.program, *first, random, remote::encodeRequest(f.program, r));
  CHECK(
      answer ==
      R"({"candidates":["find_path"],"for":"path_found","from":"drive_there","macro":"find_path","step":"regression","version":1})");

  Serving serving(f.program, *first);
  auto client = remote::makeRemotePlanner(serving.address(), f.program, 2000);
  std::optional<runtime::PlanChoice> choice = client->choose(r, random);
  REQUIRE(choice);
  CHECK(choice->step == PlanStep::Remote);
  CHECK(f.names(choice->explanation.candidates) == Names{"find_path"});
  CHECK(f.literal(choice->explanation.forLiteral) == "path_found");
  CHECK(f.name(choice->explanation.from) == "drive_there");
  REQUIRE(choice->explanation.remoteStep);
  CHECK(*choice->explanation.remoteStep == PlanStep::Regression);

  // With nothing usable (the node's during needs luck) the answer says what was missing.
  PlanRequest stuck = f.request({f.goal("luck")});
  std::vector<std::uint64_t> mustTrue(f.program.flagWords, 0);
  ir::FlagId luck = f.flag("luck");
  mustTrue[luck / 64] |= std::uint64_t{1} << (luck % 64);
  stuck.duringMustTrue = mustTrue.data();
  std::string nothing =
      remote::answerRequest(f.program, *first, random, remote::encodeRequest(f.program, stuck));
  CHECK(nothing == R"({"context":["luck"],"macro":null,"unachievable":["luck"],"version":1})");
}

namespace {

// A host planner that takes the first achiever, and says so when asked to.
struct Explaining : marie::Planner {
  explicit Explaining(bool explain) : explain_(explain) {}
  std::string name() const override { return "explaining"; }
  std::optional<std::string> choose(marie::PlanningProblem& problem) override {
    const auto& candidates = problem.achievingMacros();
    if (candidates.empty()) return std::nullopt;
    if (explain_) problem.explain(candidates, "at_goal");
    return candidates.front();
  }
  bool explain_;
};

std::vector<std::string> hostReplans(bool explain) {
  marie::CompileResult compiled = marie::compileSource(R"(
    flags { at_goal }
    operation op();
    macro drive_there { final: at_goal; simple op() { turn_on: at_goal; } }
    mission m { final: at_goal; }
  )",
                                                       "/inline/explain.plan");
  INFO(compiled.text);
  REQUIRE(compiled.program);
  marie::MissionOptions options;
  options.customPlanner = std::make_shared<Explaining>(explain);
  marie::Mission mission(*compiled.program, options);
  std::vector<std::string> lines;
  mission.onTrace([&](const marie::TraceEvent& e) {
    if (e.kind == marie::EventKind::Replan) lines.push_back(marie::JsonTraceWriter::toJson(e));
  });
  mission.bindEveryOperation(
      {[&](const marie::OperationCall& c) { mission.finishOperation(c.handle, true); }, {}});
  mission.start(0);
  return lines;
}

}  // namespace

TEST_CASE("explain: a host's planner may explain its choice, or not") {
  CHECK(
      hostReplans(false) ==
      std::vector<std::string>{
          R"({"t":0.0,"event":"replan","node":"m","goals":["at_goal"],"macro":"drive_there","step":"host","strategy":"explaining"})"});
  CHECK(
      hostReplans(true) ==
      std::vector<std::string>{
          R"({"t":0.0,"event":"replan","node":"m","goals":["at_goal"],"macro":"drive_there","step":"host","strategy":"explaining","candidates":["drive_there"],"for":"at_goal"})"});
}
