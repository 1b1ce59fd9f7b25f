// The on-line planner behind one small interface (docs/runtime.md, "The on-line planner"):
// given the goals of a node that can go no further, choose a macro.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "ir/ir.hpp"
#include "runtime/random.hpp"

namespace marie::runtime {

// A goal literal: flag must become `value`.
struct Goal {
  ir::FlagId flag;
  bool value;
  friend bool operator==(const Goal&, const Goal&) = default;
};

// Host: a planner of an embedding program's own (marie/planner.hpp).
enum class PlanStep : std::uint8_t { Goal, Regression, Random, Remote, Host };
std::string_view stepName(PlanStep step);

struct PlanRequest {
  const std::uint64_t* status;  // current flags (program.flagWords words)
  // The effective during of the node the macro would be inserted under.
  const std::uint64_t* duringMustTrue;
  const std::uint64_t* duringMustFalse;
  std::vector<Goal> goals;     // the node's final literals that do not hold
  std::vector<bool> excluded;  // by MacroId: macros with an instance among the node's ancestors,
                               // and those a `macros:` list of the node or an ancestor leaves out
};

inline constexpr ir::MacroId kNoMacro = ~ir::MacroId{0};

// Why a macro was chosen, for the trace (docs/runtime.md, "The trace"):
// ids only, turned into names when a trace is written.
struct PlanExplanation {
  // The macros the step chose among, in library order; empty when the
  // planner said nothing (a host planner, an older planner service).
  std::vector<ir::MacroId> candidates;
  // Goal and regression steps: the literal the chosen macro achieves (a
  // goal, or the unmet precondition a regression pick is for).
  std::optional<Goal> forLiteral;
  // Regression: the macro whose unmet precondition `forLiteral` is.
  ir::MacroId from = kNoMacro;
  // Remote: the step the server's planner took.
  std::optional<PlanStep> remoteStep;
};

struct PlanChoice {
  ir::MacroId macro;
  PlanStep step;
  std::string strategy;  // who chose, when not the planner itself (a remote fallback)
  std::string note;      // why, for the trace
  PlanExplanation explanation;
};

// An achiever of a goal that could not be chosen, with what blocked it.
struct BlockedMacro {
  ir::MacroId macro;
  std::vector<Goal> unmet;  // its initial and during literals that do not hold
};

// What was missing when no macro was found (docs/runtime.md, "The trace").
struct NoChoiceExplanation {
  std::vector<Goal> unachievable;     // goals that no macro's final has
  std::vector<BlockedMacro> blocked;  // the closest achievers: fewest unmet preconditions first
  std::vector<ir::MacroId> excluded;  // achievers with an instance among the node's ancestors
  std::vector<Goal> context;          // literals of the node's during that do not hold
};

class Planner {
 public:
  virtual ~Planner() = default;
  // The strategy's name for the trace (`marie2001`, `first`, ...).
  virtual std::string name() const = 0;
  virtual std::optional<PlanChoice> choose(const PlanRequest& request, Random& random) = 0;
  // After a choose() that found no macro: why, for the trace, when there is
  // more to say than that none was usable (a remote server's failure).
  virtual std::string noteOfNoChoice() const { return {}; }
  // A strategy with `+predict` (docs/runtime.md, "Working ahead"): a second
  // instance of the strategy, which prepares choices on a thread of its own.
  // Null for a strategy that does not work ahead.
  virtual Planner* preparer() { return nullptr; }
  // After a choose() that found no macro, for the trace: what was missing;
  // nothing when the strategy never chooses (`none`). Asked only when a
  // trace is written.
  virtual std::optional<NoChoiceExplanation> explainNoChoice(const PlanRequest&) const {
    return std::nullopt;
  }
};

// The macros of a program with what the strategies ask of them; built once per run.
// Each macro's preconditions (its root's initial and during) and final are
// kept as flat bitsets, one row per macro, so a check reads one row.
class MacroLibrary {
 public:
  explicit MacroLibrary(const ir::Program& program);
  const ir::Program& program() const { return program_; }

