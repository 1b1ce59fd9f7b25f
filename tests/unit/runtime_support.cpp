#include "tests/unit/runtime_support.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <sstream>

#include <doctest/doctest.h>
#include <fmt/format.h>

#include "grammar/parse.hpp"
#include "worlds/scripted_world.hpp"
#include "worlds/worlds.hpp"

namespace marie::testing {

std::shared_ptr<compiler::Compilation> compileInline(const std::string& plan) {
  compiler::CompileOptions options;
  options.overlays["/inline/test.plan"] = plan;
  auto compilation =
      std::make_shared<compiler::Compilation>(compiler::compileFile("/inline/test.plan", options));
  if (!compilation->program) {
    FAIL_CHECK("the plan does not compile:\n"
               << renderText(compilation->sources, compilation->diagnostics));
    return nullptr;
  }
  return compilation;
}

std::string describe(const marie::TraceEvent& e, bool withTime) {
  using marie::EventKind;
  std::string text;
  switch (e.kind) {
    case EventKind::Failure:
      text = fmt::format("failure {} {}", e.node, e.reason);
      break;
    case EventKind::Replan:
      text = fmt::format("replan {} {} {}", e.node, e.macro, e.step);
      break;
    case EventKind::ReplanFailed:
      text = fmt::format("replan_failed {} {}", e.node, e.why);
      break;
    case EventKind::Mission:
      text = e.success ? "mission success" : "mission failure";
      break;
    case EventKind::Flag:
      text = fmt::format("flag {} {} {}", e.flag, e.value, e.by);
      break;
    case EventKind::PlannerWait:
      text = fmt::format("planner_wait {} {}", e.node, e.reason);
      break;
    default:
      text = fmt::format("{} {}", marie::eventName(e.kind), e.node);
      break;
  }
  if (withTime) text += fmt::format(" @{}", static_cast<double>(e.t) / 1000.0);
  return text;
}

namespace {

class JsonCollector : public marie::TraceSink {
 public:
  void event(const marie::TraceEvent& e) override {
    events.push_back(e);
    json += marie::JsonTraceWriter::toJson(e);
    json += '\n';
  }
  void flush() override { flushedAt.push_back(events.size()); }
  std::vector<marie::TraceEvent> events;
  std::string json;
  std::vector<std::size_t> flushedAt;
};

// Passes every call on to `inner`, but reports what it answered from start()
// through its next finished(), before anything else: the same run, without a
// round of sensorChanges and finished ever skipped (runtime/world.hpp).
class ReportingLater final : public runtime::World {
 public:
  explicit ReportingLater(std::unique_ptr<runtime::World> inner)
      : owned_(std::move(inner)), inner_(*owned_) {}
  void bind(const ir::Program& program, runtime::Random& random) override {
    answered_.clear();
    inner_.bind(program, random);
  }
  void initialSensors(std::vector<runtime::SensorChange>& out) override {
    inner_.initialSensors(out);
  }
  void advance(Millis now) override { inner_.advance(now); }
  runtime::StartOutcome start(const runtime::OperationStart& start) override {
    runtime::StartOutcome outcome = inner_.start(start);
    if (outcome != runtime::StartOutcome::Running)
      answered_.push_back({start.handle, outcome == runtime::StartOutcome::Succeeded});
    return runtime::StartOutcome::Running;
  }
  void abort(runtime::OperationHandle handle, Millis now) override {
    std::erase_if(answered_,
                  [&](const runtime::FinishedOperation& f) { return f.handle == handle; });
    inner_.abort(handle, now);
  }
  void sensorChanges(Millis now, std::vector<runtime::SensorChange>& out) override {
    inner_.sensorChanges(now, out);
  }
  void finished(Millis now, std::vector<runtime::FinishedOperation>& out) override {
    out.insert(out.end(), answered_.begin(), answered_.end());
    answered_.clear();
    inner_.finished(now, out);
  }
  void halt() override {
    answered_.clear();
    inner_.halt();
  }

 private:
  std::unique_ptr<runtime::World> owned_;
  runtime::World& inner_;
  std::vector<runtime::FinishedOperation> answered_;
};

}  // namespace

InlineRun runInline(const std::string& plan, const InlineOptions& options) {
  InlineRun out;
  compiler::CompileOptions compileOptions;
  compileOptions.overlays["/inline/test.plan"] = plan;
  compiler::Compilation compilation = compiler::compileFile("/inline/test.plan", compileOptions);
  if (!compilation.program) {
    out.diagnostics = renderText(compilation.sources, compilation.diagnostics);
    return out;
  }
  out.compiled = true;
  const ir::Program& program = *compilation.program;

  std::unique_ptr<runtime::World> world;
  Diagnostics worldDiags;
  if (options.world.empty()) {
    world = worlds::makeDefaultWorld();
  } else {
    SourceManager sources;
    FileId id = sources.add("/inline/test.world", options.world);
    ast::File file = grammar::parse(sources, id, worldDiags);
    for (const ast::Declaration& d : file.declarations) {
      if (const auto* w = std::get_if<ast::World>(&d))
        world = worlds::makeScriptedWorld(*w, program, worldDiags);
    }
    if (!world) {
      out.compiled = false;
      out.diagnostics = renderText(sources, worldDiags);
      return out;
    }
  }
  if (!options.answersFromStart) world = std::make_unique<ReportingLater>(std::move(world));
  auto planner = runtime::makePlanner(options.planner, program);
  JsonCollector sink;
  out.result = runtime::runMission(program, *world, *planner, options.run, &sink);
  out.trace = sink.events;
  out.json = sink.json;
  out.flushedAt = sink.flushedAt;
  for (const marie::TraceEvent& e : sink.events) {
    if (e.kind != marie::EventKind::Flag) out.events.push_back(describe(e));
  }
  return out;
}

}  // namespace marie::testing
