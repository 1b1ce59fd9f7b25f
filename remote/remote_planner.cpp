#include "remote/remote_planner.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <unordered_map>

#include <nlohmann/json.hpp>

namespace marie::remote {
namespace {

using Json = nlohmann::json;

bool bit(const std::uint64_t* words, ir::FlagId f) {
  return (words[f / 64] >> (f % 64)) & 1u;
}

std::string literal(const ir::Program& program, ir::FlagId flag, bool value) {
  std::string text = value ? "" : "!";  // built in place: GCC 12 misreports `"!" + string`
  text += program.str(program.flags[flag].name);
  return text;
}

class Socket {
 public:
  explicit Socket(int fd = -1) : fd_(fd) {}
  Socket(Socket&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  Socket& operator=(Socket&& other) noexcept {
    std::swap(fd_, other.fd_);
    return *this;
  }
  ~Socket() {
    if (fd_ >= 0) ::close(fd_);
  }
  int fd() const { return fd_; }

 private:
  int fd_;
};

// Waits until fd is ready for `events` or the deadline passes.
bool waitFor(int fd, short events, std::chrono::steady_clock::time_point deadline) {
  for (;;) {
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                    deadline - std::chrono::steady_clock::now())
                    .count();
    if (left <= 0) return false;
    pollfd p{fd, events, 0};
    int ready = ::poll(&p, 1, static_cast<int>(left));
    if (ready > 0) return true;
    if (ready < 0 && errno != EINTR) return false;
  }
}

// One request, one answer line; throws std::runtime_error saying what went wrong.
std::string exchange(const std::string& host, const std::string& port, const std::string& line,
                     int timeoutMs) {
  auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeoutMs);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (int rc = ::getaddrinfo(host.c_str(), port.c_str(), &hints, &found); rc != 0) {
    throw std::runtime_error(std::string("cannot resolve host: ") + gai_strerror(rc));
  }
  std::unique_ptr<addrinfo, decltype(&::freeaddrinfo)> addresses(found, ::freeaddrinfo);
  Socket socket(::socket(found->ai_family, found->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC,
                         found->ai_protocol));
  if (socket.fd() < 0) throw std::runtime_error(std::strerror(errno));
  if (::connect(socket.fd(), found->ai_addr, found->ai_addrlen) != 0 && errno != EINPROGRESS) {
    throw std::runtime_error(std::string("cannot connect: ") + std::strerror(errno));
  }
  if (!waitFor(socket.fd(), POLLOUT, deadline)) throw std::runtime_error("no connection in time");
  int error = 0;
  socklen_t size = sizeof error;
  ::getsockopt(socket.fd(), SOL_SOCKET, SO_ERROR, &error, &size);
  if (error != 0) throw std::runtime_error(std::string("cannot connect: ") + std::strerror(error));

  std::string out = line + "\n";
  for (std::size_t sent = 0; sent < out.size();) {
    if (!waitFor(socket.fd(), POLLOUT, deadline)) throw std::runtime_error("no answer in time");
    ssize_t n = ::send(socket.fd(), out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno != EAGAIN && errno != EINTR) throw std::runtime_error(std::strerror(errno));
    if (n > 0) sent += static_cast<std::size_t>(n);
  }
  std::string answer;
  char buffer[4096];
  while (answer.find('\n') == std::string::npos) {
    if (answer.size() > (1u << 20)) throw std::runtime_error("answer too long");
    if (!waitFor(socket.fd(), POLLIN, deadline)) throw std::runtime_error("no answer in time");
    ssize_t n = ::recv(socket.fd(), buffer, sizeof buffer, 0);
    if (n == 0) throw std::runtime_error("the server closed the connection");
    if (n < 0 && errno != EAGAIN && errno != EINTR) throw std::runtime_error(std::strerror(errno));
    if (n > 0) answer.append(buffer, static_cast<std::size_t>(n));
  }
  answer.resize(answer.find('\n'));
  return answer;
}

class RemotePlanner : public runtime::Planner {
 public:
  RemotePlanner(std::string host, std::string port, const ir::Program& program, int timeoutMs)
      : host_(std::move(host)),
        port_(std::move(port)),
        program_(program),
        fallback_(runtime::makePlanner("marie2001", program)),
        timeoutMs_(timeoutMs) {
    for (ir::MacroId m = 0; m < program.macros.size(); ++m) {
      macros_.emplace(program.str(program.macros[m].name), m);
    }
  }

