// The exit statuses of `marie`, named once for every subcommand. Each
// subcommand's --help and docs/runtime.md, docs/experiment.md, docs/tools.md
// and docs/reference.md say which of them it uses; scripts and the tests rely
// on the numbers, so they never change.
#pragma once

namespace marie::driver {

enum class ExitStatus : int {
  Ok = 0,
  // The mission failed; `check` found errors; `fmt` met a file it cannot
  // format (or, with --check, would change); `compile` and `graph` met a plan
  // that does not compile or a file they cannot read or write.
  Failed = 1,
  // A malformed command line, or an option naming nothing usable (an unknown
  // planner strategy, a file that cannot be opened for writing).
  Usage = 2,
  // run, experiment, planner serve: the plan did not compile, or has no
  // mission to run. Nothing ran, as for a usage error.
  DidNotCompile = 2,
  // run, experiment: the world could not be made, or it failed while running.
  WorldError = 3,
  // planner serve: the work stopped for a reason outside the plan and its
  // world: the service could not listen. (Records and reports that cannot be
  // written are OutputError.)
  RunError = 3,
  // An output could not be written: a trace, a report, the records, a
  // formatted file or standard output (a full disk, a closed pipe). What was
  // being written is left as it was before, or removed when it was new.
  OutputError = 4,
  // Ctrl-C: 128 + SIGINT, as a shell reports a process ended by it.
  Interrupted = 130,
};

// A run ended by signal `number` (SIGTERM, SIGHUP, ...) exits as a shell
// reports a process ended by it: 128 + the signal's number.
inline int signalExitCode(int number) {
  return 128 + number;
}

inline int exitCode(ExitStatus status) {
  return static_cast<int>(status);
}

}  // namespace marie::driver
