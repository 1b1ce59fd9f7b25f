// Name resolution: every mission and macro tree flattened into Model::nodes
// in preorder, with flags resolved in conditions and turn lists, and each
// leaf's call resolved to its operation with one typed argument per parameter;
// each node's structure and conditions are checked as it is made.
#include <fmt/format.h>

#include "compiler/passes.hpp"
#include "compiler/values.hpp"

namespace marie::compiler {
namespace {

class Resolver {
 public:
  Resolver(Model& model, Diagnostics& diags) : model_(model), diags_(diags) {}

  void run() {
    for (const FlagSymbol& flag : model_.flags) flagNames_.push_back(flag.name);
    model_.flagUsed.assign(model_.flags.size(), 0);
    for (const OperationSymbol& op : model_.operations) operationNames_.push_back(op.name);
    // Sized up front from what the parser counted as it built the trees
    // (the arguments that defaults add grow past it): a
    // vector that grows copies itself, and one reserved for more than it
    // comes to hold keeps the rest of its last huge page resident.
    ast::File::Counts room;
    room.nodes = model_.trees.size();
    for (const LoadedFile& file : model_.files) {
      room.nodes += file.ast->counts.nodes;
      room.literals += file.ast->counts.literals;
      room.arguments += file.ast->counts.arguments;
    }
    model_.nodes.reserve(room.nodes);
    model_.literals.reserve(room.literals);
    model_.arguments.reserve(room.arguments);
    for (std::uint32_t t = 0; t < model_.trees.size(); ++t) {
      const ast::Tree& tree = *model_.trees[t].ast;
      // Set first: Model::treeOf finds a root's tree while it is checked.
      model_.trees[t].root = static_cast<ir::NodeId>(model_.nodes.size());
      ir::NodeId root = addNode(ir::NodeKind::And, nullptr, tree.clauses, ir::kNone, DuringMask{});
      addSuccessors(root, tree.successors, 1, DuringMask{});
    }
    releaseUnusedCapacity(model_.nodes);
    releaseUnusedCapacity(model_.literals);
    releaseUnusedCapacity(model_.arguments);
  }

 private:
  // The flags that the `during` of a node's ancestors require true and
  // false, as bits `1 << flag % 64`: an `initial` literal none of whose bits
  // is set cannot contradict them, and is not looked up along them.
  struct DuringMask {
    std::uint64_t required[2] = {0, 0};  // [0]: required true, [1]: required false
  };

  void addToMask(DuringMask& mask, LiteralRange during) const {
    for (const Literal* l = model_.begin(during); l != model_.end(during); ++l) {
      if (l->flag != ir::kNone)
        mask.required[l->negated ? 1 : 0] |= std::uint64_t{1} << (l->flag % 64);
    }
  }

  bool mayClash(const DuringMask& inherited, LiteralRange initial) const {
    for (const Literal* l = model_.begin(initial); l != model_.end(initial); ++l) {
      // `!a` clashes with a `during` that requires `a`, and `a` with one that requires `!a`.
      if (l->flag != ir::kNone &&
          (inherited.required[l->negated ? 0 : 1] >> (l->flag % 64) & 1u) != 0)
        return true;
    }
    return false;
  }

  // `inherited` is the mask of the durings of its ancestors.
  ir::NodeId addNode(ir::NodeKind kind, const ast::Node* ast, ast::List<ast::Clause> clauses,
                     ir::NodeId parent, const DuringMask& inherited) {
    auto id = static_cast<ir::NodeId>(model_.nodes.size());
    CheckedNode& node = model_.nodes.emplace_back();
    node.kind = kind;
    node.ast = ast;
    node.parent = parent;
    node.literals = static_cast<std::uint32_t>(model_.literals.size());
    if (parent != ir::kNone) {
      const CheckedNode& up = model_.nodes[parent];
      node.enclosingDuring = model_.during(up).empty() ? up.enclosingDuring : parent;
    }
    judged_ = false;
    for (const ast::Clause& clause : clauses) {
      node.clauseKinds |= clauseBit(clause.kind);
      applyClause(node, clause, limits_);
    }
    Model::NodeLiterals parts;
    bool hasLiterals = storeLiterals(id, node, parts);
    if (node.clauseKinds & Model::kLimitClauses) {
      limits_.node = id;
      model_.limits.push_back(limits_);
      limits_ = NodeLimits{};
    }
    if (node.clauseKinds &
        (clauseBit(ast::ClauseKind::Replan) | clauseBit(ast::ClauseKind::Macros)))
      model_.boundedNodes.push_back(id);
    if (ast && ir::isLeaf(kind)) resolveCall(id, ast->call());
    // Its parent and the enclosing durings are resolved already: the checks
    // of one node run while it is at hand (passes.hpp), called only for the
    // nodes in which they can find something.
    if (mayReportStructure(model_, node, judged_)) checkNodeStructure(model_, node, diags_);
    if (!hasLiterals) return id;  // most nodes: no condition to check
    bool initialMayClash =
        node.enclosingDuring != ir::kNone && mayClash(inherited, parts[LiteralPart::Initial]);
    if (mayReportConditions(model_, parts, initialMayClash))
      checkNodeConditions(model_, node, parts, initialMayClash, diags_);
    return id;
  }

