#include "monitor/http.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>

namespace marie::monitor::http {
namespace {

using Clock = std::chrono::steady_clock;

// What an error answer's peer may still send, read and dropped so that
// closing does not reset the connection before the answer is read.
constexpr std::size_t kLingerBytes = 64 * 1024;
constexpr auto kLingerTime = std::chrono::seconds(1);
constexpr std::size_t kReadChunk = 4096;
constexpr std::size_t kMaxRefused = 64;

bool isTokenChar(char c) {
  if ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z')) return true;
  return std::strchr("!#$%&'*+-.^_`|~", c) != nullptr && c != '\0';
}

bool isToken(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (!isTokenChar(c)) return false;
  }
  return true;
}

char lower(char c) {
  return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c;
}

std::string lowered(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = lower(c);
  return out;
}

std::string_view trimmed(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

int hexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// `%XX` escapes (and `+` for a space in a form); false at a broken escape.
bool percentDecoded(std::string_view in, std::string& out, bool plusIsSpace) {
  out.clear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] == '%') {
      if (i + 2 >= in.size()) return false;
      int high = hexValue(in[i + 1]);
      int low = hexValue(in[i + 2]);
      if (high < 0 || low < 0) return false;
      out += static_cast<char>(high * 16 + low);
      i += 2;
    } else if (in[i] == '+' && plusIsSpace) {
      out += ' ';
    } else {
      out += in[i];
    }
  }
  return true;
}

// The value of `name` in `a=1&b=2`, decoded; false when it is not there.
bool formValue(std::string_view form, std::string_view name, std::string& value) {
  while (!form.empty()) {
    std::size_t amp = form.find('&');
    std::string_view pair = form.substr(0, amp);
    form = amp == std::string_view::npos ? std::string_view() : form.substr(amp + 1);
    std::size_t eq = pair.find('=');
    std::string key;
    if (!percentDecoded(pair.substr(0, eq), key, true) || key != name) continue;
    if (eq == std::string_view::npos) {
      value.clear();
      return true;
    }
    if (percentDecoded(pair.substr(eq + 1), value, true)) return true;
  }
  return false;
}

// Each comma-separated token of a header such as Connection, in lower case.
template <typename F>
void forEachToken(std::string_view value, F f) {
  while (!value.empty()) {
    std::size_t comma = value.find(',');
    f(lowered(trimmed(value.substr(0, comma))));
    if (comma == std::string_view::npos) break;
    value.remove_prefix(comma + 1);
  }
}

}  // namespace

std::string_view Request::header(std::string_view name) const {
  for (const auto& [n, v] : headers) {
    if (n == name) return v;
  }
  return {};
}

std::string Request::param(std::string_view name) const {
  std::string value;
  if (formValue(query, name, value)) return value;
  std::string_view type = header("content-type");
  type = trimmed(type.substr(0, type.find(';')));
  if (lowered(type) == "application/x-www-form-urlencoded" && formValue(body, name, value)) {
    return value;
  }
  return {};
}

