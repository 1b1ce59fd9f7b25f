// The world the robot lives in, behind one small interface: the scripted
// world, the hallway simulation and external processes all implement it.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "ir/ir.hpp"
#include "runtime/random.hpp"
#include "runtime/trace.hpp"  // Millis

namespace marie::runtime {

using OperationHandle = std::uint64_t;  // unique per start within a run

struct OperationStart {
  OperationHandle handle;
  ir::NodeId node;       // the leaf that runs it
  const ir::Call* call;  // resolved call: operation id and SI arguments
  Millis now;
};

// What start() tells of the operation at once (docs/worlds.md, "Answering from
// start"). Succeeded and Failed: it finished at the start's `now`, and the
// world has nothing else to report then (sensorChanges(now) and finished(now)
// would report nothing); it is never reported by finished(). The executor
// takes it as if its next round of sensorChanges and finished had reported
// nothing but that finishing, and skips that round's calls. Running: the
// world reports its end through finished(), as always.
enum class StartOutcome : std::uint8_t { Running, Succeeded, Failed };

struct FinishedOperation {
  OperationHandle handle;
  bool ok;
};

struct SensorChange {
  ir::FlagId flag;  // a sensor flag
  bool value;
  Millis at;  // when it became due (<= the time it is reported)
};

class Observable;  // runtime/observable.hpp

// A failure of the world itself (a crashed external process, a bad map): the
// run stops with exit status 3. Not a failure of the robot's operation.
class WorldError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Tick protocol, driven by the executor (docs/runtime.md, "Time and the tick"):
//   advance(now); sensorChanges(now, ...); [during checks]; finished(now, ...);
//   [reaction: start / abort; then sensorChanges and finished again until quiet]
// A round of sensorChanges and finished is skipped when the world answered
// from start() that it has nothing to report but what that answer says.
class World {
 public:
  virtual ~World() = default;

  // Called once before the mission starts, with the program being run and the
  // run's generator (owned by the executor; draw from it only inside calls).
  virtual void bind(const ir::Program& program, Random& random) = 0;
  // Initial sensor values (applied before the first node starts).
  virtual void initialSensors(std::vector<SensorChange>& out) = 0;
  // Moves the world's clock to `now` (a multiple of the tick).
  virtual void advance(Millis now) = 0;
  // Starts an operation. A world that knows it already finished, and has
  // nothing else to report, may say so (StartOutcome); Running is always right.
  virtual StartOutcome start(const OperationStart& start) = 0;
  virtual void abort(OperationHandle handle, Millis now) = 0;
  // Appends the sensor changes due at or before `now` not yet reported, in time order.
  virtual void sensorChanges(Millis now, std::vector<SensorChange>& out) = 0;
  // Appends the operations that finished at or before `now`, in finishing order.
  virtual void finished(Millis now, std::vector<FinishedOperation>& out) = 0;
  // The mission is over (or interrupted): stop every operation.
  virtual void halt() = 0;
  // The run is held between two ticks (`paused`), or goes on again: a live
  // monitor's pause of a --realtime run (docs/monitor.md). No advance() comes
  // while held. A world that moves only when advanced needs nothing; one on a
  // clock of its own (a bridge to hardware) halts what it does meanwhile.
  virtual void pause(bool /*paused*/) {}

  // What a simulated world shows of its runs to studies and pictures
  // (runtime/observable.hpp); null for worlds that show nothing more.
  virtual Observable* observable() { return nullptr; }
};

}  // namespace marie::runtime
