// The scripted world's player: answers the executor's tick protocol from a
// checked ir::WorldScript (compiler::checkWorld makes it) and the run's
// generator. The checks themselves, and their diagnostics, are the compiler's.
#include "worlds/scripted_world.hpp"

#include <algorithm>
#include <tuple>

#include "compiler/compile.hpp"

namespace marie::worlds {
namespace {

double realOf(const ir::Value& value) {
  return value.kind == ir::TypeKind::Int ? static_cast<double>(value.integer) : value.number;
}

// Whether a call's argument equals what a rule requires; the world typed its
// value by the same parameter.
bool matches(const ir::ScriptValue& expected, const ir::Value& actual, const ir::Program& program) {
  switch (expected.kind) {
    case ir::TypeKind::Bool:
      return actual.boolean == expected.boolean;
    case ir::TypeKind::Int:
      return actual.integer == expected.integer;
    case ir::TypeKind::String:
      return actual.text != ir::kNone && actual.text < program.strings.size() &&
             program.str(actual.text) == expected.text;
    case ir::TypeKind::Enum:
      return actual.enumValue == expected.enumValue;
    default:
      return ir::sameReal(realOf(actual), expected.number);
  }
}

class ScriptedWorld final : public World {
 public:
  ScriptedWorld(ir::WorldScript script, const ir::Program& program)
      : script_(std::move(script)), program_(&program) {
    reset();
  }

  void bind(const ir::Program& program, Random& random) override {
    program_ = &program;
    random_ = &random;
    reset();
  }

  void initialSensors(std::vector<SensorChange>& out) override {
    for (const ir::ScriptAssignment& assignment : script_.initial) {
      out.push_back({assignment.flag, assignment.value, 0});
    }
  }

  // Everything the world does is keyed by time, so the clock itself needs no state.
  void advance(Millis) override {}

  StartOutcome start(const OperationStart& start) override {
    std::uint64_t sequence = ++startCount_;
    ir::ScriptOutcome outcome;  // an operation the world does not mention: ok at once
    if (start.call && start.call->operation < script_.operations.size()) {
      const ir::ScriptOperation& script = script_.operations[start.call->operation];
      std::uint32_t rule = chooseRule(script, *start.call);
      if (rule != ir::kNone) outcome = nextOutcome(rule);
      for (std::uint32_t index : script.relativeRules) {
        const ir::ScriptTimedRule& timed = script_.relative[index];
        for (const ir::ScriptAssignment& assignment : timed.assignments) {
          pending_.push_back({start.now + timed.timeMs, timed.order, sequence, assignment});
        }
      }
    }
    // Done at once, with nothing else due: said from here, never by finished().
    if (outcome.afterMs == 0 && nothingDue(start.now))
      return outcome.ok ? StartOutcome::Succeeded : StartOutcome::Failed;
    running_.push_back({start.handle, start.now + outcome.afterMs, sequence, outcome.ok});
    return StartOutcome::Running;
  }

  void abort(OperationHandle handle, Millis) override {
    std::erase_if(running_, [&](const Running& r) { return r.handle == handle; });
  }

  void sensorChanges(Millis now, std::vector<SensorChange>& out) override {
    std::vector<Pending> due;
    std::erase_if(pending_, [&](const Pending& p) {
      if (p.at > now) return false;
      due.push_back(p);
      return true;
    });
    std::stable_sort(due.begin(), due.end(), [](const Pending& a, const Pending& b) {
      return std::tie(a.at, a.order, a.sequence) < std::tie(b.at, b.order, b.sequence);
    });
    for (const Pending& p : due) out.push_back({p.assignment.flag, p.assignment.value, p.at});
  }

  void finished(Millis now, std::vector<FinishedOperation>& out) override {
    std::vector<Running> done;
    std::erase_if(running_, [&](const Running& r) {
      if (r.finishAt > now) return false;
      done.push_back(r);
      return true;
    });
    std::sort(done.begin(), done.end(), [](const Running& a, const Running& b) {
      return std::tie(a.finishAt, a.sequence) < std::tie(b.finishAt, b.sequence);
    });
    for (const Running& r : done) out.push_back({r.handle, r.ok});
  }

