// The syntax tree of one source file (.plan, .macro or .world), as written:
// names are unresolved and every piece keeps its span. Produced by
// grammar::parse, consumed by the compiler, the formatter and the LSP.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "diagnostics/source.hpp"

namespace marie::ast {

struct Ident {
  std::string text;
  Span span;
};

// `!flag` or `flag`. `span` covers the `!` when there is one.
struct Literal {
  bool negated = false;
  Ident flag;
  Span span;
};

// A conjunction of literals.
struct Condition {
  std::vector<Literal> literals;
  Span span;
};

// A literal value in an argument, a default or a world rule.
struct Value {
  enum class Kind : std::uint8_t { Bool, Int, Number, String, Quantity, Name };
  Kind kind = Kind::Int;
  bool boolean = false;
  std::int64_t integer = 0;  // Int
  double number = 0;         // Number, and the magnitude of a Quantity
  std::string text;          // String (unescaped), Name (an enum value), Quantity (the unit)
  Span span;                 // the whole literal, unit included
  Span unitSpan;             // Quantity only
};

enum class ClauseKind : std::uint8_t {
  Initial,
  During,
  Final,
  TurnOn,
  TurnOff,
  MaxRetries,
  Concurrency,
  MaxReplans,
  Timeout,
};

struct Clause {
  ClauseKind kind = ClauseKind::Initial;
  Span keyword;                 // the clause's keyword, e.g. `initial`
  Span span;                    // keyword to `;`
  Condition condition;          // Initial, During, Final
  std::vector<Ident> flags;     // TurnOn, TurnOff
  Value value;                  // MaxRetries, MaxReplans (Int), Timeout (Quantity)
  bool concurrencyAny = false;  // Concurrency: `any` (true) or `all`
  Span valueSpan;               // Concurrency: the `all`/`any` word
};

struct Argument {
  Ident name;
  Value value;
};

struct Call {
  Ident operation;
  std::vector<Argument> arguments;
  Span span;  // name to `)`
};

enum class NodeKind : std::uint8_t { And, Or, Action, Simple, Elementary };

// The keyword that writes a node of this kind.
inline std::string_view keyword(NodeKind kind) {
  switch (kind) {
    case NodeKind::And:
      return "and";
    case NodeKind::Or:
      return "or";
    case NodeKind::Action:
      return "action";
    case NodeKind::Simple:
      return "simple";
    case NodeKind::Elementary:
      return "elementary";
  }
  return "and";
}

inline bool isLeaf(NodeKind kind) {
  return kind == NodeKind::Simple || kind == NodeKind::Elementary;
}

struct Node {
  NodeKind kind = NodeKind::And;
  Span keyword;                // `and`, `or`, `action`, `simple`, `elementary`
  std::optional<Ident> label;  // composites: `and go {`; leaves: `simple go: op()`
  Call call;                   // leaves only
  std::vector<Clause> clauses;
  std::vector<Node> successors;  // composites only
  bool hasBody = false;          // leaves: `{ ... }` rather than `;`
  Span span;                     // keyword to the closing `}` or `;`
};

struct Import {
  std::string path;  // unescaped
  Span keyword;
  Span pathSpan;  // the string literal, quotes included
  Span span;
};

struct FlagDeclaration {
  Ident name;
  bool initial = false;
  std::optional<Span> initialSpan;  // the `true`/`false` after `=`
};

// `flags { ... }` or `sensors { ... }`.
struct FlagBlock {
  bool sensors = false;
  Span keyword;
  std::vector<FlagDeclaration> flags;
  Span span;
};

struct EnumDeclaration {
  Span keyword;
  Ident name;
  std::vector<Ident> values;
  Span span;
};

struct Parameter {
  Ident name;
  Ident type;
  std::optional<Value> defaultValue;
};

struct OperationDeclaration {
  Span keyword;
  Ident name;
  std::vector<Parameter> parameters;
  Span span;
};

// `mission NAME { ... }` or `macro NAME { ... }`: an `and` node named NAME.
struct Tree {
  bool isMission = false;
  Span keyword;
  Ident name;
  std::vector<Clause> clauses;
  std::vector<Node> successors;
  Span span;
};

// --- Scripted worlds (`.world` files)

// `ok after 3 s @ 0.7`
struct Outcome {
  bool ok = true;
  Span word;                         // `ok` or `fail`
  std::optional<Value> after;        // a duration
  std::optional<Value> probability;  // a number in [0, 1]
  Span span;
};

// One call's outcome: alternatives separated by `|`.
struct OutcomeChoice {
  std::vector<Outcome> alternatives;
  Span span;
};

// `plan_path(target: p2) -> fail, ok;`
struct OperationRule {
  Ident operation;
  bool hasArguments =
      false;  // `op(a: v)`: matches calls with these arguments; `op` and `op()` match every call
  std::vector<Argument> arguments;
  std::vector<OutcomeChoice> sequence;  // the n-th call takes the n-th; the last repeats
  Span span;
};

// `obstacle = true` in `init:`, `at` and `on`.
struct SensorAssignment {
  Ident flag;
  bool value = false;
  Span valueSpan;
};

// `init: obstacle = false, door_open = true;`
struct InitRule {
  Span keyword;
  std::vector<SensorAssignment> assignments;
  Span span;
};

// `at 2 s: obstacle = true;` or `on drive_path + 1 s: obstacle = true;`
struct TimedRule {
  bool relative = false;  // `on OP + DURATION` when true, `at DURATION` otherwise
  Span keyword;
  std::optional<Ident> operation;  // relative only
  Value time;                      // a duration
  std::vector<SensorAssignment> assignments;
  Span span;
};

using WorldItem = std::variant<InitRule, OperationRule, TimedRule>;

struct World {
  Span keyword;
  Ident name;
  std::vector<WorldItem> items;
  Span span;
};

using Declaration =
    std::variant<Import, FlagBlock, EnumDeclaration, OperationDeclaration, Tree, World>;

// A comment as written, kept for the formatter and the LSP.
struct Comment {
  bool block = false;  // `/* */` rather than `//`
  std::string text;    // including the delimiters
  Span span;
};

struct File {
  FileId file = kNoFile;
  std::vector<Declaration> declarations;
  std::vector<Comment> comments;  // in source order
};

}  // namespace marie::ast
