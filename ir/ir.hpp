// The validated plan-tree IR: what `compiler::compile` produces and the
// runtime executes. Flat data addressed by index: nodes in one vector with
// parent / first-child / next-sibling links, conditions as pairs of flag
// bitsets in one word pool, calls with resolved ids and SI values.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "diagnostics/source.hpp"

namespace marie::ir {

using FlagId = std::uint32_t;
using NodeId = std::uint32_t;
using CondId = std::uint32_t;  // a condition or a turn-list pair in the word pool
using StringId = std::uint32_t;
using OperationId = std::uint32_t;
using MacroId = std::uint32_t;
using EnumId = std::uint32_t;

inline constexpr std::uint32_t kNone = 0xffffffffu;
inline constexpr CondId kEmpty = 0;  // the empty condition: holds always; the empty turn lists
inline constexpr std::uint32_t kNoTimeout = 0xffffffffu;
inline constexpr std::int32_t kNoRetryLimit = -1;
inline constexpr std::int32_t kDefaultMaxReplans = 4;

enum class NodeKind : std::uint8_t { And, Or, Action, Simple, Elementary };

inline bool isLeaf(NodeKind kind) {
  return kind == NodeKind::Simple || kind == NodeKind::Elementary;
}
std::string_view kindName(NodeKind kind);

enum class TypeKind : std::uint8_t {
  Bool,
  Int,
  Number,
  String,
  Length,
  Duration,
  Angle,
  Speed,
  Enum
};

struct Type {
  TypeKind kind = TypeKind::Int;
  EnumId enumId = kNone;  // Enum only
};

// A type's name in the language (`length`); empty for TypeKind::Enum, whose
// name is the enum's (Program::typeName).
std::string_view typeKindName(TypeKind kind);

// A typed argument value. Quantities are in SI units (m, s, rad, m/s).
struct Value {
  TypeKind kind = TypeKind::Int;
  bool boolean = false;
  std::int64_t integer = 0;     // Int
  double number = 0;            // Number and every quantity, in SI
  StringId text = kNone;        // String
  std::uint32_t enumValue = 0;  // Enum: index into the enum's values
};

struct Flag {
  StringId name;
  bool sensor = false;
  bool initial = false;
  Span span;  // the declaration
};

struct Enum {
  StringId name;
  std::vector<StringId> values;
  Span span;
};

struct Parameter {
  StringId name;
  Type type;
  bool hasDefault = false;
  Value defaultValue;
};

struct Operation {
  StringId name;
  std::uint32_t firstParameter = 0;  // into Program::parameters
  std::uint32_t parameterCount = 0;
  Span span;
};

// One argument per parameter of the operation, in parameter order, defaults
// filled in, so argument i belongs to parameter firstParameter + i.
struct Call {
  OperationId operation = kNone;
  std::uint32_t firstArgument = 0;  // into Program::arguments
};

struct Node {
  NodeKind kind = NodeKind::And;
  bool concurrencyAny = false;  // Action: `concurrency: any`
  bool replanOff = false;       // `replan: off`: no insertion under it or below it
  NodeId parent = kNone;
  NodeId firstChild = kNone;
  NodeId nextSibling = kNone;
  StringId name = kNone;  // unique among siblings: `name#2` already applied
  CondId initial = kEmpty;
  CondId during = kEmpty;
  CondId final = kEmpty;
  CondId turns = kEmpty;                    // must-true half: turn_on; must-false half: turn_off
  std::int32_t maxRetries = kNoRetryLimit;  // Or
  std::int32_t maxReplans = kDefaultMaxReplans;  // And, Or, mission, macro
  std::uint32_t timeoutMs = kNoTimeout;          // leaves
  std::uint32_t call = kNone;                    // leaves: into Program::calls
  std::uint32_t macroList = kNone;  // `macros:`: into Program::macroLists; kNone: no list
};

struct Macro {
  StringId name;
  NodeId root = kNone;  // an And node; its conditions are the macro's
  Span span;
};

struct Program {
  std::vector<std::string> strings;  // interned names; see intern()

  std::vector<Flag> flags;
  std::uint32_t flagWords = 1;  // 64-bit words per flag set

  // Condition c holds its must-be-true set at words [2c * flagWords, ...) and
  // its must-be-false set right after. Condition 0 is empty.
  std::vector<std::uint64_t> conditionWords;

  std::vector<Enum> enums;
  std::vector<Operation> operations;
  std::vector<Parameter> parameters;
  std::vector<Call> calls;
  std::vector<Value> arguments;

  std::vector<Node> nodes;
  std::vector<Span> nodeSpans;  // parallel to nodes: each node's keyword, for diagnostics
  NodeId mission = kNone;       // kNone for a macro library
  std::vector<Macro> macros;    // library order: imports first, then the file, then --library files
  // The `macros:` lists of nodes: the macros each allows, in library order.
  std::vector<std::vector<MacroId>> macroLists;

  // --- access
  std::string_view str(StringId id) const { return strings[id]; }
  const std::uint64_t* mustTrue(CondId c) const { return &conditionWords[2 * c * flagWords]; }
  const std::uint64_t* mustFalse(CondId c) const {
    return &conditionWords[(2 * c + 1) * flagWords];
  }
  bool empty(CondId c) const;
  // Calls visit(flag, value) for each literal of condition c, in flag order
  // (a flag's must-be-true literal before its must-be-false one).
  template <class Visit>
  void forEachLiteral(CondId c, Visit&& visit) const {
    const std::uint64_t* t = mustTrue(c);
    const std::uint64_t* f = mustFalse(c);
    for (FlagId flag = 0; flag < flags.size(); ++flag) {
      const std::uint64_t bit = std::uint64_t{1} << (flag % 64);
      if ((t[flag / 64] & bit) != 0) visit(flag, true);
      if ((f[flag / 64] & bit) != 0) visit(flag, false);
    }
  }
  // Whether condition c holds in `status` (flagWords words).
  bool holds(CondId c, const std::uint64_t* status) const {
    const std::uint64_t* t = mustTrue(c);
    const std::uint64_t* f = mustFalse(c);
    for (std::uint32_t w = 0; w < flagWords; ++w) {
      if ((status[w] & t[w]) != t[w] || (status[w] & f[w]) != 0) return false;
    }
    return true;
  }
  std::uint32_t conditionCount() const {
    return static_cast<std::uint32_t>(conditionWords.size() / (2 * flagWords));
  }
  std::vector<std::uint64_t> initialStatus() const;

  // --- building (used by the compiler's lowering pass)
  StringId intern(std::string_view text);
  // Adds a condition from explicit literal lists, reusing an identical one.
  CondId addCondition(const std::vector<FlagId>& mustBeTrue,
                      const std::vector<FlagId>& mustBeFalse);
  CondId addCondition(const std::uint64_t* mustBeTrue, const std::uint64_t* mustBeFalse);

  // A parameter type as the language writes it: `length`, or the enum's name.
  std::string typeName(const Type& type) const;
  // The path of a node from its root (`m/go/plan_path#2`).
  std::string path(NodeId node) const;
  std::size_t memoryBytes() const;  // heap bytes held, for the IR-size benchmark

  // Build-time indexes that make intern() and addCondition() reuse entries.
  std::unordered_map<std::string, StringId> stringIndex;
  std::unordered_multimap<std::uint64_t, CondId> conditionIndex;
};

}  // namespace marie::ir
