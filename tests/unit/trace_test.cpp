// The JSON-lines trace writer: the same bytes as the JSON library printed for
// every kind of event, text that needs escaping, and lines held until the end
// of a tick.
#include <algorithm>
#include <cstdio>
#include <random>
#include <string>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "runtime/trace.hpp"
#include "tests/unit/runtime_support.hpp"

namespace {

using marie::EventKind;
using marie::TraceEvent;

// The trace's format as nlohmann::ordered_json writes it: the reference the
// writer's own serialiser must match byte for byte.
std::string libraryJson(const TraceEvent& e) {
  nlohmann::ordered_json j;
  j["t"] = static_cast<double>(e.t) / 1000.0;
  j["event"] = marie::eventName(e.kind);
  switch (e.kind) {
    case EventKind::Start:
    case EventKind::Success:
    case EventKind::Skip:
      j["node"] = e.node;
      break;
    case EventKind::Failure:
      j["node"] = e.node;
      j["reason"] = e.reason;
      break;
    case EventKind::Replan:
      j["node"] = e.node;
      j["goals"] = e.goals;
      j["macro"] = e.macro;
      j["step"] = e.step;
      j["strategy"] = e.strategy;
      if (!e.note.empty()) j["note"] = e.note;
      if (e.prepared) j["prepared"] = true;
      if (!e.candidates.empty()) j["candidates"] = e.candidates;
      if (e.moreCandidates > 0) j["more"] = e.moreCandidates;
      if (!e.forLiteral.empty()) j["for"] = e.forLiteral;
      if (!e.from.empty()) j["from"] = e.from;
      if (!e.remoteStep.empty()) j["remote_step"] = e.remoteStep;
      break;
    case EventKind::PlannerWait:
      j["node"] = e.node;
      j["reason"] = e.reason;
      j["goals"] = e.goals;
      if (!e.macro.empty()) j["macro"] = e.macro;
      j["wait"] = static_cast<double>(e.waitMs) / 1000.0;
      break;
    case EventKind::ReplanFailed:
      j["node"] = e.node;
      j["goals"] = e.goals;
      j["why"] = e.why;
      if (!e.note.empty()) j["note"] = e.note;
      if (!e.budget.empty()) {
        j["budget"] = e.budget;
        j["limit"] = e.limit;
      }
      if (!e.unachievable.empty()) j["unachievable"] = e.unachievable;
      if (!e.blocked.empty()) {
        nlohmann::ordered_json blocked = nlohmann::ordered_json::array();
        for (const marie::BlockedMacroText& b : e.blocked)
          blocked.push_back({{"macro", b.macro}, {"unmet", b.unmet}});
        j["blocked"] = std::move(blocked);
      }
      if (!e.excluded.empty()) j["excluded"] = e.excluded;
      if (!e.context.empty()) j["context"] = e.context;
      break;
    case EventKind::Flag:
      j["flag"] = e.flag;
      j["value"] = e.value;
      j["by"] = e.by;
      break;
    case EventKind::Mission: {
      j["outcome"] = e.success ? "success" : "failure";
      nlohmann::ordered_json flags = nlohmann::ordered_json::object();
      for (const auto& [name, value] : e.flags) flags[name] = value;
      j["flags"] = std::move(flags);
      j["replans"] = e.replans;
      if (!e.reason.empty()) j["reason"] = e.reason;
      break;
    }
  }
  return j.dump();
}

std::string randomText(std::mt19937& random) {
  // Mostly names, sometimes quotes, backslashes, control characters and UTF-8.
  static const std::string pieces[] = {"drive", "_",  "/",    "#2",   "\"",       "\\",
                                       "\n",    "\t", "\x01", "\x1f", "\xc3\xa9", "\xe2\x86\x92",
                                       "\x7f",  " ",  "m/go"};
  std::string text;
  int length = static_cast<int>(random() % 6);
  for (int i = 0; i < length; ++i) text += pieces[random() % std::size(pieces)];
  return text;
}

}  // namespace

