// The client of the planner service, `--planner remote:HOST:PORT`: one
// connection per request, every answer checked as a local choice would be,
// and a local choice when the server does not answer or answers wrong
// (docs/runtime.md, "The planner service").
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

#include "remote/wire.hpp"

namespace marie::remote {
namespace {

using net::waitFor;
using wire::Socket;

bool bit(const std::uint64_t* words, ir::FlagId f) {
  return (words[f / 64] >> (f % 64)) & 1u;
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

// The literals of `condition` that do not hold in `status`, as `a, !b`.
std::string unmetLiterals(const ir::Program& program, ir::CondId condition,
                          const std::uint64_t* status) {
  std::string text;
  program.forEachLiteral(condition, [&](ir::FlagId flag, bool value) {
    if (bit(status, flag) == value) return;
    if (!text.empty()) text += ", ";
    if (!value) text += "!";
    text += program.str(program.flags[flag].name);
  });
  return text;
}

class RemotePlanner : public runtime::Planner {
 public:
  RemotePlanner(std::string host, std::string port, const ir::Program& program, int timeoutMs)
      : host_(std::move(host)),
        port_(std::move(port)),
        library_(program),
        fallback_(runtime::makePlanner("marie2001", program)),
        timeoutMs_(timeoutMs) {
    for (ir::MacroId m = 0; m < program.macros.size(); ++m) {
      macros_.emplace(program.str(program.macros[m].name), m);
    }
  }

  std::string name() const override {
    return "remote:" + (host_.find(':') == std::string::npos ? host_ : "[" + host_ + "]") + ":" +
           port_;
  }

  std::optional<runtime::PlanChoice> choose(const runtime::PlanRequest& request,
                                            runtime::Random& random) override {
    noteOfNoChoice_.clear();
    std::string line;
    try {
      line = exchange(host_, port_, encodeRequest(library_.program(), request), timeoutMs_);
    } catch (const std::exception& e) {
      return fallBack(request, random, "did not answer (" + escapeText(e.what()) + ")");
    }
    Answer answer = read(line);
    if (!answer.macro) {
      if (answer.why.empty()) return std::nullopt;  // the server found no macro
      return fallBack(request, random, answer.why);
    }
    if (std::string why = whyNotUsable(*answer.macro, request); !why.empty())
      return fallBack(request, random, why);
    runtime::PlanChoice choice{macros_.at(*answer.macro), runtime::PlanStep::Remote, {}, {}, {}};
    choice.explanation = explanationOf(answer.fields);
    return choice;
  }

  // What the server chose and it found missing are facts of the plan and
  // the state: the local library says the same.
  std::optional<runtime::NoChoiceExplanation> explainNoChoice(
      const runtime::PlanRequest& request) const override {
    return runtime::explainNoChoice(library_, request);
  }

 private:
  // The macro the server named; none with `why` empty when it chose none,
  // with `why` saying what the server did otherwise.
  struct Answer {
    std::optional<std::string> macro;
    std::string why;
    wire::Json fields;  // the whole answer, for its explanation
  };

  // The explanation an answer carries, as far as it names macros and flags
  // of the plan: an older server sends none, and what this plan does not
  // have is left out rather than trusted.
  runtime::PlanExplanation explanationOf(const wire::Json& answer) const {
    runtime::PlanExplanation out;
    const ir::Program& program = library_.program();
    auto macroOf = [&](const wire::Json& name) -> std::optional<ir::MacroId> {
      if (!name.is_string()) return std::nullopt;
      auto found = macros_.find(name.get_ref<const std::string&>());
      if (found == macros_.end()) return std::nullopt;
      return found->second;
    };
    if (auto list = answer.find("candidates"); list != answer.end() && list->is_array()) {
      for (const wire::Json& name : *list) {
        if (auto m = macroOf(name)) out.candidates.push_back(*m);
      }
    }
    if (auto text = answer.find("for"); text != answer.end() && text->is_string()) {
      std::string_view literal = text->get_ref<const std::string&>();
      bool negated = literal.starts_with('!');
      if (negated) literal.remove_prefix(1);
      for (ir::FlagId f = 0; f < program.flags.size(); ++f) {
        if (program.str(program.flags[f].name) == literal)
          out.forLiteral = runtime::Goal{f, !negated};
      }
    }
    if (auto name = answer.find("from"); name != answer.end()) {
      if (auto m = macroOf(*name)) out.from = *m;
    }
    if (auto step = answer.find("step"); step != answer.end() && step->is_string()) {
      for (runtime::PlanStep known :
           {runtime::PlanStep::Goal, runtime::PlanStep::Regression, runtime::PlanStep::Random}) {
        if (step->get_ref<const std::string&>() == runtime::stepName(known)) out.remoteStep = known;
      }
    }
    return out;
  }

  static Answer read(const std::string& line) {
    auto outOfProtocol = [&](const std::string& what) {
      return Answer{std::nullopt, "answered with " + what + ": `" + escapeText(line, 80) + "`", {}};
    };
    std::string why;
    std::optional<wire::Json> answer = wire::parseLine(line, why);
    if (!answer) return outOfProtocol("a line that " + why);
    if (!answer->is_object()) return outOfProtocol("a line that is not a JSON object");
    if (auto error = answer->find("error"); error != answer->end()) {
      std::string text = error->is_string() ? error->get<std::string>() : error->dump();
      return {std::nullopt, "answered with an error: " + escapeText(text), {}};
    }
    auto macro = answer->find("macro");
    if (macro != answer->end() && macro->is_null()) return {};
    if (macro == answer->end() || !macro->is_string()) {
      return outOfProtocol("no macro name");
    }
    return {macro->get<std::string>(), {}, std::move(*answer)};
  }

  // Empty when the server's macro is one a local strategy could choose: it
  // exists and MacroLibrary::usable holds for it; otherwise what is wrong.
  std::string whyNotUsable(const std::string& name, const runtime::PlanRequest& request) const {
    std::string named = "named `" + escapeText(name, 80) + "`";
    auto found = macros_.find(name);
    if (found == macros_.end()) return named + ", which is not a macro of the plan";
    ir::MacroId m = found->second;
    if (library_.usable(m, request)) return {};
    const ir::Program& program = library_.program();
    const ir::Node& root = program.nodes[program.macros[m].root];
    if (request.excluded[m]) {
      return named +
             ", which is excluded: an instance of it is among the node's ancestors, or a "
             "`macros:` list leaves it out";
    }
    if (library_.finalHolds(m, request.status)) return named + ", whose final already holds";
    if (std::string unmet = unmetLiterals(program, root.initial, request.status); !unmet.empty())
      return named + ", whose initial `" + unmet + "` does not hold";
    if (std::string unmet = unmetLiterals(program, root.during, request.status); !unmet.empty())
      return named + ", whose during `" + unmet + "` does not hold";
    return named + ", but the during of the node it would go under does not hold";
  }

  std::optional<runtime::PlanChoice> fallBack(const runtime::PlanRequest& request,
                                              runtime::Random& random, const std::string& why) {
    std::optional<runtime::PlanChoice> choice = fallback_->choose(request, random);
    if (choice) {
      choice->strategy = fallback_->name();
      choice->note = name() + " " + why + "; chose locally with " + fallback_->name();
    } else {
      noteOfNoChoice_ = name() + " " + why + "; " + fallback_->name() + " found no macro either";
    }
    return choice;
  }

  std::string noteOfNoChoice() const override { return noteOfNoChoice_; }

  std::string host_, port_;
  runtime::MacroLibrary library_;
  std::unique_ptr<runtime::Planner> fallback_;
  int timeoutMs_;
  std::unordered_map<std::string, ir::MacroId> macros_;
  std::string noteOfNoChoice_;
};

}  // namespace

runtime::PlannerMaker remotePlannerMaker(int timeoutMs) {
  return {"remote:", "remote:HOST:PORT",
          [timeoutMs](const std::string& address, const ir::Program& program) {
            return makeRemotePlanner(address, program, timeoutMs);
          }};
}

std::unique_ptr<runtime::Planner> makeRemotePlanner(const std::string& address,
                                                    const ir::Program& program, int timeoutMs) {
  std::string shown = "`remote:" + escapeText(address, 80) + "`";
  auto colon = address.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == address.size()) {
    throw std::invalid_argument("expected remote:HOST:PORT, found " + shown);
  }
  std::string host = address.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);  // an IPv6 address
  } else if (host.find(':') != std::string::npos) {
    throw std::invalid_argument("an IPv6 host goes in brackets, as in `remote:[::1]:7411`; found " +
                                shown);
  }
  std::string port = address.substr(colon + 1);
  bool digits = port.find_first_not_of("0123456789") == std::string::npos;
  std::size_t value = digits && port.size() <= 5 ? std::stoul(port) : 0;
  if (value < 1 || value > 65535) {
    throw std::invalid_argument("the port of " + shown + " must be a number from 1 to 65535");
  }
  return std::make_unique<RemotePlanner>(host, std::to_string(value), program, timeoutMs);
}

}  // namespace marie::remote
