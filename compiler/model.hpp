// The checked program between the passes of compiler/compile.cpp: the files in
// library order, the declarations of the one namespace, and every plan tree
// flattened into one node vector with resolved literals and calls. Each pass
// reads it and adds to it; lowering turns it into an ir::Program.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "diagnostics/diagnostic.hpp"
#include "grammar/ast.hpp"
#include "ir/ir.hpp"

namespace marie::compiler {

// A loaded and parsed source file.
struct LoadedFile {
  const ast::File* ast = nullptr;
  bool isRoot = false;     // the file named on the command line
  bool isLibrary = false;  // a --library file or one of its imports
  bool isPlan = false;     // a `.plan` root: holds exactly one mission
  bool isWorld = false;    // a `.world` file
};

enum class SymbolKind : std::uint8_t { Flag, Enum, Operation, Macro, Mission };

struct Symbol {
  SymbolKind kind;
  std::uint32_t index;  // into the vector of its kind
  Span name;            // where it is declared
};

struct FlagSymbol {
  std::string_view name;
  bool sensor = false;
  bool initial = false;
  bool inRoot = false;
  Span span;
};

struct EnumSymbol {
  std::string_view name;
  std::vector<std::string_view> values;
  bool inRoot = false;
  bool builtin = false;
  Span span;
};

struct ParameterSymbol {
  std::string_view name;
  ir::Type type;
  bool typeKnown = false;  // false when the type name is undeclared
  bool hasDefault = false;
  ir::Value defaultValue;
  Span span;
};

struct OperationSymbol {
  std::string_view name;
  std::uint32_t firstParameter = 0;  // into Model::parameters
  std::uint32_t parameterCount = 0;
  Span span;
};

// A mission or a macro: the root of one plan tree.
struct TreeSymbol {
  const ast::Tree* ast = nullptr;
  bool inRoot = false;
  ir::NodeId root = ir::kNone;  // into Model::nodes, set by resolveTrees
};

// A resolved literal; `flag` is kNone when the name is undeclared.
struct Literal {
  ir::FlagId flag = ir::kNone;
  bool negated = false;
  Span span;  // the literal, `!` included; a turn-list entry's name
};

struct LiteralRange {
  std::uint32_t begin = 0;
  std::uint32_t end = 0;
  std::uint32_t size() const { return end - begin; }
  bool empty() const { return begin == end; }
};

// One node of a plan tree, in preorder: a node's subtree is [id, subtreeEnd).
struct CheckedNode {
  ir::NodeKind kind = ir::NodeKind::And;
  bool concurrencyAny = false;
  const ast::Node* ast = nullptr;  // null for a mission or macro root
  std::uint32_t tree = 0;          // into Model::trees
  ir::NodeId parent = ir::kNone;
  ir::NodeId firstChild = ir::kNone;
  ir::NodeId nextSibling = ir::kNone;
  ir::NodeId subtreeEnd = 0;
  LiteralRange initial, during, final, turnOn, turnOff;  // into Model::literals
  std::int32_t maxRetries = ir::kNoRetryLimit;
  std::int32_t maxReplans = ir::kDefaultMaxReplans;
  std::uint32_t timeoutMs = ir::kNoTimeout;
  ir::OperationId operation = ir::kNone;  // leaves whose call resolved
  std::uint32_t firstArgument = 0;        // into Model::arguments, one per parameter
  Span keyword;
  const ast::List<ast::Clause>* clauses = nullptr;  // the node's or the tree's
};

// The planner bounds of one node (docs/reference.md, "Planner bounds"), from
// its `replan:` and `macros:` clauses; set by checkPlannerBounds.
struct PlannerBound {
  ir::NodeId node = ir::kNone;
  bool replanOff = false;
  bool hasMacroList = false;
  std::vector<ir::MacroId> macros;  // hasMacroList: the listed macros, by IR macro id, each once
};

struct Model {
  std::vector<LoadedFile> files;  // library order: imports first, then the root, then libraries
  const ast::File* root = nullptr;

  std::unordered_map<std::string_view, Symbol> names;  // the one namespace of the program
  std::vector<FlagSymbol> flags;
  std::vector<EnumSymbol> enums;  // the built-in `side` first
  std::vector<OperationSymbol> operations;
  std::vector<ParameterSymbol> parameters;
  std::vector<TreeSymbol> trees;  // the mission (if any) first, then macros in library order
  bool hasMission = false;

  std::vector<CheckedNode> nodes;
  std::vector<Literal> literals;
  std::vector<ir::Value> arguments;  // string values index `strings`
  std::vector<std::string_view> strings;

  // Whether a pass could not resolve every flag name; later analyses that
  // would only repeat the error (reachability) are skipped then.
  bool unresolvedFlags = false;

  // The nodes that have a `replan:` or `macros:` clause, in node order.
  std::vector<PlannerBound> plannerBounds;

  const Literal* begin(LiteralRange r) const { return literals.data() + r.begin; }
  const Literal* end(LiteralRange r) const { return literals.data() + r.end; }
  bool isMacroTree(std::uint32_t tree) const { return !trees[tree].ast->isMission; }
};

// `!name` or `name`, for messages.
std::string literalText(const Model& model, const Literal& literal);

}  // namespace marie::compiler