  // Macros whose `final` has the goal literal, in library order.
  const std::vector<ir::MacroId>& achievers(const Goal& goal) const;
  // The union over goals, in library order, each macro once.
  std::vector<ir::MacroId> achieversOf(const std::vector<Goal>& goals) const;
  void achieversOf(const std::vector<Goal>& goals, std::vector<ir::MacroId>& out) const;
  // Macros whose initial or own during has the literal, in library order.
  const std::vector<ir::MacroId>& requiring(const Goal& literal) const;
  // Its initial, own during and the context's during hold.
  bool allowed(ir::MacroId macro, const PlanRequest& request) const;
  // Its initial and own during hold in `status`.
  bool preconditionsHold(ir::MacroId macro, const std::uint64_t* status) const;
  // The context's during (the node's effective during) holds.
  static bool contextHolds(const ir::Program& program, const PlanRequest& request);
  // A non-empty final that already holds: choosing it would do nothing.
  bool finalHolds(ir::MacroId macro, const std::uint64_t* status) const;
  bool finalEmpty(ir::MacroId macro) const { return finalEmpty_[macro] != 0; }
  // Not excluded, not already achieved, and allowed.
  bool usable(ir::MacroId macro, const PlanRequest& request) const;
  // The literals of its initial and during that do not hold, in flag order.
  std::vector<Goal> unmetPreconditions(ir::MacroId macro, const std::uint64_t* status) const;
  // How many of the literals of its initial and during, and of its final, do
  // not hold.
  std::uint32_t unmetPreconditionCount(ir::MacroId macro, const std::uint64_t* status) const;
  std::uint32_t unmetFinalCount(ir::MacroId macro, const std::uint64_t* status) const;
  // Its final has the literal.
  bool achieves(ir::MacroId macro, const Goal& literal) const {
    const std::uint64_t* words = row(literal.value ? finalTrue_ : finalFalse_, macro);
    return ((words[literal.flag / 64] >> (literal.flag % 64)) & 1u) != 0;
  }

 private:
  const std::uint64_t* row(const std::vector<std::uint64_t>& rows, ir::MacroId macro) const {
    return &rows[std::size_t{macro} * program_.flagWords];
  }

  const ir::Program& program_;
  std::vector<std::vector<ir::MacroId>> achievers_;  // by literal: flag * 2 + value
  std::vector<std::vector<ir::MacroId>> requiring_;  // by literal
  std::vector<std::uint64_t> preTrue_, preFalse_;    // by macro, flagWords words each
  std::vector<std::uint64_t> finalTrue_, finalFalse_;
  std::vector<std::uint8_t> finalEmpty_;
};

// The macros whose preconditions hold and whose final does not already hold,
// as a bitset kept up to date from one status to the next: a change of a flag
// touches only the macros that mention it (docs/runtime.md, "The on-line
// planner"). One per planner, as the runs that use it are one at a time.
class UsableMacros {
 public:
  explicit UsableMacros(const MacroLibrary& library);
  // Brings the set to `status` (program.flagWords words).
  void update(const std::uint64_t* status);
  // After update(): its initial and own during hold, and its final does not.
  bool contains(ir::MacroId macro) const { return ((bits_[macro / 64] >> (macro % 64)) & 1u) != 0; }
  // After update(): its initial and own during hold.
  bool preconditionsHold(ir::MacroId macro) const { return unmetPre_[macro] == 0; }
  // The set, 64 macros a word.
  const std::vector<std::uint64_t>& bits() const { return bits_; }

 private:
  void rebuild(const std::uint64_t* status);
  void refresh(ir::MacroId macro);

  const MacroLibrary& library_;
  bool valid_ = false;
  std::vector<std::uint64_t> status_;  // the status the set is for
  std::vector<std::uint32_t> unmetPre_, unmetFinal_;
  std::vector<std::uint64_t> bits_;
};

// The paper's algorithm (figure 5): goal, one step of regression, random.
// With randomChoice false it takes the first candidate of each step. The
// checks read `usable`, brought to request.status here.
std::optional<PlanChoice> choosePaper(const MacroLibrary& library, const PlanRequest& request,
                                      Random& random, bool randomChoice, UsableMacros& usable);

// A family of strategies that a layer above the runtime provides, such as
// `remote:HOST:PORT` (remote/remote_planner.hpp): a name that starts with
// `prefix` is made by `make` from the rest of the name.
struct PlannerMaker {
  std::string prefix;  // `remote:`
  std::string usage;   // `remote:HOST:PORT`, for the error of an unknown name
  std::function<std::unique_ptr<Planner>(const std::string& argument, const ir::Program&)> make;
};

// What kept every macro from `request`: the goals no macro achieves, the
// achievers closest to usable (at most `closest`, fewest unmet
// preconditions first, then library order), the excluded ones, the unmet
// literals of the context's during.
NoChoiceExplanation explainNoChoice(const MacroLibrary& library, const PlanRequest& request,
                                    std::size_t closest = 3);

// `marie2001`, `first`, `regress`, `none`, or a name of one of `extra`; any
// of them with `+predict` after it works ahead (Planner::preparer()).
// Throws std::invalid_argument naming the valid strategies for an unknown name.
std::unique_ptr<Planner> makePlanner(const std::string& name, const ir::Program& program,
                                     std::span<const PlannerMaker> extra = {});

}  // namespace marie::runtime
