// Warnings about the order of successors. Along an `and` list, a three-valued
// analysis (each flag known true, known false, or unknown) finds a successor
// whose `initial` can never hold after its predecessors; in an `or`, a
// successor after an earlier one with a strictly weaker `initial` is shadowed
// when the `or` tries only once.
#include <algorithm>

#include <fmt/format.h>

#include "compiler/passes.hpp"

namespace marie::compiler {
namespace {

using Word = std::uint64_t;

// The words of a set of flags.
std::size_t flagWords(const Model& model) {
  return std::max<std::size_t>(1, (model.flags.size() + 63) / 64);
}

// `kWords`, when not 0, is flagWords(model), known when compiled: the loops
// over a set's words, one or two in most programs, are then unrolled.
template <std::size_t kWords>
class FlowAnalysis {
 public:
  FlowAnalysis(const Model& model, Diagnostics& diags)
      : model_(model), diags_(diags), words_(flagWords(model)) {}

  void run() {
    computeMacroWrites();
    frames_.assign((model_.maxDepth + 2) * 3 * words(), 0);
    for (const TreeSymbol& tree : model_.trees) {
      Word* state = frame(0);
      std::fill(state, state + 2 * words(), 0);
      if (tree.ast->isMission) {
        // The mission starts from the declared values of the plan flags.
        for (ir::FlagId f = 0; f < model_.flags.size(); ++f) {
          if (!model_.flags[f].sensor) set(state, f, model_.flags[f].initial);
        }
      }
      analyze(tree.root, 0);
    }
  }

 private:
  std::size_t words() const { return kWords != 0 ? kWords : words_; }

  // A frame holds the known bits, then the values of the known flags, then
  // the flags that the subtree analysed at its depth may write.
  Word* frame(std::size_t depth) { return frames_.data() + depth * 3 * words(); }
  Word* written(std::size_t depth) { return frame(depth) + 2 * words(); }

  void set(Word* state, ir::FlagId f, bool value) {
    if (model_.flags[f].sensor) return;  // only the world writes a sensor flag: never known
    Word bit = Word{1} << (f % 64);
    state[f / 64] |= bit;
    if (value)
      state[words() + f / 64] |= bit;
    else
      state[words() + f / 64] &= ~bit;
  }

  void assume(Word* state, LiteralRange literals) {
    for (const Literal* l = model_.begin(literals); l != model_.end(literals); ++l) {
      if (l->flag != ir::kNone) set(state, l->flag, !l->negated);
    }
  }

  void add(Word* bits, LiteralRange list) const {
    for (const Literal* l = model_.begin(list); l != model_.end(list); ++l) {
      if (l->flag != ir::kNone) bits[l->flag / 64] |= Word{1} << (l->flag % 64);
    }
  }
  void addTurns(Word* bits, const CheckedNode& node) const { add(bits, model_.turns(node)); }
  // Whether the planner may be called at this node: a composite other than
  // an `action` with a `final`.
  bool plans(const CheckedNode& node) const {
    return !ir::isLeaf(node.kind) && node.kind != ir::NodeKind::Action &&
           !model_.final(node).empty();
  }

  // What any macro writes: a subtree in which the planner may be called may
  // write it too. Each tree's nodes follow its root, up to the next tree's root.
  void computeMacroWrites() {
    macroWrites_.assign(words(), 0);
    for (std::uint32_t t = 0; t < model_.trees.size(); ++t) {
      if (!model_.isMacroTree(t)) continue;
      ir::NodeId end = t + 1 < model_.trees.size() ? model_.trees[t + 1].root
                                                   : static_cast<ir::NodeId>(model_.nodes.size());
      for (ir::NodeId n = model_.trees[t].root; n < end; ++n)
        addTurns(macroWrites_.data(), model_.nodes[n]);
    }
  }

  // The flags that node n's subtree may write go into `bits`: the turn lists
  // in it, and whatever any macro writes when the planner may be called in
  // it (the caller adds that when this returns true).
  bool addSubtreeWrites(ir::NodeId n, Word* bits) const {
    const CheckedNode& node = model_.nodes[n];
    addTurns(bits, node);
    bool mayPlan = plans(node);
    for (ir::NodeId c = model_.firstChild(n); c != ir::kNone; c = model_.nodes[c].nextSibling)
      mayPlan |= addSubtreeWrites(c, bits);
    return mayPlan;
  }

