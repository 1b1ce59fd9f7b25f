// The scripted world: checks a `world` block against the program once, into
// flat tables indexed by operation, then answers the executor's tick protocol
// from those tables and the run's generator.
#include "worlds/scripted_world.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <optional>
#include <sstream>
#include <tuple>
#include <unordered_map>

#include "grammar/parse.hpp"

namespace marie::worlds {
namespace {

// Probabilities are decimals written by people: 0.1 + 0.2 + 0.7 is 1.
constexpr double kProbabilityTolerance = 1e-9;
// Times past this are "never" in any run; the clamp keeps the arithmetic defined.
constexpr double kMaxMillis = 1e15;

// --- Values, typed the way the compiler types call arguments

struct Unit {
  std::string_view name;
  ir::TypeKind dimension;
  double toSi;
};

constexpr Unit kUnits[] = {
    {"m", ir::TypeKind::Length, 1.0},
    {"cm", ir::TypeKind::Length, 0.01},
    {"mm", ir::TypeKind::Length, 0.001},
    {"s", ir::TypeKind::Duration, 1.0},
    {"ms", ir::TypeKind::Duration, 0.001},
    {"min", ir::TypeKind::Duration, 60.0},
    {"deg", ir::TypeKind::Angle, std::numbers::pi / 180.0},
    {"rad", ir::TypeKind::Angle, 1.0},
    {"m/s", ir::TypeKind::Speed, 1.0},
};

const Unit* findUnit(std::string_view name) {
  for (const Unit& unit : kUnits) {
    if (unit.name == name) return &unit;
  }
  return nullptr;
}

bool isQuantity(ir::TypeKind kind) {
  return kind == ir::TypeKind::Length || kind == ir::TypeKind::Duration ||
         kind == ir::TypeKind::Angle || kind == ir::TypeKind::Speed;
}

std::string dimensionName(ir::TypeKind kind) {
  switch (kind) {
    case ir::TypeKind::Length:
      return "length";
    case ir::TypeKind::Duration:
      return "duration";
    case ir::TypeKind::Angle:
      return "angle";
    case ir::TypeKind::Speed:
      return "speed";
    default:
      return "quantity";
  }
}

std::string unitsOf(ir::TypeKind kind) {
  std::string out;
  for (const Unit& unit : kUnits) {
    if (unit.dimension != kind) continue;
    if (!out.empty()) out += ", ";
    out += unit.name;
  }
  return out;
}

// Messages word types as the compiler's argument checks do (compiler/values.cpp).
std::string expectedTypeName(const ir::Type& type, const ir::Program& program) {
  switch (type.kind) {
    case ir::TypeKind::Bool:
      return "a `bool` (`true` or `false`)";
    case ir::TypeKind::Int:
      return "an `int`";
    case ir::TypeKind::Number:
      return "a `number`";
    case ir::TypeKind::String:
      return "a `string`";
    case ir::TypeKind::Enum:
      if (type.enumId < program.enums.size()) {
        return fmt::format("a value of enum `{}`", program.str(program.enums[type.enumId].name));
      }
      return "an enum value";
    default:
      return fmt::format("a `{}` ({})", dimensionName(type.kind), unitsOf(type.kind));
  }
}

std::string foundName(const ast::Value& value) {
  switch (value.kind) {
    case ast::Value::Kind::Bool:
      return fmt::format("`{}`", value.boolean ? "true" : "false");
    case ast::Value::Kind::Int:
      return fmt::format("the integer `{}`", value.integer);
    case ast::Value::Kind::Number:
      return fmt::format("the number `{}` without a unit", value.number);
    case ast::Value::Kind::String:
      return "a string";
    case ast::Value::Kind::Quantity:
      if (const Unit* unit = findUnit(value.text)) {
        return fmt::format("the {} `{} {}`", dimensionName(unit->dimension), value.number,
                           value.text);
      }
      return fmt::format("`{} {}`", value.number, value.text);
    case ast::Value::Kind::Name:
      return fmt::format("the name `{}`", value.text);
  }
  return "a value";
}

std::string quantityText(const ast::Value& value) {
  return fmt::format("{} {}", value.number, value.text);
}

// A value a rule argument must equal: the call's argument, typed by its parameter.
struct MatchValue {
  ir::TypeKind kind = ir::TypeKind::Int;
  bool boolean = false;
  std::int64_t integer = 0;
  double number = 0;  // Number and quantities, in SI
  std::string text;   // String
  std::uint32_t enumValue = 0;

