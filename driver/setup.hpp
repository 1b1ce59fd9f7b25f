// What the subcommands set up before they call the library, in one place:
// the compiled plan, its diagnostics rendered, and for `run`, `experiment` and
// `planner serve` the planner by its strategy name and the world by its spec.
// Each step reports what went wrong on stderr, as diagnostics or as `marie
// COMMAND: ...`, and says which exit status the command ends with.
#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "compiler/compile.hpp"
#include "driver/exit_status.hpp"
#include "runtime/executor.hpp"
#include "runtime/planner.hpp"
#include "runtime/world.hpp"
#include "worlds/worlds.hpp"

namespace marie::driver {

// What a setup step made, or the exit status the command ends with because it
// could not (the reason is already on stderr).
template <typename T>
class Made {
 public:
  Made(T made) : made_(std::move(made)) {}
  Made(ExitStatus failed) : status_(failed) {}

  explicit operator bool() const { return made_.has_value(); }
  ExitStatus status() const { return status_; }
  T& operator*() { return *made_; }
  T* operator->() { return &*made_; }

 private:
  std::optional<T> made_;
  ExitStatus status_ = ExitStatus::Ok;
};

// Renders diagnostics on stderr, coloured on a terminal.
void reportDiagnostics(const SourceManager& sources, const Diagnostics& diags);

// Compiles the plan at `planPath`, reporting every diagnostic; nullopt when it
// has errors (each command has its own status for that).
std::optional<compiler::Compilation> compilePlan(const std::string& planPath,
                                                 const compiler::CompileOptions& options);

// compilePlan, for a plan whose mission is to be run: DidNotCompile when it
// has errors or is a macro library.
Made<compiler::Compilation> compileMission(std::string_view command, const std::string& planPath,
                                           const compiler::CompileOptions& options);

// The strategies beyond the runtime's own, which every command that makes a
// planner by name offers: `remote:HOST:PORT`.
std::vector<runtime::PlannerMaker> plannerMakers();

// The planner of strategy `name` (docs/runtime.md, "The on-line planner"):
// Usage for a name that is none.
Made<std::unique_ptr<runtime::Planner>> makePlannerFor(std::string_view command,
                                                       const std::string& name,
                                                       const ir::Program& program);

// --planner-latency: a duration of 0 or more (a bare number is s), in ms;
// nullopt after saying what is wrong.
std::optional<marie::Millis> parsePlannerLatency(std::string_view command, const std::string& text);

// Reads the --predict-model file: nullopt after saying why it cannot be read
// or what is malformed in it.
std::optional<runtime::FailureModel> readFailureModel(std::string_view command,
                                                      const std::string& path);

// The world of `spec` for the compiled plan; its diagnostics are reported with
// the plan's sources, which a `.world` file joins. WorldError when it cannot
// be made. From then on this process adopts the orphaned descendants of its
// worlds, so that none outlives the run (docs/world-protocol.md).
Made<std::unique_ptr<runtime::World>> makeWorldFor(const std::string& spec,
                                                   compiler::Compilation& plan,
                                                   const worlds::WorldOptions& options = {});

// While one lives, SIGINT (Ctrl-C), SIGTERM, SIGHUP and SIGPIPE request the
// run to stop (interrupt()) instead of ending the process, so that `run` and
// `experiment` stop with a complete trace and summary and the world stopped.
// A second signal forces the end: the runs stop waiting on their worlds, and
// a process still alive one second later kills the world processes and exits
// with 128 + the first signal's number. SIGPIPE counts once, since every
// write to a closed pipe raises it again.
class CatchStopSignals {
 public:
  CatchStopSignals();
  ~CatchStopSignals();
  CatchStopSignals(const CatchStopSignals&) = delete;
  CatchStopSignals& operator=(const CatchStopSignals&) = delete;

  static const runtime::Interrupt& interrupt();
  // Asks the run to stop as a signal would, for a reason that is no signal
  // (runtime::Interrupt::kOutputFailed); does not change the exit status.
  static void requestStop(int reason);
  // 128 + the number of the signal that stopped the run (130 for Ctrl-C).
  static int exitCode();
  // How a message names the stop: "interrupted", "terminated (SIGTERM)".
  static std::string describe();
};

}  // namespace marie::driver
