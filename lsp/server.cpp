// Message handling and the stdio loop of the language server.
#include "lsp/server.hpp"

#include <cerrno>
#include <iostream>

#include <poll.h>
#include <unistd.h>

#include "lsp/features.hpp"
#include "lsp/transport.hpp"

namespace marie::lsp {
using nlohmann::json;

namespace {

// An error that becomes a JSON-RPC error response.
struct RequestError {
  int code;
  std::string message;
};

void log(const std::string& text) {
  std::cerr << "marie lsp: " << text << std::endl;
}

const json& member(const json& object, const char* name) {
  if (!object.is_object() || !object.contains(name)) {
    throw RequestError{error_code::kInvalidParams, std::string("missing `") + name + "`"};
  }
  return object.at(name);
}

std::string stringMember(const json& object, const char* name) {
  const json& value = member(object, name);
  if (!value.is_string()) {
    throw RequestError{error_code::kInvalidParams, std::string("`") + name + "` is not a string"};
  }
  return value.get<std::string>();
}

Position positionOf(const json& params) {
  const json& position = member(params, "position");
  const json& line = member(position, "line");
  const json& character = member(position, "character");
  if (!line.is_number_unsigned() || !character.is_number_unsigned()) {
    throw RequestError{error_code::kInvalidParams, "a position needs non-negative integers"};
  }
  return {line.get<std::uint32_t>(), character.get<std::uint32_t>()};
}

Range rangeOf(const json& value) {
  json start = {{"position", member(value, "start")}};
  json end = {{"position", member(value, "end")}};
  return {positionOf(start), positionOf(end)};
}

bool hasExtension(const std::string& path) {
  for (const char* extension : {".plan", ".macro", ".world"}) {
    std::string_view e(extension);
    if (path.size() >= e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0)
      return true;
  }
  return false;
}

// The path a document is compiled under: its file, or for another scheme
// (an unsaved `untitled:` buffer) the URI itself, taken as a plan.
std::string documentPath(const std::string& uri) {
  if (std::optional<std::string> path = uriToPath(uri)) return *path;
  return hasExtension(uri) ? uri : uri + ".plan";
}

// Counts the values and the nesting of a message as it is parsed, and stops
// the parse at the first value past a limit.
class JsonShape final : public json::json_sax_t {
 public:
  enum class Verdict { Fits, NotJson, TooDeep, TooManyValues };
  Verdict verdict() const { return verdict_; }

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool key(string_t&) override { return true; }
  bool start_object(std::size_t) override { return open(); }
  bool start_array(std::size_t) override { return open(); }
  bool end_object() override { return close(); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    verdict_ = Verdict::NotJson;
    return false;
  }

 private:
  bool value() {
    if (++values_ <= kMaxJsonValues) return true;
    verdict_ = Verdict::TooManyValues;
    return false;
  }
  bool open() {
    if (!value()) return false;
    if (++depth_ <= kMaxJsonDepth) return true;
    verdict_ = Verdict::TooDeep;
    return false;
  }
  bool close() {
    --depth_;
    return true;
  }

