// Planner bounds: the `replan: off;` and `macros: a, b;` clauses
// (docs/reference.md, "Planner bounds"). Checks where they stand and the names
// listed, warns about a list that cannot serve its node's final, and records
// each node's bounds for lowering.
#include <algorithm>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "compiler/passes.hpp"

namespace marie::compiler {
namespace {

class BoundsChecker {
 public:
  BoundsChecker(Model& model, Diagnostics& diags) : model_(model), diags_(diags) {
    firstMacroTree_ = model_.hasMission ? 1 : 0;
    for (std::size_t t = firstMacroTree_; t < model_.trees.size(); ++t)
      macroNames_.push_back(model_.trees[t].ast->name.text());
  }

  void run() {
    for (ir::NodeId n : model_.boundedNodes) {
      const CheckedNode& node = model_.nodes[n];
      PlannerBound bound;
      bound.node = n;
      for (const ast::Clause& clause : model_.clausesOf(node)) {
        if (clause.kind == ast::ClauseKind::Replan) {
          checkPlace(node, clause, "replan");
          bound.replanOff = true;
        } else if (clause.kind == ast::ClauseKind::Macros) {
          checkPlace(node, clause, "macros");
          bound.hasMacroList = true;
          bound.macros = resolveList(n, clause);
          listClauses_.push_back({n, &clause});
        }
      }
      if (bound.replanOff || bound.hasMacroList) model_.plannerBounds.push_back(std::move(bound));
    }
    for (const auto& [node, clause] : listClauses_) checkAchieves(node, *clause);
  }

 private:
  // Both clauses bound the planner's insertions, which only `and` and `or`
  // nodes (the mission and macro roots included) make.
  void checkPlace(const CheckedNode& node, const ast::Clause& clause, std::string_view keyword) {
    if (node.kind == ir::NodeKind::And || node.kind == ir::NodeKind::Or) return;
    diags_.clause_not_allowed(clause.keyword(), keyword, describeNode(model_, node),
                              "`and` and `or` nodes, missions and macros");
  }

  std::vector<ir::MacroId> resolveList(ir::NodeId node, const ast::Clause& clause) {
    std::vector<ir::MacroId> macros;
    ast::List<ast::Ident> names = clause.macroNames();
    for (std::size_t i = 0; i < names.size(); ++i) {
      const ast::Ident& name = names[i];
      bool repeated = false;
      for (std::size_t j = 0; j < i && !repeated; ++j) repeated = names[j].text() == name.text();
      if (repeated) {
        diags_.duplicate_member(name.span, name.text(), "the `macros:` list");
        continue;
      }
      const Symbol* found = model_.names.find(name.text());
      if (found == nullptr || found->kind != SymbolKind::Macro) {
        unresolved_.push_back(node);
        Diagnostic& d = diags_.unknown_macro(name.span, name.text());
        if (found != nullptr) {
          d.note(found->name,
                 fmt::format("`{}` is declared here as {}", name.text(), kindText(found->kind)));
        }
        std::string close = closestName(name.text(), macroNames_);
        if (!close.empty()) d.fix(name.span, close, fmt::format("did you mean `{}`?", close));
        continue;
      }
      macros.push_back(found->index - firstMacroTree_);
    }
    std::sort(macros.begin(), macros.end());  // library order, as the planner lists them
    return macros;
  }

  static std::string_view kindText(SymbolKind kind) {
    switch (kind) {
      case SymbolKind::Flag:
        return "a flag";
      case SymbolKind::Enum:
        return "an enum";
      case SymbolKind::Operation:
        return "an operation";
      default:
        return "a name";
    }
  }

  // Model::plannerBounds is in node order.
  const PlannerBound* boundOf(ir::NodeId n) const {
    auto found = std::lower_bound(model_.plannerBounds.begin(), model_.plannerBounds.end(), n,
                                  [](const PlannerBound& b, ir::NodeId id) { return b.node < id; });
    return found != model_.plannerBounds.end() && found->node == n ? &*found : nullptr;
  }

  // The goal step and regression choose by a macro's final: when no macro
  // that every `macros:` list from the tree's root to this node allows has a
  // literal of the node's final in its own, the planner can only insert
  // random picks for it.
  void checkAchieves(ir::NodeId n, const ast::Clause& clause) {
    const CheckedNode& node = model_.nodes[n];
    LiteralRange final = model_.final(node);
    if (final.empty()) return;
    for (const Literal* l = model_.begin(final); l != model_.end(final); ++l) {
      if (l->flag == ir::kNone) return;  // already an error
    }
    if (isUnresolved(n)) return;  // the error says what to fix first
    std::vector<ir::MacroId> allowed = boundOf(n)->macros;
    const ast::Clause* narrowing = nullptr;  // the nearest enclosing list that removed some
    for (ir::NodeId a = node.parent; a != ir::kNone; a = model_.nodes[a].parent) {
      const PlannerBound* outer = boundOf(a);
      if (outer == nullptr || !outer->hasMacroList) continue;
      if (isUnresolved(a)) return;
      std::vector<ir::MacroId> kept;
      std::set_intersection(allowed.begin(), allowed.end(), outer->macros.begin(),
                            outer->macros.end(), std::back_inserter(kept));
      if (kept.size() != allowed.size() && narrowing == nullptr) narrowing = listClause(a);
      allowed = std::move(kept);
    }
    for (ir::MacroId m : allowed) {
      const CheckedNode& root = model_.nodes[model_.trees[m + firstMacroTree_].root];
      LiteralRange achieves = model_.final(root);
      for (const Literal* g = model_.begin(final); g != model_.end(final); ++g) {
        for (const Literal* f = model_.begin(achieves); f != model_.end(achieves); ++f) {
          if (f->flag == g->flag && f->negated == g->negated) return;
        }
      }
    }
    std::string goals;
    for (const Literal* l = model_.begin(final); l != model_.end(final); ++l) {
      if (!goals.empty()) goals += ", ";
      goals += literalText(model_, *l);
    }
    Diagnostic& d = diags_.macros_cannot_achieve(clause.keyword(), goals);
    if (narrowing != nullptr) {
      d.note(narrowing->keyword(),
             "the `macros:` list of an enclosing node also bounds this one: only the macros "
             "both lists name may be inserted");
    }
  }

  bool isUnresolved(ir::NodeId n) const {
    return std::find(unresolved_.begin(), unresolved_.end(), n) != unresolved_.end();
  }

  const ast::Clause* listClause(ir::NodeId n) const {
    for (const auto& [node, clause] : listClauses_) {
      if (node == n) return clause;
    }
    return nullptr;
  }

  Model& model_;
  Diagnostics& diags_;
  std::uint32_t firstMacroTree_ = 0;
  std::vector<std::string_view> macroNames_;
  std::vector<std::pair<ir::NodeId, const ast::Clause*>> listClauses_;
  std::vector<ir::NodeId> unresolved_;  // nodes whose list names something that is not a macro
};

}  // namespace

void checkPlannerBounds(Model& model, Diagnostics& diags) {
  BoundsChecker(model, diags).run();
}

}  // namespace marie::compiler
