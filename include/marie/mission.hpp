// A mission that the host drives (docs/embedding.md): the host binds the
// program's operations to its own handlers, reports sensor flags and
// finished operations, and calls tick() from its own loop at its own rate.
// The executor's semantics are those of `marie run` (docs/runtime.md); only
// who owns the clock differs.
//
// Threads: start(), tick(), stop() and the queries are called from one
// thread at a time (the host's loop). setSensor() and finishOperation() may
// be called from any thread, at any time: they queue what they report, and
// the next tick applies it. Operation handlers and trace callbacks run on
// the thread that calls start(), tick() or stop(), inside that call; they may
// call setSensor() and finishOperation() but not tick() or stop().
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <marie/planner.hpp>
#include <marie/program.hpp>
#include <marie/trace.hpp>

namespace marie {

// Names one start of an operation; unique within a mission.
using OperationHandle = std::uint64_t;

// An argument of an operation call, converted to SI units.
struct ArgumentValue {
  enum class Type : std::uint8_t {
    Bool,
    Int,
    Number,
    String,
    Length,
    Duration,
    Angle,
    Speed,
    Enum
  };
  std::string name;  // the parameter's
  Type type = Type::Int;
  bool boolean = false;      // Bool
  std::int64_t integer = 0;  // Int
  double number = 0;         // Number and the quantities: m, s, rad, m/s
  std::string text;          // String, and an Enum's value
};

// What a start handler receives.
struct OperationCall {
  OperationHandle handle = 0;
  std::string operation;                 // the operation's name
  std::string node;                      // the leaf's path in the tree (`deliver/plan_route`)
  Millis now = 0;                        // mission time
  std::vector<ArgumentValue> arguments;  // in parameter order, defaults filled in

  // The argument of parameter `name`, or null.
  const ArgumentValue* argument(std::string_view name) const;
};

struct OperationHandlers {
  // A leaf starts the operation. It runs until the host calls
  // finishOperation(handle, ...), which this call may do itself for an
  // operation that is over at once.
  std::function<void(const OperationCall& call)> start;
  // The mission stops the operation before it finished: a during condition
  // broke, its timeout passed, a sibling ended an `action any`, or the
  // mission ended. A finish reported for it afterwards is ignored. Optional.
  std::function<void(OperationHandle handle, Millis now)> abort;
};

struct MissionOptions {
  std::uint64_t seed = 0;             // the planner's random choices
  int maxReplans = 100;               // mission-wide budget of inserted macros
  std::string planner = "marie2001";  // `marie2001`, `first`, `regress` or `none`, each
                                      // also with `+predict` (docs/runtime.md, "Working ahead")
  // Each planner answer arrives this long after the request, in mission time
  // (docs/runtime.md, "Planner latency"); 0 answers at once.
  Millis plannerLatency = 0;
  int predictBudget = 4;  // +predict: preparations kept at once
  // A planner of the host's own; when set, `planner` is not used.
  std::shared_ptr<Planner> customPlanner;
};

struct MissionOutcome {
  bool success = false;
  // Empty when the mission ended by itself; else the reason given to stop().
  std::string reason;
  int replans = 0;     // macros inserted
  Millis endTime = 0;  // mission time of the end
};

class Mission {
 public:
  // Throws std::invalid_argument when the program has no mission, the
  // planner's name is unknown, the planner latency is negative or the predict
  // budget under 1.
  explicit Mission(Program program, MissionOptions options = {});
  ~Mission();
  Mission(Mission&&) noexcept;
  Mission& operator=(Mission&&) noexcept;
  Mission(const Mission&) = delete;
  Mission& operator=(const Mission&) = delete;

  const Program& program() const;

  // --- before start()
  // Binds one operation. Throws std::invalid_argument for a name the program
  // does not declare or a handler without `start`.
  void bindOperation(std::string_view operation, OperationHandlers handlers);
  // Binds every operation that has no handler of its own.
  void bindEveryOperation(OperationHandlers handlers);
  // Every trace event (docs/runtime.md, "The trace"), as it happens.
  void onTrace(std::function<void(const TraceEvent& event)> callback);
  // The same to a sink, for example a JsonTraceWriter; it must outlive the mission.
  void addTraceSink(TraceSink& sink);

  // --- the host's loop
  // Starts the root at host time `now`: mission time 0. Sensor values set
  // before are the initial ones. Throws std::logic_error when an operation
  // of the program has no handler, or when the mission was started already.
  void start(std::int64_t now);
  // Applies what the host reported since the last tick (sensors, finished
  // operations), then everything due at host time `now`: timeouts, during
  // conditions, the starts and aborts that follow, the planner. Does nothing
  // once the mission has ended. Throws std::logic_error before start() or
  // when `now` is earlier than the last tick's.
  void tick(std::int64_t now);
  // Ends a running mission now: every running node is halted (its
  // operations aborted), and the outcome is a failure with `reason`.
  void stop(std::string_view reason = "interrupted");

  bool started() const;
  bool running() const;
  // Set once the mission has ended.
  const std::optional<MissionOutcome>& outcome() const;
  // Mission time of the last start() or tick().
  Millis missionTime() const;
  // A flag's value now. Throws std::invalid_argument for an unknown name.
  bool flag(std::string_view name) const;

  // --- from any thread
  // Reports a sensor flag's new value. Throws std::invalid_argument for a
  // name that is not a sensor flag of the program.
  void setSensor(std::string_view flag, bool value);
  // Reports that an operation ended, successfully or not.
  void finishOperation(OperationHandle handle, bool succeeded);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace marie
