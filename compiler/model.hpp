// The checked program between the passes of compiler/compile.cpp: the files in
// library order, the declarations of the one namespace, and every plan tree
// flattened into one node vector with resolved literals and calls. Each pass
// reads it and adds to it; lowering turns it into an ir::Program.
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "diagnostics/diagnostic.hpp"
#include "diagnostics/huge_pages.hpp"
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

// A name's bytes, read a word at a time: loads of 8 and 4 bytes that may
// overlap, never past the name's end.
inline std::uint64_t loadWord(const char* p) {
  std::uint64_t w;
  std::memcpy(&w, p, sizeof w);
  return w;
}
inline std::uint32_t loadHalfWord(const char* p) {
  std::uint32_t w;
  std::memcpy(&w, p, sizeof w);
  return w;
}

// The hash of a name for the open-addressing tables of names (NameTable, the
// lowering's strings, the language server's index): the name a word at a time
// (a name of 4 to 7 bytes as its first and last four, one of 1 to 3 as its
// first, middle and last byte, which with its length are the whole name),
// each word multiplied in, then a final mix that brings the high bits into
// the low ones that pick the slot.
inline std::uint64_t nameHash(std::string_view name) {
  constexpr std::uint64_t kMultiplier = 0x9e3779b97f4a7c15ull;
  const char* p = name.data();
  const std::size_t n = name.size();
  std::uint64_t h = n * kMultiplier;
  auto mixIn = [&h](std::uint64_t word) {
    h = (h ^ word) * kMultiplier;
    h ^= h >> 32;
  };
  if (n >= 8) {
    for (std::size_t i = 0; i + 8 < n; i += 8) mixIn(loadWord(p + i));
    mixIn(loadWord(p + n - 8));
  } else if (n >= 4) {
    mixIn(loadHalfWord(p) | std::uint64_t{loadHalfWord(p + n - 4)} << 32);
  } else if (n > 0) {
    mixIn(static_cast<unsigned char>(p[0]) |
          static_cast<unsigned>(static_cast<unsigned char>(p[n / 2])) << 8 |
          static_cast<unsigned>(static_cast<unsigned char>(p[n - 1])) << 16);
  }
  h *= 0xff51afd7ed558ccdull;
  return h ^ (h >> 29);
}

// Whether two names are the same text. Names are short: words compared
// inline (as nameHash reads them) cost less than a call to memcmp.
inline bool sameText(std::string_view a, std::string_view b) {
  const std::size_t n = a.size();
  if (n != b.size()) return false;
  const char* p = a.data();
  const char* q = b.data();
  if (n >= 8) {
    for (std::size_t i = 0; i + 8 < n; i += 8) {
      if (loadWord(p + i) != loadWord(q + i)) return false;
    }
    return loadWord(p + n - 8) == loadWord(q + n - 8);
  }
  if (n >= 4)
    return loadHalfWord(p) == loadHalfWord(q) && loadHalfWord(p + n - 4) == loadHalfWord(q + n - 4);
  return n == 0 || (p[0] == q[0] && p[n / 2] == q[n / 2] && p[n - 1] == q[n - 1]);
}

// A name of one to eight bytes as one word which, with the name's length, is
// the whole name: its first and last four bytes (which overlap below eight),
// or for one to three its first, middle and last byte, as nameHash reads them.
inline std::uint64_t shortNameWord(const char* p, std::size_t n) {
  if (n == 8) return loadWord(p);
  if (n >= 4) return loadHalfWord(p) | std::uint64_t{loadHalfWord(p + n - 4)} << 32;
  return static_cast<unsigned char>(p[0]) |
         static_cast<unsigned>(static_cast<unsigned char>(p[n / 2])) << 8 |
         static_cast<unsigned>(static_cast<unsigned char>(p[n - 1])) << 16;
}

