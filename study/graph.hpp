// `marie graph`: the plan tree of a program as Graphviz DOT, optionally with
// the outcome of each node and the macro instances the planner inserted, as
// read from a run's trace (docs/runtime.md, "The trace").
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ir/ir.hpp"
#include "runtime/trace.hpp"

namespace marie::study {

// A trace line that is not a trace event; `line` is 1-based.
class TraceReadError : public std::runtime_error {
 public:
  TraceReadError(std::size_t line, const std::string& message)
      : std::runtime_error(message), line(line) {}
  std::size_t line;
};

// Reads a JSON-lines trace as written by JsonTraceWriter. Empty lines are
// skipped; anything else that is not an event throws TraceReadError.
std::vector<TraceEvent> parseTraceJsonLines(std::string_view text);

struct PlanGraph {
  std::string dot;
  // Paths the trace names that are neither a node of the plan nor of an
  // instance it inserted: the trace is probably of another plan.
  std::vector<std::string> unknownNodes;
};

// The mission tree (and, with a trace, its inserted macro instances and each
// node's outcome) plus one cluster per library macro.
PlanGraph planGraph(const ir::Program& program, const std::vector<TraceEvent>* trace = nullptr);

}  // namespace marie::study
