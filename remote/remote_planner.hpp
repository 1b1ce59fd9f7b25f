// The `remote:HOST:PORT` strategy and the server behind it (`marie planner
// serve`): the paper ran its planner on a workstation over the robot's
// wireless link. One JSON line per request and per answer over TCP.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "runtime/planner.hpp"

namespace marie::remote {

// How long the client waits for a connection and an answer before it falls
// back to the local marie2001 strategy.
inline constexpr int kRemoteTimeoutMs = 1000;

// `address` is HOST:PORT. Throws std::invalid_argument when it is malformed.
std::unique_ptr<runtime::Planner> makeRemotePlanner(const std::string& address,
                                                    const ir::Program& program,
                                                    int timeoutMs = kRemoteTimeoutMs);

// The `remote:HOST:PORT` family of strategies, for runtime::makePlanner.
runtime::PlannerMaker remotePlannerMaker(int timeoutMs = kRemoteTimeoutMs);

struct PlannerServerOptions {
  std::string host = "127.0.0.1";
  int port = 7411;
  std::uint64_t seed = 0;                   // of the generator `planner` draws from
  const std::atomic<bool>* stop = nullptr;  // polled between connections
  // Called once the socket listens, with the port actually bound (0 asks the system).
  void (*onListening)(int port, void* context) = nullptr;
  void* context = nullptr;
};

// Serves planner requests for `program` until `stop` is set, each answered by
// `planner` (made by its strategy name where the server is set up, as for a
// run). Throws std::runtime_error when the address cannot be bound.
void servePlanner(const ir::Program& program, runtime::Planner& planner,
                  const PlannerServerOptions& options);

// The wire format, shared by the client and the server (and the tests).
std::string encodeRequest(const ir::Program& program, const runtime::PlanRequest& request);
std::string answerRequest(const ir::Program& program, runtime::Planner& local,
                          runtime::Random& random, const std::string& line);

}  // namespace marie::remote
