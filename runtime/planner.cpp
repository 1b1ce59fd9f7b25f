// The planner strategies of docs/runtime.md, "The on-line planner". Macro preconditions and
// effects are bitsets, and a library index maps each goal literal to the
// macros that achieve it, so that a choice does not scan the whole library.
#include "runtime/planner.hpp"

#include <algorithm>
#include <stdexcept>

namespace marie::runtime {

std::string_view stepName(PlanStep step) {
  switch (step) {
    case PlanStep::Goal:
      return "goal";
    case PlanStep::Regression:
      return "regression";
    case PlanStep::Random:
      return "random";
    case PlanStep::Remote:
      return "remote";
    case PlanStep::Host:
      return "host";
  }
  return "goal";
}

namespace {

// A literal as an index: flag * 2 + (value ? 1 : 0).
std::uint32_t literalIndex(ir::FlagId flag, bool value) {
  return flag * 2 + (value ? 1u : 0u);
}

}  // namespace

MacroLibrary::MacroLibrary(const ir::Program& program) : program_(program) {
  achievers_.resize(program.flags.size() * 2);
  for (ir::MacroId m = 0; m < program.macros.size(); ++m) {
    program.forEachLiteral(
        program.nodes[program.macros[m].root].final,
        [&](ir::FlagId flag, bool value) { achievers_[literalIndex(flag, value)].push_back(m); });
  }
}

const std::vector<ir::MacroId>& MacroLibrary::achievers(const Goal& goal) const {
  return achievers_[literalIndex(goal.flag, goal.value)];
}

bool MacroLibrary::allowed(ir::MacroId macro, const PlanRequest& request) const {
  const ir::Node& root = program_.nodes[program_.macros[macro].root];
  if (!program_.holds(root.initial, request.status) || !program_.holds(root.during, request.status))
    return false;
  const std::uint64_t* t = request.duringMustTrue;
  const std::uint64_t* f = request.duringMustFalse;
  for (std::uint32_t w = 0; w < program_.flagWords; ++w) {
    if ((request.status[w] & t[w]) != t[w] || (request.status[w] & f[w]) != 0) return false;
  }
  return true;
}

bool MacroLibrary::finalHolds(ir::MacroId macro, const std::uint64_t* status) const {
  const ir::Node& root = program_.nodes[program_.macros[macro].root];
  return !program_.empty(root.final) && program_.holds(root.final, status);
}

bool MacroLibrary::usable(ir::MacroId macro, const PlanRequest& request) const {
  return !request.excluded[macro] && !finalHolds(macro, request.status) && allowed(macro, request);
}

std::vector<Goal> MacroLibrary::unmetPreconditions(ir::MacroId macro,
                                                   const std::uint64_t* status) const {
  const ir::Node& root = program_.nodes[program_.macros[macro].root];
  std::vector<Goal> unmet;
  for (ir::CondId c : {root.initial, root.during}) {
    const std::uint64_t* t = program_.mustTrue(c);
    const std::uint64_t* f = program_.mustFalse(c);
    for (std::uint32_t w = 0; w < program_.flagWords; ++w) {
      std::uint64_t missingTrue = t[w] & ~status[w];
      std::uint64_t missingFalse = f[w] & status[w];
      for (std::uint64_t bits = missingTrue | missingFalse; bits != 0; bits &= bits - 1) {
        auto flag = static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits));
        Goal goal{flag, ((missingTrue >> (flag % 64)) & 1u) != 0};
        if (std::find(unmet.begin(), unmet.end(), goal) == unmet.end()) unmet.push_back(goal);
      }
    }
  }
  return unmet;
}

