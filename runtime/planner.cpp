// The planner strategies of docs/runtime.md, "The on-line planner". Macro preconditions and
// effects are bitsets, and a library index maps each goal literal to the
// macros that achieve it, so that a choice does not scan the whole library.
#include "runtime/planner.hpp"

#include <algorithm>
#include <iterator>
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
  const std::uint32_t words = program.flagWords;
  const std::size_t macros = program.macros.size();
  achievers_.resize(program.flags.size() * 2);
  requiring_.resize(program.flags.size() * 2);
  preTrue_.assign(macros * words, 0);
  preFalse_.assign(macros * words, 0);
  finalTrue_.assign(macros * words, 0);
  finalFalse_.assign(macros * words, 0);
  finalEmpty_.assign(macros, 0);
  for (ir::MacroId m = 0; m < macros; ++m) {
    const ir::Node& root = program.nodes[program.macros[m].root];
    for (std::uint32_t w = 0; w < words; ++w) {
      preTrue_[m * words + w] =
          program.mustTrue(root.initial)[w] | program.mustTrue(root.during)[w];
      preFalse_[m * words + w] =
          program.mustFalse(root.initial)[w] | program.mustFalse(root.during)[w];
      finalTrue_[m * words + w] = program.mustTrue(root.final)[w];
      finalFalse_[m * words + w] = program.mustFalse(root.final)[w];
    }
    finalEmpty_[m] = program.empty(root.final) ? 1 : 0;
    program.forEachLiteral(root.final, [&](ir::FlagId flag, bool value) {
      achievers_[literalIndex(flag, value)].push_back(m);
    });
    for (std::uint32_t w = 0; w < words; ++w) {
      for (std::uint64_t bits = preTrue_[m * words + w]; bits != 0; bits &= bits - 1)
        requiring_[literalIndex(w * 64 + __builtin_ctzll(bits), true)].push_back(m);
      for (std::uint64_t bits = preFalse_[m * words + w]; bits != 0; bits &= bits - 1)
        requiring_[literalIndex(w * 64 + __builtin_ctzll(bits), false)].push_back(m);
    }
  }
}

const std::vector<ir::MacroId>& MacroLibrary::achievers(const Goal& goal) const {
  return achievers_[literalIndex(goal.flag, goal.value)];
}

const std::vector<ir::MacroId>& MacroLibrary::requiring(const Goal& literal) const {
  return requiring_[literalIndex(literal.flag, literal.value)];
}

bool MacroLibrary::contextHolds(const ir::Program& program, const PlanRequest& request) {
  const std::uint64_t* t = request.duringMustTrue;
  const std::uint64_t* f = request.duringMustFalse;
  for (std::uint32_t w = 0; w < program.flagWords; ++w) {
    if ((request.status[w] & t[w]) != t[w] || (request.status[w] & f[w]) != 0) return false;
  }
  return true;
}

bool MacroLibrary::preconditionsHold(ir::MacroId macro, const std::uint64_t* status) const {
  const std::uint64_t* t = row(preTrue_, macro);
  const std::uint64_t* f = row(preFalse_, macro);
  for (std::uint32_t w = 0; w < program_.flagWords; ++w) {
    if ((status[w] & t[w]) != t[w] || (status[w] & f[w]) != 0) return false;
  }
  return true;
}

bool MacroLibrary::allowed(ir::MacroId macro, const PlanRequest& request) const {
  return preconditionsHold(macro, request.status) && contextHolds(program_, request);
}

bool MacroLibrary::finalHolds(ir::MacroId macro, const std::uint64_t* status) const {
  return !finalEmpty_[macro] && unmetFinalCount(macro, status) == 0;
}

bool MacroLibrary::usable(ir::MacroId macro, const PlanRequest& request) const {
  return !request.excluded[macro] && !finalHolds(macro, request.status) && allowed(macro, request);
}

std::uint32_t MacroLibrary::unmetPreconditionCount(ir::MacroId macro,
                                                   const std::uint64_t* status) const {
  const std::uint64_t* t = row(preTrue_, macro);
  const std::uint64_t* f = row(preFalse_, macro);
  std::uint32_t unmet = 0;
  for (std::uint32_t w = 0; w < program_.flagWords; ++w)
    unmet +=
        static_cast<std::uint32_t>(__builtin_popcountll((t[w] & ~status[w]) | (f[w] & status[w])));
  return unmet;
}