// The one namespace of a program: each name (a view of the sources, never
// copied) to its symbol, in one open-addressing table of power-of-two size,
// so that a lookup reads the name once and probes adjacent slots. A name of
// up to eight bytes is kept as its word (shortNameWord): a slot whose word
// and length are the name's holds it, with no compare of the text; a longer
// name is kept as its hash, and its text compared.
class NameTable {
 public:
  // The symbol declared as `name`, or null.
  const Symbol* find(std::string_view name) const {
    if (slots_.empty()) return nullptr;
    const std::size_t n = name.size();
    std::uint64_t k = key(name);
    for (std::size_t i = index(k, n);; i = (i + 1) & mask_) {
      const Slot& slot = slots_[i];
      if (!slot.used) return nullptr;
      if (slot.key == k && slot.name.size() == n && (n <= 8 || sameText(slot.name, name)))
        return &slot.symbol;
    }
  }
  // Enters `name` as `symbol`, unless it is there already: then the first
  // declaration is returned, with false.
  std::pair<Symbol*, bool> tryEmplace(std::string_view name, const Symbol& symbol) {
    if (2 * (count_ + 1) > slots_.size()) grow();
    const std::size_t n = name.size();
    std::uint64_t k = key(name);
    std::size_t i = index(k, n);
    for (; slots_[i].used; i = (i + 1) & mask_) {
      const Slot& slot = slots_[i];
      if (slot.key == k && slot.name.size() == n && (n <= 8 || sameText(slot.name, name)))
        return {&slots_[i].symbol, false};
    }
    slots_[i] = Slot{name, symbol, k, true};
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
    std::uint64_t key = 0;  // shortNameWord, or nameHash past eight bytes
    bool used = false;
  };

  static std::uint64_t key(std::string_view name) {
    const std::size_t n = name.size();
    if (n == 0) return 0;
    return n <= 8 ? shortNameWord(name.data(), n) : nameHash(name);
  }
  // The first slot to probe: the high bits of a multiplicative hash of the
  // key and the length.
  std::size_t index(std::uint64_t k, std::size_t n) const {
    return static_cast<std::size_t>(((k ^ n) * 0x9e3779b97f4a7c15ull) >> shift_);
  }
  void grow() {
    std::vector<Slot> old = std::move(slots_);
    slots_.assign(old.empty() ? 64 : 2 * old.size(), Slot{});
    mask_ = slots_.size() - 1;
    shift_ = 64 - static_cast<unsigned>(std::countr_zero(slots_.size()));
    count_ = 0;
    for (const Slot& slot : old) {
      if (slot.used) tryEmplace(slot.name, slot.symbol);
    }
  }

  std::vector<Slot> slots_;
  std::size_t mask_ = 0;  // the size of slots_ less one
  unsigned shift_ = 64;   // 64 less the bits of mask_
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

// A resolved literal; `flag` is kNone when the name is undeclared. Sixteen
// bytes: the span's file shares a word with the sign.
struct Literal {
  Literal() : file_(kNoFile31), negated(false) {}
  Literal(ir::FlagId flag, bool negated, Span span)
      : flag(flag),
        begin_(span.begin),
        end_(span.end),
        file_(span.file < kNoFile31 ? span.file : kNoFile31),
        negated(negated) {}

  // The literal, `!` included; a turn-list entry's name.
  Span span() const { return Span{file_ == kNoFile31 ? kNoFile : file_, begin_, end_}; }

  ir::FlagId flag = ir::kNone;

 private:
  static constexpr std::uint32_t kNoFile31 = 0x7fffffffu;  // a file id past 31 bits is not kept
  std::uint32_t begin_ = 0;
  std::uint32_t end_ = 0;
  std::uint32_t file_ : 31;

