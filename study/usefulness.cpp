// The one rule for useful picks (docs/experiment.md, "Useless picks").
#include "study/usefulness.hpp"

#include <algorithm>

namespace marie::study::usefulness {

Rules::Rules(const ir::Program& program) : program_(program) {
  for (ir::FlagId f = 0; f < program.flags.size(); ++f)
    flags_.emplace(std::string(program.str(program.flags[f].name)), f);
  for (const ir::Macro& macro : program.macros) {
    const ir::Node& root = program.nodes[macro.root];
    std::vector<Literal> literals;
    auto add = [&](ir::FlagId flag, bool value) {
      Literal literal{flag, value};
      if (std::find(literals.begin(), literals.end(), literal) == literals.end())
        literals.push_back(literal);
    };
    program.forEachLiteral(root.initial, add);
    program.forEachLiteral(root.during, add);
    preconditions_.emplace(std::string(program.str(macro.name)), std::move(literals));
    program.forEachLiteral(root.final, [&](ir::FlagId flag, bool value) {
      Literal literal{flag, value};
      if (!achievable(literal)) achievable_.push_back(literal);
    });
  }
}

std::optional<ir::FlagId> Rules::flag(std::string_view name) const {
  auto found = flags_.find(std::string(name));
  if (found == flags_.end()) return std::nullopt;
  return found->second;
}

bool Rules::achievable(Literal literal) const {
  return std::find(achievable_.begin(), achievable_.end(), literal) != achievable_.end();
}

const std::vector<Literal>& Rules::preconditions(std::string_view macro) const {
  auto found = preconditions_.find(std::string(macro));
  return found == preconditions_.end() ? none_ : found->second;
}

Judge::Judge(const Rules& rules)
    : rules_(rules),
      flags_(rules.program().flags.size(), false),
      changes_(rules.program().flags.size(), 0) {
  const ir::Program& program = rules.program();
  for (ir::FlagId f = 0; f < program.flags.size(); ++f) flags_[f] = program.flags[f].initial;
}

bool isInstance(const std::string& node, const std::string& prefix) {
  if (!node.starts_with(prefix)) return false;
  if (node.size() == prefix.size()) return true;
  if (node[prefix.size()] != '#' || node.size() == prefix.size() + 1) return false;
  return std::all_of(node.begin() + static_cast<std::ptrdiff_t>(prefix.size()) + 1, node.end(),
                     [](char c) { return c >= '0' && c <= '9'; });
}

void Judge::end(Pick& pick, Millis t, const std::vector<bool>& flags,
                const std::vector<std::uint64_t>& changes) {
  pick.ended = true;
  pick.endedAt = t;
  for (const auto& [flag, value] : pick.goals) pick.goalHeldAtEnd |= flags[flag] == value;
  for (ir::FlagId f = 0; f < flags.size(); ++f) {
    if (flags[f] != pick.flagsAtPick[f]) pick.madeTrue.push_back({{f, flags[f]}, changes[f]});
  }
}

void Judge::event(const TraceEvent& e) {
  last_ = e.t;
  bool nodeEvent = e.kind == EventKind::Start || e.kind == EventKind::Success ||
                   e.kind == EventKind::Skip || e.kind == EventKind::Failure;
  // The first node event after a replan is the new instance's.
  if (nodeEvent && !open_.empty()) {
    Pick& newest = picks_[open_.back()];
    if (!newest.opened && isInstance(e.node, newest.path)) {
      newest.path = e.node;
      newest.opened = true;
      newest.started = e.t;
    }
  }
  switch (e.kind) {
    case EventKind::Flag: {
      std::optional<ir::FlagId> flag = rules_.flag(e.flag);
      if (!flag || flags_[*flag] == e.value) break;
      flags_[*flag] = e.value;
      ++changes_[*flag];
      break;
    }
    case EventKind::Success:
    case EventKind::Skip:
    case EventKind::Failure:
      for (std::size_t i = open_.size(); i-- > 0;) {
        Pick& pick = picks_[open_[i]];
        if (!pick.opened || pick.path != e.node) continue;
        end(pick, e.t, flags_, changes_);
        open_.erase(open_.begin() + static_cast<std::ptrdiff_t>(i));
        break;
      }
      break;
    case EventKind::Replan: {
      Pick pick;
      pick.node = e.node;
      pick.macro = e.macro;
      pick.step = e.step;
      pick.path = e.node + "/" + e.macro;
      pick.started = e.t;
      for (const std::string& goal : e.goals) {
        bool negated = !goal.empty() && goal[0] == '!';
        std::optional<ir::FlagId> flag = rules_.flag(negated ? goal.substr(1) : goal);
        if (flag) pick.goals.emplace_back(*flag, !negated);
      }
      pick.flagsAtPick = flags_;
      pick.changesAtPick = changes_;
      open_.push_back(picks_.size());
      picks_.push_back(std::move(pick));
      break;
    }
    case EventKind::Start:
    case EventKind::ReplanFailed:
    case EventKind::Mission:
    case EventKind::PlannerWait:
      break;
  }
}

std::vector<Verdict> Judge::verdicts() const {
  std::vector<Pick> picks = picks_;
  // Instances the trace left running end with it, as the flags stand.
  for (Pick& pick : picks) {
    if (!pick.ended) end(pick, last_, flags_, changes_);
  }
  std::vector<Verdict> verdicts(picks.size());
  // Later picks first: a pick's usefulness depends only on later ones.
  for (std::size_t i = picks.size(); i-- > 0;) {
    const Pick& pick = picks[i];
    bool useful = pick.goalHeldAtEnd;
    for (std::size_t j = i + 1; j < picks.size() && !useful; ++j) {
      const Pick& later = picks[j];
      if (!verdicts[j].useful || later.node != pick.node) continue;
      for (const Literal& needed : rules_.preconditions(later.macro)) {
        if (!rules_.achievable(needed)) continue;  // a guard, not a preparation
        for (const auto& [literal, changes] : pick.madeTrue) {
          // Made true by this pick, and untouched from its end to the later pick.
          if (literal == needed && later.changesAtPick[literal.first] == changes) useful = true;
        }
      }
    }
    verdicts[i] = Verdict{pick.node, pick.macro, pick.step, pick.started, pick.endedAt, useful};
  }
  return verdicts;
}

}  // namespace marie::study::usefulness