std::uint32_t MacroLibrary::unmetFinalCount(ir::MacroId macro, const std::uint64_t* status) const {
  const std::uint64_t* t = row(finalTrue_, macro);
  const std::uint64_t* f = row(finalFalse_, macro);
  std::uint32_t unmet = 0;
  for (std::uint32_t w = 0; w < program_.flagWords; ++w)
    unmet +=
        static_cast<std::uint32_t>(__builtin_popcountll((t[w] & ~status[w]) | (f[w] & status[w])));
  return unmet;
}

std::vector<Goal> MacroLibrary::unmetPreconditions(ir::MacroId macro,
                                                   const std::uint64_t* status) const {
  const std::uint64_t* t = row(preTrue_, macro);
  const std::uint64_t* f = row(preFalse_, macro);
  std::vector<Goal> unmet;
  for (std::uint32_t w = 0; w < program_.flagWords; ++w) {
    std::uint64_t missingTrue = t[w] & ~status[w];
    for (std::uint64_t bits = missingTrue | (f[w] & status[w]); bits != 0; bits &= bits - 1) {
      auto bit = static_cast<std::uint32_t>(__builtin_ctzll(bits));
      unmet.push_back({w * 64 + bit, ((missingTrue >> bit) & 1u) != 0});
    }
  }
  return unmet;
}

void MacroLibrary::achieversOf(const std::vector<Goal>& goals,
                               std::vector<ir::MacroId>& out) const {
  out.clear();
  if (goals.empty()) return;
  const auto& first = achievers(goals[0]);
  out.assign(first.begin(), first.end());
  // Each list is in library order: merging keeps the union in order.
  std::vector<ir::MacroId> merged;
  for (std::size_t g = 1; g < goals.size(); ++g) {
    const auto& list = achievers(goals[g]);
    if (list.empty()) continue;
    merged.clear();
    merged.reserve(out.size() + list.size());
    std::set_union(out.begin(), out.end(), list.begin(), list.end(), std::back_inserter(merged));
    out.swap(merged);
  }
}

std::vector<ir::MacroId> MacroLibrary::achieversOf(const std::vector<Goal>& goals) const {
  std::vector<ir::MacroId> out;
  achieversOf(goals, out);
  return out;
}

UsableMacros::UsableMacros(const MacroLibrary& library)
    : library_(library),
      status_(library.program().flagWords, 0),
      unmetPre_(library.program().macros.size(), 0),
      unmetFinal_(library.program().macros.size(), 0),
      bits_((library.program().macros.size() + 63) / 64, 0) {}

void UsableMacros::refresh(ir::MacroId m) {
  bool in = unmetPre_[m] == 0 && (library_.finalEmpty(m) || unmetFinal_[m] > 0);
  std::uint64_t bit = std::uint64_t{1} << (m % 64);
  bits_[m / 64] = in ? bits_[m / 64] | bit : bits_[m / 64] & ~bit;
}

void UsableMacros::rebuild(const std::uint64_t* status) {
  for (ir::MacroId m = 0; m < unmetPre_.size(); ++m) {
    unmetPre_[m] = library_.unmetPreconditionCount(m, status);
    unmetFinal_[m] = library_.unmetFinalCount(m, status);
    refresh(m);
  }
}

