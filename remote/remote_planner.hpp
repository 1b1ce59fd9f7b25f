// The `remote:HOST:PORT` strategy and the server behind it (`marie planner
// serve`): the paper ran its planner on a workstation over the robot's
// wireless link. One JSON line per request and per answer over TCP
// (docs/runtime.md, "The planner service").
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>

#include "runtime/planner.hpp"

namespace marie::remote {

// The version of the wire format; a request of another version is answered
// with an error.
inline constexpr int kProtocolVersion = 1;

// How long the client waits for a connection and an answer before it falls
// back to the local marie2001 strategy.
inline constexpr int kRemoteTimeoutMs = 1000;

// `address` is HOST:PORT with PORT from 1 to 65535 (an IPv6 HOST in
// brackets). Throws std::invalid_argument saying what is wrong otherwise.
std::unique_ptr<runtime::Planner> makeRemotePlanner(const std::string& address,
                                                    const ir::Program& program,
                                                    int timeoutMs = kRemoteTimeoutMs);

// The `remote:HOST:PORT` family of strategies, for runtime::makePlanner.
runtime::PlannerMaker remotePlannerMaker(int timeoutMs = kRemoteTimeoutMs);

struct PlannerServerOptions {
  std::string host = "127.0.0.1";
  int port = 7411;
  std::uint64_t seed = 0;  // of the generator `planner` draws from
  // A connection must send a whole request line within this time of opening
  // (or of its last answer), and take its answers within this time of their
  // being ready; otherwise it is closed.
  int clientTimeoutMs = 5000;
  std::size_t maxRequestBytes = 64 * 1024;  // one request line, newline excluded
  std::size_t maxConnections = 1024;        // more are refused with an error line
  const std::atomic<bool>* stop = nullptr;  // checked at least every 100 ms
  // Called once the socket listens, with the port actually bound (0 asks the system).
  void (*onListening)(int port, void* context) = nullptr;
  void* context = nullptr;
};

// Answers beyond this many bytes that a client has not taken stop the
// reading of its further requests until it takes them.
inline constexpr std::size_t kMaxPendingAnswerBytes = 16 * 1024;

// Serves planner requests for `program` until `stop` is set, each answered by
// `planner` (made by its strategy name where the server is set up, as for a
// run), many connections at once on one thread. Throws std::runtime_error
// when the address cannot be bound.
void servePlanner(const ir::Program& program, runtime::Planner& planner,
                  const PlannerServerOptions& options);

// The server's side of the wire format: decodes one request line, asks the
// planner, encodes the answer. The answer to a malformed request is an
// `error` answer in the project's own words.
class RequestAnswerer {
 public:
  RequestAnswerer(const ir::Program& program, runtime::Planner& planner);
  // The answer line (without its newline) to one request line. Never throws
  // for any bytes of `line`.
  std::string answer(std::string_view line, runtime::Random& random);

 private:
  const ir::Program& program_;
  runtime::Planner& planner_;
  std::unordered_map<std::string_view, ir::FlagId> flags_;
  std::unordered_map<std::string_view, ir::MacroId> macros_;
};

// The wire format, shared by the client and the server (and the tests).
std::string encodeRequest(const ir::Program& program, const runtime::PlanRequest& request);
std::string answerRequest(const ir::Program& program, runtime::Planner& local,
                          runtime::Random& random, const std::string& line);

// `text` from outside (a server's macro name or error, a client's request)
// made safe for a trace, a terminal or a message: valid UTF-8 is kept;
// control characters, line separators and bidirectional controls are shown
// as `\xNN` or `\u{NNNN}`, every byte that is not UTF-8 as `\xNN`; cut
// after about `maxBytes` with `...`.
std::string escapeText(std::string_view text, std::size_t maxBytes = 200);

// Whether `text` is well-formed UTF-8 (no overlong forms or surrogates).
bool validUtf8(std::string_view text);

}  // namespace marie::remote
