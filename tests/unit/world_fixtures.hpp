// Small builders for the world tests: a program with a few operations and
// flags made by hand (as the compiler would lower it), `world` syntax trees,
// and a driver that plays the executor's side of the tick protocol.
#pragma once

#include <algorithm>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "grammar/ast.hpp"
#include "ir/ir.hpp"
#include "runtime/world.hpp"

namespace marie::testing {

struct ParameterSpec {
  std::string name;
  ir::Type type;
  std::optional<ir::Value> defaultValue;
};

// Builds an ir::Program the way the compiler's lowering does: interned names,
// calls holding one argument per parameter with the defaults filled in.
class ProgramBuilder {
 public:
  ir::FlagId flag(const std::string& name, bool sensor, bool initial = false) {
    program.flags.push_back({program.intern(name), sensor, initial, Span{}});
    program.flagWords = static_cast<std::uint32_t>(program.flags.size() / 64 + 1);
    return static_cast<ir::FlagId>(program.flags.size() - 1);
  }

  ir::EnumId enumeration(const std::string& name, const std::vector<std::string>& values) {
    ir::Enum e{program.intern(name), {}, Span{}};
    for (const std::string& v : values) e.values.push_back(program.intern(v));
    program.enums.push_back(std::move(e));
    return static_cast<ir::EnumId>(program.enums.size() - 1);
  }

  ir::OperationId operation(const std::string& name, const std::vector<ParameterSpec>& parameters) {
    ir::Operation op;
    op.name = program.intern(name);
    op.firstParameter = static_cast<std::uint32_t>(program.parameters.size());
    op.parameterCount = static_cast<std::uint32_t>(parameters.size());
    for (const ParameterSpec& spec : parameters) {
      ir::Parameter p;
      p.name = program.intern(spec.name);
      p.type = spec.type;
      p.hasDefault = spec.defaultValue.has_value();
      if (spec.defaultValue) p.defaultValue = *spec.defaultValue;
      program.parameters.push_back(p);
    }
    program.operations.push_back(op);
    return static_cast<ir::OperationId>(program.operations.size() - 1);
  }

  // A call with the given arguments by parameter name; the others take their defaults.
  std::uint32_t call(ir::OperationId op,
                     const std::vector<std::pair<std::string, ir::Value>>& args) {
    const ir::Operation& operation = program.operations[op];
    ir::Call call{op, static_cast<std::uint32_t>(program.arguments.size())};
    for (std::uint32_t i = 0; i < operation.parameterCount; ++i) {
      const ir::Parameter& parameter = program.parameters[operation.firstParameter + i];
      ir::Value value = parameter.defaultValue;
      for (const auto& [name, given] : args) {
        if (program.str(parameter.name) == name) value = given;
      }
      program.arguments.push_back(value);
    }
    program.calls.push_back(call);
    return static_cast<std::uint32_t>(program.calls.size() - 1);
  }

  ir::Value text(const std::string& s) {
    ir::Value v;
    v.kind = ir::TypeKind::String;
    v.text = program.intern(s);
    return v;
  }

  ir::Program program;
};

inline ir::Type typeOf(ir::TypeKind kind, ir::EnumId enumId = ir::kNone) {
  return {kind, enumId};
}

inline ir::Value enumValue(std::uint32_t index) {
  ir::Value v;
  v.kind = ir::TypeKind::Enum;
  v.enumValue = index;
  return v;
}

inline ir::Value real(ir::TypeKind kind, double si) {
  ir::Value v;
  v.kind = kind;
  v.number = si;
  return v;
}

inline ir::Value integer(std::int64_t n) {
  ir::Value v;
  v.kind = ir::TypeKind::Int;
  v.integer = n;
  return v;
}

inline ir::Value boolean(bool b) {
  ir::Value v;
  v.kind = ir::TypeKind::Bool;
  v.boolean = b;
  return v;
}

// --- `world` syntax trees. Every piece gets its own span (file 0, distinct
// offsets), so that tests can tell which one a diagnostic points at. Names
// and lists live in the builder's arena, as a parsed tree's live in its file's.
class WorldBuilder {
 public:
  WorldBuilder() { items_.reserve(64); }  // rule() hands out references into it

  Span span(std::uint32_t width = 1) {
    Span s{0, next_, next_ + width};
    next_ += width + 1;
    return s;
  }
  std::string_view text(const std::string& text) { return arena_.copy(std::string_view(text)); }
  // A name's span is as wide as its text, as in a parsed tree.
  ast::Ident ident(const std::string& name) {
    return {text(name), span(static_cast<std::uint32_t>(name.size()))};
  }

  // The unit ends the literal's span, as in a parsed one.
  ast::Value quantity(double magnitude, const std::string& unit) {
    ast::Value v;
    v.kind = ast::Value::Kind::Quantity;
    v.setQuantity(arena_, magnitude, text(unit));
    v.span = span(static_cast<std::uint32_t>(unit.size()) + 1);
    return v;
  }
  ast::Value number(double n) {
    ast::Value v;
    v.kind = ast::Value::Kind::Number;
    v.setNumber(n);
    v.span = span();
    return v;
  }
  ast::Value integer(std::int64_t n) {
    ast::Value v;
    v.kind = ast::Value::Kind::Int;
    v.setInteger(n);
    v.span = span();
    return v;
  }
  ast::Value name(const std::string& text) {
    ast::Value v;
    v.kind = ast::Value::Kind::Name;
    v.setText(this->text(text));
    v.span = span();
    return v;
  }
  ast::Value string(const std::string& text) {
    ast::Value v;
    v.kind = ast::Value::Kind::String;
    v.setText(this->text(text));
    v.span = span();
    return v;
  }
  ast::Value boolean(bool b) {
    ast::Value v;
    v.kind = ast::Value::Kind::Bool;
    v.boolean = b;
    v.span = span();
    return v;
  }