  // `above` is the mask of the durings of the parent's ancestors.
  void addSuccessors(ir::NodeId parent, ast::List<ast::Node> successors, std::uint32_t depth,
                     const DuringMask& above) {
    if (successors.empty()) return;
    if (depth > model_.maxDepth) model_.maxDepth = depth;
    DuringMask inherited = above;
    addToMask(inherited, model_.during(model_.nodes[parent]));
    ir::NodeId previous = ir::kNone;
    for (const ast::Node& successor : successors) {
      // The first successor is the node after its parent (Model::firstChild).
      ir::NodeId id =
          addNode(irKind(successor.kind), &successor, successor.clauses, parent, inherited);
      if (previous != ir::kNone) model_.nodes[previous].nextSibling = id;
      previous = id;
      addSuccessors(id, successor.successors(), depth + 1, inherited);
    }
  }

  // `node` is the last of Model::nodes: no node is added while its clauses
  // are read, so nothing moves it.
  void applyClause(CheckedNode& node, const ast::Clause& clause, NodeLimits& limits) {
    switch (clause.kind) {
      case ast::ClauseKind::Initial:
        resolveCondition(clause.condition(), LiteralPart::Initial);
        break;
      case ast::ClauseKind::During:
        resolveCondition(clause.condition(), LiteralPart::During);
        break;
      case ast::ClauseKind::Final:
        resolveCondition(clause.condition(), LiteralPart::Final);
        break;
      case ast::ClauseKind::TurnOn:
        resolveFlagList(clause.flags(), false, LiteralPart::TurnOn);
        break;
      case ast::ClauseKind::TurnOff:
        resolveFlagList(clause.flags(), true, LiteralPart::TurnOff);
        break;
      // checkNodeStructure is called for the clauses it may report
      // (compiler/structure.cpp): one on a node that may not have it, a
      // count that is not positive, a negative timeout.
      case ast::ClauseKind::MaxRetries:
        limits.maxRetries = clampCount(clause.value().integer());
        if (node.kind != ir::NodeKind::Or || !countAtLeast(clause.value(), 1)) judged_ = true;
        break;
      case ast::ClauseKind::MaxReplans:
        limits.maxReplans = clampCount(clause.value().integer());
        if ((node.kind != ir::NodeKind::And && node.kind != ir::NodeKind::Or) ||
            !countAtLeast(clause.value(), 0))
          judged_ = true;
        break;
      case ast::ClauseKind::Concurrency:
        node.concurrencyAny = clause.concurrencyAny;
        if (node.kind != ir::NodeKind::Action) judged_ = true;
        break;
      case ast::ClauseKind::Timeout: {
        if (!ir::isLeaf(node.kind) || !(clause.value().number() >= 0)) judged_ = true;
        ir::Value duration;
        bool converted =
            convertValue(model_, clause.value(), ir::Type{ir::TypeKind::Duration, ir::kNone},
                         "timeout", diags_, duration);
        if (converted && duration.number >= 0) {
          double ms = duration.number * 1000.0 + 0.5;
          limits.timeoutMs = ms >= static_cast<double>(ir::kNoTimeout)
                                 ? ir::kNoTimeout - 1
                                 : static_cast<std::uint32_t>(ms);
        }
        break;
      }
      case ast::ClauseKind::Replan:
      case ast::ClauseKind::Macros:
        break;  // checkPlannerBounds (compiler/bounds.cpp)
    }
  }

  // Whether `value` is an integer of at least `least`.
  static bool countAtLeast(const ast::Value& value, std::int64_t least) {
    return value.kind == ast::Value::Kind::Int && value.integer() >= least;
  }

  // A negative count is reported by the structure pass; it is stored as 0.
  static std::int32_t clampCount(std::int64_t value) {
    if (value < 0) return 0;
    return value > INT32_MAX ? INT32_MAX : static_cast<std::int32_t>(value);
  }

  // A clause's literals are resolved and appended in the order of the
  // clauses; storeLiterals puts them in the order of the parts when the
  // clauses were not (a later clause of the same kind replaces an earlier one).
  void resolveCondition(const ast::Condition& condition, LiteralPart part) {
    unsigned k = beginPart(part);
    for (const ast::Literal& literal : condition.literals) {
      model_.literals.push_back(
          Literal{resolveFlag(literal.flag), literal.negated(), literal.span()});
    }
    partEnd_[k] = static_cast<std::uint32_t>(model_.literals.size());
  }

