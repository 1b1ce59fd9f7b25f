// The scripted world (docs/worlds.md) against the World interface:
// every rule of its semantics, and every check of its file against the plan.
#include <doctest/doctest.h>

#include <map>

#include "tests/unit/world_fixtures.hpp"
#include "worlds/scripted_world.hpp"

using namespace marie;
using namespace marie::testing;
using marie::Millis;

namespace {

// The plan the worlds below are written for.
struct Plan {
  ProgramBuilder b;
  ir::FlagId obstacle = b.flag("obstacle", true);
  ir::FlagId doorOpen = b.flag("door_open", true);
  ir::FlagId pathFound = b.flag("path_found", false);
  ir::EnumId place = b.enumeration("place", {"hall", "p2b", "p2"});
  ir::EnumId side = b.enumeration("side", {"left", "right"});
  ir::OperationId planPath =
      b.operation("plan_path", {{"target", typeOf(ir::TypeKind::Enum, place), {}}});
  ir::OperationId drivePath = b.operation(
      "drive_path", {{"speed", typeOf(ir::TypeKind::Speed), real(ir::TypeKind::Speed, 0.4)}});
  ir::OperationId followWall =
      b.operation("follow_wall", {{"side", typeOf(ir::TypeKind::Enum, side), {}},
                                  {"distance", typeOf(ir::TypeKind::Length), {}}});
  ir::OperationId wait = b.operation("wait", {});
  ir::OperationId say =
      b.operation("say", {{"text", typeOf(ir::TypeKind::String), {}},
                          {"loud", typeOf(ir::TypeKind::Bool), boolean(false)},
                          {"times", typeOf(ir::TypeKind::Int), integer(1)},
                          {"gain", typeOf(ir::TypeKind::Number), real(ir::TypeKind::Number, 1.0)}});

  std::uint32_t planHall = b.call(planPath, {{"target", enumValue(0)}});
  std::uint32_t planP2 = b.call(planPath, {{"target", enumValue(2)}});
  std::uint32_t driveDefault = b.call(drivePath, {});
  std::uint32_t driveFast = b.call(drivePath, {{"speed", real(ir::TypeKind::Speed, 0.8)}});
  std::uint32_t followLeft3 =
      b.call(followWall, {{"side", enumValue(0)}, {"distance", real(ir::TypeKind::Length, 3.0)}});
  std::uint32_t followRight3 =
      b.call(followWall, {{"side", enumValue(1)}, {"distance", real(ir::TypeKind::Length, 3.0)}});
  std::uint32_t waitCall = b.call(wait, {});
  std::uint32_t sayHi = b.call(say, {{"text", b.text("hi")}});
  std::uint32_t sayHiLoud = b.call(say, {{"text", b.text("hi")},
                                         {"loud", boolean(true)},
                                         {"times", integer(3)},
                                         {"gain", real(ir::TypeKind::Number, 2.0)}});

  const ir::Program& program() const { return b.program; }
};

std::unique_ptr<runtime::World> build(const Plan& plan, const WorldBuilder& w) {
  Diagnostics diags;
  auto world = worlds::makeScriptedWorld(w.world, plan.program(), diags);
  for (const Diagnostic& d : diags.all()) MESSAGE(d.message);
  REQUIRE(world != nullptr);
  REQUIRE(diags.all().empty());
  return world;
}

// Checks `w` and returns its diagnostics; the world must have been refused.
Diagnostics refused(const Plan& plan, const WorldBuilder& w) {
  Diagnostics diags;
  auto world = worlds::makeScriptedWorld(w.world, plan.program(), diags);
  CHECK(world == nullptr);
  CHECK(diags.hasErrors());
  return diags;
}

void checkOnly(const Diagnostics& diags, DiagKind kind, Span where) {
  REQUIRE(diags.all().size() == 1);
  CHECK(diags.all()[0].kind == kind);
  CHECK(diags.all()[0].span == where);
}

struct Change {
  ir::FlagId flag;
  bool value;
  Millis at;
  friend bool operator==(const Change&, const Change&) = default;
};

std::vector<Change> changes(const std::vector<runtime::SensorChange>& reported) {
  std::vector<Change> out;
  for (const runtime::SensorChange& c : reported) out.push_back({c.flag, c.value, c.at});
  return out;
}

}  // namespace

