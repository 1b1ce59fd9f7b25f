// The host-driven Mission of marie/mission.hpp: the executor's MissionRun
// over a world whose operations are the host's handlers and whose sensors
// and finishings are what the host reported since the last tick.
#include <marie/mission.hpp>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <stdexcept>
#include <utility>

#include "runtime/executor.hpp"
#include "runtime/planner.hpp"
#include "runtime/world.hpp"

namespace marie {
namespace {

ArgumentValue::Type publicType(ir::TypeKind kind) {
  switch (kind) {
    case ir::TypeKind::Bool:
      return ArgumentValue::Type::Bool;
    case ir::TypeKind::Int:
      return ArgumentValue::Type::Int;
    case ir::TypeKind::Number:
      return ArgumentValue::Type::Number;
    case ir::TypeKind::String:
      return ArgumentValue::Type::String;
    case ir::TypeKind::Length:
      return ArgumentValue::Type::Length;
    case ir::TypeKind::Duration:
      return ArgumentValue::Type::Duration;
    case ir::TypeKind::Angle:
      return ArgumentValue::Type::Angle;
    case ir::TypeKind::Speed:
      return ArgumentValue::Type::Speed;
    case ir::TypeKind::Enum:
      return ArgumentValue::Type::Enum;
  }
  return ArgumentValue::Type::Int;
}

ArgumentValue argumentOf(const ir::Program& program, const ir::Parameter& parameter,
                         const ir::Value& value) {
  ArgumentValue out;
  out.name = program.str(parameter.name);
  out.type = publicType(parameter.type.kind);
  out.boolean = value.boolean;
  out.integer = value.integer;
  out.number = value.number;
  if (parameter.type.kind == ir::TypeKind::String) out.text = program.str(value.text);
  if (parameter.type.kind == ir::TypeKind::Enum)
    out.text = program.str(program.enums[parameter.type.enumId].values[value.enumValue]);
  return out;
}

// What the host reported from any thread, applied at the next tick.
class HostReports {
 public:
  void sensor(ir::FlagId flag, bool value, Millis at) {
    std::lock_guard lock(mutex_);
    sensors_.push_back({flag, value, at});
  }
  void finished(OperationHandle handle, bool ok) {
    std::lock_guard lock(mutex_);
    finished_.push_back({handle, ok});
  }
  void takeSensors(std::vector<runtime::SensorChange>& out) {
    std::lock_guard lock(mutex_);
    out.insert(out.end(), sensors_.begin(), sensors_.end());
    sensors_.clear();
  }
  void takeFinished(std::vector<runtime::FinishedOperation>& out) {
    std::lock_guard lock(mutex_);
    out.insert(out.end(), finished_.begin(), finished_.end());
    finished_.clear();
  }

 private:
  std::mutex mutex_;
  std::vector<runtime::SensorChange> sensors_;
  std::vector<runtime::FinishedOperation> finished_;
};

// The world of a host-driven mission: starts and aborts go to the handlers;
// sensors and finishings come from the reports.
class HostWorld final : public runtime::World {
 public:
  HostWorld(const ir::Program& program, const std::vector<OperationHandlers>& handlers,
            HostReports& reports)
      : program_(program), handlers_(handlers), reports_(reports) {}

  void bind(const ir::Program&, runtime::Random&) override {}
  void initialSensors(std::vector<runtime::SensorChange>& out) override {
    reports_.takeSensors(out);
  }
  void advance(Millis) override {}

  runtime::StartOutcome start(const runtime::OperationStart& start) override {
    const ir::Operation& op = program_.operations[start.call->operation];
    OperationCall call;
    call.handle = start.handle;
    call.operation = program_.str(op.name);
    call.node = program_.path(start.node);
    call.now = start.now;
    for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
      call.arguments.push_back(argumentOf(program_, program_.parameters[op.firstParameter + i],
                                          program_.arguments[start.call->firstArgument + i]));
    }
    if (liveOperation_.size() < start.handle) liveOperation_.resize(start.handle, ir::kNone);
    liveOperation_[start.handle - 1] = start.call->operation;
    handlers_[start.call->operation].start(call);
    return runtime::StartOutcome::Running;  // the host reports the end
  }

  void abort(OperationHandle handle, Millis now) override {
    if (!live(handle)) return;
    const OperationHandlers& handlers = handlers_[liveOperation_[handle - 1]];
    liveOperation_[handle - 1] = ir::kNone;
    if (handlers.abort) handlers.abort(handle, now);
  }