  friend bool operator==(const MatchValue&, const MatchValue&) = default;
};

// Converted values may differ in the last bits from the compiler's (40 cm
// computed as 40 * 0.01 or as 40 / 100), so reals compare with a tolerance.
bool sameReal(double a, double b) {
  return std::fabs(a - b) <= 1e-9 * std::max({1.0, std::fabs(a), std::fabs(b)});
}

double realOf(const ir::Value& value) {
  return value.kind == ir::TypeKind::Int ? static_cast<double>(value.integer) : value.number;
}

bool matches(const MatchValue& expected, const ir::Value& actual, const ir::Program& program) {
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
      return sameReal(realOf(actual), expected.number);
  }
}

// --- The checked world

struct Alternative {
  bool ok = true;
  Millis after = 0;
  double probability = 1;  // resolved: an alternative without `@` has its share
};

struct Choice {
  std::vector<Alternative> alternatives;
};

struct ArgumentMatch {
  std::uint32_t index = 0;  // argument position in the call (parameter order)
  MatchValue value;
};

struct OperationRule {
  ir::OperationId operation = ir::kNone;
  std::vector<ArgumentMatch> arguments;  // sorted by index; empty for the bare-name rule
  std::vector<Choice> sequence;
};

struct Assignment {
  ir::FlagId flag = 0;
  bool value = false;
};

struct TimedRule {
  Millis time = 0;      // absolute, or after each start of `operation`
  std::uint32_t order;  // position among the world's items: ties in one tick go in written order
  std::vector<Assignment> assignments;
};

// Per operation: its argument rules in written order, its bare-name rule and
// its `on` rules.
struct OperationScript {
  std::vector<std::uint32_t> argumentRules;
  std::uint32_t bareRule = ir::kNone;
  std::vector<std::uint32_t> relativeRules;
};

struct Script {
  std::vector<Assignment> initial;
  std::vector<OperationRule> rules;
  std::vector<TimedRule> absolute;
  std::vector<TimedRule> relative;
  std::vector<OperationScript> operations;  // indexed by OperationId
};

// --- Checking: ast::World -> Script

class ScriptChecker {
 public:
  ScriptChecker(const ir::Program& program, Diagnostics& diags) : program_(program), diags_(diags) {
    for (ir::OperationId op = 0; op < program.operations.size(); ++op) {
      operationsByName_.emplace(program.str(program.operations[op].name), op);
    }
    for (ir::FlagId flag = 0; flag < program.flags.size(); ++flag) {
      flagsByName_.emplace(program.str(program.flags[flag].name), flag);
    }
    script_.operations.resize(program.operations.size());
  }

  std::optional<Script> check(const ast::World& world) {
    std::size_t errorsBefore = diags_.errorCount();
    for (std::uint32_t order = 0; order < world.items.size(); ++order) {
      std::visit([&](const auto& item) { checkItem(item, order); }, world.items[order]);
    }
    if (diags_.errorCount() > errorsBefore) return std::nullopt;
    return std::move(script_);
  }

 private:
  void checkItem(const ast::InitRule& rule, std::uint32_t) {
    for (const ast::SensorAssignment& assignment : rule.assignments) {
      std::optional<ir::FlagId> flag = sensorFlag(assignment.flag);
      if (!flag) continue;
      if (std::find(initialised_.begin(), initialised_.end(), *flag) != initialised_.end()) {
        diags_.world_duplicate_init(assignment.flag.span, assignment.flag.text);
        continue;
      }
      initialised_.push_back(*flag);
      script_.initial.push_back({*flag, assignment.value});
    }
  }

