// Internal to the remote layer: reading one line of the wire format as JSON
// without letting the JSON library's exceptions or messages through, and the
// socket both ends hold.
#pragma once

#include <unistd.h>

#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include <nlohmann/json.hpp>

namespace marie::remote::wire {

using Json = nlohmann::json;

// Deeper than this, a line is not of the protocol (whose messages nest two levels).
inline constexpr int kMaxDepth = 8;

// The JSON value of `line`, or nothing with `why` saying in the project's
// words what is wrong (not UTF-8, not JSON at byte N, nested too deep).
std::optional<Json> parseLine(std::string_view line, std::string& why);

// A socket descriptor, closed with its owner.
class Socket {
 public:
  explicit Socket(int fd = -1) : fd_(fd) {}
  Socket(Socket&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  Socket& operator=(Socket&& other) noexcept {
    std::swap(fd_, other.fd_);
    return *this;
  }
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;
  ~Socket() {
    if (fd_ >= 0) ::close(fd_);
  }
  int fd() const { return fd_; }

 private:
  int fd_;
};

}  // namespace marie::remote::wire
