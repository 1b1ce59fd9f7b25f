// libFuzzer target: arbitrary bytes as what a peer sends to the live
// monitor's HTTP server (docs/monitor.md, "The HTTP side"), read request by
// request as one connection reads them, under the server's limits and under
// small ones. Crashes, sanitizer reports and any of these are findings: a
// request that claims more bytes than it was given, an incomplete request
// beyond the bounds, an error without its status or its words, a request
// whose answer depends on bytes after it, and a method other than GET or
// POST let through.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "monitor/http.hpp"

namespace {

using marie::monitor::http::Limits;
using marie::monitor::http::parseRequest;
using Status = marie::monitor::http::Parsed::Status;

void require(bool holds) {
  if (!holds) __builtin_trap();
}

void readConnection(std::string_view bytes, const Limits& limits) {
  for (int requests = 0; requests < 64; ++requests) {
    auto parsed = parseRequest(bytes, limits);
    if (parsed.status == Status::Incomplete) {
      require(bytes.size() < limits.headBytes + limits.bodyBytes);
      return;
    }
    if (parsed.status == Status::Error) {
      int s = parsed.errorStatus;
      require(s == 400 || s == 405 || s == 413 || s == 431 || s == 501 || s == 505);
      require(!parsed.error.empty());
      return;
    }
    require(parsed.consumed > 0 && parsed.consumed <= bytes.size());
    const auto& request = parsed.request;
    require(request.method == "GET" || request.method == "POST");
    require(!request.path.empty() && request.path.front() == '/');
    require(request.body.size() <= limits.bodyBytes);
    // The same request without what follows it reads the same.
    auto alone = parseRequest(bytes.substr(0, parsed.consumed), limits);
    require(alone.status == Status::Complete && alone.consumed == parsed.consumed &&
            alone.request.path == request.path && alone.request.body == request.body &&
            alone.request.keepAlive == request.keepAlive);
    (void)request.param("do");
    bytes.remove_prefix(parsed.consumed);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  readConnection(bytes, Limits{});
  readConnection(bytes, Limits{64, 8});
  return 0;
}