  void halt() override {
    running_.clear();
    pending_.clear();
  }

 private:
  // Whether sensorChanges(now) and finished(now) would report nothing.
  bool nothingDue(Millis now) const {
    return std::none_of(running_.begin(), running_.end(),
                        [&](const Running& r) { return r.finishAt <= now; }) &&
           std::none_of(pending_.begin(), pending_.end(),
                        [&](const Pending& p) { return p.at <= now; });
  }

  struct Running {
    OperationHandle handle;
    Millis finishAt;
    std::uint64_t sequence;  // start order breaks ties between equal finishing times
    bool ok;
  };

  struct Pending {
    Millis at;
    std::uint32_t order;
    std::uint64_t sequence;  // 0 for `at` rules; the start's for `on` rules
    ir::ScriptAssignment assignment;
  };

  void reset() {
    startCount_ = 0;
    running_.clear();
    pending_.clear();
    callCounts_.assign(script_.rules.size(), 0);
    for (const ir::ScriptTimedRule& timed : script_.absolute) {
      for (const ir::ScriptAssignment& assignment : timed.assignments) {
        pending_.push_back({timed.timeMs, timed.order, 0, assignment});
      }
    }
  }

  std::uint32_t chooseRule(const ir::ScriptOperation& script, const ir::Call& call) const {
    const ir::Value* arguments = program_->arguments.data() + call.firstArgument;
    for (std::uint32_t index : script.argumentRules) {
      const ir::ScriptRule& rule = script_.rules[index];
      bool all = std::all_of(rule.arguments.begin(), rule.arguments.end(),
                             [&](const ir::ScriptArgument& m) {
                               return matches(m.value, arguments[m.index], *program_);
                             });
      if (all) return index;
    }
    return script.bareRule;
  }

  ir::ScriptOutcome nextOutcome(std::uint32_t ruleIndex) {
    const ir::ScriptRule& rule = script_.rules[ruleIndex];
    if (rule.sequence.empty()) return {};
    std::uint32_t& calls = callCounts_[ruleIndex];
    const ir::ScriptChoice& choice =
        rule.sequence[std::min<std::size_t>(calls, rule.sequence.size() - 1)];
    ++calls;
    if (choice.alternatives.empty()) return {};
    if (choice.alternatives.size() == 1 || random_ == nullptr) return choice.alternatives.front();
    double draw = drawUnit(*random_);
    double cumulative = 0;
    for (const ir::ScriptOutcome& alternative : choice.alternatives) {
      cumulative += alternative.probability;
      if (draw < cumulative) return alternative;
    }
    // Rounding left the draw past the last boundary: the last alternative that can happen.
    for (auto it = choice.alternatives.rbegin(); it != choice.alternatives.rend(); ++it) {
      if (it->probability > 0) return *it;
    }
    return choice.alternatives.back();
  }

  ir::WorldScript script_;
  const ir::Program* program_;
  Random* random_ = nullptr;
  std::uint64_t startCount_ = 0;
  std::vector<std::uint32_t> callCounts_;  // per rule
  std::vector<Running> running_;
  std::vector<Pending> pending_;
};

}  // namespace

std::unique_ptr<World> makeScriptedWorld(ir::WorldScript script, const ir::Program& program) {
  return std::make_unique<ScriptedWorld>(std::move(script), program);
}

std::unique_ptr<World> makeScriptedWorld(const ast::World& world, const ir::Program& program,
                                         Diagnostics& diags) {
  std::optional<ir::WorldScript> script = compiler::checkWorld(world, program, diags);
  if (!script) return nullptr;
  return makeScriptedWorld(std::move(*script), program);
}

std::unique_ptr<World> loadScriptedWorld(const std::string& path, const ir::Program& program,
                                         SourceManager& sources, Diagnostics& diags) {
  compiler::WorldCompilation world = compiler::compileWorld(path, &program, sources, diags);
  if (!world.script) return nullptr;
  return makeScriptedWorld(std::move(*world.script), program);
}

}  // namespace marie::worlds
