// The on-line planner behind one small interface (LANGUAGE.md section 5):
// given the goals of a node that can go no further, choose a macro.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "compiler/ir.hpp"
#include "runtime/random.hpp"

namespace marie::runtime {

// A goal literal: flag must become `value`.
struct Goal {
  ir::FlagId flag;
  bool value;
  friend bool operator==(const Goal&, const Goal&) = default;
};

enum class PlanStep : std::uint8_t { Goal, Regression, Random, Remote };
std::string_view stepName(PlanStep step);

struct PlanRequest {
  const std::uint64_t* status;          // current flags (program.flagWords words)
  // The effective during of the node the macro would be inserted under.
  const std::uint64_t* duringMustTrue;
  const std::uint64_t* duringMustFalse;
  std::vector<Goal> goals;              // the node's final literals that do not hold
  std::vector<bool> excluded;           // by MacroId: macros with an instance among the node's ancestors
};

struct PlanChoice {
  ir::MacroId macro;
  PlanStep step;
};

class Planner {
 public:
  virtual ~Planner() = default;
  // The strategy's name for the trace (`marie2001`, `first`, ...).
  virtual std::string name() const = 0;
  virtual std::optional<PlanChoice> choose(const PlanRequest& request, Random& random) = 0;
  // A note for the trace when the strategy had to fall back (remote timeouts).
  virtual std::string takeNotice() { return {}; }
};

// `marie2001`, `first`, `regress`, `none`, or `remote:HOST:PORT`. Throws
// std::invalid_argument naming the valid strategies for an unknown name.
std::unique_ptr<Planner> makePlanner(const std::string& name, const ir::Program& program);

}  // namespace marie::runtime
