// Warnings about declarations of the root file that nothing uses, and about
// macros that achieve nothing their precondition does not already give.
#include <array>

#include "compiler/passes.hpp"

namespace marie::compiler {
namespace {

std::uint32_t fact(const Literal& literal) {
  return 2 * literal.flag + (literal.negated ? 0 : 1);
}

void checkFlags(const Model& model, Diagnostics& diags) {
  const std::vector<std::uint8_t>& used = model.flagUsed;
  for (ir::FlagId f = 0; f < model.flags.size(); ++f) {
    if (model.flags[f].inRoot && !used[f])
      diags.unused_flag(model.flags[f].span, model.flags[f].name);
  }
}

void checkEnums(const Model& model, Diagnostics& diags) {
  std::vector<bool> used(model.enums.size(), false);
  for (const ParameterSymbol& p : model.parameters) {
    if (p.typeKnown && p.type.kind == ir::TypeKind::Enum) used[p.type.enumId] = true;
  }
  for (std::size_t e = 0; e < model.enums.size(); ++e) {
    if (model.enums[e].inRoot && !used[e])
      diags.unused_enum(model.enums[e].span, model.enums[e].name);
  }
}

// A macro is used when one of its `final` literals is a goal some other tree
// can hand the planner (the `final` of an and / or / mission / macro node) or
// a precondition of another macro that regression can turn into a goal.
class GoalUses {
 public:
  explicit GoalUses(const Model& model) : trees_(2 * model.flags.size(), {ir::kNone, ir::kNone}) {}

  void add(const Model& model, LiteralRange literals, std::uint32_t tree) {
    for (const Literal* l = model.begin(literals); l != model.end(literals); ++l) {
      if (l->flag == ir::kNone) continue;
      auto& seen = trees_[fact(*l)];
      if (seen[0] == ir::kNone)
        seen[0] = tree;
      else if (seen[0] != tree && seen[1] == ir::kNone)
        seen[1] = tree;
    }
  }

  // Whether a tree other than `tree` uses the fact of `literal`.
  bool usedByOther(const Literal& literal, std::uint32_t tree) const {
    const auto& seen = trees_[fact(literal)];
    return (seen[0] != ir::kNone && seen[0] != tree) || seen[1] != ir::kNone;
  }

 private:
  std::vector<std::array<std::uint32_t, 2>> trees_;  // up to two distinct trees per fact
};

void checkMacros(const Model& model, Diagnostics& diags) {
  // Only the macros of the root file are judged: without one, nothing below
  // needs the walk over every node.
  bool judged = false;
  for (std::uint32_t t = 0; t < model.trees.size() && !judged; ++t) {
    judged = model.isMacroTree(t) && model.trees[t].inRoot;
  }
  if (!judged) return;
  GoalUses uses(model);
  // The nodes follow their tree's root, up to the next tree's root.
  std::uint32_t tree = 0;
  for (ir::NodeId n = 0; n < model.nodes.size(); ++n) {
    while (tree + 1 < model.trees.size() && model.trees[tree + 1].root <= n) ++tree;
    const CheckedNode& node = model.nodes[n];
    if (node.kind == ir::NodeKind::And || node.kind == ir::NodeKind::Or) {
      uses.add(model, model.final(node), tree);
    }
  }
  for (std::uint32_t t = 0; t < model.trees.size(); ++t) {
    if (!model.isMacroTree(t)) continue;
    const CheckedNode& root = model.nodes[model.trees[t].root];
    uses.add(model, model.initial(root), t);
    uses.add(model, model.during(root), t);
  }
  for (std::uint32_t t = 0; t < model.trees.size(); ++t) {
    if (!model.isMacroTree(t) || !model.trees[t].inRoot) continue;
    const CheckedNode& root = model.nodes[model.trees[t].root];
    if (model.final(root).empty()) continue;
    const ast::Ident& name = model.trees[t].ast->name;
    bool used = false, implied = true;
    LiteralRange final = model.final(root);
    for (const Literal* goal = model.begin(final); goal != model.end(final); ++goal) {
      if (goal->flag == ir::kNone) {
        // An undeclared flag was reported; do not add noise, and nothing says
        // the `initial` gives it.
        used = true;
        implied = false;
        continue;
      }
      used = used || uses.usedByOther(*goal, t);
      bool given = false;
      LiteralRange initial = model.initial(root);
      for (const Literal* p = model.begin(initial); p != model.end(initial); ++p) {
        given = given || (p->flag == goal->flag && p->negated == goal->negated);
      }
      implied = implied && given;
    }
    // A macro library checked on its own serves plans that are not here.
    if (!used && model.hasMission) diags.unused_macro(name.span, name.text());
    if (implied) diags.macro_achieves_nothing_new(name.span, name.text());
  }
}

}  // namespace

void checkUsage(const Model& model, Diagnostics& diags) {
  // A root file without a mission or a macro is a library of declarations
  // for the files that import it: nothing in it is expected to use them.
  bool rootHasTree = false;
  for (const TreeSymbol& tree : model.trees) rootHasTree = rootHasTree || tree.inRoot;
  if (rootHasTree) {
    checkFlags(model, diags);
    checkEnums(model, diags);
  }
  checkMacros(model, diags);
}

}  // namespace marie::compiler