 public:
  bool negated : 1;
};

static_assert(sizeof(Literal) == 16);

struct LiteralRange {
  std::uint32_t begin = 0;
  std::uint32_t end = 0;
  std::uint32_t size() const { return end - begin; }
  bool empty() const { return begin == end; }
};

// The parts of a node's literals, in the order they follow each other in
// Model::literals.
enum class LiteralPart : std::uint8_t { Initial, During, Final, TurnOn, TurnOff };

// One node of a plan tree, in preorder, with what name resolution found: its
// links, its resolved literals, counts and call. The rest (its clauses, its
// keyword, its names) is read from the syntax tree. Forty bytes: what most
// nodes lack is implied or kept apart, and read through the Model.
// - Its successors follow it: the first is the next node, when that node's
//   parent is this one (Model::firstChild); its tree is found from the roots
//   (Model::treeOf).
// - Its literals are one block of Model::literals, from `literals` up to the
//   next node's: its `initial`, `during`, `final`, `turn_on` and `turn_off`
//   in that order, with where each of the first four ends in `ends`,
//   counted from `literals` (the last takes the rest). A node whose first
//   four parts hold more than 254 literals has its ends in Model::wideEnds.
// - `max_retries:`, `max_replans:` and `timeout:` are in Model::limits, for
//   the nodes whose clauseKinds has their bit (Model::limitsOf).
struct CheckedNode {
  const ast::Node* ast = nullptr;  // null for a mission or macro root
  ir::NodeId parent = ir::kNone;
  ir::NodeId nextSibling = ir::kNone;
  // The nearest ancestor in the same tree whose `during` is not empty: the
  // walk up to every `during` that holds while this node runs.
  ir::NodeId enclosingDuring = ir::kNone;
  std::uint32_t literals = 0;             // its first literal in Model::literals
  ir::OperationId operation = ir::kNone;  // leaves whose call resolved
  std::uint32_t firstArgument = 0;        // into Model::arguments, one per parameter
  // The kinds of its clauses, bit `1 << ClauseKind`: the passes that judge
  // a few kinds of clause skip the nodes that have none of them.
  std::uint16_t clauseKinds = 0;
  ir::NodeKind kind = ir::NodeKind::And;
  bool concurrencyAny = false;
  // The ends of its initial, during, final and turn_on; kWideEnds: in Model::wideEnds.
  std::uint8_t ends[4] = {};
};

inline constexpr std::uint8_t kWideEnds = 255;

// The ends of the first four parts of a node whose literals do not fit in
// CheckedNode::ends, counted from its first literal.
struct WideEnds {
  ir::NodeId node = ir::kNone;
  std::uint32_t ends[4] = {};
};

// The counts and the timeout of a node that has a `max_retries:`,
// `max_replans:` or `timeout:` clause.
struct NodeLimits {
  ir::NodeId node = ir::kNone;
  std::int32_t maxRetries = ir::kNoRetryLimit;
  std::int32_t maxReplans = ir::kDefaultMaxReplans;
  std::uint32_t timeoutMs = ir::kNoTimeout;
};

// A resolved argument in sixteen bytes: an ir::Value holds only the field of
// its kind (compiler/values.cpp), so the number and the integer share a word,
// and the string and the enum value another.
struct ResolvedValue {
  ir::TypeKind kind = ir::TypeKind::Int;
  bool boolean = false;
  std::uint32_t small = 0;  // String: the text (a StringId); Enum: the value's index
  std::uint64_t bits = 0;   // Int: the integer; Number and quantities: the double's bits

  static ResolvedValue of(const ir::Value& value) {
    ResolvedValue out;
    out.kind = value.kind;
    out.boolean = value.boolean;
    if (value.kind == ir::TypeKind::String) {
      out.small = value.text;
    } else if (value.kind == ir::TypeKind::Enum) {
      out.small = value.enumValue;
    } else if (value.kind == ir::TypeKind::Int) {
      out.bits = static_cast<std::uint64_t>(value.integer);
    } else {
      std::memcpy(&out.bits, &value.number, sizeof out.bits);
    }
    return out;
  }
  ir::Value value() const {
    ir::Value out;
    out.kind = kind;
    out.boolean = boolean;
    if (kind == ir::TypeKind::String) {
      out.text = small;
    } else if (kind == ir::TypeKind::Enum) {
      out.enumValue = small;
    } else if (kind == ir::TypeKind::Int) {
      out.integer = static_cast<std::int64_t>(bits);
    } else {
      std::memcpy(&out.number, &bits, sizeof bits);
    }
    return out;
  }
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

  LargeVector<CheckedNode> nodes;
  std::vector<std::uint8_t> flagUsed;  // per flag: whether a literal names it (resolveTrees)
  std::uint32_t maxDepth = 0;          // of a node below its tree's root (the root is at 0)
  LargeVector<Literal> literals;
  std::vector<WideEnds> wideEnds;        // in node order
  std::vector<NodeLimits> limits;        // in node order
  LargeVector<ResolvedValue> arguments;  // string values index `strings`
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

  // The accessors below take a node of `nodes` itself, never a copy: its id
  // and the node after it are found from its address.
  ir::NodeId idOf(const CheckedNode& node) const {
    return static_cast<ir::NodeId>(&node - nodes.data());
  }
  // Its first successor, or kNone.
  ir::NodeId firstChild(ir::NodeId n) const {
    return n + 1 < nodes.size() && nodes[n + 1].parent == n ? n + 1 : ir::kNone;
  }
  ir::NodeId firstChild(const CheckedNode& node) const { return firstChild(idOf(node)); }
  // The mission or macro a node belongs to: the last tree whose root is not after it.
  std::uint32_t treeOf(ir::NodeId n) const {
    auto after = std::upper_bound(trees.begin(), trees.end(), n,
                                  [](ir::NodeId id, const TreeSymbol& t) { return id < t.root; });
    return static_cast<std::uint32_t>(after - trees.begin() - 1);
  }

