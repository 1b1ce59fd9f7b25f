// The `exec:` world: runs the external process, sends one JSON request per
// World call and reads its answer (sensor changes and finished operations up
// to `done`), with a deadline on every read and write so that a broken world
// ends the run with a WorldError instead of hanging or crashing it.
#include "worlds/exec_world.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <optional>
#include <thread>
#include <unordered_map>
#include <unordered_set>

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <spawn.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "ir/value_json.hpp"

extern char** environ;  // NOLINT: the environment the world process inherits

namespace marie::worlds {
namespace {

using Json = nlohmann::ordered_json;  // keeps `type` first in what the world reads
using Clock = std::chrono::steady_clock;

// A world that writes a line this long without a newline is broken, not chatty.
constexpr std::size_t kMaxLineBytes = 1u << 20;
// How much of an offending line an error message quotes.
constexpr std::size_t kQuotedLineBytes = 200;

std::string excerpt(std::string_view line) {
  if (line.size() <= kQuotedLineBytes) return std::string(line);
  return std::string(line.substr(0, kQuotedLineBytes)) + "...";
}

std::string seconds(Millis ms) {
  return fmt::format("{} s", static_cast<double>(ms) / 1000.0);
}

// SIGPIPE would kill the whole runtime when the world has closed its input.
// Blocked for the duration of a write and consumed if the write raised it, so
// that the process-wide disposition stays what the program chose.
class SigpipeGuard {
 public:
  SigpipeGuard() {
    sigemptyset(&pipe_);
    sigaddset(&pipe_, SIGPIPE);
    sigset_t pending;
    sigpending(&pending);
    wasPending_ = sigismember(&pending, SIGPIPE) == 1;
    pthread_sigmask(SIG_BLOCK, &pipe_, &saved_);
  }
  ~SigpipeGuard() {
    if (raised_ && !wasPending_) {
      timespec zero{0, 0};
      while (sigtimedwait(&pipe_, nullptr, &zero) == -1 && errno == EINTR) {
      }
    }
    pthread_sigmask(SIG_SETMASK, &saved_, nullptr);
  }
  void raised() { raised_ = true; }

 private:
  sigset_t pipe_;
  sigset_t saved_;
  bool wasPending_ = false;
  bool raised_ = false;
};

class ExecWorld final : public World {
 public:
  ExecWorld(std::string command, const ir::Program& program, ExecWorldOptions options)
      : command_(std::move(command)), program_(&program), options_(options) {}

  ~ExecWorld() override { stopProcess(false); }

  ExecWorld(const ExecWorld&) = delete;
  ExecWorld& operator=(const ExecWorld&) = delete;

  void bind(const ir::Program& program, Random&) override {
    stopProcess(false);
    program_ = &program;
    sensorsByName_.clear();
    for (ir::FlagId flag = 0; flag < program.flags.size(); ++flag) {
      if (program.flags[flag].sensor)
        sensorsByName_.emplace(program.str(program.flags[flag].name), flag);
    }
    running_.clear();
    sensors_.clear();
    finished_.clear();
    initial_.clear();
    failure_.clear();
    now_ = 0;
    startProcess();
    request(helloMessage(), "hello", Answer::Hello);
    initial_ = std::move(sensors_);
    sensors_.clear();
  }

  void initialSensors(std::vector<SensorChange>& out) override {
    out.insert(out.end(), initial_.begin(), initial_.end());
  }

  void advance(Millis now) override {
    now_ = now;
    request({{"type", "tick"}, {"t", now / 1000.0}, {"ms", now}}, "tick", Answer::Events);
  }

