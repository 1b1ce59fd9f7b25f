// libFuzzer target: arbitrary bytes as the language server's standard input
// (docs/lsp.md). After a first byte that sets the chunk sizes, the bytes go
// through the transport's reader in chunks of varying size, as a pipe
// delivers them, and every message it yields through the server's handling,
// after an `initialize` of the harness's own so that the document requests
// are reached. Findings: a crash, a sanitizer report, a message over the
// size limit handed on, a reply that is not framed JSON or that carries the
// JSON library's text.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "lsp/server.hpp"
#include "lsp/transport.hpp"

namespace {

// A finding: libFuzzer reports the input that broke an invariant.
void require(bool holds) {
  if (!holds) __builtin_trap();
}

// What the server sends must be JSON-RPC in the project's own words. A reply
// may quote what the client sent (a document's text, a method's name), so the
// JSON library's wording is a finding only when the input does not carry it.
void checkOutgoing(marie::lsp::Server& server, bool inputQuotesLibraryText) {
  for (const std::string& body : server.takeOutgoing()) {
    nlohmann::json reply = nlohmann::json::parse(body, nullptr, /*allow_exceptions=*/false);
    require(!reply.is_discarded() && reply.is_object());
    require(reply.value("jsonrpc", "") == "2.0");
    require(inputQuotesLibraryText || body.find("json.exception") == std::string::npos);
    const std::string framed = marie::lsp::frameMessage(body);
    require(framed.size() > body.size() &&
            framed.compare(framed.size() - body.size(), body.size(), body) == 0);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using marie::lsp::MessageReader;
  if (size == 0) return 0;
  // The first byte chooses the sizes of the chunks a read returns, so that
  // headers and bodies are split at every place; the rest is the stream.
  const std::size_t step = static_cast<std::size_t>(data[0] % 31) + 1;
  const std::string_view input(reinterpret_cast<const char*>(data) + 1, size - 1);
  const bool quotesLibraryText = input.find("json.exception") != std::string_view::npos;
  std::size_t at = 0;
  std::size_t round = 0;
  MessageReader reader([&](char* buffer, std::size_t room) -> long {
    if (at >= input.size()) return 0;
    std::size_t chunk = std::min({room, input.size() - at, step + (round++ % 7) * step});
    std::memcpy(buffer, input.data() + at, chunk);
    at += chunk;
    return static_cast<long>(chunk);
  });

  marie::lsp::ServerOptions options;
  options.version = "fuzz";
  marie::lsp::Server server(options);
  server.receive(R"({"jsonrpc":"2.0","id":0,"method":"initialize","params":{"capabilities":{}}})");
  checkOutgoing(server, quotesLibraryText);

  std::string body, error;
  for (int messages = 0; messages < 64 && !server.exitRequested(); ++messages) {
    MessageReader::Status status = reader.next(body, error);
    if (status == MessageReader::Status::End) break;
    switch (status) {
      case MessageReader::Status::Message:
        require(body.size() <= marie::lsp::kMaxMessageBytes);
        server.receive(body);
        break;
      case MessageReader::Status::BadHeader:
        require(!error.empty());
        server.receiveMalformedFrame(error);
        break;
      case MessageReader::Status::TooLarge:
        require(!error.empty());
        server.receiveTooLarge(error);
        break;
      case MessageReader::Status::End:
        break;
    }
    checkOutgoing(server, quotesLibraryText);
    if (server.hasPending() && !reader.hasCompleteMessage()) {
      server.publishPending();
      checkOutgoing(server, quotesLibraryText);
    }
  }
  return 0;
}
