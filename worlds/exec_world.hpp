// The `exec:COMMAND` world: an external process (a simulator, a robot's
// bridge) that speaks the world protocol of docs/world-protocol.md, JSON
// lines in lock-step on its standard input and output.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ir/ir.hpp"
#include "runtime/executor.hpp"
#include "worlds/world.hpp"

namespace marie::worlds {

// The version the runtime speaks; it also accepts worlds that answer with
// version 1 (docs/world-protocol.md, "Versions").
inline constexpr int kWorldProtocolVersion = 2;

struct ExecWorldOptions {
  // What `hello` tells the world of the run: the seed, the trial number (0
  // outside an experiment) and the parameters given with `--set`. A value
  // that is a JSON number is sent as one, any other as a string.
  std::uint64_t seed = 0;
  std::uint64_t trial = 0;
  std::vector<std::pair<std::string, std::string>> parameters;
  Millis answerTimeoutMs = 10000;  // the longest wait for the whole answer to one request
  Millis startTimeoutMs = 30000;   // the same for `hello`: a simulator takes a while to start
  Millis exitGraceMs = 2000;       // after `halt`, how long the process may take to exit
  Millis termGraceMs = 1000;       // after SIGTERM, how long before SIGKILL
  // What one answer may hold before `done` (docs/world-protocol.md).
  std::size_t maxLineBytes = std::size_t{1} << 20;
  std::size_t maxAnswerBytes = std::size_t{16} << 20;
  std::size_t maxAnswerEvents = 10000;
  // A stop requested from outside (a signal): a wait on a silent world is
  // given up within 0.1 s, the requests after it are not sent, and halt()
  // stops the process without waiting for an answer; a second request
  // skips the graces.
  const runtime::Interrupt* interrupt = nullptr;
  // Where the warnings go (a world that ignored `halt`); default: stderr.
  std::function<void(const std::string&)> warn;
};

// The process is started by bind() (again for each run) with `/bin/sh -c
// COMMAND`, in a process group of its own; its standard error passes through
// with control characters escaped. Every failure of the process (it exits,
// hangs, or writes something the protocol does not allow) throws WorldError
// naming the offending line, after the process was stopped.
std::unique_ptr<World> makeExecWorld(const std::string& command, const ir::Program& program,
                                     const ExecWorldOptions& options = {});

// One line of a world's output as the protocol reads it, before it is checked
// against the request it answers and the plan.
struct WorldLine {
  enum class Kind { Blank, Hello, Done, Sensor, Finished, Error, Unknown };
  Kind kind = Kind::Blank;
  std::string type;          // the `type`, for Unknown
  std::int64_t version = 0;  // Hello
  bool pauses = false;       // Hello: its `requests` name `pause` (pause and resume)
  std::string flag;          // Sensor
  bool value = false;        // Sensor: the value; Finished: `ok`
  std::uint64_t id = 0;      // Finished
  std::string message;       // Error
};

// Parses one line (without its `\n`; a trailing `\r` is allowed). Returns
// nullopt and sets `problem` ("is not valid JSON") for a line the protocol
// does not allow whatever it answers. Never throws.
std::optional<WorldLine> parseWorldLine(std::string_view line, std::string& problem);

// `text` from a world, safe for a terminal: control characters other than
// newline and tab, DEL and the C1 controls become `\xNN` escapes.
std::string escapeWorldText(std::string_view text);

// The signal's name, `SIGSEGV`, or `signal N` for a number without one.
std::string signalName(int number);

// Makes this process the reaper of its orphaned descendants
// (PR_SET_CHILD_SUBREAPER), so that a world's child that leaves its process
// group (setsid) is still found and stopped with the world. For a program
// that starts exec worlds (`marie run`, `marie experiment`).
void adoptOrphanedDescendants();

// Kills (SIGKILL) every exec world process still running in this process
// and every process that inherited one's environment, without waiting: for
// a program that must end at once. Not async-signal-safe.
void killExecWorlds();

// Kills and reaps every child this process still has: what is left of the
// worlds (descendants adopted by adoptOrphanedDescendants()) once no world
// runs any more. Returns how many there were.
int reapLeftoverChildren();

}  // namespace marie::worlds