  // `state` (frame `depth`) is what is known when node `n` starts. What its
  // subtree may write is left in written(depth), for its parent.
  void analyze(ir::NodeId n, std::size_t depth) {
    const CheckedNode& node = model_.nodes[n];
    Word* state = frame(depth);
    Word* bits = written(depth);
    std::fill(bits, bits + words(), 0);
    bool mayPlan = false;
    if (model_.hasLiterals(node)) {  // most composites have none
      Model::NodeLiterals parts = model_.literalsOf(node);
      assume(state, parts[LiteralPart::Initial]);  // it started, so its initial held
      assume(state, parts[LiteralPart::During]);   // and its during holds while it runs
      add(bits, parts.turns());
      mayPlan = node.kind != ir::NodeKind::Action && !parts[LiteralPart::Final].empty();
    }
    if (node.kind == ir::NodeKind::And)
      mayPlan |= analyzeAnd(n, depth);
    else if (node.kind == ir::NodeKind::Or)
      mayPlan |= analyzeOr(n, depth);
    if (mayPlan) {
      for (std::size_t w = 0; w < words(); ++w) bits[w] |= macroWrites_[w];
    }
    mayPlan_ = mayPlan;
  }

  // Returns whether the planner may be called in a successor's subtree.
  bool analyzeAnd(ir::NodeId n, std::size_t depth) {
    Word* state = frame(depth);
    bool mayPlan = false;
    for (ir::NodeId c = model_.firstChild(n); c != ir::kNone; c = model_.nodes[c].nextSibling) {
      const CheckedNode& child = model_.nodes[c];
      // A leaf without literals starts whatever is known, and changes nothing.
      if (ir::isLeaf(child.kind) && !model_.hasLiterals(child)) continue;
      Model::NodeLiterals parts = model_.literalsOf(child);
      checkCanStart(parts[LiteralPart::Initial], state);
      mayPlan |= enter(c, depth);
      forgetChild(state, child, parts.turns(), depth);
      // After a successor that succeeded its `final` holds; its turn lists
      // were applied unless it could have been skipped.
      LiteralRange final = parts[LiteralPart::Final];
      assume(state, final);
      if (final.empty()) {
        assume(state, parts[LiteralPart::TurnOff]);
        assume(state, parts[LiteralPart::TurnOn]);
      }
    }
    return mayPlan;
  }

  bool analyzeOr(ir::NodeId n, std::size_t depth) {
    Word* state = frame(depth);
    bool mayPlan = false;
    for (ir::NodeId c = model_.firstChild(n); c != ir::kNone; c = model_.nodes[c].nextSibling) {
      const CheckedNode& child = model_.nodes[c];
      if (ir::isLeaf(child.kind) && !model_.hasLiterals(child)) continue;  // it writes nothing
      mayPlan |= enter(c, depth);
      // A later successor runs after this one ran, whatever it did.
      forgetChild(state, child, ir::isLeaf(child.kind) ? model_.turns(child) : LiteralRange{},
                  depth);
    }
    checkShadowing(n);
    return mayPlan;
  }

  // Runs the analysis of a composite successor from a copy of the state, and
  // leaves what it may write in written(depth + 1); an `action`'s is only
  // collected. Returns whether the planner may be called in it.
  bool enter(ir::NodeId c, std::size_t depth) {
    const CheckedNode& child = model_.nodes[c];
    if (ir::isLeaf(child.kind)) return false;
    if (child.kind == ir::NodeKind::Action) {
      Word* bits = written(depth + 1);
      std::fill(bits, bits + words(), 0);
      bool mayPlan = addSubtreeWrites(c, bits);
      if (mayPlan) {
        for (std::size_t w = 0; w < words(); ++w) bits[w] |= macroWrites_[w];
      }
      return mayPlan;
    }
    std::copy(frame(depth), frame(depth) + 2 * words(), frame(depth + 1));
    analyze(c, depth + 1);
    return mayPlan_;
  }