  // One part of a node's literals.
  LiteralRange part(const CheckedNode& node, LiteralPart which) const {
    auto k = static_cast<unsigned>(which);
    if (node.ends[0] == kWideEnds) return widePart(node, k);
    std::uint32_t first = node.literals;
    return {k == 0 ? first : first + node.ends[k - 1],
            k < 4 ? first + node.ends[k] : literalsEnd(node)};
  }
  // All five parts at once, for a pass that reads most of them.
  struct NodeLiterals {
    std::uint32_t bounds[6];  // where each part begins, then where the last ends
    LiteralRange operator[](LiteralPart which) const {
      auto k = static_cast<unsigned>(which);
      return {bounds[k], bounds[k + 1]};
    }
    LiteralRange turns() const { return {bounds[3], bounds[5]}; }
  };
  NodeLiterals literalsOf(const CheckedNode& node) const {
    NodeLiterals out;
    out.bounds[0] = node.literals;
    if (node.ends[0] == kWideEnds) {
      for (unsigned k = 0; k < 4; ++k) out.bounds[k + 1] = widePart(node, k).end;
    } else {
      for (unsigned k = 0; k < 4; ++k) out.bounds[k + 1] = node.literals + node.ends[k];
    }
    out.bounds[5] = literalsEnd(node);
    return out;
  }
  // Whether a node has any literal: most nodes have none.
  bool hasLiterals(const CheckedNode& node) const { return node.literals != literalsEnd(node); }
  // Both turn lists, turn_on's then turn_off's: the flags a node writes.
  LiteralRange turns(const CheckedNode& node) const {
    return {part(node, LiteralPart::TurnOn).begin, literalsEnd(node)};
  }
  LiteralRange initial(const CheckedNode& node) const { return part(node, LiteralPart::Initial); }
  LiteralRange during(const CheckedNode& node) const { return part(node, LiteralPart::During); }
  LiteralRange final(const CheckedNode& node) const { return part(node, LiteralPart::Final); }
  LiteralRange turnOn(const CheckedNode& node) const { return part(node, LiteralPart::TurnOn); }
  LiteralRange turnOff(const CheckedNode& node) const { return part(node, LiteralPart::TurnOff); }

  // `max_retries:`, `max_replans:` and `timeout:` of a node, the defaults
  // when it has none of them.
  NodeLimits limitsOf(const CheckedNode& node) const {
    if ((node.clauseKinds & kLimitClauses) == 0) return NodeLimits{};
    ir::NodeId id = idOf(node);
    auto it = std::lower_bound(limits.begin(), limits.end(), id,
                               [](const NodeLimits& l, ir::NodeId n) { return l.node < n; });
    return it != limits.end() && it->node == id ? *it : NodeLimits{};
  }

  bool isMacroTree(std::uint32_t tree) const { return !trees[tree].ast->isMission; }
  // The clauses of a node, or of the mission or macro at a root.
  ast::List<ast::Clause> clausesOf(const CheckedNode& node) const {
    return node.ast ? node.ast->clauses : trees[treeOf(idOf(node))].ast->clauses;
  }
  // `and`, `simple`, ...; `mission` or `macro` at a root.
  Span keywordOf(const CheckedNode& node) const {
    return node.ast ? node.ast->keyword() : trees[treeOf(idOf(node))].ast->keyword;
  }

  // The clauses whose values are in `limits`.
  static constexpr std::uint16_t kLimitClauses =
      (1u << static_cast<unsigned>(ast::ClauseKind::MaxRetries)) |
      (1u << static_cast<unsigned>(ast::ClauseKind::MaxReplans)) |
      (1u << static_cast<unsigned>(ast::ClauseKind::Timeout));

 private:
  // Where a node's block of literals ends: where the next node's begins.
  std::uint32_t literalsEnd(const CheckedNode& node) const {
    const CheckedNode* next = &node + 1;
    return next != std::to_address(nodes.end()) ? next->literals
                                                : static_cast<std::uint32_t>(literals.size());
  }
  LiteralRange widePart(const CheckedNode& node, unsigned k) const {
    ir::NodeId id = idOf(node);
    const WideEnds& wide =
        *std::lower_bound(wideEnds.begin(), wideEnds.end(), id,
                          [](const WideEnds& w, ir::NodeId n) { return w.node < n; });
    std::uint32_t first = node.literals;
    return {k == 0 ? first : first + wide.ends[k - 1],
            k < 4 ? first + wide.ends[k] : literalsEnd(node)};
  }
};

static_assert(sizeof(CheckedNode) <= 40, "a node of a large plan: keep it small");
static_assert(sizeof(ResolvedValue) == 16);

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
