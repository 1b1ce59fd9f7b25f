// Relaxed reachability of the goals: which flag values can ever hold,
// starting from the declared initial values (sensor flags free) and adding the
// turn lists of every node whose effective initial can hold, until nothing
// changes. Deletes are ignored, so this over-approximates: a goal it cannot
// reach is certainly unreachable.
#include "compiler/passes.hpp"

namespace marie::compiler {
namespace {

// Flag value `f = v` is fact 2f + v.
std::uint32_t fact(const Literal& literal) {
  return 2 * literal.flag + (literal.negated ? 0 : 1);
}

class Reachability {
 public:
  explicit Reachability(const Model& model) : model_(model) {}

  void run() {
    reached_.assign(2 * model_.flags.size(), 0);
    waiting_.assign(2 * model_.flags.size(), {});
    missing_.assign(model_.nodes.size(), 0);
    for (ir::FlagId f = 0; f < model_.flags.size(); ++f) {
      if (model_.flags[f].sensor) {
        reached_[2 * f] = reached_[2 * f + 1] = 1;
      } else {
        reached_[2 * f + (model_.flags[f].initial ? 1 : 0)] = 1;
      }
    }
    // Each node waits on the facts of its effective initial not yet reached.
    // A node that writes nothing adds no fact: it need not wait.
    const std::size_t count = model_.nodes.size();
    for (ir::NodeId n = 0; n < count; ++n) {
      const CheckedNode& node = model_.nodes[n];
      if (!model_.hasLiterals(node)) continue;  // most nodes
      LiteralRange turns = model_.turns(node);
      if (turns.empty()) continue;
      wait(n, model_.initial(node));
      for (ir::NodeId a = node.enclosingDuring; a != ir::kNone; a = model_.nodes[a].enclosingDuring)
        wait(n, model_.during(model_.nodes[a]));
      // A node that can start at once adds its facts now: the facts only
      // grow, so the nodes after it wait on fewer and the fixpoint is the same.
      if (missing_[n] == 0) reach(turns);
    }
    while (!ready_.empty()) {
      ir::NodeId n = ready_.back();
      ready_.pop_back();
      reach(model_.turns(model_.nodes[n]));
    }
  }

  bool reached(const Literal& literal) const { return reached_[fact(literal)] != 0; }

 private:
  void wait(ir::NodeId node, LiteralRange condition) {
    for (const Literal* l = model_.begin(condition); l != model_.end(condition); ++l) {
      if (reached_[fact(*l)]) continue;
      ++missing_[node];
      waiting_[fact(*l)].push_back(node);
    }
  }

  void reach(LiteralRange effects) {
    for (const Literal* l = model_.begin(effects); l != model_.end(effects); ++l) {
      std::uint32_t f = fact(*l);
      if (reached_[f]) continue;
      reached_[f] = 1;
      for (ir::NodeId n : waiting_[f]) {
        if (--missing_[n] == 0) ready_.push_back(n);
      }
      waiting_[f].clear();
    }
  }

  const Model& model_;
  std::vector<std::uint8_t> reached_;
  std::vector<std::vector<ir::NodeId>> waiting_;
  std::vector<std::uint32_t> missing_;
  std::vector<ir::NodeId> ready_;
};

}  // namespace

void checkReachability(const Model& model, Diagnostics& diags) {
  // An undeclared flag was reported already; every goal that depends on it
  // would only repeat that error.
  if (model.unresolvedFlags) return;
  Reachability reachability(model);
  reachability.run();
  for (const TreeSymbol& tree : model.trees) {
    const CheckedNode& root = model.nodes[tree.root];
    for (const Literal* goal = model.begin(model.final(root)); goal != model.end(model.final(root));
         ++goal) {
      if (reachability.reached(*goal)) continue;
      diags.unreachable_goal(goal->span(), literalText(model, *goal),
                             goal->negated ? "false" : "true");
    }
  }
}

}  // namespace marie::compiler
