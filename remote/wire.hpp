// Internal to the remote layer: reading one line of the wire format as JSON
// without letting the JSON library's exceptions or messages through, and the
// socket both ends hold.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "net/socket.hpp"

namespace marie::remote::wire {

using Json = nlohmann::json;

// Deeper than this, a line is not of the protocol (whose messages nest two levels).
inline constexpr int kMaxDepth = 8;

// The JSON value of `line`, or nothing with `why` saying in the project's
// words what is wrong (not UTF-8, not JSON at byte N, nested too deep).
std::optional<Json> parseLine(std::string_view line, std::string& why);

using net::Socket;  // the socket both ends hold

}  // namespace marie::remote::wire