Parsed parseRequest(std::string_view bytes, const Limits& limits) {
  Parsed out;
  auto fail = [&](int status, std::string why) {
    out.status = Parsed::Status::Error;
    out.errorStatus = status;
    out.error = std::move(why);
    return out;
  };
  auto headTooLong = [&] {
    return fail(431, "the request line and headers are longer than the limit of " +
                         std::to_string(limits.headBytes) + " bytes");
  };
  std::size_t pos = 0;
  // The next line without its line end (CRLF, or a bare LF); false while it
  // has not all arrived.
  auto nextLine = [&](std::string_view& line) {
    std::size_t end = bytes.find('\n', pos);
    if (end == std::string_view::npos) return false;
    line = bytes.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = end + 1;
    return true;
  };
  auto incomplete = [&] {
    if (bytes.size() >= limits.headBytes) return headTooLong();
    return out;
  };

  // Empty lines before the request line are allowed (RFC 9112, 2.2).
  std::string_view line;
  do {
    if (!nextLine(line)) return incomplete();
    if (pos > limits.headBytes) return headTooLong();
  } while (line.empty());

  // METHOD SP TARGET SP HTTP/1.x
  const std::string_view malformed = "the request line is not `METHOD /path HTTP/1.1`";
  std::size_t space1 = line.find(' ');
  std::size_t space2 = space1 == std::string_view::npos ? space1 : line.find(' ', space1 + 1);
  if (space2 == std::string_view::npos || line.find(' ', space2 + 1) != std::string_view::npos) {
    return fail(400, std::string(malformed));
  }
  std::string_view method = line.substr(0, space1);
  std::string_view target = line.substr(space1 + 1, space2 - space1 - 1);
  std::string_view version = line.substr(space2 + 1);
  if (!isToken(method) || target.empty()) return fail(400, std::string(malformed));
  for (char c : target) {
    if (static_cast<unsigned char>(c) <= 0x20 || static_cast<unsigned char>(c) >= 0x7f) {
      return fail(400, std::string(malformed));
    }
  }
  if (version.size() != 8 || !version.starts_with("HTTP/") || version[6] != '.' ||
      version[5] < '0' || version[5] > '9' || version[7] < '0' || version[7] > '9') {
    return fail(400, std::string(malformed));
  }
  if (version[5] != '1') return fail(505, "this server speaks HTTP/1.1 and HTTP/1.0 only");
  if (method != "GET" && method != "POST") {
    return fail(405, "the method `" + std::string(method) + "` is not allowed: GET or POST");
  }
  // The absolute form (`http://host/path`) names the same path.
  for (std::string_view scheme : {"http://", "https://"}) {
    if (target.size() > scheme.size() && lowered(target.substr(0, scheme.size())) == scheme) {
      std::size_t slash = target.find('/', scheme.size());
      target = slash == std::string_view::npos ? std::string_view("/") : target.substr(slash);
    }
  }
  if (target.front() != '/') return fail(400, "the request's path does not begin with `/`");
  std::size_t question = target.find('?');
  Request& request = out.request;
  request.method = std::string(method);
  if (question != std::string_view::npos) request.query = std::string(target.substr(question + 1));
  if (!percentDecoded(target.substr(0, question), request.path, false) ||
      request.path.find('\0') != std::string::npos) {
    return fail(400, "the request's path has a broken %-escape");
  }
  request.keepAlive = version[7] != '0';

  // Headers, up to the empty line.
  while (true) {
    if (!nextLine(line)) return incomplete();
    if (pos > limits.headBytes) return headTooLong();
    if (line.empty()) break;
    if (line.front() == ' ' || line.front() == '\t') {
      return fail(400, "a header is continued on a line of its own (obsolete line folding)");
    }
    std::size_t colon = line.find(':');
    if (colon == std::string_view::npos || !isToken(line.substr(0, colon))) {
      return fail(400, "a header line is not `Name: value`");
    }
    std::string_view value = trimmed(line.substr(colon + 1));
    for (char c : value) {
      auto u = static_cast<unsigned char>(c);
      if ((u < 0x20 && c != '\t') || u == 0x7f) {
        return fail(400, "the header `" + std::string(line.substr(0, colon)) +
                             "` holds a control character");
      }
    }
    request.headers.emplace_back(lowered(line.substr(0, colon)), std::string(value));
  }

  std::size_t length = 0;
  bool lengthSeen = false;
  for (const auto& [name, value] : request.headers) {
    if (name == "transfer-encoding") {
      return fail(501,
                  "a request body in chunks (Transfer-Encoding) is not supported: "
                  "send Content-Length");
    }
    if (name == "connection") {
      forEachToken(value, [&](const std::string& token) {
        if (token == "close") request.keepAlive = false;
        if (token == "keep-alive" && version[7] == '0') request.keepAlive = true;
      });
    }
    if (name != "content-length") continue;
    std::size_t n = 0;
    auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), n);
    if (value.empty() || value.front() == '+' || value.front() == '-' ||
        end != value.data() + value.size() ||
        (ec != std::errc() && ec != std::errc::result_out_of_range)) {
      return fail(400, "the Content-Length `" + value + "` is not a number of bytes");
    }
    if (ec == std::errc::result_out_of_range) n = static_cast<std::size_t>(-1);
    if (lengthSeen && n != length) return fail(400, "two different Content-Length headers");
    length = n;
    lengthSeen = true;
  }
  if (length > limits.bodyBytes) {
    return fail(413, "the request body is longer than the limit of " +
                         std::to_string(limits.bodyBytes) + " bytes");
  }
  if (bytes.size() - pos < length) return out;  // the body is on its way
  request.body = std::string(bytes.substr(pos, length));
  out.consumed = pos + length;
  out.status = Parsed::Status::Complete;
  return out;
}

std::string_view statusText(int status) {
  switch (status) {
    case 200:
      return "OK";
    case 400:
      return "Bad Request";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 408:
      return "Request Timeout";
    case 413:
      return "Content Too Large";
    case 431:
      return "Request Header Fields Too Large";
    case 500:
      return "Internal Server Error";
    case 501:
      return "Not Implemented";
    case 503:
      return "Service Unavailable";
    case 505:
      return "HTTP Version Not Supported";
    default:
      return "Unknown";
  }
}

