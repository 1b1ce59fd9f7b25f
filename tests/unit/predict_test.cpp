// Planner latency and working ahead (docs/runtime.md, "Planner latency" and
// "Working ahead"): waiting, re-choosing, preparations and their ranking, and
// the failure model's file.
#include <doctest/doctest.h>

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/predict.hpp"
#include "tests/unit/runtime_support.hpp"

using marie::testing::InlineOptions;
using marie::testing::runInline;

namespace {

InlineOptions latency(const char* world, const char* planner, marie::Millis ms) {
  InlineOptions options;
  options.world = world;
  options.planner = planner;
  options.run.plannerLatencyMs = ms;
  return options;
}

// Three macros achieve the goal; the drive fails after 3 s.
constexpr const char* kThreeWays = R"(
  flags { done }
  operation drive(); operation fix();
  macro fix_a { final: done; simple fix() { turn_on: done; } }
  macro fix_b { final: done; simple fix() { turn_on: done; } }
  macro fix_c { final: done; simple fix() { turn_on: done; } }
  mission m { final: done; and go { final: done; simple drive(); } }
)";
constexpr const char* kLateFailure = "world w { drive -> fail after 3 s; }";

std::string chosen(const marie::testing::InlineRun& run) {
  for (const marie::TraceEvent& e : run.trace) {
    if (e.kind == marie::EventKind::Replan) return e.macro;
  }
  return {};
}

}  // namespace

TEST_CASE("a node waits for a slow answer and takes it when it arrives") {
  auto run = runInline(kThreeWays, latency(kLateFailure, "first", 500));
  REQUIRE(run.compiled);
  CHECK(run.events == std::vector<std::string>{
                          "start m", "start m/go", "start m/go/drive",
                          "failure m/go/drive operation", "planner_wait m/go request",
                          "replan m/go fix_a goal", "start m/go/fix_a", "start m/go/fix_a/fix",
                          "success m/go/fix_a/fix", "success m/go/fix_a", "success m/go",
                          "success m", "mission success"});
  CHECK(run.result.plannerWaitMs == 500);
  CHECK(run.result.endTimeMs == 3500);
  CHECK(
      run.json.find(
          R"("event":"planner_wait","node":"m/go","reason":"request","goals":["done"],"wait":0.5)") !=
      std::string::npos);
}

TEST_CASE("an answer that is no longer allowed when it arrives is chosen again and counted") {
  auto run = runInline(
      R"(
    flags { done }
    sensors { blocked }
    operation drive(); operation fix();
    macro fix_free { initial: !blocked; final: done; simple fix() { turn_on: done; } }
    macro fix_blocked { initial: blocked; final: done; simple fix() { turn_on: done; } }
    mission m { final: done; and go { final: done; simple drive(); } }
  )",
      latency("world w { drive -> fail after 1 s; at 1.5 s: blocked = true; }", "first", 1000));
  REQUIRE(run.compiled);
  CHECK(run.result.rechosen == 1);
  CHECK(run.result.plannerWaitMs == 2000);
  CHECK(chosen(run) == "fix_blocked");
  CHECK(run.json.find(R"("reason":"stale","goals":["done"],"macro":"fix_free")") !=
        std::string::npos);
}

TEST_CASE("a prepared choice is used with no wait and counted") {
  auto run = runInline(kThreeWays, latency(kLateFailure, "marie2001+predict", 2000));
  REQUIRE(run.compiled);
  CHECK(run.result.plannerWaitMs == 0);
  CHECK(run.result.endTimeMs == 3000);
  CHECK(run.result.prediction.used == 1);
  CHECK(run.result.prediction.made == run.result.prediction.used + run.result.prediction.discarded);
  CHECK(run.json.find(R"("strategy":"marie2001+predict","prepared":true)") != std::string::npos);
}

TEST_CASE("a preparation still on its way is waited for, for the rest of its time only") {
  auto run =
      runInline(kThreeWays, latency("world w { drive -> fail after 1 s; }", "first+predict", 2500));
  REQUIRE(run.compiled);
  CHECK(run.result.plannerWaitMs == 1500);
  CHECK(run.result.prediction.used == 1);
  CHECK(run.json.find(R"("reason":"prepared")") != std::string::npos);
}

