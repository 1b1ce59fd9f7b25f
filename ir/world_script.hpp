// A checked scripted world (docs/worlds.md): what the compiler makes of a
// `world` block against a program, and all that the scripted world plays.
// Flat data addressed by index: rules in one vector, per operation the indexes
// of its rules; times in milliseconds, probabilities resolved.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ir/ir.hpp"

namespace marie::ir {

// One way a call can end: `ok after 3 s @ 0.7`.
struct ScriptOutcome {
  bool ok = true;
  std::int64_t afterMs = 0;
  double probability = 1;  // resolved: an alternative written without `@` has its share
};

// What one call draws from: alternatives that take consecutive parts of [0, 1)
// in written order.
struct ScriptChoice {
  std::vector<ScriptOutcome> alternatives;
};

// A value an argument rule requires of a call's argument, typed by the
// parameter the way the compiler types call arguments.
struct ScriptValue {
  TypeKind kind = TypeKind::Int;
  bool boolean = false;
  std::int64_t integer = 0;
  double number = 0;  // Number and quantities, in SI
  std::string text;   // String: the world's string, which the program need not hold
  std::uint32_t enumValue = 0;

  friend bool operator==(const ScriptValue&, const ScriptValue&) = default;
};

struct ScriptArgument {
  std::uint32_t index = 0;  // argument position in the call (parameter order)
  ScriptValue value;
};

// `OP(ARGS) -> OUTCOMES;`: the n-th call it governs takes sequence[n], the last repeats.
struct ScriptRule {
  OperationId operation = kNone;
  std::vector<ScriptArgument> arguments;  // sorted by index; empty for the bare-name rule
  std::vector<ScriptChoice> sequence;
};

struct ScriptAssignment {
  FlagId flag = 0;  // a sensor flag
  bool value = false;
};

// `at T: ...` (absolute) or `on OP + T: ...` (after each start of OP).
struct ScriptTimedRule {
  std::int64_t timeMs = 0;
  std::uint32_t order = 0;  // position among the world's items: ties in one tick go as written
  std::vector<ScriptAssignment> assignments;
};

// The rules of one operation: its argument rules in written order (the first
// that governs a call wins), its bare-name rule, and its `on` rules.
struct ScriptOperation {
  std::vector<std::uint32_t> argumentRules;  // into WorldScript::rules
  std::uint32_t bareRule = kNone;            // into WorldScript::rules
  std::vector<std::uint32_t> relativeRules;  // into WorldScript::relative
};

struct WorldScript {
  std::vector<ScriptAssignment> initial;  // `init:`, in written order
  std::vector<ScriptRule> rules;
  std::vector<ScriptTimedRule> absolute;
  std::vector<ScriptTimedRule> relative;
  std::vector<ScriptOperation> operations;  // indexed by OperationId of the program
};

// Reals of a world and of a program compare with a relative tolerance:
// converted values may differ in the last bits (40 cm computed as 40 * 0.01
// or as 40 / 100).
inline bool sameReal(double a, double b) {
  return std::fabs(a - b) <= 1e-9 * std::max({1.0, std::fabs(a), std::fabs(b)});
}

}  // namespace marie::ir