  void sensorChanges(Millis, std::vector<runtime::SensorChange>& out) override {
    reports_.takeSensors(out);
  }

  void finished(Millis, std::vector<runtime::FinishedOperation>& out) override {
    const std::size_t first = out.size();
    reports_.takeFinished(out);
    // A finish reported for an aborted, finished or unknown operation is dropped.
    auto stale = std::remove_if(out.begin() + static_cast<std::ptrdiff_t>(first), out.end(),
                                [&](const runtime::FinishedOperation& f) {
                                  if (!live(f.handle)) return true;
                                  liveOperation_[f.handle - 1] = ir::kNone;
                                  return false;
                                });
    out.erase(stale, out.end());
  }

  void halt() override { liveOperation_.clear(); }

 private:
  bool live(OperationHandle handle) const {
    return handle != 0 && handle <= liveOperation_.size() &&
           liveOperation_[handle - 1] != ir::kNone;
  }

  const ir::Program& program_;
  const std::vector<OperationHandlers>& handlers_;
  HostReports& reports_;
  // By handle - 1: the operation of a start that neither finished nor was aborted.
  std::vector<ir::OperationId> liveOperation_;
};

// Sends the executor's events to the host's callbacks.
class CallbackSink final : public TraceSink {
 public:
  void add(std::function<void(const TraceEvent&)> callback) {
    callbacks_.push_back(std::move(callback));
  }
  bool empty() const { return callbacks_.empty(); }
  void event(const TraceEvent& event) override {
    for (const auto& callback : callbacks_) callback(event);
  }

 private:
  std::vector<std::function<void(const TraceEvent&)>> callbacks_;
};

// The host's planner seen through the problem of marie/planner.hpp.
class HostProblem final : public PlanningProblem {
 public:
  HostProblem(const runtime::MacroLibrary& library, const runtime::PlanRequest& request,
              runtime::Random& random)
      : program_(library.program()), request_(request), random_(random) {
    for (const runtime::Goal& goal : request.goals) {
      goals_.push_back({std::string(program_.str(program_.flags[goal.flag].name)), goal.value});
    }
    std::vector<bool> usable(program_.macros.size(), false);
    for (ir::MacroId m = 0; m < program_.macros.size(); ++m) {
      if (!library.usable(m, request)) continue;
      usable[m] = true;
      usableIds_.push_back(m);
      usable_.push_back(std::string(macroName(m)));
    }
    for (ir::MacroId m : library.achieversOf(request.goals)) {
      if (usable[m]) achieving_.push_back(std::string(macroName(m)));
    }
  }

  // The usable macro named `name`, or nothing.
  std::optional<ir::MacroId> usableMacro(std::string_view name) const {
    for (std::size_t i = 0; i < usable_.size(); ++i) {
      if (usable_[i] == name) return usableIds_[i];
    }
    return std::nullopt;
  }

  const std::vector<GoalLiteral>& goals() const override { return goals_; }
  bool flag(std::string_view name) const override {
    for (ir::FlagId f = 0; f < program_.flags.size(); ++f) {
      if (program_.str(program_.flags[f].name) == name)
        return ((request_.status[f / 64] >> (f % 64)) & 1u) != 0;
    }
    return false;
  }
  const std::vector<std::string>& usableMacros() const override { return usable_; }
  const std::vector<std::string>& achievingMacros() const override { return achieving_; }
  std::size_t randomIndex(std::size_t n) override {
    return static_cast<std::size_t>(runtime::drawIndex(random_, n));
  }
  void explain(const std::vector<std::string>& candidates, std::string_view forLiteral) override {
    explanation_ = {};
    for (const std::string& name : candidates) {
      std::optional<ir::MacroId> macro = macroNamed(name);
      if (!macro)
        throw std::logic_error("a planner explained its choice with `" + name +
                               "`, which is not a macro of the program");
      explanation_.candidates.push_back(*macro);
    }
    if (forLiteral.empty()) return;
    bool negated = forLiteral.starts_with('!');
    std::string_view flagName = forLiteral.substr(negated ? 1 : 0);
    for (ir::FlagId f = 0; f < program_.flags.size(); ++f) {
      if (program_.str(program_.flags[f].name) == flagName) {
        explanation_.forLiteral = runtime::Goal{f, !negated};
        return;
      }
    }
    throw std::logic_error("a planner explained its choice with `" + std::string(forLiteral) +
                           "`, which is not a flag literal of the program");
  }
  // What the host said of its choice, if anything.
  runtime::PlanExplanation& explanation() { return explanation_; }