  std::string name() const override { return "remote:" + host_ + ":" + port_; }

  std::optional<runtime::PlanChoice> choose(const runtime::PlanRequest& request,
                                            runtime::Random& random) override {
    std::string why;
    try {
      Json answer =
          Json::parse(exchange(host_, port_, encodeRequest(program_, request), timeoutMs_));
      if (answer.at("macro").is_null()) return std::nullopt;
      auto found = macros_.find(answer.at("macro").get<std::string>());
      if (found == macros_.end()) throw std::runtime_error("it chose an unknown macro");
      if (request.excluded[found->second]) throw std::runtime_error("it chose an excluded macro");
      return runtime::PlanChoice{found->second, runtime::PlanStep::Remote, {}, {}};
    } catch (const std::exception& e) {
      why = e.what();
    }
    std::optional<runtime::PlanChoice> choice = fallback_->choose(request, random);
    if (choice) {
      choice->strategy = fallback_->name();
      choice->note =
          name() + " did not answer (" + why + "); chose locally with " + fallback_->name();
    }
    return choice;
  }

 private:
  std::string host_, port_;
  const ir::Program& program_;
  std::unique_ptr<runtime::Planner> fallback_;
  int timeoutMs_;
  std::unordered_map<std::string_view, ir::MacroId> macros_;
};

}  // namespace

std::string encodeRequest(const ir::Program& program, const runtime::PlanRequest& request) {
  Json status = Json::array(), goals = Json::array(), during = Json::array(),
       excluded = Json::array();
  for (ir::FlagId f = 0; f < program.flags.size(); ++f) {
    if (bit(request.status, f)) status.push_back(program.str(program.flags[f].name));
    if (bit(request.duringMustTrue, f)) during.push_back(literal(program, f, true));
    if (bit(request.duringMustFalse, f)) during.push_back(literal(program, f, false));
  }
  for (const runtime::Goal& g : request.goals) goals.push_back(literal(program, g.flag, g.value));
  for (ir::MacroId m = 0; m < request.excluded.size(); ++m) {
    if (request.excluded[m]) excluded.push_back(program.str(program.macros[m].name));
  }
  Json j = {{"version", 1},
            {"status", status},
            {"goals", goals},
            {"during", during},
            {"excluded", excluded}};
  return j.dump();
}

std::string answerRequest(const ir::Program& program, runtime::Planner& local,
                          runtime::Random& random, const std::string& line) {
  try {
    Json j = Json::parse(line);
    std::unordered_map<std::string_view, ir::FlagId> flags;
    for (ir::FlagId f = 0; f < program.flags.size(); ++f)
      flags.emplace(program.str(program.flags[f].name), f);
    std::unordered_map<std::string_view, ir::MacroId> macros;
    for (ir::MacroId m = 0; m < program.macros.size(); ++m)
      macros.emplace(program.str(program.macros[m].name), m);
    auto parseLiteral = [&](const std::string& text) {
      bool negated = !text.empty() && text[0] == '!';
      auto found = flags.find(std::string_view(text).substr(negated ? 1 : 0));
      if (found == flags.end()) throw std::runtime_error("unknown flag `" + text + "`");
      return runtime::Goal{found->second, !negated};
    };
    std::vector<std::uint64_t> status(program.flagWords, 0), duringTrue(program.flagWords, 0),
        duringFalse(program.flagWords, 0);
    for (const auto& name : j.at("status")) {
      runtime::Goal g = parseLiteral(name.get<std::string>());
      status[g.flag / 64] |= std::uint64_t{1} << (g.flag % 64);
    }
    for (const auto& text : j.at("during")) {
      runtime::Goal g = parseLiteral(text.get<std::string>());
      (g.value ? duringTrue : duringFalse)[g.flag / 64] |= std::uint64_t{1} << (g.flag % 64);
    }
    runtime::PlanRequest request;
    request.status = status.data();
    request.duringMustTrue = duringTrue.data();
    request.duringMustFalse = duringFalse.data();
    for (const auto& text : j.at("goals"))
      request.goals.push_back(parseLiteral(text.get<std::string>()));
    request.excluded.assign(program.macros.size(), false);
    for (const auto& name : j.at("excluded")) {
      auto found = macros.find(name.get<std::string>());
      if (found != macros.end()) request.excluded[found->second] = true;
    }
    std::optional<runtime::PlanChoice> choice = local.choose(request, random);
    Json answer = {{"macro", nullptr}};
    if (choice) {
      answer["macro"] = program.str(program.macros[choice->macro].name);
      answer["step"] = runtime::stepName(choice->step);
    }
    return answer.dump();
  } catch (const std::exception& e) {
    return Json{{"error", e.what()}}.dump();
  }
}