Response textResponse(int status, std::string body) {
  Response r;
  r.status = status;
  r.body = std::move(body);
  if (status == 405) r.headers.emplace_back("Allow", "GET, POST");
  return r;
}

namespace {

// Sends all of `data`, each wait for room at most `timeout` and the whole
// by `until`; false once the peer is gone, too slow, or the server stops.
bool sendAll(int fd, std::string_view data, std::chrono::milliseconds timeout, int wakeFd,
             Clock::time_point until = Clock::time_point::max()) {
  while (!data.empty()) {
    ssize_t n = ::send(fd, data.data(), data.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n > 0) {
      data.remove_prefix(static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return false;
    auto now = Clock::now();
    if (now >= until || !net::waitFor(fd, POLLOUT, std::min(until, now + timeout), wakeFd)) {
      return false;
    }
  }
  return true;
}

std::string head(const Response& r, bool keepAlive) {
  std::string out = "HTTP/1.1 " + std::to_string(r.status) + " ";
  out += statusText(r.status);
  out += "\r\nContent-Type: " + r.type + "\r\nCache-Control: no-store\r\n";
  for (const auto& [name, value] : r.headers) out += name + ": " + value + "\r\n";
  if (r.stream) {
    out += "Transfer-Encoding: chunked\r\n";
  } else {
    out += "Content-Length: " + std::to_string(r.body.size()) + "\r\n";
  }
  out += keepAlive ? "Connection: keep-alive\r\n\r\n" : "Connection: close\r\n\r\n";
  return out;
}

class ChunkedStream final : public Stream {
 public:
  ChunkedStream(int fd, std::chrono::milliseconds timeout, int wakeFd, bool open)
      : fd_(fd), timeout_(timeout), wakeFd_(wakeFd), open_(open) {}
  bool write(std::string_view data) override {
    if (!open_ || data.empty()) return open_;
    char size[20];
    int n = std::snprintf(size, sizeof size, "%zx\r\n", data.size());
    std::string chunk(size, static_cast<std::size_t>(n));
    chunk.append(data);
    chunk += "\r\n";
    open_ = sendAll(fd_, chunk, timeout_, wakeFd_);
    return open_;
  }
  void finish() {
    if (open_) open_ = sendAll(fd_, "0\r\n\r\n", timeout_, wakeFd_);
  }

 private:
  int fd_;
  std::chrono::milliseconds timeout_;
  int wakeFd_;
  bool open_;
};

// After the last answer: no more from us, and what the peer still sends is
// read and dropped (for a bounded time), so that it gets the answer whole.
void linger(int fd, int wakeFd) {
  ::shutdown(fd, SHUT_WR);
  auto until = Clock::now() + kLingerTime;
  std::size_t dropped = 0;
  char buffer[kReadChunk];
  while (dropped < kLingerBytes && net::waitFor(fd, POLLIN, until, wakeFd)) {
    ssize_t n = ::recv(fd, buffer, sizeof buffer, MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) return;
    if (n > 0) dropped += static_cast<std::size_t>(n);
  }
}

}  // namespace

Server::Server(Handler handler, ServerOptions options)
    : handler_(std::move(handler)),
      options_(options),
      wake_(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) {}

Server::~Server() {
  stop();
}

bool Server::listen(const std::string& host, int port, std::string& why) {
  if (wake_.fd() < 0) {
    why = std::strerror(errno);
    return false;
  }
  listener_ = net::listenOn(host, port, port_, why);
  if (listener_.fd() < 0) return false;
  acceptThread_ = std::thread([this] { acceptLoop(); });
  return true;
}

void Server::stop() {
  if (wake_.fd() >= 0) {
    std::uint64_t one = 1;
    [[maybe_unused]] ssize_t n = ::write(wake_.fd(), &one, sizeof one);
  }
  if (acceptThread_.joinable()) acceptThread_.join();
  std::lock_guard lock(mutex_);
  for (Connection& c : connections_) {
    if (c.thread.joinable()) c.thread.join();
  }
  connections_.clear();
  refused_.clear();
  listener_ = net::Socket();
}

void Server::refuse(net::Socket socket, int status, const std::string& body) {
  std::string answer = head(textResponse(status, body), false) + body;
  [[maybe_unused]] ssize_t n =
      ::send(socket.fd(), answer.data(), answer.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  ::shutdown(socket.fd(), SHUT_WR);
  // Kept a moment, its input read and dropped, so that closing does not
  // reset the connection before the peer reads why; beyond a few, closed.
  if (refused_.size() < kMaxRefused)
    refused_.push_back({std::move(socket), Clock::now() + kLingerTime});
}

void Server::acceptLoop() {
  std::vector<pollfd> polled;
  while (true) {
    {
      std::lock_guard lock(mutex_);
      connections_.remove_if([](Connection& c) {
        if (!c.done) return false;
        c.thread.join();
        return true;
      });
    }
    polled.assign({{wake_.fd(), POLLIN, 0}, {listener_.fd(), POLLIN, 0}});
    for (const Refused& r : refused_) polled.push_back({r.socket.fd(), POLLIN, 0});
    int ready = ::poll(polled.data(), polled.size(), 250);
    if (polled[0].revents != 0) return;
    auto now = Clock::now();
    for (std::size_t i = 2; i < polled.size(); ++i) {
      Refused& r = refused_[i - 2];
      char buffer[kReadChunk];
      ssize_t n =
          polled[i].revents != 0 ? ::recv(r.socket.fd(), buffer, sizeof buffer, MSG_DONTWAIT) : -1;
      if (n == 0 || (n < 0 && polled[i].revents != 0 && errno != EAGAIN) || now >= r.until) {
        r.socket = net::Socket();
      }
    }
    std::erase_if(refused_, [](const Refused& r) { return r.socket.fd() < 0; });
    if (ready <= 0 || polled[1].revents == 0) continue;
    net::Socket client(::accept4(listener_.fd(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (client.fd() < 0) {
      if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
        pollfd wake{wake_.fd(), POLLIN, 0};
        ::poll(&wake, 1, 100);  // out of descriptors: let connections end first
      }
      continue;
    }
    std::lock_guard lock(mutex_);
    if (connections_.size() >= options_.maxConnections) {
      refuse(std::move(client), 503,
             "the monitor serves its limit of " + std::to_string(options_.maxConnections) +
                 " connections at once; try again later\n");
      continue;
    }
    Connection& c = connections_.emplace_back();
    c.socket = std::move(client);
    try {
      c.thread = std::thread([this, &c] {
        serve(c);
        c.socket = net::Socket();
        c.done = true;
      });
    } catch (const std::system_error&) {
      refuse(std::move(c.socket), 503, "the monitor cannot start another connection\n");
      connections_.pop_back();
    }
  }
}

void Server::serve(Connection& c) {
  const int fd = c.socket.fd();
  const int wake = wake_.fd();
  std::string input;
  auto deadline = Clock::now() + options_.readTimeout;
  for (int served = 0;;) {
    Parsed parsed = parseRequest(input, options_.limits);
    if (parsed.status == Parsed::Status::Incomplete) {
      bool more = net::waitFor(fd, POLLIN, deadline, wake);
      char buffer[kReadChunk];
      ssize_t n = more ? ::recv(fd, buffer, sizeof buffer, MSG_DONTWAIT) : -1;
      if (n > 0) {
        input.append(buffer, static_cast<std::size_t>(n));
      } else if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR) || !more) {
        if (!more && !input.empty() && Clock::now() >= deadline) {
          // A request begun and not finished in time hears why.
          char seconds[32];
          std::snprintf(seconds, sizeof seconds, "%g s",
                        static_cast<double>(options_.readTimeout.count()) / 1000);
          Response r =
              textResponse(408, std::string("the request was not whole within ") + seconds + "\n");
          sendAll(fd, head(r, false) + r.body, options_.writeTimeout, wake);
          linger(fd, wake);
        }
        return;
      }
      continue;
    }
    if (parsed.status == Parsed::Status::Error) {
      Response r = textResponse(parsed.errorStatus, parsed.error + "\n");
      if (sendAll(fd, head(r, false) + r.body, options_.writeTimeout, wake)) linger(fd, wake);
      return;
    }
    input.erase(0, parsed.consumed);
    ++served;
    bool keepAlive = parsed.request.keepAlive && served < options_.maxRequestsPerConnection;
    Response response;
    try {
      response = handler_(parsed.request);
    } catch (const std::exception&) {
      response = textResponse(500, "the monitor could not answer this request\n");
    }
    if (response.stream) {
      bool open = sendAll(fd, head(response, false), options_.writeTimeout, wake);
      ChunkedStream stream(fd, options_.writeTimeout, wake, open);
      if (response.stream(stream)) stream.finish();
      return;
    }
    // A whole answer (the structure of a large tree is megabytes) is taken
    // by a deadline, so that a peer reading a byte at a time lets it go.
    std::string answer = head(response, keepAlive) + response.body;
    if (!sendAll(fd, answer, options_.writeTimeout, wake, Clock::now() + options_.answerTimeout)) {
      return;
    }
    if (!keepAlive) {
      linger(fd, wake);
      return;
    }
    deadline = Clock::now() + options_.readTimeout;
  }
}

}  // namespace marie::monitor::http
