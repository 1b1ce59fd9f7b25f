// Warnings about the order of successors. Along an `and` list, a three-valued
// analysis (each flag known true, known false, or unknown) finds a successor
// whose `initial` can never hold after its predecessors; in an `or`, a
// successor after an earlier one with a strictly weaker `initial` is shadowed
// when the `or` tries only once.
#include <algorithm>
#include <cstdlib>
#include <memory>
#include <new>

#include <fmt/format.h>

#include "compiler/passes.hpp"

namespace marie::compiler {
namespace {

using Word = std::uint64_t;

class FlowAnalysis {
 public:
  FlowAnalysis(const Model& model, Diagnostics& diags)
      : model_(model), diags_(diags), words_((model.flags.size() + 63) / 64 + 1) {}

  void run() {
    computeChanges();
    frames_.assign((model_.maxDepth + 2) * 2 * words_, 0);
    for (const TreeSymbol& tree : model_.trees) {
      Word* state = frame(0);
      std::fill(state, state + 2 * words_, 0);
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
  // A frame holds the known bits, then the values of the known flags.
  Word* frame(std::size_t depth) { return frames_.data() + depth * 2 * words_; }
  const Word* changes(ir::NodeId n) const { return changes_.get() + n * words_; }

  void set(Word* state, ir::FlagId f, bool value) {
    if (model_.flags[f].sensor) return;  // only the world writes a sensor flag: never known
    Word bit = Word{1} << (f % 64);
    state[f / 64] |= bit;
    if (value)
      state[words_ + f / 64] |= bit;
    else
      state[words_ + f / 64] &= ~bit;
  }

  void assume(Word* state, LiteralRange literals) {
    for (const Literal* l = model_.begin(literals); l != model_.end(literals); ++l) {
      if (l->flag != ir::kNone) set(state, l->flag, !l->negated);
    }
  }

  // The flags that a node's subtree may write: its turn lists, and when the
  // planner may be called inside it, whatever any macro writes.
  void computeChanges() {
    // calloc: a large block comes zeroed from the system, so that the rows
    // never written (those of leaves, below) are never made resident.
    changes_.reset(static_cast<Word*>(
        std::calloc(std::max<std::size_t>(1, model_.nodes.size() * words_), sizeof(Word))));
    if (!changes_) throw std::bad_alloc();
    std::vector<Word> macroWrites(words_, 0);
    std::vector<std::uint8_t> mayReplan(model_.nodes.size(), 0);
    auto add = [&](Word* bits, LiteralRange list) {
      for (const Literal* l = model_.begin(list); l != model_.end(list); ++l) {
        if (l->flag != ir::kNone) bits[l->flag / 64] |= Word{1} << (l->flag % 64);
      }
    };
    // Each tree's nodes follow its root, up to the next tree's root.
    for (std::uint32_t t = 0; t < model_.trees.size(); ++t) {
      if (!model_.isMacroTree(t)) continue;
      ir::NodeId end = t + 1 < model_.trees.size() ? model_.trees[t + 1].root
                                                   : static_cast<ir::NodeId>(model_.nodes.size());
      for (ir::NodeId n = model_.trees[t].root; n < end; ++n) {
        add(macroWrites.data(), model_.nodes[n].turnOn);
        add(macroWrites.data(), model_.nodes[n].turnOff);
      }
    }
    for (ir::NodeId n = static_cast<ir::NodeId>(model_.nodes.size()); n-- > 0;) {
      const CheckedNode& node = model_.nodes[n];
      if (ir::isLeaf(node.kind)) {
        // A leaf's changes are its turn lists (forgetChild reads them there):
        // they go straight into its parent's row, and a leaf never plans.
        Word* up = changes_.get() + node.parent * words_;
        add(up, node.turnOn);
        add(up, node.turnOff);
        continue;
      }
      Word* bits = changes_.get() + n * words_;
      add(bits, node.turnOn);
      add(bits, node.turnOff);
      bool plans =
          !node.final.empty() && !ir::isLeaf(node.kind) && node.kind != ir::NodeKind::Action;
      mayReplan[n] |= plans ? 1 : 0;
      if (mayReplan[n]) {
        for (std::size_t w = 0; w < words_; ++w) bits[w] |= macroWrites[w];
      }
      if (node.parent != ir::kNone) {
        Word* up = changes_.get() + node.parent * words_;
        for (std::size_t w = 0; w < words_; ++w) up[w] |= bits[w];
        mayReplan[node.parent] |= mayReplan[n];
      }
    }
  }

  // `state` (frame `depth`) is what is known when node `n` starts.
  void analyze(ir::NodeId n, std::size_t depth) {
    const CheckedNode& node = model_.nodes[n];
    Word* state = frame(depth);
    assume(state, node.initial);  // it started, so its initial held
    assume(state, node.during);   // and its during holds while it runs
    if (node.kind == ir::NodeKind::And)
      analyzeAnd(node, depth);
    else if (node.kind == ir::NodeKind::Or)
      analyzeOr(node, depth);
  }

  void analyzeAnd(const CheckedNode& node, std::size_t depth) {
    Word* state = frame(depth);
    for (ir::NodeId c = node.firstChild; c != ir::kNone; c = model_.nodes[c].nextSibling) {
      const CheckedNode& child = model_.nodes[c];
      checkCanStart(child, state);
      enter(c, depth);
      forgetChild(state, child);
      // After a successor that succeeded its `final` holds; its turn lists
      // were applied unless it could have been skipped.
      assume(state, child.final);
      if (child.final.empty()) {
        assume(state, child.turnOff);
        assume(state, child.turnOn);
      }
    }
  }

  void analyzeOr(const CheckedNode& node, std::size_t depth) {
    Word* state = frame(depth);
    for (ir::NodeId c = node.firstChild; c != ir::kNone; c = model_.nodes[c].nextSibling) {
      enter(c, depth);
      forgetChild(state,
                  model_.nodes[c]);  // a later successor runs after this one ran, whatever it did
    }
    checkShadowing(node);
  }

  // Runs the analysis of a composite successor from a copy of the state.
  void enter(ir::NodeId c, std::size_t depth) {
    if (ir::isLeaf(model_.nodes[c].kind) || model_.nodes[c].kind == ir::NodeKind::Action) return;
    std::copy(frame(depth), frame(depth) + 2 * words_, frame(depth + 1));
    analyze(c, depth + 1);
  }

  // What a successor may have written is no longer known after it ran.
  void forgetChild(Word* state, const CheckedNode& child) {
    if (!ir::isLeaf(child.kind)) {
      const Word* bits = changes(static_cast<ir::NodeId>(&child - model_.nodes.data()));
      for (std::size_t w = 0; w < words_; ++w) state[w] &= ~bits[w];
      return;
    }
    forgetFlags(state, child.turnOn);
    forgetFlags(state, child.turnOff);
  }

  void forgetFlags(Word* state, LiteralRange list) {
    for (const Literal* l = model_.begin(list); l != model_.end(list); ++l) {
      if (l->flag != ir::kNone) state[l->flag / 64] &= ~(Word{1} << (l->flag % 64));
    }
  }

  void checkCanStart(const CheckedNode& child, const Word* state) {
    for (const Literal* l = model_.begin(child.initial); l != model_.end(child.initial); ++l) {
      if (l->flag == ir::kNone) continue;
      Word bit = Word{1} << (l->flag % 64);
      if (!(state[l->flag / 64] & bit)) continue;
      bool value = (state[words_ + l->flag / 64] & bit) != 0;
      if (value != l->negated) continue;  // the literal holds
      diags_.successor_never_starts(l->span, model_.flags[l->flag].name, value ? "true" : "false");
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
  void checkShadowing(const CheckedNode& node) {
    if (node.maxRetries != 1) return;
    std::vector<std::pair<ir::NodeId, std::vector<std::uint32_t>>> earlier;
    for (ir::NodeId c = node.firstChild; c != ir::kNone; c = model_.nodes[c].nextSibling) {
      std::vector<std::uint32_t> set = literalSet(model_.nodes[c].initial);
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
  std::size_t words_;
  struct Free {
    void operator()(Word* p) const { std::free(p); }
  };
  std::unique_ptr<Word, Free> changes_;  // per composite node, words_ each
  std::vector<Word> frames_;             // the state at each depth of the walk
};

}  // namespace

void checkFlow(const Model& model, Diagnostics& diags) {
  FlowAnalysis(model, diags).run();
}

}  // namespace marie::compiler