  std::size_t values_ = 0;
  std::size_t depth_ = 0;
  Verdict verdict_ = Verdict::Fits;
};

}  // namespace

Server::Server(ServerOptions options) : options_(std::move(options)) {}

void Server::respond(const json& id, json result) {
  outgoing_.push_back(json{{"jsonrpc", "2.0"}, {"id", id}, {"result", std::move(result)}}.dump(
      -1, ' ', false, json::error_handler_t::replace));
}

void Server::respondError(const json& id, int code, const std::string& message) {
  outgoing_.push_back(
      json{{"jsonrpc", "2.0"}, {"id", id}, {"error", {{"code", code}, {"message", message}}}}.dump(
          -1, ' ', false, json::error_handler_t::replace));
}

void Server::notify(const std::string& method, json params) {
  outgoing_.push_back(
      json{{"jsonrpc", "2.0"}, {"method", method}, {"params", std::move(params)}}.dump(
          -1, ' ', false, json::error_handler_t::replace));
}

std::vector<std::string> Server::takeOutgoing() {
  std::vector<std::string> taken;
  taken.swap(outgoing_);
  return taken;
}

void Server::receiveMalformedFrame(const std::string& why) {
  log("unreadable message header: " + why);
  respondError(nullptr, error_code::kParseError, "unreadable message header: " + why);
}

void Server::receiveTooLarge(const std::string& why) {
  log("refused " + why);
  respondError(nullptr, error_code::kInvalidRequest, "refused " + why);
}

void Server::receive(const std::string& body) {
  // A first pass checks the limits without building anything; only a
  // message within them is parsed into a document.
  JsonShape shape;
  json::sax_parse(body, &shape);
  switch (shape.verdict()) {
    case JsonShape::Verdict::Fits:
      break;
    case JsonShape::Verdict::NotJson:
      log("a message that is not JSON");
      respondError(nullptr, error_code::kParseError, "the message is not valid JSON");
      return;
    case JsonShape::Verdict::TooDeep:
      log("refused a message nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      respondError(nullptr, error_code::kInvalidRequest,
                   "the message is nested deeper than " + std::to_string(kMaxJsonDepth) +
                       " levels, more than the server accepts");
      return;
    case JsonShape::Verdict::TooManyValues:
      log("refused a message of more than " + std::to_string(kMaxJsonValues) + " JSON values");
      respondError(nullptr, error_code::kInvalidRequest,
                   "the message has more than " + std::to_string(kMaxJsonValues) +
                       " JSON values, more than the server accepts");
      return;
  }
  json message = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (message.is_discarded()) {
    log("a message that is not JSON");
    respondError(nullptr, error_code::kParseError, "the message is not valid JSON");
    return;
  }
  if (!message.is_object()) {
    respondError(nullptr, error_code::kInvalidRequest, "a message must be a JSON object");
    return;
  }
  const json* id = nullptr;
  if (message.contains("id")) {
    id = &message["id"];
    if (!id->is_string() && !id->is_number_integer()) {
      respondError(nullptr, error_code::kInvalidRequest, "`id` must be a string or an integer");
      return;
    }
  }
  json replyId = id ? *id : json(nullptr);
  if (!message.contains("jsonrpc") || message["jsonrpc"] != "2.0") {
    respondError(replyId, error_code::kInvalidRequest, "`jsonrpc` must be \"2.0\"");
    return;
  }
  if (!message.contains("method")) {
    // A response to a request of ours; the server sends none, so there is nothing to match.
    if (id && (message.contains("result") || message.contains("error"))) return;
    respondError(replyId, error_code::kInvalidRequest, "a request needs a `method`");
    return;
  }
  if (!message["method"].is_string()) {
    respondError(replyId, error_code::kInvalidRequest, "`method` must be a string");
    return;
  }
  // An absent (or null) `params` is an empty one.
  json params = message.contains("params") && !message["params"].is_null() ? message["params"]
                                                                           : json::object();
  if (!params.is_object() && !params.is_array()) {
    respondError(replyId, error_code::kInvalidRequest, "`params` must be an object or an array");
    return;
  }
  dispatch(message["method"].get<std::string>(), params, id);
}

void Server::dispatch(const std::string& method, const json& params, const json* id) {
  if (!id) {
    try {
      notification(method, params);
    } catch (const RequestError& e) {
      log(method + ": " + e.message);
    } catch (const json::exception&) {
      log(method + ": a parameter of the wrong type");
    } catch (const std::exception& e) {
      log(method + " failed: " + e.what());
    }
    return;
  }
  if (shutdownRequested_) {
    respondError(*id, error_code::kInvalidRequest, "the server is shutting down");
    return;
  }
  if (!initialized_ && method != "initialize") {
    respondError(*id, error_code::kServerNotInitialized, "the server is not initialized yet");
    return;
  }
  try {
    json result = request(method, params);
    respond(*id, std::move(result));
  } catch (const RequestError& e) {
    respondError(*id, e.code, e.message);
  } catch (const json::exception&) {
    // The library's text names its own internals, not the protocol's fields.
    respondError(*id, error_code::kInvalidParams,
                 "a parameter of `" + method + "` has the wrong type");
  } catch (const std::exception& e) {
    log(method + " failed: " + e.what());
    respondError(*id, error_code::kInternalError,
                 "the server failed to handle `" + method + "` (its log says why)");
  }
}

json Server::request(const std::string& method, const json& params) {
  if (method == "initialize") {
    if (initialized_) throw RequestError{error_code::kInvalidRequest, "already initialized"};
    return initialize(params);
  }
  if (method == "shutdown") {
    shutdownRequested_ = true;
    return nullptr;
  }
  auto uriOf = [&params] { return stringMember(member(params, "textDocument"), "uri"); };
  if (method == "textDocument/hover") {
    std::string uri = uriOf();
    return hover(analysisOf(uri, document(params)), positionOf(params));
  }
  if (method == "textDocument/definition") {
    std::string uri = uriOf();
    return definition(analysisOf(uri, document(params)), positionOf(params));
  }
  if (method == "textDocument/references") {
    std::string uri = uriOf();
    bool includeDeclaration = true;
    if (params.contains("context") && params["context"].is_object() &&
        params["context"].contains("includeDeclaration")) {
      const json& include = params["context"]["includeDeclaration"];
      if (!include.is_boolean()) {
        throw RequestError{error_code::kInvalidParams,
                           "`context.includeDeclaration` is not a boolean"};
      }
      includeDeclaration = include.get<bool>();
    }
    return references(analysisOf(uri, document(params)), positionOf(params), includeDeclaration);
  }
  if (method == "textDocument/completion") {
    std::string uri = uriOf();
    Document& doc = document(params);
    return completion(analysisOf(uri, doc), doc.text, positionOf(params));
  }
  if (method == "textDocument/documentSymbol") {
    std::string uri = uriOf();
    return documentSymbols(analysisOf(uri, document(params)));
  }
  if (method == "textDocument/codeAction") {
    std::string uri = uriOf();
    return codeActions(analysisOf(uri, document(params)), rangeOf(member(params, "range")));
  }
  if (method == "textDocument/formatting") {
    Document& doc = document(params);
    return formatDocument(doc.path, doc.text);
  }
  throw RequestError{error_code::kMethodNotFound, "unknown method `" + method + "`"};
}

void Server::notification(const std::string& method, const json& params) {
  if (method == "exit") {
    exitRequested_ = true;
    return;
  }
  // Before initialize, notifications are dropped (the protocol's rule); after
  // shutdown only `exit` means anything.
  if (!initialized_ || shutdownRequested_) return;
  if (method == "textDocument/didOpen") return didOpen(params);
  if (method == "textDocument/didChange") return didChange(params);
  if (method == "textDocument/didClose") return didClose(params);
  // Others (initialized, didSave, $/cancelRequest, $/setTrace, ...) need no action.
}

json Server::initialize(const json& params) {
  if (params.is_object() && params.contains("initializationOptions") &&
      params["initializationOptions"].is_object()) {
    const json& init = params["initializationOptions"];
    if (init.contains("includeDirs") && init["includeDirs"].is_array()) {
      for (const json& dir : init["includeDirs"]) {
        if (dir.is_string()) options_.includeDirs.push_back(dir.get<std::string>());
      }
    }
  }
  initialized_ = true;
  json completionTriggers = json::array({":", "(", ",", "!"});
  return {{"capabilities",
           {{"positionEncoding", "utf-16"},
            {"textDocumentSync", {{"openClose", true}, {"change", 2}}},  // 2: incremental
            {"hoverProvider", true},
            {"definitionProvider", true},
            {"referencesProvider", true},
            {"completionProvider", {{"triggerCharacters", completionTriggers}}},
            {"documentSymbolProvider", true},
            {"documentFormattingProvider", true},
            {"codeActionProvider", {{"codeActionKinds", json::array({"quickfix"})}}}}},
          {"serverInfo", {{"name", "marie"}, {"version", options_.version}}}};
}

Server::Document& Server::document(const json& params) {
  std::string uri = stringMember(member(params, "textDocument"), "uri");
  auto found = documents_.find(uri);
  if (found == documents_.end()) {
    throw RequestError{error_code::kInvalidParams, "the document `" + uri + "` is not open"};
  }
  return found->second;
}

void Server::invalidateAll() {
  // Any open document may import the one that changed.
  for (auto& [uri, doc] : documents_) {
    doc.analysis.reset();
    doc.publishDue = true;
  }
}

void Server::didOpen(const json& params) {
  const json& item = member(params, "textDocument");
  std::string uri = stringMember(item, "uri");
  Document doc;
  doc.path = documentPath(uri);
  doc.text = stringMember(item, "text");
  if (item.contains("version") && item["version"].is_number_integer())
    doc.version = item["version"].get<int>();
  documents_[uri] = std::move(doc);
  invalidateAll();
}

void Server::didChange(const json& params) {
  Document& doc = document(params);
  const json& item = params["textDocument"];
  const json& changes = member(params, "contentChanges");
  if (!changes.is_array()) throw RequestError{error_code::kInvalidParams, "contentChanges"};
  std::string text = doc.text;
  for (const json& change : changes) {
    std::string replacement = stringMember(change, "text");
    if (change.contains("range")) {
      applyEdit(text, rangeOf(change["range"]), replacement);
    } else {
      text = std::move(replacement);
    }
  }
  doc.text = std::move(text);
  if (item.contains("version") && item["version"].is_number_integer())
    doc.version = item["version"].get<int>();
  invalidateAll();
}

void Server::didClose(const json& params) {
  std::string uri = stringMember(member(params, "textDocument"), "uri");
  if (documents_.erase(uri) == 0) return;
  notify("textDocument/publishDiagnostics", {{"uri", uri}, {"diagnostics", json::array()}});
  invalidateAll();
}

const Analysis& Server::analysisOf(const std::string& uri, Document& doc) {
  if (!doc.analysis) {
    AnalysisOptions options;
    options.includeDirs = options_.includeDirs;
    options.stdlibDir = options_.stdlibDir;
    for (const auto& [openUri, open] : documents_) options.overlays[open.path] = open.text;
    doc.analysis = std::make_unique<Analysis>(uri, doc.path, options);
  }
  return *doc.analysis;
}

bool Server::hasPending() const {
  for (const auto& [uri, doc] : documents_) {
    if (doc.publishDue) return true;
  }
  return false;
}

void Server::publishPending() {
  for (auto& [uri, doc] : documents_) {
    if (!doc.publishDue) continue;
    doc.publishDue = false;
    try {
      notify("textDocument/publishDiagnostics",
             publishDiagnostics(analysisOf(uri, doc), doc.version));
    } catch (const std::exception& e) {
      log("checking " + uri + " failed: " + e.what());
    }
  }
}

namespace {

bool writeAll(int fd, const std::string& data) {
  std::size_t written = 0;
  while (written < data.size()) {
    ssize_t n = ::write(fd, data.data() + written, data.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    written += static_cast<std::size_t>(n);
  }
  return true;
}

bool inputWaiting(int fd) {
  pollfd request{fd, POLLIN, 0};
  return ::poll(&request, 1, 0) > 0;
}

}  // namespace

int runServer(int in, int out, const ServerOptions& options) {
  MessageReader reader([in](char* buffer, std::size_t size) -> long {
    for (;;) {
      ssize_t n = ::read(in, buffer, size);
      if (n < 0 && errno == EINTR) continue;
      return static_cast<long>(n);
    }
  });
  Server server(options);
  auto flush = [&] {
    for (const std::string& body : server.takeOutgoing()) {
      if (!writeAll(out, frameMessage(body))) return false;
    }
    return true;
  };
  std::string body, error;
  for (;;) {
    if (server.hasPending() && !reader.hasCompleteMessage() && !inputWaiting(in)) {
      server.publishPending();
      if (!flush()) break;
    }
    MessageReader::Status status = reader.next(body, error);
    if (status == MessageReader::Status::End) break;
    if (status == MessageReader::Status::BadHeader) {
      server.receiveMalformedFrame(error);
    } else if (status == MessageReader::Status::TooLarge) {
      server.receiveTooLarge(error);
    } else {
      server.receive(body);
    }
    if (!flush()) break;
    if (server.exitRequested()) return server.exitCode();
  }
  log(server.exitCode() == 0 ? "input closed after shutdown" : "input closed without shutdown");
  return server.exitCode();
}

}  // namespace marie::lsp