  void checkItem(const ast::TimedRule& rule, std::uint32_t order) {
    TimedRule timed;
    timed.order = order;
    std::optional<ir::OperationId> op;
    if (rule.relative) {
      if (rule.operation) op = operation(*rule.operation);
    }
    std::optional<Millis> time = duration(rule.time, rule.relative ? "on" : "at");
    for (const ast::SensorAssignment& assignment : rule.assignments) {
      if (std::optional<ir::FlagId> flag = sensorFlag(assignment.flag)) {
        timed.assignments.push_back({*flag, assignment.value});
      }
    }
    if (!time) return;
    timed.time = *time;
    if (!rule.relative) {
      script_.absolute.push_back(std::move(timed));
    } else if (op) {
      script_.operations[*op].relativeRules.push_back(
          static_cast<std::uint32_t>(script_.relative.size()));
      script_.relative.push_back(std::move(timed));
    }
  }

  void checkItem(const ast::OperationRule& rule, std::uint32_t) {
    std::optional<ir::OperationId> op = operation(rule.operation);
    OperationRule checked;
    bool argumentsOk = true;
    if (op) {
      checked.operation = *op;
      argumentsOk = arguments(rule, *op, checked.arguments);
    }
    for (const ast::OutcomeChoice& choice : rule.sequence) {
      checked.sequence.push_back(outcomeChoice(choice));
    }
    if (!op || !argumentsOk) return;

    OperationScript& script = script_.operations[*op];
    auto index = static_cast<std::uint32_t>(script_.rules.size());
    if (checked.arguments.empty()) {
      if (script.bareRule != ir::kNone) {
        diags_.world_duplicate_rule(rule.operation.span, rule.operation.text);
        return;
      }
      script.bareRule = index;
    } else {
      for (std::uint32_t earlier : script.argumentRules) {
        if (sameArguments(script_.rules[earlier].arguments, checked.arguments)) {
          diags_.world_duplicate_rule(rule.operation.span, rule.operation.text);
          return;
        }
      }
      script.argumentRules.push_back(index);
    }
    script_.rules.push_back(std::move(checked));
  }

  static bool sameArguments(const std::vector<ArgumentMatch>& a,
                            const std::vector<ArgumentMatch>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (a[i].index != b[i].index) return false;
      const MatchValue& x = a[i].value;
      const MatchValue& y = b[i].value;
      bool real = isQuantity(x.kind) || x.kind == ir::TypeKind::Number;
      if (real ? !sameReal(x.number, y.number) : !(x == y)) return false;
    }
    return true;
  }

  std::optional<ir::OperationId> operation(const ast::Ident& name) {
    auto it = operationsByName_.find(name.text);
    if (it != operationsByName_.end()) return it->second;
    Diagnostic& d = diags_.world_unknown_operation(name.span, name.text);
    std::vector<std::string_view> candidates;
    for (const auto& [known, id] : operationsByName_) candidates.push_back(known);
    std::sort(candidates.begin(), candidates.end());
    std::string suggestion = closestName(name.text, candidates);
    if (!suggestion.empty())
      d.fix(name.span, suggestion, fmt::format("did you mean `{}`?", suggestion));
    return std::nullopt;
  }

  std::optional<ir::FlagId> sensorFlag(const ast::Ident& name) {
    auto it = flagsByName_.find(name.text);
    if (it == flagsByName_.end()) {
      Diagnostic& d = diags_.world_unknown_sensor(name.span, name.text);
      std::vector<std::string_view> candidates;
      for (const ir::Flag& flag : program_.flags) {
        if (flag.sensor) candidates.push_back(program_.str(flag.name));
      }
      std::string suggestion = closestName(name.text, candidates);
      if (!suggestion.empty()) {
        d.fix(name.span, suggestion, fmt::format("did you mean `{}`?", suggestion));
      }
      return std::nullopt;
    }
    const ir::Flag& flag = program_.flags[it->second];
    if (!flag.sensor) {
      diags_.world_sets_plan_flag(name.span, name.text)
          .note(flag.span, "declared here as a plan flag");
      return std::nullopt;
    }
    return it->second;
  }

