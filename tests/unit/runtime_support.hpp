// Helpers for runtime tests: compile an inline plan, build an inline scripted
// world, run the mission, and read the trace as conformance-style lines.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "compiler/compile.hpp"
#include "runtime/executor.hpp"
#include "runtime/trace.hpp"

namespace marie::testing {

struct InlineRun {
  bool compiled = false;
  std::string diagnostics;  // rendered, when it did not compile
  runtime::RunResult result;
  std::vector<std::string> events;  // `start m`, `failure m/x during`, `replan m mac goal`...
  std::vector<marie::TraceEvent> trace;
  std::string json;                    // the JSON-lines trace
  std::vector<std::size_t> flushedAt;  // at each flush of the sink, the events so far
};

struct InlineOptions {
  std::string world;  // the text of a `.world` file; empty: the default world
  std::string planner = "first";
  runtime::RunOptions run;
  // false: what the world answers from start() reaches the executor through
  // finished() instead, as from a world that never answers from start().
  bool answersFromStart = true;
};

// Compiles `plan` (a `.plan` text) and runs it.
InlineRun runInline(const std::string& plan, const InlineOptions& options = {});

// The compiled program of an inline plan (nullptr with a failed CHECK when it does not compile).
std::shared_ptr<compiler::Compilation> compileInline(const std::string& plan);

// `start m`, `failure m/a during @1.5` (with time when `withTime`).
std::string describe(const marie::TraceEvent& event, bool withTime = false);

}  // namespace marie::testing