TEST_CASE("scripted world: the n-th call takes the n-th outcome and the last repeats") {
  Plan plan;
  WorldBuilder w;
  w.rule("plan_path", {w.fail(), w.fail(), w.ok()});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(run.runNow(plan.planHall, 0) == false);
  CHECK(run.runNow(plan.planHall, 0) == false);
  CHECK(run.runNow(plan.planHall, 100) == true);
  CHECK(run.runNow(plan.planHall, 200) == true);
  CHECK(run.runNow(plan.planHall, 300) == true);
}

TEST_CASE("scripted world: a rule matching the arguments wins over the bare name") {
  Plan plan;
  WorldBuilder w;
  w.rule("plan_path", {w.ok()});
  w.rule("plan_path", {w.fail()}, {{"target", w.name("p2")}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(run.runNow(plan.planP2, 0) == false);
  CHECK(run.runNow(plan.planHall, 0) == true);
  CHECK(run.runNow(plan.planP2, 0) == false);
}

TEST_CASE("scripted world: each rule keeps its own count of calls") {
  Plan plan;
  WorldBuilder w;
  w.rule("plan_path", {w.fail(), w.ok()});
  w.rule("plan_path", {w.fail(), w.ok()}, {{"target", w.name("p2")}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(run.runNow(plan.planHall, 0) == false);
  CHECK(run.runNow(plan.planP2, 0) == false);
  CHECK(run.runNow(plan.planHall, 0) == true);
  CHECK(run.runNow(plan.planP2, 0) == true);
}

TEST_CASE("scripted world: the first argument rule that matches wins") {
  Plan plan;
  WorldBuilder w;
  w.rule("follow_wall", {w.fail()}, {{"side", w.name("left")}});
  w.rule("follow_wall", {w.ok(w.quantity(1, "s"))}, {{"distance", w.quantity(3, "m")}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(run.runNow(plan.followLeft3, 0) == false);
  CHECK(run.runNow(plan.followRight3, 0) == std::nullopt);  // the second rule: ok after 1 s
  auto done = run.finished(1000);
  REQUIRE(done.size() == 1);
  CHECK(done[0].ok);
}

TEST_CASE("scripted world: a call's defaults are filled in before matching") {
  Plan plan;
  WorldBuilder w;
  w.rule("drive_path", {w.fail()}, {{"speed", w.quantity(0.4, "m/s")}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(run.runNow(plan.driveDefault, 0) == false);
  // No rule matches 0.8 m/s and there is no bare rule: not mentioned, so ok at once.
  CHECK(run.runNow(plan.driveFast, 0) == true);
}

TEST_CASE("scripted world: quantities match in SI units whatever unit they are written in") {
  Plan plan;
  WorldBuilder w;
  w.rule("follow_wall", {w.fail()},
         {{"distance", w.quantity(300, "cm")}, {"side", w.name("left")}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(run.runNow(plan.followLeft3, 0) == false);
  CHECK(run.runNow(plan.followRight3, 0) == true);
}

TEST_CASE("scripted world: strings, bools, ints and numbers match as the compiler types them") {
  Plan plan;
  WorldBuilder w;
  w.rule("say", {w.fail()},
         {{"text", w.string("hi")},
          {"loud", w.boolean(true)},
          {"times", w.integer(3)},
          {"gain", w.integer(2)}});
  w.rule("say", {w.ok(w.quantity(1, "s"))}, {{"text", w.string("hi")}, {"gain", w.number(1.0)}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(run.runNow(plan.sayHiLoud, 0) == false);
  CHECK(run.runNow(plan.sayHi, 0) == std::nullopt);  // the second rule, with gain's default
}

TEST_CASE("scripted world: an operation the world does not mention succeeds at once") {
  Plan plan;
  WorldBuilder w;
  w.rule("drive_path", {w.fail()});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(run.runNow(plan.waitCall, 0) == true);
  CHECK(run.runNow(plan.planHall, 300) == true);
}

TEST_CASE("scripted world: `after D` finishes at the first tick at or after start + D") {
  Plan plan;
  WorldBuilder w;
  w.rule("drive_path", {w.ok(w.quantity(250, "ms"))});
  w.rule("wait", {w.fail(w.quantity(0, "s"))});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  run.advance(100);
  auto drive = run.start(plan.driveDefault, 100);
  CHECK(run.finished(100).empty());
  CHECK(run.finished(300).empty());
  auto done = run.finished(400);
  REQUIRE(done.size() == 1);
  CHECK(done[0].handle == drive);
  CHECK(done[0].ok);
  CHECK(run.runNow(plan.waitCall, 400) == false);  // `after 0 s`: within its tick
}

TEST_CASE("scripted world: operations are reported in finishing order, ties in start order") {
  Plan plan;
  WorldBuilder w;
  w.rule("drive_path", {w.ok(w.quantity(2, "s"))});
  w.rule("wait", {w.ok(w.quantity(1, "s"))});
  w.rule("plan_path", {w.fail(w.quantity(2, "s"))});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  auto drive = run.start(plan.driveDefault, 0);
  auto plan1 = run.start(plan.planHall, 0);
  auto wait = run.start(plan.waitCall, 0);
  auto done = run.finished(3000);
  REQUIRE(done.size() == 3);
  CHECK(done[0].handle == wait);
  CHECK(done[1].handle == drive);
  CHECK(done[2].handle == plan1);
  CHECK_FALSE(done[2].ok);
}

TEST_CASE("scripted world: an aborted operation never reports") {
  Plan plan;
  WorldBuilder w;
  w.rule("drive_path", {w.ok(w.quantity(3, "s"))});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  auto first = run.start(plan.driveDefault, 0);
  auto second = run.start(plan.driveDefault, 0);
  run.abort(first, 1000);
  auto done = run.finished(5000);
  REQUIRE(done.size() == 1);
  CHECK(done[0].handle == second);
}

TEST_CASE("scripted world: random alternatives are drawn from the run's generator at the start") {
  Plan plan;
  WorldBuilder w;
  w.ruleOf("follow_wall", {w.choice({w.outcome(true, w.quantity(5, "s"), w.number(0.7)),
                                     w.outcome(false, w.quantity(2, "s"))})});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program(), 7);
  runtime::Random reference(7);
  std::map<runtime::OperationHandle, bool> expected;
  for (int i = 0; i < 40; ++i) {
    auto handle = run.start(plan.followLeft3, 0);
    expected[handle] = runtime::drawUnit(reference) < 0.7;
  }
  CHECK(run.random == reference);  // one draw per start, nothing more
  std::map<runtime::OperationHandle, bool> got;
  for (auto& f : run.finished(1900)) got[f.handle] = f.ok;
  CHECK(got.empty());
  for (auto& f : run.finished(2000)) got[f.handle] = f.ok;  // the failures, after 2 s
  for (auto& [handle, ok] : got) CHECK_FALSE(ok);
  for (auto& f : run.finished(5000)) got[f.handle] = f.ok;
  CHECK(got == expected);
  int oks = 0;
  for (auto& [handle, ok] : expected) oks += ok ? 1 : 0;
  CHECK(oks > 0);
  CHECK(oks < 40);
}

TEST_CASE("scripted world: alternatives without a probability share what is left") {
  Plan plan;
  WorldBuilder w;
  w.ruleOf("wait", {w.choice({w.outcome(true, std::nullopt, w.number(0.4)), w.outcome(false),
                              w.outcome(false, w.quantity(1, "s"))})});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program(), 11);
  constexpr int kStarts = 30000;
  int ok = 0, failAtOnce = 0, failLater = 0;
  for (int i = 0; i < kStarts; ++i) {
    Millis now = 2000 * i;
    auto handle = run.start(plan.waitCall, now);
    auto done = run.finished(now);
    if (done.empty()) {
      auto later = run.finished(now + 1000);
      REQUIRE(later.size() == 1);
      CHECK_FALSE(later[0].ok);
      ++failLater;
    } else {
      REQUIRE(done.size() == 1);
      CHECK(done[0].handle == handle);
      ++(done[0].ok ? ok : failAtOnce);
    }
  }
  CHECK(ok / double(kStarts) == doctest::Approx(0.4).epsilon(0.04));
  CHECK(failAtOnce / double(kStarts) == doctest::Approx(0.3).epsilon(0.05));
  CHECK(failLater / double(kStarts) == doctest::Approx(0.3).epsilon(0.05));
}

TEST_CASE("scripted world: an outcome with one candidate draws nothing") {
  Plan plan;
  WorldBuilder w;
  w.rule("plan_path", {w.fail(), w.ok(w.quantity(1, "s"))});
  w.ruleOf("wait", {w.choice({w.outcome(true, std::nullopt, w.number(1.0))})});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program(), 3);
  const runtime::Random untouched(3);
  run.runNow(plan.planHall, 0);
  run.runNow(plan.planHall, 0);
  run.runNow(plan.waitCall, 0);
  run.runNow(plan.driveDefault, 0);
  CHECK(run.random == untouched);
}

TEST_CASE("scripted world: `on OP + D` fires D after each start, aborted or not") {
  Plan plan;
  WorldBuilder w;
  w.rule("drive_path", {w.ok(w.quantity(10, "s"))});
  w.on("drive_path", w.quantity(1, "s"), {{"obstacle", true}});
  w.on("drive_path", w.quantity(1.5, "s"), {{"obstacle", false}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  auto first = run.start(plan.driveDefault, 0);
  CHECK(run.sensors(900).empty());
  run.abort(first, 500);
  run.start(plan.driveDefault, 600);
  CHECK(changes(run.sensors(1000)) == std::vector<Change>{{plan.obstacle, true, 1000}});
  CHECK(run.sensors(1400).empty());
  CHECK(changes(run.sensors(1500)) == std::vector<Change>{{plan.obstacle, false, 1500}});
  CHECK(changes(run.sensors(1600)) == std::vector<Change>{{plan.obstacle, true, 1600}});
  CHECK(changes(run.sensors(2100)) == std::vector<Change>{{plan.obstacle, false, 2100}});
  CHECK(run.sensors(5000).empty());
}

TEST_CASE("scripted world: `on OP + 0 s` fires in the tick of the start, after it") {
  Plan plan;
  WorldBuilder w;
  w.on("wait", w.quantity(0, "s"), {{"door_open", true}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  run.advance(300);
  CHECK(run.sensors(300).empty());
  CHECK(run.runNow(plan.waitCall, 300) == true);
  CHECK(changes(run.sensors(300)) == std::vector<Change>{{plan.doorOpen, true, 300}});
  CHECK(run.sensors(300).empty());
}

TEST_CASE("scripted world: `at T` is absolute time, reported at the first tick at or after it") {
  Plan plan;
  WorldBuilder w;
  w.at(w.quantity(2, "s"), {{"obstacle", true}});
  w.at(w.quantity(2.05, "s"), {{"obstacle", false}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(run.sensors(0).empty());
  CHECK(run.sensors(1900).empty());
  CHECK(changes(run.sensors(2000)) == std::vector<Change>{{plan.obstacle, true, 2000}});
  CHECK(changes(run.sensors(2100)) == std::vector<Change>{{plan.obstacle, false, 2050}});
}

TEST_CASE("scripted world: changes due in one tick come together, by time, then as written") {
  Plan plan;
  WorldBuilder w;
  w.on("wait", w.quantity(1, "s"), {{"door_open", true}});
  w.at(w.quantity(1, "s"), {{"obstacle", true}, {"door_open", false}});
  w.at(w.quantity(500, "ms"), {{"obstacle", false}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  run.start(plan.waitCall, 0);
  CHECK(changes(run.sensors(1000)) == std::vector<Change>{{plan.obstacle, false, 500},
                                                          {plan.doorOpen, true, 1000},
                                                          {plan.obstacle, true, 1000},
                                                          {plan.doorOpen, false, 1000}});
}

TEST_CASE("scripted world: a change that does not alter the value is still reported") {
  Plan plan;
  WorldBuilder w;
  w.init({{"obstacle", false}});
  w.at(w.quantity(1, "s"), {{"obstacle", false}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(changes(run.sensors(1000)) == std::vector<Change>{{plan.obstacle, false, 1000}});
}

TEST_CASE("scripted world: `init` gives the initial sensor values, in written order") {
  Plan plan;
  WorldBuilder w;
  w.init({{"door_open", true}});
  w.init({{"obstacle", false}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  CHECK(changes(run.initial()) ==
        std::vector<Change>{{plan.doorOpen, true, 0}, {plan.obstacle, false, 0}});
  CHECK(run.sensors(0).empty());  // init values are not changes of the run
}

TEST_CASE("scripted world: bind starts a new run, with call counts and timed changes anew") {
  Plan plan;
  WorldBuilder w;
  w.rule("plan_path", {w.fail(), w.ok()});
  w.at(w.quantity(1, "s"), {{"obstacle", true}});
  auto world = build(plan, w);
  for (int runNumber = 0; runNumber < 2; ++runNumber) {
    WorldDriver run(*world, plan.program());
    CHECK(run.runNow(plan.planHall, 0) == false);
    CHECK(run.runNow(plan.planHall, 0) == true);
    CHECK(changes(run.sensors(1000)) == std::vector<Change>{{plan.obstacle, true, 1000}});
  }
}

TEST_CASE("scripted world: halt stops every operation and change") {
  Plan plan;
  WorldBuilder w;
  w.rule("drive_path", {w.ok(w.quantity(1, "s"))});
  w.on("drive_path", w.quantity(2, "s"), {{"obstacle", true}});
  auto world = build(plan, w);
  WorldDriver run(*world, plan.program());
  run.start(plan.driveDefault, 0);
  world->halt();
  CHECK(run.finished(5000).empty());
  CHECK(run.sensors(5000).empty());
}

// --- Checks of the world against the plan

TEST_CASE("scripted world check: an operation the plan does not declare") {
  Plan plan;
  WorldBuilder w;
  auto& rule = w.rule("plan_pth", {w.ok()});
  Span where = rule.operation.span;
  Diagnostics diags = refused(plan, w);
  checkOnly(diags, DiagKind::world_unknown_operation, where);
  REQUIRE(diags.all()[0].fixes.size() == 1);
  CHECK(diags.all()[0].fixes[0].replacement == "plan_path");

  WorldBuilder relative;
  relative.on("drive_fast", relative.quantity(1, "s"), {{"obstacle", true}});
  Span op = std::get<ast::TimedRule>(relative.world.items[0]).operation->span;
  checkOnly(refused(plan, relative), DiagKind::world_unknown_operation, op);
}

TEST_CASE("scripted world check: a flag that is not a declared sensor flag") {
  Plan plan;
  WorldBuilder w;
  w.at(w.quantity(1, "s"), {{"obstacel", true}});
  Span flag = std::get<ast::TimedRule>(w.world.items[0]).assignments[0].flag.span;
  Diagnostics diags = refused(plan, w);
  checkOnly(diags, DiagKind::world_unknown_sensor, flag);
  REQUIRE(diags.all()[0].fixes.size() == 1);
  CHECK(diags.all()[0].fixes[0].replacement == "obstacle");
}

TEST_CASE("scripted world check: a plan flag set by the world") {
  Plan plan;
  for (int form = 0; form < 3; ++form) {
    WorldBuilder w;
    if (form == 0) w.init({{"path_found", true}});
    if (form == 1) w.at(w.quantity(1, "s"), {{"path_found", true}});
    if (form == 2) w.on("wait", w.quantity(1, "s"), {{"path_found", true}});
    Span flag = std::visit(
        [](const auto& item) -> Span {
          if constexpr (requires { item.assignments; }) return item.assignments[0].flag.span;
          return {};
        },
        w.world.items[0]);
    checkOnly(refused(plan, w), DiagKind::world_sets_plan_flag, flag);
  }
}

TEST_CASE("scripted world check: a probability outside [0, 1]") {
  Plan plan;
  for (double p : {1.5, -0.1}) {
    WorldBuilder w;
    ast::Value probability = w.number(p);
    Span where = probability.span;
    w.ruleOf("wait", {w.choice({w.outcome(true, std::nullopt, probability), w.outcome(false)})});
    checkOnly(refused(plan, w), DiagKind::probability_out_of_range, where);
  }
}

TEST_CASE("scripted world check: probabilities over 1, or under 1 when all are given") {
  Plan plan;
  {
    WorldBuilder w;
    w.ruleOf("wait", {w.choice({w.outcome(true, std::nullopt, w.number(0.7)),
                                w.outcome(false, std::nullopt, w.number(0.5)), w.outcome(false)})});
    Span where = std::get<ast::OperationRule>(w.world.items[0]).sequence[0].span;
    Diagnostics diags = refused(plan, w);
    checkOnly(diags, DiagKind::probabilities_over_one, where);
    CHECK(diags.all()[0].message.find("1.2") != std::string::npos);
  }
  {
    WorldBuilder w;
    w.ruleOf("wait", {w.choice({w.outcome(true, std::nullopt, w.number(0.3)),
                                w.outcome(false, std::nullopt, w.number(0.3))})});
    Span where = std::get<ast::OperationRule>(w.world.items[0]).sequence[0].span;
    checkOnly(refused(plan, w), DiagKind::probabilities_under_one, where);
  }
  {  // decimals that add up to 1 only up to rounding are fine
    WorldBuilder w;
    w.ruleOf("wait", {w.choice({w.outcome(true, std::nullopt, w.number(0.1)),
                                w.outcome(false, std::nullopt, w.number(0.2)),
                                w.outcome(false, std::nullopt, w.number(0.7))})});
    build(plan, w);
  }
  {  // under 1 is fine when some alternative takes the rest
    WorldBuilder w;
    w.ruleOf("wait", {w.choice({w.outcome(true, std::nullopt, w.number(0.3)), w.outcome(false)})});
    build(plan, w);
  }
}

TEST_CASE("scripted world check: an `init` value given twice") {
  Plan plan;
  WorldBuilder w;
  w.init({{"obstacle", false}});
  w.init({{"door_open", true}, {"obstacle", true}});
  Span second = std::get<ast::InitRule>(w.world.items[1]).assignments[1].flag.span;
  checkOnly(refused(plan, w), DiagKind::world_duplicate_init, second);
}

TEST_CASE("scripted world check: arguments the operation does not have or of the wrong type") {
  Plan plan;
  struct Case {
    std::string op, parameter;
    ast::Value value;
    DiagKind kind;
    bool atName;  // the diagnostic points at the argument's name, else at its value
  };
  WorldBuilder v;
  std::vector<Case> cases = {
      {"plan_path", "goal", v.name("p2"), DiagKind::unknown_argument, true},
      {"plan_path", "target", v.name("kitchen"), DiagKind::undeclared_enum_value, false},
      {"plan_path", "target", v.string("p2"), DiagKind::type_mismatch, false},
      {"follow_wall", "distance", v.quantity(3, "s"), DiagKind::wrong_dimension, false},
      {"follow_wall", "distance", v.integer(3), DiagKind::type_mismatch, false},
      {"follow_wall", "distance", v.quantity(3, "furlong"), DiagKind::unknown_unit, false},
      {"say", "loud", v.integer(1), DiagKind::type_mismatch, false},
      {"say", "times", v.number(1.5), DiagKind::type_mismatch, false},
      {"say", "text", v.name("hi"), DiagKind::type_mismatch, false},
  };
  for (const Case& c : cases) {
    CAPTURE(c.op);
    CAPTURE(c.parameter);
    WorldBuilder w;
    auto& rule = w.rule(c.op, {w.ok()}, {{c.parameter, c.value}});
    Span where = c.atName ? rule.arguments[0].name.span : rule.arguments[0].value.span;
    if (c.kind == DiagKind::unknown_unit) where = rule.arguments[0].value.unitSpan();
    checkOnly(refused(plan, w), c.kind, where);
  }
}

TEST_CASE("scripted world check: an argument given twice") {
  Plan plan;
  WorldBuilder w;
  auto& rule =
      w.rule("plan_path", {w.ok()}, {{"target", w.name("p2")}, {"target", w.name("hall")}});
  checkOnly(refused(plan, w), DiagKind::duplicate_argument, rule.arguments[1].name.span);
}

TEST_CASE("scripted world check: a rule that could never be used") {
  Plan plan;
  {
    WorldBuilder w;
    w.rule("wait", {w.ok()});
    auto& second = w.rule("wait", {w.fail()});
    checkOnly(refused(plan, w), DiagKind::world_duplicate_rule, second.operation.span);
  }
  {
    WorldBuilder w;
    w.rule("follow_wall", {w.ok()}, {{"side", w.name("left")}, {"distance", w.quantity(3, "m")}});
    auto& second = w.rule("follow_wall", {w.fail()},
                          {{"distance", w.quantity(300, "cm")}, {"side", w.name("left")}});
    checkOnly(refused(plan, w), DiagKind::world_duplicate_rule, second.operation.span);
  }
}

TEST_CASE("scripted world check: times must be non-negative durations") {
  Plan plan;
  {
    WorldBuilder w;
    ast::Value time = w.quantity(-1, "s");
    Span where = time.span;
    w.at(time, {{"obstacle", true}});
    checkOnly(refused(plan, w), DiagKind::world_negative_time, where);
  }
  {
    WorldBuilder w;
    ast::Value after = w.quantity(2, "m");
    Span where = after.span;
    w.rule("wait", {w.ok(after)});
    checkOnly(refused(plan, w), DiagKind::wrong_dimension, where);
  }
  {
    WorldBuilder w;
    ast::Value after = w.integer(2);
    Span where = after.span;
    w.rule("wait", {w.ok(after)});
    checkOnly(refused(plan, w), DiagKind::type_mismatch, where);
  }
}

TEST_CASE("scripted world check: every error of a world is reported, not just the first") {
  Plan plan;
  WorldBuilder w;
  w.rule("no_such_op", {w.ok()});
  w.at(w.quantity(1, "s"), {{"no_such_flag", true}});
  w.init({{"path_found", true}});
  Diagnostics diags = refused(plan, w);
  REQUIRE(diags.all().size() == 3);
  CHECK(diags.all()[0].kind == DiagKind::world_unknown_operation);
  CHECK(diags.all()[1].kind == DiagKind::world_unknown_sensor);
  CHECK(diags.all()[2].kind == DiagKind::world_sets_plan_flag);
}