  bool arguments(const ast::OperationRule& rule, ir::OperationId op,
                 std::vector<ArgumentMatch>& out) {
    const ir::Operation& operation = program_.operations[op];
    bool ok = true;
    for (const ast::Argument& argument : rule.arguments) {
      std::uint32_t index = ir::kNone;
      for (std::uint32_t i = 0; i < operation.parameterCount; ++i) {
        if (program_.str(program_.parameters[operation.firstParameter + i].name) ==
            argument.name.text) {
          index = i;
        }
      }
      if (index == ir::kNone) {
        diags_.unknown_argument(argument.name.span, rule.operation.text, argument.name.text);
        ok = false;
        continue;
      }
      bool duplicate = std::any_of(out.begin(), out.end(),
                                   [&](const ArgumentMatch& m) { return m.index == index; });
      if (duplicate) {
        diags_.duplicate_argument(argument.name.span, argument.name.text);
        ok = false;
        continue;
      }
      const ir::Parameter& parameter = program_.parameters[operation.firstParameter + index];
      std::optional<MatchValue> value = argumentValue(argument, parameter);
      if (!value) {
        ok = false;
        continue;
      }
      out.push_back({index, std::move(*value)});
    }
    std::sort(out.begin(), out.end(),
              [](const ArgumentMatch& a, const ArgumentMatch& b) { return a.index < b.index; });
    return ok;
  }

  std::optional<MatchValue> argumentValue(const ast::Argument& argument,
                                          const ir::Parameter& parameter) {
    const ast::Value& value = argument.value;
    const ir::Type& type = parameter.type;
    MatchValue out;
    out.kind = type.kind;
    auto mismatch = [&] {
      diags_.type_mismatch(value.span, expectedTypeName(type, program_), argument.name.text,
                           foundName(value));
      return std::nullopt;
    };
    switch (type.kind) {
      case ir::TypeKind::Bool:
        if (value.kind != ast::Value::Kind::Bool) return mismatch();
        out.boolean = value.boolean;
        return out;
      case ir::TypeKind::Int:
        if (value.kind != ast::Value::Kind::Int) return mismatch();
        out.integer = value.integer;
        return out;
      case ir::TypeKind::Number:
        if (value.kind == ast::Value::Kind::Int) {
          out.number = static_cast<double>(value.integer);
        } else if (value.kind == ast::Value::Kind::Number) {
          out.number = value.number;
        } else {
          return mismatch();
        }
        return out;
      case ir::TypeKind::String:
        if (value.kind != ast::Value::Kind::String) return mismatch();
        out.text = value.text;
        return out;
      case ir::TypeKind::Enum: {
        if (value.kind != ast::Value::Kind::Name) return mismatch();
        if (type.enumId >= program_.enums.size()) return mismatch();
        const ir::Enum& declared = program_.enums[type.enumId];
        for (std::uint32_t i = 0; i < declared.values.size(); ++i) {
          if (program_.str(declared.values[i]) == value.text) {
            out.enumValue = i;
            return out;
          }
        }
        Diagnostic& d =
            diags_.undeclared_enum_value(value.span, value.text, program_.str(declared.name));
        std::vector<std::string_view> names;
        for (ir::StringId v : declared.values) names.push_back(program_.str(v));
        std::string close = closestName(value.text, names);
        if (!close.empty()) d.fix(value.span, close, fmt::format("did you mean `{}`?", close));
        return std::nullopt;
      }
      default: {  // a quantity
        if (value.kind != ast::Value::Kind::Quantity) return mismatch();
        const Unit* unit = findUnit(value.text);
        if (!unit) {
          diags_.unknown_unit(value.unitSpan.valid() ? value.unitSpan : value.span, value.text);
          return std::nullopt;
        }
        if (unit->dimension != type.kind) {
          diags_.wrong_dimension(value.span, quantityText(value), dimensionName(unit->dimension),
                                 argument.name.text, dimensionName(type.kind), unitsOf(type.kind));
          return std::nullopt;
        }
        out.number = value.number * unit->toSi;
        return out;
      }
    }
  }

