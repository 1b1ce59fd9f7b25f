// The MARIE language server: JSON-RPC requests and notifications in, responses
// and published diagnostics out. Transport-free, so that tests can drive it
// message by message; runServer() connects it to a pair of file descriptors.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lsp/analysis.hpp"

namespace marie::lsp {

// JSON-RPC and LSP error codes.
namespace error_code {
inline constexpr int kParseError = -32700;
inline constexpr int kInvalidRequest = -32600;
inline constexpr int kMethodNotFound = -32601;
inline constexpr int kInvalidParams = -32602;
inline constexpr int kInternalError = -32603;
inline constexpr int kServerNotInitialized = -32002;
}  // namespace error_code

// Limits of one message's JSON, checked while it is read and before any
// document is built: without them a few megabytes of `[[],[],...]` or of
// nested arrays become a tree many times that size (docs/lsp.md, "Limits").
// Real messages stay far below both: a document's text is one value.
inline constexpr std::size_t kMaxJsonDepth = 64;
inline constexpr std::size_t kMaxJsonValues = 100'000;

struct ServerOptions {
  std::string version;                   // reported as serverInfo.version
  std::vector<std::string> includeDirs;  // -I, as for marie check
  std::string stdlibDir;                 // empty: the installed standard macros
};

class Server {
 public:
  explicit Server(ServerOptions options);

  // Handles one message body (its JSON text); what it answers is queued.
  void receive(const std::string& body);
  // A frame whose header could not be read: answered with a parse error.
  void receiveMalformedFrame(const std::string& why);
  // A frame over the size limit, skipped unread: answered with an
  // invalid-request error saying why.
  void receiveTooLarge(const std::string& why);
  // Re-checks the documents changed since their last diagnostics and queues
  // those diagnostics. The run loop calls it when no input is waiting, so that
  // a burst of edits is checked once.
  void publishPending();
  bool hasPending() const;
  // The JSON texts to send, in order; taking them empties the queue.
  std::vector<std::string> takeOutgoing();

  bool exitRequested() const { return exitRequested_; }
  // 0 when `exit` came after `shutdown`, 1 otherwise (the protocol's rule).
  int exitCode() const { return shutdownRequested_ ? 0 : 1; }

 private:
  struct Document {
    std::string path;  // the file path, or a name standing for a non-file URI
    std::string text;
    std::optional<int> version;
    std::unique_ptr<Analysis> analysis;  // null when out of date
    bool publishDue = true;
  };

  void dispatch(const std::string& method, const nlohmann::json& params, const nlohmann::json* id);
  nlohmann::json request(const std::string& method, const nlohmann::json& params);
  void notification(const std::string& method, const nlohmann::json& params);

  nlohmann::json initialize(const nlohmann::json& params);
  void didOpen(const nlohmann::json& params);
  void didChange(const nlohmann::json& params);
  void didClose(const nlohmann::json& params);
  Document& document(const nlohmann::json& params);  // by params.textDocument.uri
  const Analysis& analysisOf(const std::string& uri, Document& document);
  void invalidateAll();

  void respond(const nlohmann::json& id, nlohmann::json result);
  void respondError(const nlohmann::json& id, int code, const std::string& message);
  void notify(const std::string& method, nlohmann::json params);

  ServerOptions options_;
  std::map<std::string, Document> documents_;  // by URI
  std::vector<std::string> outgoing_;
  bool initialized_ = false;
  bool shutdownRequested_ = false;
  bool exitRequested_ = false;
};

// Serves the protocol on `in` / `out` until `exit` or the end of the input;
// returns the process exit status.
int runServer(int in, int out, const ServerOptions& options);

}  // namespace marie::lsp