  // A turn list as literals: `turn_on: a` sets `a`, `turn_off: a` sets `!a`.
  void resolveFlagList(ast::List<ast::Ident> flags, bool off, LiteralPart part) {
    unsigned k = beginPart(part);
    for (const ast::Ident& flag : flags) {
      model_.literals.push_back(Literal{resolveFlag(flag), off, flag.span});
    }
    partEnd_[k] = static_cast<std::uint32_t>(model_.literals.size());
  }

  unsigned beginPart(LiteralPart part) {
    auto k = static_cast<unsigned>(part);
    if ((filled_ >> k) != 0) inOrder_ = false;  // this part or a later one came first
    filled_ |= 1u << k;
    partBegin_[k] = static_cast<std::uint32_t>(model_.literals.size());
    return k;
  }

  // Records where the node's parts end, once they are in order.
  // Returns false for a node without literals; else leaves its parts in
  // `parts`, as Model::literalsOf would read them.
  bool storeLiterals(ir::NodeId id, CheckedNode& node, Model::NodeLiterals& parts) {
    if (filled_ == 0) return false;
    if (!inOrder_) reorderLiterals(node.literals);
    std::uint32_t ends[4];
    std::uint32_t end = 0;
    parts.bounds[0] = node.literals;
    for (unsigned k = 0; k < 4; ++k) {
      if ((filled_ >> k) & 1u) end = partEnd_[k] - node.literals;
      ends[k] = end;
      parts.bounds[k + 1] = node.literals + end;
    }
    parts.bounds[5] = static_cast<std::uint32_t>(model_.literals.size());
    if (end < kWideEnds) {
      for (unsigned k = 0; k < 4; ++k) node.ends[k] = static_cast<std::uint8_t>(ends[k]);
    } else {
      node.ends[0] = kWideEnds;
      WideEnds& wide = model_.wideEnds.emplace_back();
      wide.node = id;
      std::copy(ends, ends + 4, wide.ends);
    }
    filled_ = 0;
    inOrder_ = true;
    return true;
  }

  // The node's literals from `first` on, in the order of their parts; a
  // part's earlier clauses are dropped.
  [[gnu::noinline]] void reorderLiterals(std::uint32_t first) {
    scratch_.assign(model_.literals.begin() + first, model_.literals.end());
    model_.literals.resize(first);
    for (unsigned k = 0; k < 5; ++k) {
      if (!((filled_ >> k) & 1u)) continue;
      auto from = scratch_.begin() + (partBegin_[k] - first);
      auto to = scratch_.begin() + (partEnd_[k] - first);
      partBegin_[k] = static_cast<std::uint32_t>(model_.literals.size());
      model_.literals.insert(model_.literals.end(), from, to);
      partEnd_[k] = static_cast<std::uint32_t>(model_.literals.size());
    }
  }

  ir::FlagId resolveFlag(const ast::Ident& name) {
    const Symbol* symbol = model_.names.find(name.text());
    if (symbol && symbol->kind == SymbolKind::Flag) {
      model_.flagUsed[symbol->index] = 1;
      return symbol->index;
    }
    return reportUndeclaredFlag(name);
  }

  // Kept out of line, so that the common path above stays short.
  [[gnu::noinline]] ir::FlagId reportUndeclaredFlag(const ast::Ident& name) {
    model_.unresolvedFlags = true;
    Diagnostic& d = diags_.undeclared_flag(name.span, name.text());
    std::string close = closestName(name.text(), flagNames_);
    if (!close.empty()) d.fix(name.span, close, fmt::format("did you mean `{}`?", close));
    return ir::kNone;
  }

