// The executor: runs a program's mission against a world with an on-line
// planner, tick by tick (docs/runtime.md).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ir/ir.hpp"
#include "runtime/planner.hpp"
#include "runtime/predict.hpp"
#include "runtime/trace.hpp"
#include "runtime/world.hpp"

namespace marie::runtime {

// A request from outside to stop a run, set by a signal handler or another
// thread: the number of the first signal (SIGINT for Ctrl-C; any non-zero
// number for a stop that is no signal) and how many requests arrived. A second
// request asks to end at once, without waiting on the world.
struct Interrupt {
  // A stop that is no signal: an output of the run could not be written.
  static constexpr int kOutputFailed = -1;

  std::atomic<int> signal{0};
  std::atomic<int> count{0};

  bool requested() const { return count.load() > 0; }
  bool forced() const { return count.load() > 1; }
  // Usable in a signal handler: lock-free atomics only.
  void request(int number) {
    int expected = 0;
    signal.compare_exchange_strong(expected, number);
    count.fetch_add(1);
  }
};

// The `reason` of the `mission` event of a run cut by signal `number`
// (docs/runtime.md): `interrupted` for SIGINT (and any number that is not one
// of these), `terminated` for SIGTERM, `hangup` for SIGHUP, `broken_pipe` for
// SIGPIPE, `output_error` for Interrupt::kOutputFailed.
const char* interruptReason(int number);

// Called by runMission between ticks, on the thread that ticks: a live
// monitor publishes what the tick did there and may hold the run while its
// page has it paused. Returns the wall time it held the run, which a
// --realtime run does not make up for afterwards.
class TickHook {
 public:
  virtual ~TickHook() = default;
  virtual std::chrono::steady_clock::duration betweenTicks(Millis now) = 0;
};

struct RunOptions {
  std::uint64_t seed = 0;
  Millis tickMs = 100;
  int maxReplans = 100;                  // mission-wide budget of inserted macros
  Millis maxTimeMs = -1;                 // -1: no limit
  bool realtime = false;                 // pace ticks by the wall clock
  const Interrupt* interrupt = nullptr;  // set by a signal handler: stop and report
  TickHook* tickHook = nullptr;          // a live monitor (monitor/monitor.hpp)
  // Each planner answer arrives this long after the request (docs/runtime.md,
  // "Planner latency"); 0 answers at once.
  Millis plannerLatencyMs = 0;
  // A strategy that works ahead keeps at most this many preparations at once.
  int predictBudget = 4;
  // What earlier trials learned about where the plan fails: ranks what a
  // strategy that works ahead prepares. Null: the plan's own structure does.
  const FailureModel* predictModel = nullptr;
};

// What a strategy that works ahead did with its preparations.
struct PredictionCounts {
  int made = 0;       // preparations asked for
  int used = 0;       // answered a replan
  int discarded = 0;  // dropped: the state they assumed did not come, or the run ended
};

struct RunResult {
  bool success = false;
  std::string reason;  // empty, `max_time`, or an interruptReason()
  int replans = 0;
  Millis endTimeMs = 0;
  double plannerSeconds = 0;  // wall time spent choosing macros
  Millis plannerWaitMs = 0;   // simulated time nodes spent waiting for planner answers
  int rechosen = 0;           // answers no longer allowed when they arrived, asked again
  PredictionCounts prediction;
  std::vector<std::uint64_t> finalStatus;
};

// One mission, driven from outside one tick at a time: begin() starts the
// root at time 0, tick(now) moves the world to `now` and settles everything
// that is due, end() cuts what still runs (when given a reason), halts the
// world and emits the `mission` event. Times are the mission's own, from 0,
// and must not decrease. `trace` may be null (no events are built at all).
// Every call may throw WorldError when the world fails.
class MissionRun {
 public:
  MissionRun(const ir::Program& program, World& world, Planner& planner, const RunOptions& options,
             TraceSink* trace);
  ~MissionRun();
  MissionRun(const MissionRun&) = delete;
  MissionRun& operator=(const MissionRun&) = delete;

  void begin();
  void tick(Millis now);
  bool running() const;
  Millis now() const;
  // The flags now (program.flagWords words).
  const std::uint64_t* status() const;
  // `cutReason` is null when the mission ended by itself, else an
  // interruptReason(), `max_time` or the host's own word, which the `mission`
  // event carries.
  RunResult end(const char* cutReason);

 private:
  std::unique_ptr<class Executor> executor_;
};

// Runs one mission in the executor's own loop over MissionRun: simulated time
// in steps of options.tickMs (or paced by the wall clock with
// options.realtime), until it ends, options.maxTimeMs or options.interrupt.
// `trace` may be null. Throws WorldError when the world fails.
RunResult runMission(const ir::Program& program, World& world, Planner& planner,
                     const RunOptions& options, TraceSink* trace);

}  // namespace marie::runtime