 private:
  std::string_view macroName(ir::MacroId m) const { return program_.str(program_.macros[m].name); }
  std::optional<ir::MacroId> macroNamed(std::string_view name) const {
    for (ir::MacroId m = 0; m < program_.macros.size(); ++m) {
      if (macroName(m) == name) return m;
    }
    return std::nullopt;
  }

  const ir::Program& program_;
  const runtime::PlanRequest& request_;
  runtime::Random& random_;
  std::vector<GoalLiteral> goals_;
  std::vector<std::string> usable_;
  std::vector<ir::MacroId> usableIds_;  // parallel to usable_
  std::vector<std::string> achieving_;
  runtime::PlanExplanation explanation_;
};

class HostPlanner final : public runtime::Planner {
 public:
  HostPlanner(const ir::Program& program, std::shared_ptr<marie::Planner> host)
      : library_(program), host_(std::move(host)) {}

  std::string name() const override { return host_->name(); }

  std::optional<runtime::PlanChoice> choose(const runtime::PlanRequest& request,
                                            runtime::Random& random) override {
    HostProblem problem(library_, request, random);
    std::optional<std::string> chosen = host_->choose(problem);
    if (!chosen) return std::nullopt;
    std::optional<ir::MacroId> macro = problem.usableMacro(*chosen);
    if (!macro) {
      throw std::logic_error("planner `" + host_->name() + "` chose `" + *chosen +
                             "`, which is not among the macros usable now");
    }
    return runtime::PlanChoice{
        *macro, runtime::PlanStep::Host, {}, {}, std::move(problem.explanation())};
  }

 private:
  runtime::MacroLibrary library_;
  std::shared_ptr<marie::Planner> host_;
};

}  // namespace