void UsableMacros::update(const std::uint64_t* status) {
  const std::uint32_t words = library_.program().flagWords;
  if (!valid_) {
    rebuild(status);
    std::copy(status, status + words, status_.begin());
    valid_ = true;
    return;
  }
  // What the changed flags touch, against a rebuild: the cheaper one.
  std::size_t touched = 0;
  for (std::uint32_t w = 0; w < words; ++w) {
    for (std::uint64_t bits = status[w] ^ status_[w]; bits != 0; bits &= bits - 1) {
      ir::FlagId flag = w * 64 + __builtin_ctzll(bits);
      for (bool value : {false, true}) {
        touched +=
            library_.requiring({flag, value}).size() + library_.achievers({flag, value}).size();
      }
    }
  }
  if (touched == 0) return;
  if (touched > unmetPre_.size() * words) {
    rebuild(status);
  } else {
    for (std::uint32_t w = 0; w < words; ++w) {
      for (std::uint64_t bits = status[w] ^ status_[w]; bits != 0; bits &= bits - 1) {
        ir::FlagId flag = w * 64 + __builtin_ctzll(bits);
        bool now = ((status[w] >> (flag % 64)) & 1u) != 0;
        // The literal `flag = now` came to hold; `flag = !now` no longer does.
        // Each macro's bit is refreshed after each change of its counts, so
        // it is right once the last one is made.
        for (ir::MacroId m : library_.requiring({flag, now})) {
          --unmetPre_[m];
          refresh(m);
        }
        for (ir::MacroId m : library_.requiring({flag, !now})) {
          ++unmetPre_[m];
          refresh(m);
        }
        for (ir::MacroId m : library_.achievers({flag, now})) {
          --unmetFinal_[m];
          refresh(m);
        }
        for (ir::MacroId m : library_.achievers({flag, !now})) {
          ++unmetFinal_[m];
          refresh(m);
        }
      }
    }
  }
  std::copy(status, status + words, status_.begin());
}

namespace {

// marie2001 and first: goal, then one step of regression, then any allowed macro.
class PaperPlanner : public Planner {
 public:
  PaperPlanner(const ir::Program& program, bool random)
      : library_(program), usable_(library_), random_(random) {}
  std::string name() const override { return random_ ? "marie2001" : "first"; }

  std::optional<PlanChoice> choose(const PlanRequest& request, Random& random) override {
    return choosePaper(library_, request, random, random_, usable_);
  }

  std::optional<NoChoiceExplanation> explainNoChoice(const PlanRequest& request) const override {
    return marie::runtime::explainNoChoice(library_, request);
  }

 private:
  MacroLibrary library_;
  UsableMacros usable_;
  bool random_;
};

class RegressPlanner : public Planner {
 public:
  explicit RegressPlanner(const ir::Program& program) : library_(program), usable_(library_) {}
  std::string name() const override { return "regress"; }

  // Breadth-first backwards from the goals through unmet preconditions; the
  // allowed macros found at the shallowest level start a shortest chain.
  std::optional<PlanChoice> choose(const PlanRequest& request, Random& random) override {
    // Under a context whose during does not hold no macro is allowed.
    if (!MacroLibrary::contextHolds(library_.program(), request)) return std::nullopt;
    usable_.update(request.status);
    constexpr int kMaxDepth = 16;
    // By literal: 0 not reached, kGoal a goal, else 1 + the macro whose
    // unmet precondition it was first found as.
    constexpr std::uint32_t kGoal = ~std::uint32_t{0};
    std::vector<std::uint32_t> reachedFrom(library_.program().flags.size() * 2, 0);
    std::vector<bool> visitedMacro(library_.program().macros.size(), false);
    std::vector<Goal> frontier;
    for (const Goal& g : request.goals) {
      if (reachedFrom[literalIndex(g.flag, g.value)] == 0) {
        reachedFrom[literalIndex(g.flag, g.value)] = kGoal;
        frontier.push_back(g);
      }
    }
    std::vector<ir::MacroId> achieving;
    for (int depth = 0; depth < kMaxDepth && !frontier.empty(); ++depth) {
      std::vector<ir::MacroId> candidates;
      std::vector<Goal> next;
      library_.achieversOf(frontier, achieving);
      for (ir::MacroId m : achieving) {
        if (request.excluded[m] || visitedMacro[m]) continue;
        visitedMacro[m] = true;
        if (usable_.contains(m)) {
          candidates.push_back(m);
        } else if (!usable_.preconditionsHold(m)) {
          for (const Goal& g : library_.unmetPreconditions(m, request.status)) {
            if (reachedFrom[literalIndex(g.flag, g.value)] == 0) {
              reachedFrom[literalIndex(g.flag, g.value)] = m + 1;
              next.push_back(g);
            }
          }
        }
      }
      if (!candidates.empty()) {
        ir::MacroId chosen = candidates[drawIndex(random, candidates.size())];
        PlanChoice choice{chosen, depth == 0 ? PlanStep::Goal : PlanStep::Regression, {}, {}, {}};
        for (const Goal& g : frontier) {
          if (!library_.achieves(chosen, g)) continue;
          choice.explanation.forLiteral = g;
          std::uint32_t origin = reachedFrom[literalIndex(g.flag, g.value)];
          if (origin != kGoal) choice.explanation.from = origin - 1;
          break;
        }
        choice.explanation.candidates = std::move(candidates);
        return choice;
      }
      frontier = std::move(next);
    }
    return choosePaper(library_, request, random, true, usable_);
  }