  void start(const OperationStart& start) override {
    now_ = start.now;
    Json message = {{"type", "start"}, {"id", start.handle}};
    Json args = Json::object();
    if (start.call && start.call->operation < program_->operations.size()) {
      const ir::Operation& op = program_->operations[start.call->operation];
      message["operation"] = std::string(program_->str(op.name));
      for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
        const ir::Parameter& parameter = program_->parameters[op.firstParameter + i];
        args[std::string(program_->str(parameter.name))] = ir::valueJson<Json>(
            *program_, parameter.type, program_->arguments[start.call->firstArgument + i]);
      }
    }
    message["args"] = std::move(args);
    message["t"] = start.now / 1000.0;
    message["ms"] = start.now;
    running_.insert(start.handle);
    request(message, "start", Answer::Events);
  }

  void abort(OperationHandle handle, Millis now) override {
    now_ = now;
    running_.erase(handle);
    // An answer read before the abort may hold its finishing; an aborted operation never reports.
    std::erase_if(finished_, [&](const FinishedOperation& f) { return f.handle == handle; });
    request({{"type", "abort"}, {"id", handle}, {"t", now / 1000.0}, {"ms", now}}, "abort",
            Answer::Events);
  }

  void sensorChanges(Millis, std::vector<SensorChange>& out) override {
    out.insert(out.end(), sensors_.begin(), sensors_.end());
    sensors_.clear();
  }

  void finished(Millis, std::vector<FinishedOperation>& out) override {
    out.insert(out.end(), finished_.begin(), finished_.end());
    finished_.clear();
  }

  void halt() override { stopProcess(true); }

 private:
  enum class Answer { Hello, Events, Halt };

  Json helloMessage() const {
    Json operations = Json::array();
    for (const ir::Operation& op : program_->operations) {
      Json parameters = Json::array();
      for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
        const ir::Parameter& parameter = program_->parameters[op.firstParameter + i];
        Json p = {{"name", std::string(program_->str(parameter.name))},
                  {"type", program_->typeName(parameter.type)}};
        if (parameter.type.kind == ir::TypeKind::Enum &&
            parameter.type.enumId < program_->enums.size()) {
          Json values = Json::array();
          for (ir::StringId v : program_->enums[parameter.type.enumId].values) {
            values.push_back(std::string(program_->str(v)));
          }
          p["values"] = std::move(values);
        }
        if (parameter.hasDefault) {
          p["default"] = ir::valueJson<Json>(*program_, parameter.type, parameter.defaultValue);
        }
        parameters.push_back(std::move(p));
      }
      operations.push_back(
          {{"name", std::string(program_->str(op.name))}, {"parameters", std::move(parameters)}});
    }
    Json sensors = Json::array();
    for (const ir::Flag& flag : program_->flags) {
      if (flag.sensor) {
        sensors.push_back(
            {{"name", std::string(program_->str(flag.name))}, {"initial", flag.initial}});
      }
    }
    return {{"type", "hello"},
            {"version", kWorldProtocolVersion},
            {"operations", std::move(operations)},
            {"sensors", std::move(sensors)}};
  }

  // --- The exchange

  void request(const Json& message, std::string_view what, Answer answer) {
    if (!failure_.empty()) throw WorldError(failure_);
    if (pid_ < 0) fail(fmt::format("world process `{}` is not running", command_));
    writeLine(message.dump() + "\n", what);
    readAnswer(what, answer);
  }

  void readAnswer(std::string_view what, Answer answer) {
    bool greeted = answer != Answer::Hello;
    // One deadline for the whole answer, so that a world cannot stall the run
    // by writing events forever without `done`.
    Millis timeoutMs = answer == Answer::Hello ? options_.startTimeoutMs : options_.answerTimeoutMs;
    Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(timeoutMs);
    for (;;) {
      std::string line = readLine(what, deadline, timeoutMs);
      if (line.find_first_not_of(" \t") == std::string::npos) continue;  // blank lines are allowed
      Json message = Json::parse(line, nullptr, false);
      if (message.is_discarded()) badLine(line, "is not valid JSON");
      if (!message.is_object() || !message.contains("type") || !message["type"].is_string()) {
        badLine(line, "is not a JSON object with a string `type`");
      }
      const std::string type = message["type"].get<std::string>();
      if (!greeted) {
        if (type != "hello") badLine(line, "should be the world's `hello`");
        checkVersion(message, line);
        greeted = true;
      } else if (type == "done") {
        return;
      } else if (type == "sensor" && answer != Answer::Halt) {
        sensorMessage(message, line);
      } else if (type == "finished" && answer == Answer::Events) {
        finishedMessage(message, line);
      } else if (type == "error") {
        std::string text = message.contains("message") && message["message"].is_string()
                               ? message["message"].get<std::string>()
                               : std::string("(no message)");
        badLine(line, fmt::format("reports an error: {}", text));
      } else if (type == "sensor" || type == "finished" || type == "hello") {
        badLine(line, fmt::format("is a `{}` message, which cannot answer `{}`", type, what));
      } else {
        badLine(line, fmt::format("has the unknown message type `{}`", type));
      }
    }
  }

