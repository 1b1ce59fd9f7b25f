// The check of a scripted world against a program (docs/worlds.md,
// "Checks"): a `world` block in, a flat ir::WorldScript out. Types, units and
// messages are those of the argument checks of plans (values.cpp).
#include <algorithm>
#include <cmath>
#include <optional>
#include <string_view>
#include <unordered_map>

#include <fmt/format.h>

#include "compiler/passes.hpp"
#include "compiler/values.hpp"

namespace marie::compiler {
namespace {

// Probabilities are decimals written by people: 0.1 + 0.2 + 0.7 is 1.
constexpr double kProbabilityTolerance = 1e-9;
// Times past this are "never" in any run; the clamp keeps the arithmetic defined.
constexpr double kMaxMillis = 1e15;

bool isQuantity(ir::TypeKind kind) {
  return kind == ir::TypeKind::Length || kind == ir::TypeKind::Duration ||
         kind == ir::TypeKind::Angle || kind == ir::TypeKind::Speed;
}

// Types are worded as the argument checks of plans word them; the enum's
// name comes from the program here, not from the compiler's model.
std::string expectedTypeName(const ir::Type& type, const ir::Program& program) {
  const bool known = type.kind == ir::TypeKind::Enum && type.enumId < program.enums.size();
  return expectedType(type, known ? program.str(program.enums[type.enumId].name) : "");
}

std::string quantityText(const ast::Value& value) {
  return fmt::format("{} {}", value.number(), value.text());
}

// One pass over the world's items, in written order, so that every error is
// reported and "the first rule" means the first in the file.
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

