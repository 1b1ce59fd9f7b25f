// The checked program between the passes of compiler/compile.cpp: the files in
// library order, the declarations of the one namespace, and every plan tree
// flattened into one node vector with resolved literals and calls. Each pass
// reads it and adds to it; lowering turns it into an ir::Program.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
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

// The hash of a name for the open-addressing tables of names (NameTable, the
// lowering's strings, the language server's index): FNV-1a, then a final mix
// of the high bits into the low ones that pick the slot.
inline std::uint64_t nameHash(std::string_view name) {
  std::uint64_t h = 14695981039346656037ull;
  for (char c : name) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  return h ^ (h >> 29);
}

// Whether two names are the same text. Names are short: a loop the compiler
// inlines costs less than a call to memcmp.
inline bool sameText(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i]) return false;
  }
  return true;
}

// The one namespace of a program: each name (a view of the sources, never
// copied) to its symbol, in one open-addressing table of power-of-two size,
// so that a lookup hashes the name once and probes adjacent slots.
class NameTable {
 public:
  // The symbol declared as `name`, or null.
  const Symbol* find(std::string_view name) const {
    if (slots_.empty()) return nullptr;
    std::uint32_t h = hash(name);
    for (std::size_t i = h & mask_;; i = (i + 1) & mask_) {
      const Slot& slot = slots_[i];
      if (!slot.used) return nullptr;
      if (slot.hash == h && sameText(slot.name, name)) return &slot.symbol;
    }
  }
  // Enters `name` as `symbol`, unless it is there already: then the first
  // declaration is returned, with false.
  std::pair<Symbol*, bool> tryEmplace(std::string_view name, const Symbol& symbol) {
    if (2 * (count_ + 1) > slots_.size()) grow();
    std::uint32_t h = hash(name);
    std::size_t i = h & mask_;
    for (; slots_[i].used; i = (i + 1) & mask_) {
      if (slots_[i].hash == h && sameText(slots_[i].name, name)) return {&slots_[i].symbol, false};
    }
    slots_[i] = Slot{name, symbol, h, true};
    ++count_;
    return {&slots_[i].symbol, true};
  }
  // Calls `f(symbol)` for every symbol, in no particular order.
  template <typename F>
  void forEach(F f) {
    for (Slot& slot : slots_) {
      if (slot.used) f(slot.symbol);
    }
  }

 private:
  struct Slot {
    std::string_view name;
    Symbol symbol{};
    std::uint32_t hash = 0;  // compared before the text: most probes end there
    bool used = false;
  };

  static std::uint32_t hash(std::string_view name) {
    return static_cast<std::uint32_t>(nameHash(name));
  }
  void grow() {
    std::vector<Slot> old = std::move(slots_);
    slots_.assign(old.empty() ? 64 : 2 * old.size(), Slot{});
    mask_ = slots_.size() - 1;
    count_ = 0;
    for (const Slot& slot : old) {
      if (slot.used) tryEmplace(slot.name, slot.symbol);
    }
  }

  std::vector<Slot> slots_;
  std::size_t mask_ = 0;  // the size of slots_ less one
  std::size_t count_ = 0;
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

// One node of a plan tree, in preorder, with what name resolution found: its
// links, its resolved literals, counts and call. The rest (its clauses, its
// keyword, its names) is read from the syntax tree.
struct CheckedNode {
  ir::NodeKind kind = ir::NodeKind::And;
  bool concurrencyAny = false;
  // The kinds of its clauses, bit `1 << ClauseKind`: the passes that judge
  // a few kinds of clause skip the nodes that have none of them.
  std::uint16_t clauseKinds = 0;
  const ast::Node* ast = nullptr;  // null for a mission or macro root
  std::uint32_t tree = 0;          // into Model::trees
  ir::NodeId parent = ir::kNone;
  ir::NodeId firstChild = ir::kNone;
  ir::NodeId nextSibling = ir::kNone;
  // The nearest ancestor in the same tree whose `during` is not empty: the
  // walk up to every `during` that holds while this node runs.
  ir::NodeId enclosingDuring = ir::kNone;
  LiteralRange initial, during, final, turnOn, turnOff;  // into Model::literals
  std::int32_t maxRetries = ir::kNoRetryLimit;
  std::int32_t maxReplans = ir::kDefaultMaxReplans;
  std::uint32_t timeoutMs = ir::kNoTimeout;
  ir::OperationId operation = ir::kNone;  // leaves whose call resolved
  std::uint32_t firstArgument = 0;        // into Model::arguments, one per parameter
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

  NameTable names;  // the one namespace of the program
  std::vector<FlagSymbol> flags;
  std::vector<EnumSymbol> enums;  // the built-in `side` first
  std::vector<OperationSymbol> operations;
  std::vector<ParameterSymbol> parameters;
  std::vector<TreeSymbol> trees;  // the mission (if any) first, then macros in library order
  bool hasMission = false;

  std::vector<CheckedNode> nodes;
  std::vector<std::uint8_t> flagUsed;  // per flag: whether a literal names it (resolveTrees)
  std::uint32_t maxDepth = 0;          // of a node below its tree's root (the root is at 0)
  std::vector<Literal> literals;
  std::vector<ir::Value> arguments;  // string values index `strings`
  std::vector<std::string_view> strings;

  // Whether a pass could not resolve every flag name; later analyses that
  // would only repeat the error (reachability) are skipped then.
  bool unresolvedFlags = false;

  // The nodes that have a `replan:` or `macros:` clause, in node order: their
  // ids, as resolveTrees found them, and their bounds, set by checkPlannerBounds.
  std::vector<ir::NodeId> boundedNodes;
  std::vector<PlannerBound> plannerBounds;

  const Literal* begin(LiteralRange r) const { return literals.data() + r.begin; }
  const Literal* end(LiteralRange r) const { return literals.data() + r.end; }
  bool isMacroTree(std::uint32_t tree) const { return !trees[tree].ast->isMission; }
  // The clauses of a node, or of the mission or macro at a root.
  ast::List<ast::Clause> clausesOf(const CheckedNode& node) const {
    return node.ast ? node.ast->clauses : trees[node.tree].ast->clauses;
  }
  // `and`, `simple`, ...; `mission` or `macro` at a root.
  Span keywordOf(const CheckedNode& node) const {
    return node.ast ? node.ast->keyword() : trees[node.tree].ast->keyword;
  }
};

// The bit of a clause kind in CheckedNode::clauseKinds.
constexpr std::uint16_t clauseBit(ast::ClauseKind kind) {
  return static_cast<std::uint16_t>(1u << static_cast<unsigned>(kind));
}

// The IR's kind of a node written with `kind`.
inline ir::NodeKind irKind(ast::NodeKind kind) {
  switch (kind) {
    case ast::NodeKind::And:
      return ir::NodeKind::And;
    case ast::NodeKind::Or:
      return ir::NodeKind::Or;
    case ast::NodeKind::Action:
      return ir::NodeKind::Action;
    case ast::NodeKind::Simple:
      return ir::NodeKind::Simple;
    case ast::NodeKind::Elementary:
      return ir::NodeKind::Elementary;
  }
  return ir::NodeKind::And;
}

// `!name` or `name`, for messages.
std::string literalText(const Model& model, const Literal& literal);

}  // namespace marie::compiler