TEST_CASE("a prepared choice keeps the distribution of the choice made on demand") {
  // Each of three macros about a third of the time, prepared or not, and the
  // same run from the same seed.
  std::map<std::string, int> prepared, onDemand;
  for (std::uint64_t seed = 0; seed < 300; ++seed) {
    InlineOptions ahead = latency(kLateFailure, "marie2001+predict", 2000);
    ahead.run.seed = seed;
    auto run = runInline(kThreeWays, ahead);
    REQUIRE(run.result.prediction.used == 1);
    ++prepared[chosen(run)];
    InlineOptions plain = latency(kLateFailure, "marie2001", 2000);
    plain.run.seed = seed;
    ++onDemand[chosen(runInline(kThreeWays, plain))];
    if (seed < 3) CHECK(runInline(kThreeWays, ahead).json == run.json);
  }
  for (const char* macro : {"fix_a", "fix_b", "fix_c"}) {
    CHECK(prepared[macro] > 70);
    CHECK(prepared[macro] < 130);
    CHECK(onDemand[macro] > 70);
    CHECK(onDemand[macro] < 130);
  }
}

TEST_CASE("with a budget of one, a learned model prepares the failure that comes") {
  // The drive fails when `blocked` rises: by the plan's structure alone the
  // first hypothesis is a failure with the flags of now, which never comes.
  const char* plan = R"(
    flags { done }
    sensors { blocked }
    operation drive(); operation fix();
    macro fix_it { final: done; simple fix() { turn_on: done; } }
    mission m { final: done; and go { final: done; simple drive() { during: !blocked; } } }
  )";
  const char* world = "world w { drive -> ok after 10 s; at 4 s: blocked = true; }";
  InlineOptions unranked = latency(world, "first+predict", 2000);
  unranked.run.predictBudget = 1;
  auto plain = runInline(plan, unranked);
  REQUIRE(plain.compiled);
  CHECK(plain.result.prediction.used == 0);
  CHECK(plain.result.plannerWaitMs == 2000);

  marie::runtime::FailureModel model;
  model.trials = 10;
  model.nodes["m/go/drive"].failed = 9;
  model.nodes["m/go/drive"].reasons["during"] = 9;
  model.nodes["m/go/drive"].flagsTrue["blocked"] = 9;
  InlineOptions ranked = unranked;
  ranked.run.predictModel = &model;
  auto learned = runInline(plan, ranked);
  CHECK(learned.result.prediction.used == 1);
  CHECK(learned.result.plannerWaitMs == 0);
}

TEST_CASE("at zero latency without +predict nothing waits and no preparation is made") {
  auto run = runInline(kThreeWays, latency(kLateFailure, "marie2001", 0));
  CHECK(run.result.plannerWaitMs == 0);
  CHECK(run.result.prediction.made == 0);
  CHECK(run.json.find("planner_wait") == std::string::npos);
  CHECK(run.json.find("prepared") == std::string::npos);
}

TEST_CASE("the failure model reads back what it wrote and names what is malformed") {
  marie::runtime::FailureModel model;
  model.trials = 3;
  model.nodes["m/go/drive"].failed = 2;
  model.nodes["m/go/drive"].reasons["during"] = 2;
  model.nodes["m/go/drive"].flagsTrue["blocked"] = 1;
  marie::runtime::FailureModel back =
      marie::runtime::parseFailureModel(marie::runtime::failureModelJson(model));
  CHECK(back.trials == 3);
  CHECK(back.nodes.at("m/go/drive").failed == 2);
  CHECK(back.nodes.at("m/go/drive").reasons.at("during") == 2);
  CHECK(back.nodes.at("m/go/drive").flagsTrue.at("blocked") == 1);

  auto error = [](const std::string& text) {
    try {
      marie::runtime::parseFailureModel(text);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  CHECK(error("{") == "not a JSON document");
  CHECK(error("{}").find("marie_failure_model") != std::string::npos);
  CHECK(error(R"({"marie_failure_model":1,"trials":1,"nodes":{"a":{"failed":-1}}})") ==
        "nodes.`a`.failed must be a whole number, 0 or more");
  CHECK(
      error(R"({"marie_failure_model":1,"trials":1,"nodes":{"a":{"failed":1,"flags":{"x":2}}}})") ==
      "nodes.`a`.flags.x is more than the node's `failed`");
  CHECK(error(R"({"marie_failure_model":1,"trials":1})") ==
        "`nodes` must be an object of node paths");
}