  std::optional<ir::WorldScript> check(const ast::World& world) {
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
        diags_.world_duplicate_init(assignment.flag.span, assignment.flag.text());
        continue;
      }
      initialised_.push_back(*flag);
      script_.initial.push_back({*flag, assignment.value});
    }
  }

  void checkItem(const ast::TimedRule& rule, std::uint32_t order) {
    ir::ScriptTimedRule timed;
    timed.order = order;
    std::optional<ir::OperationId> op;
    if (rule.relative) {
      if (rule.operation) op = operation(*rule.operation);
    }
    std::optional<std::int64_t> time = duration(rule.time, rule.relative ? "on" : "at");
    for (const ast::SensorAssignment& assignment : rule.assignments) {
      if (std::optional<ir::FlagId> flag = sensorFlag(assignment.flag)) {
        timed.assignments.push_back({*flag, assignment.value});
      }
    }
    if (!time) return;
    timed.timeMs = *time;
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
    ir::ScriptRule checked;
    bool argumentsOk = true;
    if (op) {
      checked.operation = *op;
      argumentsOk = arguments(rule, *op, checked.arguments);
    }
    for (const ast::OutcomeChoice& choice : rule.sequence) {
      checked.sequence.push_back(outcomeChoice(choice));
    }
    if (!op || !argumentsOk) return;

    ir::ScriptOperation& script = script_.operations[*op];
    auto index = static_cast<std::uint32_t>(script_.rules.size());
    if (checked.arguments.empty()) {
      if (script.bareRule != ir::kNone) {
        diags_.world_duplicate_rule(rule.operation.span, rule.operation.text());
        return;
      }
      script.bareRule = index;
    } else {
      for (std::uint32_t earlier : script.argumentRules) {
        if (sameArguments(script_.rules[earlier].arguments, checked.arguments)) {
          diags_.world_duplicate_rule(rule.operation.span, rule.operation.text());
          return;
        }
      }
      script.argumentRules.push_back(index);
    }
    script_.rules.push_back(std::move(checked));
  }

  static bool sameArguments(const std::vector<ir::ScriptArgument>& a,
                            const std::vector<ir::ScriptArgument>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (a[i].index != b[i].index) return false;
      const ir::ScriptValue& x = a[i].value;
      const ir::ScriptValue& y = b[i].value;
      bool real = isQuantity(x.kind) || x.kind == ir::TypeKind::Number;
      if (real ? !ir::sameReal(x.number, y.number) : !(x == y)) return false;
    }
    return true;
  }

  std::optional<ir::OperationId> operation(const ast::Ident& name) {
    auto it = operationsByName_.find(name.text());
    if (it != operationsByName_.end()) return it->second;
    Diagnostic& d = diags_.world_unknown_operation(name.span, name.text());
    std::vector<std::string_view> candidates;
    for (const auto& [known, id] : operationsByName_) candidates.push_back(known);
    std::sort(candidates.begin(), candidates.end());
    std::string suggestion = closestName(name.text(), candidates);
    if (!suggestion.empty())
      d.fix(name.span, suggestion, fmt::format("did you mean `{}`?", suggestion));
    return std::nullopt;
  }

  std::optional<ir::FlagId> sensorFlag(const ast::Ident& name) {
    auto it = flagsByName_.find(name.text());
    if (it == flagsByName_.end()) {
      Diagnostic& d = diags_.world_unknown_sensor(name.span, name.text());
      std::vector<std::string_view> candidates;
      for (const ir::Flag& flag : program_.flags) {
        if (flag.sensor) candidates.push_back(program_.str(flag.name));
      }
      std::string suggestion = closestName(name.text(), candidates);
      if (!suggestion.empty()) {
        d.fix(name.span, suggestion, fmt::format("did you mean `{}`?", suggestion));
      }
      return std::nullopt;
    }
    const ir::Flag& flag = program_.flags[it->second];
    if (!flag.sensor) {
      diags_.world_sets_plan_flag(name.span, name.text())
          .note(flag.span, "declared here as a plan flag");
      return std::nullopt;
    }
    return it->second;
  }

  bool arguments(const ast::OperationRule& rule, ir::OperationId op,
                 std::vector<ir::ScriptArgument>& out) {
    const ir::Operation& operation = program_.operations[op];
    bool ok = true;
    for (const ast::Argument& argument : rule.arguments) {
      std::uint32_t index = ir::kNone;
      for (std::uint32_t i = 0; i < operation.parameterCount; ++i) {
        if (program_.str(program_.parameters[operation.firstParameter + i].name) ==
            argument.name.text()) {
          index = i;
        }
      }
      if (index == ir::kNone) {
        diags_.unknown_argument(argument.name.span, rule.operation.text(), argument.name.text());
        ok = false;
        continue;
      }
      bool duplicate = std::any_of(out.begin(), out.end(),
                                   [&](const ir::ScriptArgument& m) { return m.index == index; });
      if (duplicate) {
        diags_.duplicate_argument(argument.name.span, argument.name.text());
        ok = false;
        continue;
      }
      const ir::Parameter& parameter = program_.parameters[operation.firstParameter + index];
      std::optional<ir::ScriptValue> value = argumentValue(argument, parameter);
      if (!value) {
        ok = false;
        continue;
      }
      out.push_back({index, std::move(*value)});
    }
    std::sort(out.begin(), out.end(), [](const ir::ScriptArgument& a, const ir::ScriptArgument& b) {
      return a.index < b.index;
    });
    return ok;
  }

  std::optional<ir::ScriptValue> argumentValue(const ast::Argument& argument,
                                               const ir::Parameter& parameter) {
    const ast::Value& value = argument.value;
    const ir::Type& type = parameter.type;
    ir::ScriptValue out;
    out.kind = type.kind;
    auto mismatch = [&] {
      diags_.type_mismatch(value.span, expectedTypeName(type, program_), argument.name.text(),
                           foundValue(value));
      return std::nullopt;
    };
    switch (type.kind) {
      case ir::TypeKind::Bool:
        if (value.kind != ast::Value::Kind::Bool) return mismatch();
        out.boolean = value.boolean;
        return out;
      case ir::TypeKind::Int:
        if (value.kind != ast::Value::Kind::Int) return mismatch();
        out.integer = value.integer();
        return out;
      case ir::TypeKind::Number:
        if (value.kind == ast::Value::Kind::Int) {
          out.number = static_cast<double>(value.integer());
        } else if (value.kind == ast::Value::Kind::Number) {
          out.number = value.number();
        } else {
          return mismatch();
        }
        return out;
      case ir::TypeKind::String:
        if (value.kind != ast::Value::Kind::String) return mismatch();
        out.text = value.text();
        return out;
      case ir::TypeKind::Enum: {
        if (value.kind != ast::Value::Kind::Name) return mismatch();
        if (type.enumId >= program_.enums.size()) return mismatch();
        const ir::Enum& declared = program_.enums[type.enumId];
        for (std::uint32_t i = 0; i < declared.values.size(); ++i) {
          if (program_.str(declared.values[i]) == value.text()) {
            out.enumValue = i;
            return out;
          }
        }
        Diagnostic& d =
            diags_.undeclared_enum_value(value.span, value.text(), program_.str(declared.name));
        std::vector<std::string_view> names;
        for (ir::StringId v : declared.values) names.push_back(program_.str(v));
        std::string close = closestName(value.text(), names);
        if (!close.empty()) d.fix(value.span, close, fmt::format("did you mean `{}`?", close));
        return std::nullopt;
      }
      default: {  // a quantity
        if (value.kind != ast::Value::Kind::Quantity) return mismatch();
        const Unit* unit = findUnit(value.text());
        if (!unit) {
          diags_.unknown_unit(value.unitSpan().valid() ? value.unitSpan() : value.span,
                              value.text());
          return std::nullopt;
        }
        if (unit->dimension != type.kind) {
          diags_.wrong_dimension(value.span, quantityText(value),
                                 withArticle(typeName(unit->dimension)), argument.name.text(),
                                 withArticle(typeName(type.kind)), unitList(type.kind));
          return std::nullopt;
        }
        out.number = value.number() * unit->toSi;
        return out;
      }
    }
  }

  // A time of the world (`after`, `at`, `on ... +`) in milliseconds.
  std::optional<std::int64_t> duration(const ast::Value& value, std::string_view what) {
    if (value.kind != ast::Value::Kind::Quantity) {
      diags_.type_mismatch(value.span, "a `duration` (s, ms, min)", what, foundValue(value));
      return std::nullopt;
    }
    const Unit* unit = findUnit(value.text());
    if (!unit) {
      diags_.unknown_unit(value.unitSpan().valid() ? value.unitSpan() : value.span, value.text());
      return std::nullopt;
    }
    if (unit->dimension != ir::TypeKind::Duration) {
      diags_.wrong_dimension(value.span, quantityText(value),
                             withArticle(typeName(unit->dimension)), what, "a duration",
                             unitList(ir::TypeKind::Duration));
      return std::nullopt;
    }
    if (value.number() < 0) {
      diags_.world_negative_time(value.span, quantityText(value));
      return std::nullopt;
    }
    double millis = std::min(value.number() * unit->toSi * 1000.0, kMaxMillis);
    return static_cast<std::int64_t>(std::llround(millis));
  }

  ir::ScriptChoice outcomeChoice(const ast::OutcomeChoice& choice) {
    ir::ScriptChoice out;
    double given = 0;
    std::size_t without = 0;
    bool valid = true;
    for (const ast::Outcome& outcome : choice.alternatives) {
      ir::ScriptOutcome alternative;
      alternative.ok = outcome.ok;
      if (outcome.after) {
        std::optional<std::int64_t> after = duration(*outcome.after, "after");
        alternative.afterMs = after.value_or(0);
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
    for (ir::ScriptOutcome& alternative : out.alternatives) {
      if (alternative.probability < 0) alternative.probability = share;
    }
    return out;
  }

  std::optional<double> probability(const ast::Value& value) {
    double p = 0;
    if (value.kind == ast::Value::Kind::Int) {
      p = static_cast<double>(value.integer());
    } else if (value.kind == ast::Value::Kind::Number) {
      p = value.number();
    } else {
      diags_.type_mismatch(value.span, "a `number` in [0, 1]", "@", foundValue(value));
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
  ir::WorldScript script_;
};

}  // namespace

std::optional<ir::WorldScript> checkWorld(const ast::World& world, const ir::Program& program,
                                          Diagnostics& diags) {
  return ScriptChecker(program, diags).check(world);
}

const ast::World* worldOfFile(const ast::File& file, bool parsed, Diagnostics& diags) {
  const ast::World* world = nullptr;
  bool extra = false;
  for (const ast::Declaration& declaration : file.declarations) {
    const auto* candidate = std::get_if<ast::World>(&declaration);
    if (candidate != nullptr && world == nullptr) {
      world = candidate;
      continue;
    }
    std::visit([&](const auto& d) { diags.world_file_content(d.keyword); }, declaration);
    extra = true;
  }
  // After a syntax error the world may be in the part that did not parse.
  if (world == nullptr && parsed) diags.world_file_content(Span{file.file, 0, 0});
  return extra ? nullptr : world;
}

}  // namespace marie::compiler