  ast::Outcome outcome(bool ok, std::optional<ast::Value> after = std::nullopt,
                       std::optional<ast::Value> probability = std::nullopt) {
    ast::Outcome o;
    o.ok = ok;
    o.word = span();
    o.after = std::move(after);
    o.probability = std::move(probability);
    o.span = span();
    return o;
  }
  ast::Outcome ok(std::optional<ast::Value> after = std::nullopt) { return outcome(true, after); }
  ast::Outcome fail(std::optional<ast::Value> after = std::nullopt) {
    return outcome(false, after);
  }

  ast::OutcomeChoice choice(std::vector<ast::Outcome> alternatives) {
    return {arena_.copy(alternatives), span()};
  }

  // `op -> o1, o2;` with one alternative per call, or `op(args) -> ...`.
  ast::OperationRule& rule(const std::string& op, std::vector<ast::Outcome> sequence,
                           std::vector<std::pair<std::string, ast::Value>> args = {}) {
    std::vector<ast::OutcomeChoice> choices;
    for (ast::Outcome& o : sequence) choices.push_back(choice({std::move(o)}));
    return ruleOf(op, std::move(choices), std::move(args));
  }

  ast::OperationRule& ruleOf(const std::string& op, std::vector<ast::OutcomeChoice> sequence,
                             std::vector<std::pair<std::string, ast::Value>> args = {}) {
    ast::OperationRule r;
    r.operation = ident(op);
    r.hasArguments = !args.empty();
    std::vector<ast::Argument> arguments;
    for (auto& [name, value] : args) arguments.push_back({ident(name), value});
    r.arguments = arena_.copy(arguments);
    r.sequence = arena_.copy(sequence);
    r.span = span();
    add(r);
    return std::get<ast::OperationRule>(items_.back());
  }

  ast::List<ast::SensorAssignment> assignments(
      const std::vector<std::pair<std::string, bool>>& values) {
    std::vector<ast::SensorAssignment> out;
    for (const auto& [flag, value] : values) out.push_back({ident(flag), value, span()});
    return arena_.copy(out);
  }

  void init(const std::vector<std::pair<std::string, bool>>& values) {
    add(ast::InitRule{span(), assignments(values), span()});
  }

  void at(ast::Value time, const std::vector<std::pair<std::string, bool>>& values) {
    ast::TimedRule r;
    r.keyword = span();
    r.time = std::move(time);
    r.assignments = assignments(values);
    r.span = span();
    add(r);
  }

  void on(const std::string& op, ast::Value delay,
          const std::vector<std::pair<std::string, bool>>& values) {
    ast::TimedRule r;
    r.relative = true;
    r.keyword = span();
    r.operation = ident(op);
    r.time = std::move(delay);
    r.assignments = assignments(values);
    r.span = span();
    add(r);
  }

  ast::World world;

 private:
  void add(const ast::WorldItem& item) {
    items_.push_back(item);
    world.items = ast::List<ast::WorldItem>(items_.data(), items_.size());
  }

  std::uint32_t next_ = 0;
  ast::Arena arena_;
  std::vector<ast::WorldItem> items_;
};

// Plays the executor: starts calls, aborts them, and collects what the world
// reports, with the same call order as runtime/executor.cpp.
class WorldDriver {
 public:
  WorldDriver(runtime::World& world, const ir::Program& program, std::uint64_t seed = 0)
      : random(seed), world_(world), program_(program) {
    world_.bind(program_, random);
  }

  std::vector<runtime::SensorChange> initial() {
    std::vector<runtime::SensorChange> out;
    world_.initialSensors(out);
    return out;
  }

  runtime::OperationHandle start(std::uint32_t call, marie::Millis now) {
    runtime::OperationHandle handle = ++lastHandle_;
    runtime::StartOutcome outcome = world_.start({handle, 0, &program_.calls[call], now});
    if (outcome != runtime::StartOutcome::Running)
      finishedAtStart_.push_back({handle, outcome == runtime::StartOutcome::Succeeded});
    return handle;
  }

  // An aborted operation is never taken as finished, though the world said so from start.
  void abort(runtime::OperationHandle handle, marie::Millis now) {
    std::erase_if(finishedAtStart_,
                  [&](const runtime::FinishedOperation& f) { return f.handle == handle; });
    world_.abort(handle, now);
  }

  // One tick's first half: advance, then what became due.
  void advance(marie::Millis now) { world_.advance(now); }

  std::vector<runtime::SensorChange> sensors(marie::Millis now) {
    std::vector<runtime::SensorChange> out;
    world_.sensorChanges(now, out);
    return out;
  }

  std::vector<runtime::FinishedOperation> finished(marie::Millis now) {
    // What finished as it started, first, as the executor takes it.
    std::vector<runtime::FinishedOperation> out = std::move(finishedAtStart_);
    finishedAtStart_.clear();
    world_.finished(now, out);
    return out;
  }

  // Starts `call` at `now` and returns whether it finished ok within that tick
  // (nullopt: it did not finish).
  std::optional<bool> runNow(std::uint32_t call, marie::Millis now) {
    runtime::OperationHandle handle = start(call, now);
    for (const runtime::FinishedOperation& f : finished(now)) {
      if (f.handle == handle) return f.ok;
    }
    return std::nullopt;
  }

  runtime::Random random;

 private:
  runtime::World& world_;
  const ir::Program& program_;
  runtime::OperationHandle lastHandle_ = 0;
  std::vector<runtime::FinishedOperation> finishedAtStart_;
};

}  // namespace marie::testing