std::vector<ir::MacroId> MacroLibrary::achieversOf(const std::vector<Goal>& goals) const {
  std::vector<ir::MacroId> out;
  for (const Goal& goal : goals) {
    const auto& list = achievers(goal);
    out.insert(out.end(), list.begin(), list.end());
  }
  std::sort(out.begin(), out.end());  // library order, each once
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

namespace {

// marie2001 and first: goal, then one step of regression, then any allowed macro.
class PaperPlanner : public Planner {
 public:
  PaperPlanner(const ir::Program& program, bool random) : library_(program), random_(random) {}
  std::string name() const override { return random_ ? "marie2001" : "first"; }

  std::optional<PlanChoice> choose(const PlanRequest& request, Random& random) override {
    return choosePaper(library_, request, random, random_);
  }

 private:
  MacroLibrary library_;
  bool random_;
};

class RegressPlanner : public Planner {
 public:
  explicit RegressPlanner(const ir::Program& program) : library_(program) {}
  std::string name() const override { return "regress"; }

  // Breadth-first backwards from the goals through unmet preconditions; the
  // allowed macros found at the shallowest level start a shortest chain.
  std::optional<PlanChoice> choose(const PlanRequest& request, Random& random) override {
    constexpr int kMaxDepth = 16;
    std::vector<std::uint8_t> visitedLiteral(library_.program().flags.size() * 2, 0);
    std::vector<bool> visitedMacro(library_.program().macros.size(), false);
    std::vector<Goal> frontier;
    for (const Goal& g : request.goals) {
      if (!visitedLiteral[literalIndex(g.flag, g.value)]) {
        visitedLiteral[literalIndex(g.flag, g.value)] = 1;
        frontier.push_back(g);
      }
    }
    for (int depth = 0; depth < kMaxDepth && !frontier.empty(); ++depth) {
      std::vector<ir::MacroId> candidates;
      std::vector<Goal> next;
      for (ir::MacroId m : library_.achieversOf(frontier)) {
        if (request.excluded[m] || visitedMacro[m]) continue;
        visitedMacro[m] = true;
        if (library_.usable(m, request)) {
          candidates.push_back(m);
        } else if (!library_.allowed(m, request)) {
          for (const Goal& g : library_.unmetPreconditions(m, request.status)) {
            if (!visitedLiteral[literalIndex(g.flag, g.value)]) {
              visitedLiteral[literalIndex(g.flag, g.value)] = 1;
              next.push_back(g);
            }
          }
        }
      }
      if (!candidates.empty()) {
        return PlanChoice{candidates[drawIndex(random, candidates.size())],
                          depth == 0 ? PlanStep::Goal : PlanStep::Regression,
                          {},
                          {}};
      }
      frontier = std::move(next);
    }
    return choosePaper(library_, request, random, true);
  }

 private:
  MacroLibrary library_;
};

class OfflinePlanner : public Planner {
 public:
  std::string name() const override { return "none"; }
  std::optional<PlanChoice> choose(const PlanRequest&, Random&) override { return std::nullopt; }
};

}  // namespace

std::optional<PlanChoice> choosePaper(const MacroLibrary& library, const PlanRequest& request,
                                      Random& random, bool randomChoice) {
  auto pick = [&](const std::vector<ir::MacroId>& candidates, PlanStep step) {
    std::size_t index = randomChoice ? drawIndex(random, candidates.size()) : 0;
    return PlanChoice{candidates[index], step, {}, {}};
  };
  // 1. Allowed macros that achieve a goal.
  std::vector<ir::MacroId> achieving = library.achieversOf(request.goals);
  std::vector<ir::MacroId> candidates;
  for (ir::MacroId m : achieving) {
    if (library.usable(m, request)) candidates.push_back(m);
  }
  if (!candidates.empty()) return pick(candidates, PlanStep::Goal);

  // 2. One step of regression: the unmet preconditions of the achieving macros
  //    that are not allowed become the goals.
  std::vector<Goal> newGoals;
  for (ir::MacroId m : achieving) {
    if (request.excluded[m] || library.allowed(m, request)) continue;
    for (const Goal& g : library.unmetPreconditions(m, request.status)) {
      if (std::find(newGoals.begin(), newGoals.end(), g) == newGoals.end()) newGoals.push_back(g);
    }
  }
  for (ir::MacroId m : library.achieversOf(newGoals)) {
    if (library.usable(m, request)) candidates.push_back(m);
  }
  if (!candidates.empty()) return pick(candidates, PlanStep::Regression);

  // 3. Any allowed macro (the only step that can choose one with an empty final).
  for (ir::MacroId m = 0; m < library.program().macros.size(); ++m) {
    if (library.usable(m, request)) candidates.push_back(m);
  }
  if (!candidates.empty()) return pick(candidates, PlanStep::Random);
  return std::nullopt;
}

std::unique_ptr<Planner> makePlanner(const std::string& name, const ir::Program& program,
                                     std::span<const PlannerMaker> extra) {
  if (name == "marie2001") return std::make_unique<PaperPlanner>(program, true);
  if (name == "first") return std::make_unique<PaperPlanner>(program, false);
  if (name == "regress") return std::make_unique<RegressPlanner>(program);
  if (name == "none") return std::make_unique<OfflinePlanner>();
  std::string expected = "marie2001, first, regress, none";
  for (const PlannerMaker& maker : extra) {
    if (name.starts_with(maker.prefix))
      return maker.make(name.substr(maker.prefix.size()), program);
    expected += ", " + maker.usage;
  }
  throw std::invalid_argument("unknown planner `" + name + "`: expected " + expected);
}

}  // namespace marie::runtime