TEST_CASE("trace writer: every event kind is written as the JSON library writes it") {
  std::mt19937 random(7);
  for (int i = 0; i < 20000; ++i) {
    TraceEvent e;
    e.kind = static_cast<EventKind>(i % 9);
    e.t = i < 12000 ? i * 7 : static_cast<marie::Millis>(random() % 4000000000u) * 1000 + i % 1000;
    e.node = randomText(random);
    e.reason = i % 3 == 0 ? "" : randomText(random);
    for (int g = 0; g < i % 4; ++g) e.goals.push_back(randomText(random));
    e.macro = randomText(random);
    e.step = randomText(random);
    e.strategy = randomText(random);
    e.note = i % 2 == 0 ? "" : randomText(random);
    e.why = randomText(random);
    e.flag = randomText(random);
    e.value = i % 5 == 0;
    e.by = randomText(random);
    e.success = i % 7 == 0;
    for (int f = 0; f < i % 5; ++f)
      e.flags.emplace_back(std::string("f").append(std::to_string(f)), f % 2 == 0);
    e.replans = i % 11;
    e.waitMs = i % 3 == 0 ? 0 : static_cast<marie::Millis>(random() % 100000);
    e.prepared = i % 4 == 1;
    if (i % 6 == 0) e.macro.clear();
    // The planner's explanation, each field present or not.
    auto someTexts = [&](int most) {
      std::vector<std::string> texts;
      for (int k = static_cast<int>(random() % static_cast<unsigned>(most + 1)); k > 0; --k)
        texts.push_back(randomText(random));
      return texts;
    };
    e.candidates = someTexts(3);
    e.moreCandidates = i % 3 == 0 ? static_cast<int>(random() % 100000) : 0;
    e.forLiteral = i % 4 == 0 ? "" : randomText(random);
    e.from = i % 3 == 1 ? "" : randomText(random);
    e.remoteStep = i % 5 < 3 ? "" : randomText(random);
    e.unachievable = someTexts(2);
    for (int b = static_cast<int>(random() % 3); b > 0; --b)
      e.blocked.push_back({randomText(random), someTexts(3)});
    e.excluded = someTexts(2);
    e.context = someTexts(2);
    e.budget = i % 2 == 0 ? "" : randomText(random);
    e.limit = static_cast<int>(random() % 1000);
    INFO("event " << i);
    REQUIRE(marie::JsonTraceWriter::toJson(e) == libraryJson(e));
  }
}

TEST_CASE("trace writer: bytes that are not UTF-8 become U+FFFD, and the line stays valid") {
  TraceEvent e;
  e.kind = EventKind::Failure;
  e.node = "m/\xff/x\xc3";
  e.reason = "a\xe2\x82";
  std::string line = marie::JsonTraceWriter::toJson(e);
  CHECK(line ==
        "{\"t\":0.0,\"event\":\"failure\",\"node\":\"m/\xef\xbf\xbd/x\xef\xbf\xbd\","
        "\"reason\":\"a\xef\xbf\xbd\xef\xbf\xbd\"}");
  CHECK(nlohmann::json::accept(line));
}

TEST_CASE("trace writer: a tick's lines are held until flush, then written whole") {
  std::FILE* file = std::tmpfile();
  REQUIRE(file != nullptr);
  auto written = [&] {
    std::fflush(file);
    return std::ftell(file);
  };
  TraceEvent e;
  e.node = "m";
  const auto line = static_cast<long>(marie::JsonTraceWriter::toJson(e).size() + 1);
  {
    marie::JsonTraceWriter writer(file);
    writer.event(e);
    writer.event(e);
    CHECK(written() == 0);
    writer.flush();
    CHECK(written() == 2 * line);
    writer.event(e);
    CHECK(written() == 2 * line);
  }  // the writer's end writes what it held
  CHECK(written() == 3 * line);
  std::fclose(file);
}

TEST_CASE("the executor flushes the trace at the end of every tick that had events") {
  auto run = marie::testing::runInline(
      R"(
    flags { a, b }
    operation op1(); operation op2();
    mission m { simple op1() { turn_on: a; } simple op2() { turn_on: b; } }
  )",
      {"world w { op1 -> ok after 300 ms; op2 -> ok after 1 s; }", "first", {}});
  REQUIRE(run.compiled);
  REQUIRE(run.trace.size() > 4);
  for (std::size_t i = 0; i + 1 < run.trace.size(); ++i) {
    if (run.trace[i].t == run.trace[i + 1].t) continue;
    INFO("after event " << i << " at " << run.trace[i].t);
    CHECK(std::find(run.flushedAt.begin(), run.flushedAt.end(), i + 1) != run.flushedAt.end());
  }
  REQUIRE_FALSE(run.flushedAt.empty());
  CHECK(run.flushedAt.back() == run.trace.size());
}