  void checkVersion(const Json& message, const std::string& line) {
    auto version = message.find("version");
    if (version == message.end() || !version->is_number_integer()) {
      badLine(line, "is a `hello` without an integer `version`");
    }
    if (version->get<std::int64_t>() != kWorldProtocolVersion) {
      badLine(line, fmt::format("speaks protocol version {}, but this runtime speaks version {}",
                                version->get<std::int64_t>(), kWorldProtocolVersion));
    }
  }

  void sensorMessage(const Json& message, const std::string& line) {
    auto flag = message.find("flag");
    auto value = message.find("value");
    if (flag == message.end() || !flag->is_string() || value == message.end() ||
        !value->is_boolean()) {
      badLine(line, "is a `sensor` message without a string `flag` and a boolean `value`");
    }
    auto it = sensorsByName_.find(flag->get<std::string>());
    if (it == sensorsByName_.end()) {
      badLine(line, fmt::format("sets `{}`, which the plan does not declare as a sensor flag",
                                flag->get<std::string>()));
    }
    sensors_.push_back({it->second, value->get<bool>(), now_});
  }

  void finishedMessage(const Json& message, const std::string& line) {
    auto id = message.find("id");
    auto ok = message.find("ok");
    if (id == message.end() || !id->is_number_unsigned() || ok == message.end() ||
        !ok->is_boolean()) {
      badLine(line, "is a `finished` message without an integer `id` and a boolean `ok`");
    }
    auto handle = id->get<OperationHandle>();
    if (running_.erase(handle) == 0) {
      badLine(line, fmt::format("finishes operation {}, which is not running", handle));
    }
    finished_.push_back({handle, ok->get<bool>()});
  }

  // --- Lines on the pipes, with deadlines

