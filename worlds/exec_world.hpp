// The `exec:COMMAND` world: an external process (a simulator, a robot's
// bridge) that speaks the world protocol of docs/world-protocol.md, JSON
// lines in lock-step on its standard input and output.
#pragma once

#include <memory>
#include <string>

#include "ir/ir.hpp"
#include "worlds/world.hpp"

namespace marie::worlds {

inline constexpr int kWorldProtocolVersion = 1;

struct ExecWorldOptions {
  Millis answerTimeoutMs = 10000;  // the longest wait for the whole answer to one request
  Millis startTimeoutMs = 30000;   // the same for `hello`: a simulator takes a while to start
  Millis exitGraceMs = 1000;       // after `halt`, how long the process may take to exit
};

// The process is started by bind() (again for each run) with `/bin/sh -c
// COMMAND`; its standard error passes through. Every failure of the process
// (it exits, hangs, or writes something the protocol does not allow) throws
// WorldError naming the offending line, after the process was stopped.
std::unique_ptr<World> makeExecWorld(const std::string& command, const ir::Program& program,
                                     const ExecWorldOptions& options = {});

}  // namespace marie::worlds
