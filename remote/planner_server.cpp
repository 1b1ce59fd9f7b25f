// `marie planner serve`: one thread, one poll() loop over non-blocking
// sockets (docs/runtime.md, "The planner service"). An answer takes
// microseconds, so what needs care is the clients: each has a deadline for
// its request and one for taking its answers, and bounded buffers, so that a
// slow or stuck client costs only its own connection.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <list>
#include <stdexcept>
#include <vector>

#include "remote/remote_planner.hpp"
#include "remote/wire.hpp"

namespace marie::remote {
namespace {

using Clock = std::chrono::steady_clock;
using wire::Json;
using wire::Socket;

constexpr int kStopCheckMs = 100;         // the longest poll(), so that `stop` is seen in time
constexpr std::size_t kReadChunk = 4096;  // read per connection per round: fair to the others
constexpr std::size_t kAcceptsPerRound = 256;
// Refused and misbehaving connections get their error line and are kept
// just long enough to read it (closing with unread input would reset the
// connection and lose the line); beyond this many, they are closed at once.
constexpr std::size_t kMaxClosingConnections = 64;
constexpr int kClosingGraceMs = 1000;
// The kernel's send buffer of a connection: small, so that a client that
// does not read its answers is held back after a few hundred of them rather
// than after megabytes of work for the server.
constexpr int kSendBufferBytes = 32 * 1024;

std::string errorLine(const std::string& message) {
  return Json{{"version", kProtocolVersion}, {"error", message}}.dump() + "\n";
}

std::string seconds(int ms) {
  std::string text = std::to_string(ms / 1000);
  if (ms % 1000 != 0) {
    char fraction[8];
    std::snprintf(fraction, sizeof fraction, ".%03d", ms % 1000);
    text += fraction;
    while (text.back() == '0') text.pop_back();
  }
  return text + " s";
}

struct Connection {
  explicit Connection(Socket s) : socket(std::move(s)) {}
  Socket socket;
  std::string input;           // received bytes not yet answered: at most one partial line more
  std::string output;          // answers not yet sent
  Clock::time_point deadline;  // for the next request while output is empty, else for sending it
  bool closing = false;        // no more requests: send the output, then read out and close
  bool shutDown = false;       // the output is sent and our side of the connection is shut
  bool done = false;           // to be closed
};

class Server {
 public:
  Server(const ir::Program& program, runtime::Planner& planner, const PlannerServerOptions& options)
      : answerer_(program, planner),
        random_(options.seed),
        options_(options),
        timeout_(std::chrono::milliseconds(std::max(1, options.clientTimeoutMs))) {}

  void listen();
  void run();

 private:
  void acceptClients(Clock::time_point now);
  void readFrom(Connection& c, Clock::time_point now);
  void writeTo(Connection& c, Clock::time_point now);
  void answerLines(Connection& c, Clock::time_point now);
  void queue(Connection& c, const std::string& line, Clock::time_point now);
  void closeAfter(Connection& c, const std::string& line, Clock::time_point now);
  // A request line over --max-request: an error line, then the connection closes.
  void refuseLongRequest(Connection& c, Clock::time_point now);
  void expire(Connection& c);
  std::size_t serving() const { return connections_.size() - closingCount(); }
  std::size_t closingCount() const {
    return static_cast<std::size_t>(std::count_if(connections_.begin(), connections_.end(),
                                                  [](const Connection& c) { return c.closing; }));
  }

