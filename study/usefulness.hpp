// Whether each of a trial's picks was useful, by one rule whatever the
// strategy or the step that chose it (docs/experiment.md, "Useless picks"):
// a pick is useful when, as its macro instance ends, one of the goals of its
// `replan` event holds, or when it made true a precondition of a later
// useful pick at the same node that still held when that pick was made (a
// condition that some macro's final names: docs/experiment.md).
// Judged from the trace and the program alone.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "ir/ir.hpp"
#include "runtime/trace.hpp"

namespace marie::study::usefulness {

using Literal = std::pair<ir::FlagId, bool>;

// What the rule needs of a program: its flags by name, each macro's
// preconditions (the literals of its initial and of its during) and the
// literals some macro's final names, the ones a repair can be for. Built
// once, shared read-only between threads.
class Rules {
 public:
  explicit Rules(const ir::Program& program);

  const ir::Program& program() const { return program_; }
  std::optional<ir::FlagId> flag(std::string_view name) const;
  // The preconditions of the macro named `macro`; empty for an unknown name.
  const std::vector<Literal>& preconditions(std::string_view macro) const;
  // Whether some macro's final names `literal`: a condition the library
  // knows how to bring about, rather than a guard of the state.
  bool achievable(Literal literal) const;

 private:
  const ir::Program& program_;
  std::unordered_map<std::string, ir::FlagId> flags_;
  std::unordered_map<std::string, std::vector<Literal>> preconditions_;
  std::vector<Literal> achievable_;
  std::vector<Literal> none_;
};

// One pick as judged at the end of the trial.
struct Verdict {
  std::string node;   // the node the macro was inserted under
  std::string macro;  // the macro picked
  std::string step;   // the planner's step: goal, regression, random, remote
  Millis started = 0;
  Millis ended = 0;
  bool useful = false;
};

// Follows one trial's trace event by event and judges its picks at the end.
class Judge {
 public:
  explicit Judge(const Rules& rules);
  void event(const TraceEvent& event);
  // The verdicts in pick order. An instance still running when the trace
  // ends is judged as if it ended with the last event.
  std::vector<Verdict> verdicts() const;

 private:
  struct Pick {
    std::string node, macro, step, path;
    bool opened = false, ended = false;
    std::vector<Literal> goals;
    std::vector<bool> flagsAtPick;
    std::vector<std::uint64_t> changesAtPick;  // each flag's change count when picked
    Millis started = 0, endedAt = 0;
    bool goalHeldAtEnd = false;
    // Literals that held at the end and not at the pick, with the flag's
    // change count at the end: still the pick's doing while it is unchanged.
    std::vector<std::pair<Literal, std::uint64_t>> madeTrue;
  };
  static void end(Pick& pick, Millis t, const std::vector<bool>& flags,
                  const std::vector<std::uint64_t>& changes);

  const Rules& rules_;
  std::vector<bool> flags_;
  std::vector<std::uint64_t> changes_;
  std::vector<Pick> picks_;
  std::vector<std::size_t> open_;  // indexes into picks_, innermost last
  Millis last_ = 0;
};

// Whether trace node `node` is the instance `prefix` (`parent/macro`) or
// `prefix#k`, a later one of the same name.
bool isInstance(const std::string& node, const std::string& prefix);

}  // namespace marie::study::usefulness
