// Tree structure: which node may stand inside which, which clause belongs to
// which kind of node, and counts that cannot be negative. Name resolution
// runs these checks on each node as it makes it (compiler/resolve.cpp).
#include <string>

#include <fmt/format.h>

#include "compiler/passes.hpp"

namespace marie::compiler {

std::string describeNode(const Model& model, const CheckedNode& node) {
  if (!node.ast)
    return model.trees[model.treeOf(model.idOf(node))].ast->isMission ? "a mission" : "a macro";
  switch (node.kind) {
    case ir::NodeKind::And:
      return "an `and` node";
    case ir::NodeKind::Or:
      return "an `or` node";
    case ir::NodeKind::Action:
      return "an `action` node";
    case ir::NodeKind::Simple:
      return "a `simple` leaf";
    case ir::NodeKind::Elementary:
      return "an `elementary` leaf";
  }
  return "a node";
}

namespace {

void checkPlacement(const Model& model, const CheckedNode& node, Diagnostics& diags) {
  if (!node.ast) return;
  bool inAction = model.nodes[node.parent].kind == ir::NodeKind::Action;
  if (node.kind == ir::NodeKind::Elementary && !inAction) {
    diags.elementary_outside_action(model.keywordOf(node));
  } else if (node.kind == ir::NodeKind::Simple && inAction) {
    diags.simple_inside_action(model.keywordOf(node));
  } else if (!ir::isLeaf(node.kind) && inAction) {
    diags.composite_inside_action(model.keywordOf(node), ir::kindName(node.kind));
  }
}

void checkCount(const ast::Clause& clause, std::string_view name, Diagnostics& diags) {
  if (clause.value().kind == ast::Value::Kind::Int && clause.value().integer() < 0) {
    diags.negative_count(clause.value().span, name, clause.value().integer());
  }
}

void checkClauses(const Model& model, const CheckedNode& node, Diagnostics& diags) {
  if ((node.clauseKinds & kJudgedClauses) == 0) return;
  bool isOr = node.kind == ir::NodeKind::Or;
  bool isAction = node.kind == ir::NodeKind::Action;
  bool isLeaf = ir::isLeaf(node.kind);
  bool replans = node.kind == ir::NodeKind::And || isOr;  // roots are `and` nodes
  for (const ast::Clause& clause : model.clausesOf(node)) {
    switch (clause.kind) {
      case ast::ClauseKind::MaxRetries:
        if (!isOr) {
          diags.clause_not_allowed(clause.keyword(), "max_retries", describeNode(model, node),
                                   "`or` nodes");
        }
        checkCount(clause, "max_retries", diags);
        // The count gates every try, the first included: 0 would run nothing.
        if (isOr && clause.value().kind == ast::Value::Kind::Int && clause.value().integer() == 0) {
          diags.zero_retries(clause.value().span);
        }
        break;
      case ast::ClauseKind::Concurrency:
        if (!isAction) {
          diags.clause_not_allowed(clause.keyword(), "concurrency", describeNode(model, node),
                                   "`action` nodes");
        }
        break;
      case ast::ClauseKind::MaxReplans:
        if (!replans) {
          diags.clause_not_allowed(clause.keyword(), "max_replans", describeNode(model, node),
                                   "`and` and `or` nodes, missions and macros");
        }
        checkCount(clause, "max_replans", diags);
        break;
      case ast::ClauseKind::Timeout:
        if (!isLeaf) {
          diags.clause_not_allowed(clause.keyword(), "timeout", describeNode(model, node),
                                   "`simple` and `elementary` leaves");
        }
        if (clause.value().number() < 0) {
          diags.negative_count(
              clause.value().span, "timeout",
              fmt::format("{} {}", clause.value().number(), clause.value().text()));
        }
        break;
      default:
        break;
    }
  }
}

}  // namespace

void checkNodeStructure(const Model& model, const CheckedNode& node, Diagnostics& diags) {
  checkPlacement(model, node, diags);
  checkClauses(model, node, diags);
}

}  // namespace marie::compiler