  void writeLine(const std::string& text, std::string_view what) {
    SigpipeGuard guard;
    Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(options_.answerTimeoutMs);
    std::size_t written = 0;
    while (written < text.size()) {
      ssize_t n = ::write(toWorld_, text.data() + written, text.size() - written);
      if (n > 0) {
        written += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno == EPIPE) {
        guard.raised();
        processGone(fmt::format("closed its input before the runtime could send `{}`", what));
      }
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
        fail(fmt::format("world process `{}`: cannot send `{}`: {}", command_, what,
                         std::strerror(errno)));
      }
      int left = millisUntil(deadline);
      if (left <= 0) hung(fmt::format("did not read `{}`", what), options_.answerTimeoutMs);
      pollfd pfd{toWorld_, POLLOUT, 0};
      if (::poll(&pfd, 1, left) == 0)
        hung(fmt::format("did not read `{}`", what), options_.answerTimeoutMs);
    }
  }

  std::string readLine(std::string_view what, Clock::time_point deadline, Millis timeoutMs) {
    for (;;) {
      std::size_t newline = buffer_.find('\n');
      if (newline != std::string::npos) {
        std::string line = buffer_.substr(0, newline);
        buffer_.erase(0, newline + 1);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        ++linesRead_;
        lastLine_ = line;
        return line;
      }
      if (buffer_.size() > kMaxLineBytes) {
        ++linesRead_;
        lastLine_ = buffer_;
        badLine(buffer_, fmt::format("is longer than {} bytes", kMaxLineBytes));
      }
      int left = millisUntil(deadline);
      if (left <= 0) hung(fmt::format("did not answer `{}`", what), timeoutMs);
      pollfd pfd{fromWorld_, POLLIN, 0};
      int ready = ::poll(&pfd, 1, left);
      if (ready < 0 && errno == EINTR) continue;
      if (ready == 0) hung(fmt::format("did not answer `{}`", what), timeoutMs);
      char chunk[65536];
      ssize_t n = ::read(fromWorld_, chunk, sizeof chunk);
      if (n > 0) {
        buffer_.append(chunk, static_cast<std::size_t>(n));
      } else if (n == 0) {
        std::string unfinished =
            buffer_.empty() ? std::string()
                            : fmt::format(", in the middle of a line (`{}`)", excerpt(buffer_));
        processGone(fmt::format("stopped writing while the runtime waited for its answer to `{}`{}",
                                what, unfinished));
      } else if (errno != EINTR && errno != EAGAIN && errno != EWOULDBLOCK) {
        fail(fmt::format("world process `{}`: cannot read its answer to `{}`: {}", command_, what,
                         std::strerror(errno)));
      }
    }
  }

  static int millisUntil(Clock::time_point deadline) {
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    return static_cast<int>(std::clamp<std::int64_t>(left.count(), 0, 1 << 30));
  }

  // --- Failures: each stops the process, then throws

  [[noreturn]] void badLine(const std::string& line, const std::string& problem) {
    fail(fmt::format("world process `{}`: line {} of its output {}: {}", command_, linesRead_,
                     problem, excerpt(line)));
  }

  [[noreturn]] void hung(const std::string& what, Millis timeoutMs) {
    fail(fmt::format("world process `{}` {} within {} at t = {}{}", command_, what,
                     seconds(timeoutMs), seconds(now_), lastLineNote()));
  }

  [[noreturn]] void processGone(const std::string& what) {
    std::string status = stopProcess(false);
    fail(fmt::format("world process `{}` {}{}{}", command_, what,
                     status.empty() ? "" : "; it " + status, lastLineNote()));
  }

  std::string lastLineNote() const {
    if (linesRead_ == 0) return " (it wrote no output)";
    return fmt::format(" (its last line of output, line {}: {})", linesRead_, excerpt(lastLine_));
  }

  [[noreturn]] void fail(const std::string& message) {
    stopProcess(false);
    failure_ = message;
    throw WorldError(message);
  }

  // --- The process

  void startProcess() {
    int input[2];
    int output[2];
    if (::pipe2(input, O_CLOEXEC) != 0) {
      fail(fmt::format("cannot start world process `{}`: {}", command_, std::strerror(errno)));
    }
    if (::pipe2(output, O_CLOEXEC) != 0) {
      int error = errno;
      ::close(input[0]);
      ::close(input[1]);
      fail(fmt::format("cannot start world process `{}`: {}", command_, std::strerror(error)));
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, input[0], STDIN_FILENO);
    posix_spawn_file_actions_adddup2(&actions, output[1], STDOUT_FILENO);
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    // Its own process group, so that stopping the world also stops what the shell started.
    posix_spawnattr_setpgroup(&attributes, 0);
    sigset_t none;
    sigemptyset(&none);
    posix_spawnattr_setsigmask(&attributes, &none);
    sigset_t defaults;
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGPIPE);
    sigaddset(&defaults, SIGINT);
    sigaddset(&defaults, SIGTERM);
    posix_spawnattr_setsigdefault(&attributes, &defaults);
    posix_spawnattr_setflags(
        &attributes, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    std::string shell = "/bin/sh";
    std::string dashC = "-c";
    char* argv[] = {shell.data(), dashC.data(), command_.data(), nullptr};
    pid_t pid = -1;
    int spawned = posix_spawn(&pid, "/bin/sh", &actions, &attributes, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
    ::close(input[0]);
    ::close(output[1]);
    if (spawned != 0) {
      ::close(input[1]);
      ::close(output[0]);
      fail(fmt::format("cannot start world process `{}`: {}", command_, std::strerror(spawned)));
    }
    pid_ = pid;
    toWorld_ = input[1];
    fromWorld_ = output[0];
    ::fcntl(toWorld_, F_SETFL, ::fcntl(toWorld_, F_GETFL) | O_NONBLOCK);
    ::fcntl(fromWorld_, F_SETFL, ::fcntl(fromWorld_, F_GETFL) | O_NONBLOCK);
    buffer_.clear();
    linesRead_ = 0;
    lastLine_.clear();
  }

  // Stops the process: tells it to halt (with `awaitDone`, waits for its
  // `done`), closes its input, gives it exitGraceMs to exit, then kills its
  // process group and reaps it. Never throws. Returns how it ended ("exited
  // with status 3"), or "" when no process ran.
  std::string stopProcess(bool awaitDone) {
    if (pid_ < 0) return {};
    if (awaitDone && failure_.empty()) {
      try {
        writeLine(Json({{"type", "halt"}}).dump() + "\n", "halt");
        readAnswer("halt", Answer::Halt);
      } catch (const WorldError&) {
        return {};  // fail() has stopped the process and recorded why
      }
    } else if (toWorld_ >= 0) {
      // A world that has gone wrong is still told to halt, once, without waiting on it.
      SigpipeGuard guard;
      const std::string halt = Json({{"type", "halt"}}).dump() + "\n";
      if (::write(toWorld_, halt.data(), halt.size()) < 0 && errno == EPIPE) guard.raised();
    }
    if (toWorld_ >= 0) ::close(toWorld_);
    toWorld_ = -1;
    std::string how = awaitExit();
    // The shell may have left children in the group; the unreaped leader keeps its id ours.
    ::kill(-pid_, SIGKILL);
    while (::waitpid(pid_, nullptr, 0) < 0 && errno == EINTR) {
    }
    if (fromWorld_ >= 0) ::close(fromWorld_);
    fromWorld_ = -1;
    pid_ = -1;
    return how;
  }

  // Waits up to exitGraceMs for the process to exit, without reaping it.
  std::string awaitExit() {
    Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(options_.exitGraceMs);
    for (;;) {
      siginfo_t info{};
      int waited = ::waitid(P_PID, static_cast<id_t>(pid_), &info, WEXITED | WNOHANG | WNOWAIT);
      if (waited == 0 && info.si_pid == pid_) {
        if (info.si_code == CLD_EXITED) return fmt::format("exited with status {}", info.si_status);
        return fmt::format("was killed by signal {} ({})", info.si_status,
                           strsignal(info.si_status));
      }
      if (waited < 0 && errno != EINTR) return {};
      if (Clock::now() >= deadline) return "did not exit and was killed";
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  std::string command_;
  const ir::Program* program_;
  ExecWorldOptions options_;

  pid_t pid_ = -1;
  int toWorld_ = -1;
  int fromWorld_ = -1;
  std::string buffer_;  // bytes read but not yet split into lines
  std::uint64_t linesRead_ = 0;
  std::string lastLine_;
  std::string failure_;  // set once the world failed: every later call throws it again

  Millis now_ = 0;
  std::unordered_map<std::string, ir::FlagId> sensorsByName_;
  std::unordered_set<OperationHandle> running_;
  std::vector<SensorChange> initial_;
  std::vector<SensorChange> sensors_;
  std::vector<FinishedOperation> finished_;
};

}  // namespace

std::unique_ptr<World> makeExecWorld(const std::string& command, const ir::Program& program,
                                     const ExecWorldOptions& options) {
  return std::make_unique<ExecWorld>(command, program, options);
}

}  // namespace marie::worlds