  RequestAnswerer answerer_;
  runtime::Random random_;
  const PlannerServerOptions& options_;
  Clock::duration timeout_;
  Socket listener_;
  std::list<Connection> connections_;
  Clock::time_point acceptPausedUntil_{};  // out of file descriptors: try again later
};

// Makes room for the connections allowed: each is a file descriptor.
void raiseDescriptorLimit(std::size_t connections) {
  rlimit limit{};
  if (::getrlimit(RLIMIT_NOFILE, &limit) != 0) return;
  rlim_t wanted = static_cast<rlim_t>(connections + kMaxClosingConnections + 32);
  if (limit.rlim_cur != RLIM_INFINITY && limit.rlim_cur < wanted) {
    limit.rlim_cur = limit.rlim_max == RLIM_INFINITY ? wanted : std::min(wanted, limit.rlim_max);
    ::setrlimit(RLIMIT_NOFILE, &limit);
  }
}

void Server::listen() {
  in_addr address{};
  if (::inet_pton(AF_INET, options_.host.c_str(), &address) != 1) {
    throw std::runtime_error("`" + options_.host + "` is not an IPv4 address");
  }
  int port = 0;
  std::string why;
  listener_ = net::listenOn(options_.host, options_.port, port, why);
  if (listener_.fd() < 0) {
    throw std::runtime_error("cannot listen on " + options_.host + ":" +
                             std::to_string(options_.port) + ": " + why);
  }
  raiseDescriptorLimit(options_.maxConnections);
  if (options_.onListening != nullptr) options_.onListening(port, options_.context);
}

void Server::run() {
  std::vector<pollfd> polled;
  std::vector<Connection*> polledConnections;
  while (options_.stop == nullptr || !options_.stop->load()) {
    Clock::time_point now = Clock::now();
    Clock::time_point wake = now + std::chrono::milliseconds(kStopCheckMs);
    polled.clear();
    polledConnections.clear();
    bool accepting = now >= acceptPausedUntil_;
    polled.push_back({listener_.fd(), static_cast<short>(accepting ? POLLIN : 0), 0});
    for (Connection& c : connections_) {
      short events = 0;
      // A client that leaves its answers unread gets no further requests read.
      if (c.output.size() < kMaxPendingAnswerBytes || c.closing) events |= POLLIN;
      if (!c.output.empty()) events |= POLLOUT;
      polled.push_back({c.socket.fd(), events, 0});
      polledConnections.push_back(&c);
      wake = std::min(wake, c.deadline);
    }
    if (!accepting) wake = std::min(wake, acceptPausedUntil_);
    auto waitMs = std::chrono::ceil<std::chrono::milliseconds>(wake - now).count();
    int ready = ::poll(polled.data(), polled.size(), static_cast<int>(std::max<long>(0, waitMs)));
    if (ready < 0 && errno != EINTR) throw std::runtime_error(std::strerror(errno));
    now = Clock::now();
    if (ready > 0) {
      for (std::size_t i = 1; i < polled.size(); ++i) {
        Connection& c = *polledConnections[i - 1];
        short revents = polled[i].revents;
        if (revents & POLLOUT) writeTo(c, now);
        if (!c.done && (revents & (POLLIN | POLLHUP | POLLERR))) readFrom(c, now);
      }
      if (polled[0].revents & POLLIN) acceptClients(now);
    }
    for (Connection& c : connections_) {
      if (!c.done && now >= c.deadline) expire(c);
    }
    connections_.remove_if([](const Connection& c) { return c.done; });
  }
}

void Server::acceptClients(Clock::time_point now) {
  for (std::size_t n = 0; n < kAcceptsPerRound; ++n) {
    Socket client(::accept4(listener_.fd(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (client.fd() < 0) {
      if (errno == EINTR || errno == ECONNABORTED) continue;
      if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
        acceptPausedUntil_ = now + std::chrono::milliseconds(100);
      }
      return;
    }
    if (serving() >= options_.maxConnections) {
      if (closingCount() >= kMaxClosingConnections) continue;  // closed without a word
      Connection& refused = connections_.emplace_back(std::move(client));
      closeAfter(
          refused,
          errorLine("the planner service is serving its limit of " +
                    std::to_string(options_.maxConnections) + " connections; try again later"),
          now);
      writeTo(refused, now);
      continue;
    }
    int sendBuffer = kSendBufferBytes;
    ::setsockopt(client.fd(), SOL_SOCKET, SO_SNDBUF, &sendBuffer, sizeof sendBuffer);
    Connection& c = connections_.emplace_back(std::move(client));
    c.deadline = now + timeout_;
  }
}

void Server::readFrom(Connection& c, Clock::time_point now) {
  char buffer[kReadChunk];
  ssize_t n = ::recv(c.socket.fd(), buffer, sizeof buffer, MSG_DONTWAIT);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return;
    c.done = true;  // reset by the peer
    return;
  }
  if (c.closing) {
    if (n == 0) c.done = true;  // read out: the error line has arrived
    return;
  }
  if (n == 0) {
    // The client sent all it will: a last line without its newline is a request too.
    if (!c.input.empty()) c.input += '\n';
    answerLines(c, now);
    c.closing = true;
    if (c.output.empty()) c.done = true;
    c.deadline = now + timeout_;
    return;
  }
  c.input.append(buffer, static_cast<std::size_t>(n));
  answerLines(c, now);
}

void Server::answerLines(Connection& c, Clock::time_point now) {
  std::size_t start = 0;
  while (!c.closing && c.output.size() < kMaxPendingAnswerBytes) {
    std::size_t end = c.input.find('\n', start);
    if (end == std::string::npos) break;
    std::string_view line(c.input.data() + start, end - start);
    if (line.ends_with('\r')) line.remove_suffix(1);
    start = end + 1;
    if (line.size() > options_.maxRequestBytes) {
      start = c.input.size();
      refuseLongRequest(c, now);
      break;
    }
    if (line.find_first_not_of(" \t") == std::string_view::npos) continue;  // a blank line
    queue(c, answerer_.answer(line, random_) + "\n", now);
  }
  c.input.erase(0, start);
  if (!c.closing && c.input.find('\n') == std::string::npos &&
      c.input.size() > options_.maxRequestBytes) {
    refuseLongRequest(c, now);
  }
  if (c.input.empty() && c.input.capacity() > kReadChunk) c.input.shrink_to_fit();
}

void Server::refuseLongRequest(Connection& c, Clock::time_point now) {
  closeAfter(c,
             errorLine("the request is longer than the limit of " +
                       std::to_string(options_.maxRequestBytes) + " bytes"),
             now);
}

void Server::queue(Connection& c, const std::string& line, Clock::time_point now) {
  if (c.output.empty()) c.deadline = now + timeout_;  // the write deadline starts
  c.output += line;
}

void Server::closeAfter(Connection& c, const std::string& line, Clock::time_point now) {
  c.input.clear();
  queue(c, line, now);
  c.closing = true;
  c.deadline =
      now + std::min<Clock::duration>(timeout_, std::chrono::milliseconds(kClosingGraceMs));
}

void Server::writeTo(Connection& c, Clock::time_point now) {
  while (!c.output.empty()) {
    ssize_t n =
        ::send(c.socket.fd(), c.output.data(), c.output.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) c.done = true;
      return;
    }
    c.output.erase(0, static_cast<std::size_t>(n));
  }
  if (c.output.capacity() > kMaxPendingAnswerBytes) c.output.shrink_to_fit();
  if (c.closing) {
    if (!c.shutDown) {
      ::shutdown(c.socket.fd(), SHUT_WR);
      c.shutDown = true;
    }
    return;  // read out until the client closes, or the grace ends
  }
  c.deadline = now + timeout_;  // the read deadline of the next request starts
  answerLines(c, now);          // requests held back while answers waited
}

void Server::expire(Connection& c) {
  if (!c.closing && c.output.empty()) {
    // A slow client: it hears why, if it listens, and loses its connection.
    std::string line = errorLine("no whole request line within " +
                                 seconds(options_.clientTimeoutMs) + "; closing the connection");
    ::send(c.socket.fd(), line.data(), line.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  }
  c.done = true;  // a client that does not take its answers, or a closing one whose grace ended
}

}  // namespace

void servePlanner(const ir::Program& program, runtime::Planner& planner,
                  const PlannerServerOptions& options) {
  Server server(program, planner, options);
  server.listen();
  server.run();
}

}  // namespace marie::remote