  std::optional<NoChoiceExplanation> explainNoChoice(const PlanRequest& request) const override {
    return marie::runtime::explainNoChoice(library_, request);
  }

 private:
  MacroLibrary library_;
  UsableMacros usable_;
};

class OfflinePlanner : public Planner {
 public:
  std::string name() const override { return "none"; }
  std::optional<PlanChoice> choose(const PlanRequest&, Random&) override { return std::nullopt; }
};

// `NAME+predict`: chooses as NAME does, and has a second NAME prepare choices ahead.
class PredictingPlanner : public Planner {
 public:
  PredictingPlanner(std::unique_ptr<Planner> chooser, std::unique_ptr<Planner> preparer)
      : chooser_(std::move(chooser)), preparer_(std::move(preparer)) {}
  std::string name() const override { return chooser_->name() + std::string(kPredictSuffix); }
  std::optional<PlanChoice> choose(const PlanRequest& request, Random& random) override {
    return chooser_->choose(request, random);
  }
  std::string noteOfNoChoice() const override { return chooser_->noteOfNoChoice(); }
  Planner* preparer() override { return preparer_.get(); }

 private:
  static constexpr std::string_view kPredictSuffix = "+predict";
  std::unique_ptr<Planner> chooser_, preparer_;
};

}  // namespace

std::optional<PlanChoice> choosePaper(const MacroLibrary& library, const PlanRequest& request,
                                      Random& random, bool randomChoice, UsableMacros& usable) {
  // Under a context whose during does not hold no macro is allowed.
  if (!MacroLibrary::contextHolds(library.program(), request)) return std::nullopt;
  usable.update(request.status);
  auto isUsable = [&](ir::MacroId m) { return !request.excluded[m] && usable.contains(m); };
  // The candidates move into the explanation: keeping them costs no copy.
  auto pick = [&](std::vector<ir::MacroId>& candidates, PlanStep step) {
    std::size_t index = randomChoice ? drawIndex(random, candidates.size()) : 0;
    PlanChoice choice{candidates[index], step, {}, {}, {}};
    choice.explanation.candidates = std::move(candidates);
    return choice;
  };
  // 1. Allowed macros that achieve a goal: each goal's achievers filtered
  //    (without a branch per macro: which pass is random), then merged in
  //    library order.
  std::vector<ir::MacroId> candidates, merged;
  for (const Goal& goal : request.goals) {
    const std::vector<ir::MacroId>& list = library.achievers(goal);
    std::size_t before = candidates.size(), kept = before;
    candidates.resize(before + list.size());
    for (ir::MacroId m : list) {
      candidates[kept] = m;
      kept += static_cast<std::size_t>(isUsable(m));
    }
    candidates.resize(kept);
    if (before != 0 && kept != before) {
      merged.clear();
      auto middle = candidates.begin() + static_cast<std::ptrdiff_t>(before);
      std::set_union(candidates.begin(), middle, middle, candidates.end(),
                     std::back_inserter(merged));
      candidates.swap(merged);
    }
  }
  if (!candidates.empty()) {
    PlanChoice choice = pick(candidates, PlanStep::Goal);
    for (const Goal& goal : request.goals) {
      if (library.achieves(choice.macro, goal)) {
        choice.explanation.forLiteral = goal;
        break;
      }
    }
    return choice;
  }

  // 2. One step of regression: the unmet preconditions of the achieving macros
  //    that are not allowed become the goals.
  std::vector<ir::MacroId> achieving;
  library.achieversOf(request.goals, achieving);
  std::vector<Goal> newGoals;
  std::vector<ir::MacroId> newGoalFrom;  // parallel: the macro each was first unmet for
  for (ir::MacroId m : achieving) {
    if (request.excluded[m] || usable.preconditionsHold(m)) continue;
    for (const Goal& g : library.unmetPreconditions(m, request.status)) {
      if (std::find(newGoals.begin(), newGoals.end(), g) == newGoals.end()) {
        newGoals.push_back(g);
        newGoalFrom.push_back(m);
      }
    }
  }
  std::vector<ir::MacroId> regressing;
  library.achieversOf(newGoals, regressing);
  for (ir::MacroId m : regressing) {
    if (isUsable(m)) candidates.push_back(m);
  }
  if (!candidates.empty()) {
    PlanChoice choice = pick(candidates, PlanStep::Regression);
    for (std::size_t i = 0; i < newGoals.size(); ++i) {
      if (library.achieves(choice.macro, newGoals[i])) {
        choice.explanation.forLiteral = newGoals[i];
        choice.explanation.from = newGoalFrom[i];
        break;
      }
    }
    return choice;
  }

  // 3. Any allowed macro (the only step that can choose one with an empty final).
  const std::vector<std::uint64_t>& bits = usable.bits();
  for (std::size_t w = 0; w < bits.size(); ++w) {
    for (std::uint64_t word = bits[w]; word != 0; word &= word - 1) {
      auto m = static_cast<ir::MacroId>(w * 64 + __builtin_ctzll(word));
      if (!request.excluded[m]) candidates.push_back(m);
    }
  }
  if (!candidates.empty()) return pick(candidates, PlanStep::Random);
  return std::nullopt;
}