  // What a successor may have written is no longer known after it ran; the
  // parent at `depth` may write it too.
  // `turns` are a leaf's turn lists.
  void forgetChild(Word* state, const CheckedNode& child, LiteralRange turns, std::size_t depth) {
    Word* parentBits = written(depth);
    if (!ir::isLeaf(child.kind)) {
      const Word* bits = written(depth + 1);
      for (std::size_t w = 0; w < words(); ++w) {
        state[w] &= ~bits[w];
        parentBits[w] |= bits[w];
      }
      return;
    }
    forgetFlags(state, turns);
    add(parentBits, turns);
  }

  void forgetFlags(Word* state, LiteralRange list) {
    for (const Literal* l = model_.begin(list); l != model_.end(list); ++l) {
      if (l->flag != ir::kNone) state[l->flag / 64] &= ~(Word{1} << (l->flag % 64));
    }
  }

  void checkCanStart(LiteralRange initial, const Word* state) {
    for (const Literal* l = model_.begin(initial); l != model_.end(initial); ++l) {
      if (l->flag == ir::kNone) continue;
      Word bit = Word{1} << (l->flag % 64);
      if (!(state[l->flag / 64] & bit)) continue;
      bool value = (state[words() + l->flag / 64] & bit) != 0;
      if (value != l->negated) continue;  // the literal holds
      diags_.successor_never_starts(l->span(), model_.flags[l->flag].name,
                                    value ? "true" : "false");
      return;  // one warning per successor
    }
  }

  // The distinct literals of an `initial`, sorted, for subset tests.
  std::vector<std::uint32_t> literalSet(LiteralRange range) const {
    std::vector<std::uint32_t> set;
    for (const Literal* l = model_.begin(range); l != model_.end(range); ++l) {
      if (l->flag != ir::kNone) set.push_back(2 * l->flag + (l->negated ? 1 : 0));
    }
    std::sort(set.begin(), set.end());
    set.erase(std::unique(set.begin(), set.end()), set.end());
    return set;
  }

  // Like `catch (Base)` before `catch (Derived)`: an earlier successor whose
  // initial is a proper subset of a later one's is tried first whenever the
  // later one could start. Equal initials are a retry, not shadowing. Only an
  // `or` that tries once (`max_retries: 1`) never runs the later one: any
  // other chooses again among the untried successors when the earlier fails.
  void checkShadowing(ir::NodeId n) {
    if (model_.limitsOf(model_.nodes[n]).maxRetries != 1) return;
    std::vector<std::pair<ir::NodeId, std::vector<std::uint32_t>>> earlier;
    for (ir::NodeId c = model_.firstChild(n); c != ir::kNone; c = model_.nodes[c].nextSibling) {
      std::vector<std::uint32_t> set = literalSet(model_.initial(model_.nodes[c]));
      for (const auto& [before, beforeSet] : earlier) {
        if (beforeSet.size() < set.size() &&
            std::includes(set.begin(), set.end(), beforeSet.begin(), beforeSet.end())) {
          diags_.shadowed_or_successor(model_.keywordOf(model_.nodes[c]))
              .note(
                  model_.keywordOf(model_.nodes[before]),
                  beforeSet.empty()
                      ? std::string("this earlier successor has no `initial`, so it is tried first")
                      : std::string("this earlier successor needs only part of that `initial`"));
          break;
        }
      }
      earlier.emplace_back(c, std::move(set));
    }
  }

  const Model& model_;
  Diagnostics& diags_;
  const std::size_t words_;  // see words()
  std::vector<Word> macroWrites_;
  std::vector<Word> frames_;  // the state at each depth of the walk
  bool mayPlan_ = false;      // set by analyze: whether the planner may be called in its subtree
};

}  // namespace

void checkFlow(const Model& model, Diagnostics& diags) {
  switch (flagWords(model)) {
    case 1:
      FlowAnalysis<1>(model, diags).run();
      break;
    case 2:
      FlowAnalysis<2>(model, diags).run();
      break;
    default:
      FlowAnalysis<0>(model, diags).run();
      break;
  }
}

}  // namespace marie::compiler