const ArgumentValue* OperationCall::argument(std::string_view name) const {
  for (const ArgumentValue& a : arguments) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

struct Mission::State {
  State(Program programIn, MissionOptions optionsIn)
      : program(std::move(programIn)),
        ir(program.ir()),
        options(std::move(optionsIn)),
        handlers(ir.operations.size()),
        world(ir, handlers, reports) {}

  Program program;
  const ir::Program& ir;
  MissionOptions options;
  std::vector<OperationHandlers> handlers;  // by operation id
  OperationHandlers everyOperation;
  HostReports reports;
  HostWorld world;
  std::unique_ptr<runtime::Planner> planner;
  CallbackSink callbacks;
  TraceFanout sinks;
  std::unique_ptr<runtime::MissionRun> run;
  std::optional<MissionOutcome> outcome;
  std::int64_t origin = 0;      // host time of start()
  std::atomic<Millis> now = 0;  // mission time; read by setSensor on any thread
  bool inCall = false;          // inside start(), tick() or stop(): handlers run now

  // Marks the span of a call that runs handlers and trace callbacks, which
  // must not call tick() or stop() themselves.
  class InCall {
   public:
    explicit InCall(bool& flag) : flag_(flag) { flag_ = true; }
    ~InCall() { flag_ = false; }
    InCall(const InCall&) = delete;
    InCall& operator=(const InCall&) = delete;

   private:
    bool& flag_;
  };

  // Ends the run and records the outcome.
  void end(const char* reason) {
    runtime::RunResult result = run->end(reason);
    outcome = MissionOutcome{result.success, result.reason, result.replans, result.endTimeMs};
  }
};

Mission::Mission(Program program, MissionOptions options)
    : state_(std::make_unique<State>(std::move(program), std::move(options))) {
  if (!state_->program.hasMission())
    throw std::invalid_argument("the program has no mission (a macro library cannot be run)");
  if (state_->options.plannerLatency < 0)
    throw std::invalid_argument("the planner latency must be 0 or more");
  if (state_->options.predictBudget < 1)
    throw std::invalid_argument("the predict budget must be 1 or more");
  if (state_->options.customPlanner) {
    state_->planner = std::make_unique<HostPlanner>(state_->ir, state_->options.customPlanner);
  } else {
    state_->planner = runtime::makePlanner(state_->options.planner, state_->ir);
  }
}

Mission::~Mission() = default;
Mission::Mission(Mission&&) noexcept = default;
Mission& Mission::operator=(Mission&&) noexcept = default;

const Program& Mission::program() const {
  return state_->program;
}

void Mission::bindOperation(std::string_view operation, OperationHandlers handlers) {
  std::optional<OperationIndex> op = state_->program.findOperation(operation);
  if (!op)
    throw std::invalid_argument("the program declares no operation `" + std::string(operation) +
                                "`");
  if (!handlers.start)
    throw std::invalid_argument("the handlers of `" + std::string(operation) + "` have no start");
  state_->handlers[*op] = std::move(handlers);
}

void Mission::bindEveryOperation(OperationHandlers handlers) {
  if (!handlers.start) throw std::invalid_argument("the handlers have no start");
  state_->everyOperation = std::move(handlers);
}

void Mission::onTrace(std::function<void(const TraceEvent& event)> callback) {
  if (state_->callbacks.empty()) state_->sinks.add(&state_->callbacks);
  state_->callbacks.add(std::move(callback));
}

void Mission::addTraceSink(TraceSink& sink) {
  state_->sinks.add(&sink);
}

void Mission::start(std::int64_t now) {
  State& s = *state_;
  if (s.run) throw std::logic_error("the mission was started already");
  // Every operation a tree can call needs a handler before anything runs.
  std::string missing;
  for (const ir::Call& call : s.ir.calls) {
    OperationHandlers& handlers = s.handlers[call.operation];
    if (handlers.start) continue;
    if (s.everyOperation.start) {
      handlers = s.everyOperation;
      continue;
    }
    const std::string name(s.ir.str(s.ir.operations[call.operation].name));
    if (missing.find("`" + name + "`") == std::string::npos)
      missing += (missing.empty() ? "`" : ", `") + name + "`";
  }
  if (!missing.empty()) throw std::logic_error("no handler for the operations " + missing);

  runtime::RunOptions options;
  options.seed = s.options.seed;
  options.maxReplans = s.options.maxReplans;
  options.plannerLatencyMs = s.options.plannerLatency;
  options.predictBudget = s.options.predictBudget;
  s.run = std::make_unique<runtime::MissionRun>(s.ir, s.world, *s.planner, options,
                                                s.sinks.empty() ? nullptr : &s.sinks);
  s.origin = now;
  s.now = 0;
  State::InCall guard(s.inCall);
  s.run->begin();
  if (!s.run->running()) s.end(nullptr);
}

void Mission::tick(std::int64_t now) {
  State& s = *state_;
  if (!s.run) throw std::logic_error("tick() before start()");
  if (s.inCall) throw std::logic_error("tick() from inside a handler or trace callback");
  if (s.outcome) return;
  const Millis missionNow = now - s.origin;
  if (missionNow < s.now.load())
    throw std::logic_error("tick() with a time earlier than the last one");
  s.now = missionNow;
  State::InCall guard(s.inCall);
  s.run->tick(missionNow);
  if (!s.run->running()) s.end(nullptr);
}

void Mission::stop(std::string_view reason) {
  State& s = *state_;
  if (s.inCall) throw std::logic_error("stop() from inside a handler or trace callback");
  if (!s.run || s.outcome) return;
  const std::string why(reason.empty() ? "interrupted" : reason);
  State::InCall guard(s.inCall);
  s.end(why.c_str());
}

bool Mission::started() const {
  return state_->run != nullptr;
}

bool Mission::running() const {
  return state_->run != nullptr && !state_->outcome;
}

const std::optional<MissionOutcome>& Mission::outcome() const {
  return state_->outcome;
}

Millis Mission::missionTime() const {
  return state_->now;
}

bool Mission::flag(std::string_view name) const {
  const State& s = *state_;
  std::optional<FlagIndex> f = s.program.findFlag(name);
  if (!f) throw std::invalid_argument("the program declares no flag `" + std::string(name) + "`");
  if (!s.run) return s.program.initialValue(*f);
  return ((s.run->status()[*f / 64] >> (*f % 64)) & 1u) != 0;
}

void Mission::setSensor(std::string_view flag, bool value) {
  std::optional<FlagIndex> f = state_->program.findFlag(flag);
  if (!f || !state_->program.isSensor(*f))
    throw std::invalid_argument("`" + std::string(flag) + "` is not a sensor flag of the program");
  state_->reports.sensor(*f, value, state_->now);
}

void Mission::finishOperation(OperationHandle handle, bool succeeded) {
  state_->reports.finished(handle, succeeded);
}

}  // namespace marie