NoChoiceExplanation explainNoChoice(const MacroLibrary& library, const PlanRequest& request,
                                    std::size_t closest) {
  const ir::Program& program = library.program();
  NoChoiceExplanation out;
  for (ir::FlagId flag = 0; flag < program.flags.size(); ++flag) {
    for (bool value : {false, true}) {
      const std::uint64_t* words = value ? request.duringMustTrue : request.duringMustFalse;
      bool required = ((words[flag / 64] >> (flag % 64)) & 1u) != 0;
      bool holds = (((request.status[flag / 64] >> (flag % 64)) & 1u) != 0) == value;
      if (required && !holds) out.context.push_back({flag, value});
    }
  }
  for (const Goal& goal : request.goals) {
    if (library.achievers(goal).empty()) out.unachievable.push_back(goal);
  }
  for (ir::MacroId m : library.achieversOf(request.goals)) {
    if (request.excluded[m]) {
      out.excluded.push_back(m);
    } else if (std::vector<Goal> unmet = library.unmetPreconditions(m, request.status);
               !unmet.empty()) {
      out.blocked.push_back({m, std::move(unmet)});
    }
  }
  // Stable: among as many unmet preconditions, library order.
  std::stable_sort(
      out.blocked.begin(), out.blocked.end(),
      [](const BlockedMacro& a, const BlockedMacro& b) { return a.unmet.size() < b.unmet.size(); });
  if (out.blocked.size() > closest) out.blocked.resize(closest);
  return out;
}

std::unique_ptr<Planner> makePlanner(const std::string& name, const ir::Program& program,
                                     std::span<const PlannerMaker> extra) {
  constexpr std::string_view kPredict = "+predict";
  if (name.size() > kPredict.size() && name.ends_with(kPredict)) {
    std::string base = name.substr(0, name.size() - kPredict.size());
    if (base.ends_with(kPredict))
      throw std::invalid_argument("planner `" + name + "`: `+predict` may be given once");
    return std::make_unique<PredictingPlanner>(makePlanner(base, program, extra),
                                               makePlanner(base, program, extra));
  }
  if (name == "marie2001") return std::make_unique<PaperPlanner>(program, true);
  if (name == "first") return std::make_unique<PaperPlanner>(program, false);
  if (name == "regress") return std::make_unique<RegressPlanner>(program);
  if (name == "none") return std::make_unique<OfflinePlanner>();
  std::string expected = "marie2001, first, regress, none";  // each also with `+predict`
  for (const PlannerMaker& maker : extra) {
    if (name.starts_with(maker.prefix))
      return maker.make(name.substr(maker.prefix.size()), program);
    expected += ", " + maker.usage;
  }
  throw std::invalid_argument("unknown planner `" + name + "`: expected " + expected);
}

}  // namespace marie::runtime