  // A time of the world (`after`, `at`, `on ... +`) in milliseconds.
  std::optional<Millis> duration(const ast::Value& value, std::string_view what) {
    if (value.kind != ast::Value::Kind::Quantity) {
      diags_.type_mismatch(value.span, "a `duration` (s, ms, min)", what, foundName(value));
      return std::nullopt;
    }
    const Unit* unit = findUnit(value.text);
    if (!unit) {
      diags_.unknown_unit(value.unitSpan.valid() ? value.unitSpan : value.span, value.text);
      return std::nullopt;
    }
    if (unit->dimension != ir::TypeKind::Duration) {
      diags_.wrong_dimension(value.span, quantityText(value), dimensionName(unit->dimension), what,
                             "duration", unitsOf(ir::TypeKind::Duration));
      return std::nullopt;
    }
    if (value.number < 0) {
      diags_.world_negative_time(value.span, quantityText(value));
      return std::nullopt;
    }
    double millis = std::min(value.number * unit->toSi * 1000.0, kMaxMillis);
    return static_cast<Millis>(std::llround(millis));
  }

  Choice outcomeChoice(const ast::OutcomeChoice& choice) {
    Choice out;
    double given = 0;
    std::size_t without = 0;
    bool valid = true;
    for (const ast::Outcome& outcome : choice.alternatives) {
      Alternative alternative;
      alternative.ok = outcome.ok;
      if (outcome.after) {
        std::optional<Millis> after = duration(*outcome.after, "after");
        alternative.after = after.value_or(0);
      }
      if (outcome.probability) {
        std::optional<double> p = probability(*outcome.probability);
        if (p) {
          alternative.probability = *p;
          given += *p;
        } else {
          valid = false;
        }
      } else {
        alternative.probability = -1;  // takes its share below
        ++without;
      }
      out.alternatives.push_back(alternative);
    }
    if (!valid) return out;
    if (given > 1 + kProbabilityTolerance) {
      diags_.probabilities_over_one(choice.span, fmt::format("{:.6g}", given));
    } else if (without == 0 && given < 1 - kProbabilityTolerance) {
      diags_.probabilities_under_one(choice.span, fmt::format("{:.6g}", given));
    }
    double share = without > 0 ? std::max(0.0, 1 - given) / static_cast<double>(without) : 0;
    for (Alternative& alternative : out.alternatives) {
      if (alternative.probability < 0) alternative.probability = share;
    }
    return out;
  }

  std::optional<double> probability(const ast::Value& value) {
    double p = 0;
    if (value.kind == ast::Value::Kind::Int) {
      p = static_cast<double>(value.integer);
    } else if (value.kind == ast::Value::Kind::Number) {
      p = value.number;
    } else {
      diags_.type_mismatch(value.span, "a `number` in [0, 1]", "@", foundName(value));
      return std::nullopt;
    }
    if (!(p >= 0 && p <= 1)) {
      diags_.probability_out_of_range(value.span, p);
      return std::nullopt;
    }
    return p;
  }

  const ir::Program& program_;
  Diagnostics& diags_;
  std::unordered_map<std::string_view, ir::OperationId> operationsByName_;
  std::unordered_map<std::string_view, ir::FlagId> flagsByName_;
  std::vector<ir::FlagId> initialised_;
  Script script_;
};

// --- Running: the World interface over a Script

class ScriptedWorld final : public World {
 public:
  ScriptedWorld(Script script, const ir::Program& program)
      : script_(std::move(script)), program_(&program) {
    reset();
  }

  void bind(const ir::Program& program, Random& random) override {
    program_ = &program;
    random_ = &random;
    reset();
  }

  void initialSensors(std::vector<SensorChange>& out) override {
    for (const Assignment& assignment : script_.initial) {
      out.push_back({assignment.flag, assignment.value, 0});
    }
  }

  // Everything the world does is keyed by time, so the clock itself needs no state.
  void advance(Millis) override {}

  void start(const OperationStart& start) override {
    std::uint64_t sequence = ++startCount_;
    Alternative outcome;  // an operation the world does not mention: ok at once
    if (start.call && start.call->operation < script_.operations.size()) {
      const OperationScript& script = script_.operations[start.call->operation];
      std::uint32_t rule = chooseRule(script, *start.call);
      if (rule != ir::kNone) outcome = nextOutcome(rule);
      for (std::uint32_t index : script.relativeRules) {
        const TimedRule& timed = script_.relative[index];
        for (const Assignment& assignment : timed.assignments) {
          pending_.push_back({start.now + timed.time, timed.order, sequence, assignment});
        }
      }
    }
    running_.push_back({start.handle, start.now + outcome.after, sequence, outcome.ok});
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
    Assignment assignment;
  };

