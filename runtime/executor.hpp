// The executor: runs a program's mission against a world with an on-line
// planner, tick by tick (LANGUAGE.md sections 5 and 6).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "ir/ir.hpp"
#include "runtime/planner.hpp"
#include "runtime/trace.hpp"
#include "runtime/world.hpp"

namespace marie::runtime {

struct RunOptions {
  std::uint64_t seed = 0;
  Millis tickMs = 100;
  int maxReplans = 100;                          // mission-wide budget of inserted macros
  Millis maxTimeMs = -1;                         // -1: no limit
  bool realtime = false;                         // pace ticks by the wall clock
  const std::atomic<bool>* interrupt = nullptr;  // set by a signal handler: stop and report
};

struct RunResult {
  bool success = false;
  std::string reason;  // empty, `interrupted` or `max_time`
  int replans = 0;
  Millis endTimeMs = 0;
  double plannerSeconds = 0;  // wall time spent choosing macros
  std::vector<std::uint64_t> finalStatus;
};

// Runs one mission. `trace` may be null (no events are built at all).
// Throws WorldError when the world fails.
RunResult runMission(const ir::Program& program, World& world, Planner& planner,
                     const RunOptions& options, TraceSink* trace);

}  // namespace marie::runtime