runtime::PlannerMaker remotePlannerMaker(int timeoutMs) {
  return {"remote:", "remote:HOST:PORT",
          [timeoutMs](const std::string& address, const ir::Program& program) {
            return makeRemotePlanner(address, program, timeoutMs);
          }};
}

std::unique_ptr<runtime::Planner> makeRemotePlanner(const std::string& address,
                                                    const ir::Program& program, int timeoutMs) {
  auto colon = address.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == address.size()) {
    throw std::invalid_argument("expected remote:HOST:PORT, found `remote:" + address + "`");
  }
  std::string port = address.substr(colon + 1);
  if (port.find_first_not_of("0123456789") != std::string::npos || port.size() > 5) {
    throw std::invalid_argument("the port of `remote:" + address + "` is not a number");
  }
  return std::make_unique<RemotePlanner>(address.substr(0, colon), port, program, timeoutMs);
}

void servePlanner(const ir::Program& program, runtime::Planner& planner,
                  const PlannerServerOptions& options) {
  runtime::Random random(options.seed);
  Socket listener(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  int yes = 1;
  ::setsockopt(listener.fd(), SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(options.port));
  if (::inet_pton(AF_INET, options.host.c_str(), &address.sin_addr) != 1) {
    throw std::runtime_error("`" + options.host + "` is not an IPv4 address");
  }
  if (::bind(listener.fd(), reinterpret_cast<sockaddr*>(&address), sizeof address) != 0 ||
      ::listen(listener.fd(), 16) != 0) {
    throw std::runtime_error("cannot listen on " + options.host + ":" +
                             std::to_string(options.port) + ": " + std::strerror(errno));
  }
  socklen_t size = sizeof address;
  ::getsockname(listener.fd(), reinterpret_cast<sockaddr*>(&address), &size);
  if (options.onListening != nullptr) options.onListening(ntohs(address.sin_port), options.context);

  while (options.stop == nullptr || !options.stop->load()) {
    pollfd p{listener.fd(), POLLIN, 0};
    if (::poll(&p, 1, 200) <= 0) continue;
    Socket client(::accept4(listener.fd(), nullptr, nullptr, SOCK_CLOEXEC));
    if (client.fd() < 0) continue;
    // One connection at a time, each line a request; a slow client is cut off.
    std::string pending;
    char buffer[4096];
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (waitFor(client.fd(), POLLIN, deadline)) {
      ssize_t n = ::recv(client.fd(), buffer, sizeof buffer, 0);
      if (n <= 0) break;
      pending.append(buffer, static_cast<std::size_t>(n));
      if (pending.size() > (1u << 20)) break;
      std::size_t end;
      while ((end = pending.find('\n')) != std::string::npos) {
        std::string answer = answerRequest(program, planner, random, pending.substr(0, end)) + "\n";
        pending.erase(0, end + 1);
        ::send(client.fd(), answer.data(), answer.size(), MSG_NOSIGNAL);
      }
    }
  }
}

}  // namespace marie::remote