  void reset() {
    startCount_ = 0;
    running_.clear();
    pending_.clear();
    callCounts_.assign(script_.rules.size(), 0);
    for (const TimedRule& timed : script_.absolute) {
      for (const Assignment& assignment : timed.assignments) {
        pending_.push_back({timed.time, timed.order, 0, assignment});
      }
    }
  }

  std::uint32_t chooseRule(const OperationScript& script, const ir::Call& call) const {
    const ir::Value* arguments = program_->arguments.data() + call.firstArgument;
    for (std::uint32_t index : script.argumentRules) {
      const OperationRule& rule = script_.rules[index];
      bool all = std::all_of(
          rule.arguments.begin(), rule.arguments.end(),
          [&](const ArgumentMatch& m) { return matches(m.value, arguments[m.index], *program_); });
      if (all) return index;
    }
    return script.bareRule;
  }

  Alternative nextOutcome(std::uint32_t ruleIndex) {
    const OperationRule& rule = script_.rules[ruleIndex];
    if (rule.sequence.empty()) return {};
    std::uint32_t& calls = callCounts_[ruleIndex];
    const Choice& choice = rule.sequence[std::min<std::size_t>(calls, rule.sequence.size() - 1)];
    ++calls;
    if (choice.alternatives.empty()) return {};
    if (choice.alternatives.size() == 1 || random_ == nullptr) return choice.alternatives.front();
    double draw = drawUnit(*random_);
    double cumulative = 0;
    for (const Alternative& alternative : choice.alternatives) {
      cumulative += alternative.probability;
      if (draw < cumulative) return alternative;
    }
    // Rounding left the draw past the last boundary: the last alternative that can happen.
    for (auto it = choice.alternatives.rbegin(); it != choice.alternatives.rend(); ++it) {
      if (it->probability > 0) return *it;
    }
    return choice.alternatives.back();
  }

  Script script_;
  const ir::Program* program_;
  Random* random_ = nullptr;
  std::uint64_t startCount_ = 0;
  std::vector<std::uint32_t> callCounts_;  // per rule
  std::vector<Running> running_;
  std::vector<Pending> pending_;
};

}  // namespace

std::unique_ptr<World> makeScriptedWorld(const ast::World& world, const ir::Program& program,
                                         Diagnostics& diags) {
  std::optional<Script> script = ScriptChecker(program, diags).check(world);
  if (!script) return nullptr;
  return std::make_unique<ScriptedWorld>(std::move(*script), program);
}

std::unique_ptr<World> loadScriptedWorld(const std::string& path, const ir::Program& program,
                                         SourceManager& sources, Diagnostics& diags) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    diags.cannot_read_file(Span{}, path, std::strerror(errno));
    return nullptr;
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    diags.cannot_read_file(Span{}, path, "a read error");
    return nullptr;
  }
  std::string contents = std::move(text).str();
  if (contents.size() > grammar::kMaxSourceBytes) {
    diags.file_too_large(Span{}, path, contents.size(), grammar::kMaxSourceBytes);
    return nullptr;
  }
  FileId file = sources.add(path, std::move(contents));
  std::size_t errorsBefore = diags.errorCount();
  ast::File parsed = grammar::parse(sources, file, diags);
  if (diags.errorCount() > errorsBefore) return nullptr;

  const ast::World* world = nullptr;
  for (const ast::Declaration& declaration : parsed.declarations) {
    const auto* candidate = std::get_if<ast::World>(&declaration);
    if (candidate == nullptr || world != nullptr) {
      diags.world_file_content(std::visit([](const auto& d) { return d.keyword; }, declaration));
      return nullptr;
    }
    world = candidate;
  }
  if (world == nullptr) {
    diags.world_file_content(Span{file, 0, 0});
    return nullptr;
  }
  return makeScriptedWorld(*world, program, diags);
}

}  // namespace marie::worlds
