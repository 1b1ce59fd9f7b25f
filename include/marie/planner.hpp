// A planner of the host's own (docs/embedding.md, "A planner of your own"):
// when a node runs out of successors before its final condition holds, the
// mission asks it which macro to insert. The built-in strategies are chosen
// by name in MissionOptions instead.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace marie {

// A goal literal: `flag` must become `value`.
struct GoalLiteral {
  std::string flag;
  bool value = true;
};

// What the node needs, and what the library offers in the current state.
// Valid only during the call to Planner::choose.
class PlanningProblem {
 public:
  virtual ~PlanningProblem() = default;
  // The node's final literals that do not hold now.
  virtual const std::vector<GoalLiteral>& goals() const = 0;
  // A flag's value now; false for a name the program does not declare.
  virtual bool flag(std::string_view name) const = 0;
  // Macros that may be inserted now (their initial and during hold, and
  // they are neither an ancestor's instance nor already achieved), in
  // library order.
  virtual const std::vector<std::string>& usableMacros() const = 0;
  // Those of usableMacros() whose final has one of the goals: the paper's
  // first step.
  virtual const std::vector<std::string>& achievingMacros() const = 0;
  // A uniform index in [0, n) from the mission's seeded generator, so that a
  // random planner repeats its choices under the same seed.
  virtual std::size_t randomIndex(std::size_t n) = 0;
  // Optional, before choose() returns: the macros the choice was made
  // among and the goal literal (`flag` or `!flag`, or empty) it is for, for
  // the trace's replan event (docs/runtime.md, "The trace"). Names that are
  // not macros of the program are a programming error, as for choose().
  virtual void explain(const std::vector<std::string>& candidates, std::string_view forLiteral) {
    (void)candidates;
    (void)forLiteral;
  }
};

class Planner {
 public:
  virtual ~Planner() = default;
  // The strategy's name for the trace.
  virtual std::string name() const = 0;
  // The macro to insert, by name, or nothing: the node then fails as the
  // language says (docs/runtime.md, "The on-line planner"). A name that is
  // not among usableMacros() is a programming error: the tick that asked
  // throws std::logic_error.
  virtual std::optional<std::string> choose(PlanningProblem& problem) = 0;
};

}  // namespace marie