  void resolveCall(ir::NodeId id, const ast::Call& call) {
    const Symbol* symbol = model_.names.find(call.operation.text());
    if (!symbol || symbol->kind != SymbolKind::Operation) {
      reportNotAnOperation(call, symbol);
      return;
    }
    const OperationSymbol& op = model_.operations[symbol->index];
    auto first = static_cast<std::uint32_t>(model_.arguments.size());
    // One value per parameter, appended one by one: a resize would call
    // memset for the one or two values of a typical call.
    for (std::uint32_t i = 0; i < op.parameterCount; ++i) model_.arguments.emplace_back();
    Given given(op.parameterCount, wideGiven_);
    std::uint32_t position = 0;
    for (const ast::Argument& argument : call.arguments) {
      std::uint32_t slot = findParameter(op, argument.name.text(), position++);
      if (slot == ir::kNone) {
        reportUnknownArgument(op, argument.name);
        continue;
      }
      if (given.test(slot)) {
        reportDuplicateArgument(argument.name);
        continue;
      }
      given.set(slot);
      const ParameterSymbol& parameter = model_.parameters[op.firstParameter + slot];
      if (parameter.typeKnown) {
        ir::Value converted;
        convertValue(model_, argument.value, parameter.type, parameter.name, diags_, converted);
        model_.arguments[first + slot] = ResolvedValue::of(converted);
      }
    }
    for (std::uint32_t slot = 0; slot < op.parameterCount; ++slot) {
      if (given.test(slot)) continue;
      const ParameterSymbol& parameter = model_.parameters[op.firstParameter + slot];
      if (parameter.hasDefault)
        model_.arguments[first + slot] = ResolvedValue::of(parameter.defaultValue);
      else
        reportMissingArgument(call, parameter, op);
    }
    model_.nodes[id].operation = symbol->index;
    model_.nodes[id].firstArgument = first;
  }

  [[gnu::noinline]] void reportNotAnOperation(const ast::Call& call, const Symbol* symbol) {
    if (symbol && symbol->kind == SymbolKind::Macro) {
      diags_.macro_called_as_operation(call.operation.span, call.operation.text());
      return;
    }
    Diagnostic& d = diags_.undeclared_operation(call.operation.span, call.operation.text());
    std::string close = closestName(call.operation.text(), operationNames_);
    if (!close.empty()) d.fix(call.operation.span, close, fmt::format("did you mean `{}`?", close));
  }

  // Arguments are mostly written in the parameters' order: the parameter at
  // the argument's position is tried first.
  std::uint32_t findParameter(const OperationSymbol& op, std::string_view name,
                              std::uint32_t position) const {
    if (position < op.parameterCount &&
        sameText(model_.parameters[op.firstParameter + position].name, name))
      return position;
    for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
      if (sameText(model_.parameters[op.firstParameter + i].name, name)) return i;
    }
    return ir::kNone;
  }

  [[gnu::noinline]] void reportDuplicateArgument(const ast::Ident& name) {
    diags_.duplicate_argument(name.span, name.text());
  }

  [[gnu::noinline]] void reportMissingArgument(const ast::Call& call,
                                               const ParameterSymbol& parameter,
                                               const OperationSymbol& op) {
    diags_.missing_argument(call.operation.span, parameter.name, op.name);
  }

  [[gnu::noinline]] void reportUnknownArgument(const OperationSymbol& op, const ast::Ident& name) {
    Diagnostic& d = diags_.unknown_argument(name.span, op.name, name.text());
    std::vector<std::string_view> candidates;
    for (std::uint32_t i = 0; i < op.parameterCount; ++i)
      candidates.push_back(model_.parameters[op.firstParameter + i].name);
    std::string close = closestName(name.text(), candidates);
    if (!close.empty()) d.fix(name.span, close, fmt::format("did you mean `{}`?", close));
  }

  // The parameters a call gave: one word for up to 64 of them, which every
  // real operation has, else a vector kept from call to call.
  class Given {
   public:
    Given(std::uint32_t count, std::vector<bool>& wide) : wide_(count > 64 ? &wide : nullptr) {
      if (wide_) wide_->assign(count, false);
    }
    bool test(std::uint32_t slot) const {
      return wide_ ? (*wide_)[slot] : ((bits_ >> slot) & 1u) != 0;
    }
    void set(std::uint32_t slot) {
      if (wide_)
        (*wide_)[slot] = true;
      else
        bits_ |= std::uint64_t{1} << slot;
    }

   private:
    std::vector<bool>* wide_;
    std::uint64_t bits_ = 0;
  };

  Model& model_;
  Diagnostics& diags_;
  std::vector<std::string_view> flagNames_;
  std::vector<std::string_view> operationNames_;
  std::vector<bool> wideGiven_;
  // Where the parts of the node being made begin and end in Model::literals.
  std::uint32_t partBegin_[5] = {}, partEnd_[5] = {};
  unsigned filled_ = 0;  // bit k: the node has part k
  bool inOrder_ = true;  // its clauses came in the order of the parts, each once
  bool judged_ = false;  // it has a clause that checkNodeStructure may report
  NodeLimits limits_;    // its limits, the defaults again once it is made
  std::vector<Literal> scratch_;
};

}  // namespace

void resolveTrees(Model& model, Diagnostics& diags) {
  Resolver(model, diags).run();
}

std::string literalText(const Model& model, const Literal& literal) {
  std::string_view name = literal.flag == ir::kNone ? "?" : model.flags[literal.flag].name;
  return literal.negated ? fmt::format("!{}", name) : std::string(name);
}

}  // namespace marie::compiler
