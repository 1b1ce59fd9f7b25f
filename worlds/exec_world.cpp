// The `exec:` world: runs the external process, sends one JSON request per
// World call and reads its answer (sensor changes and finished operations up
// to `done`), with a deadline on every read and write and a bound on every
// answer, so that a broken world ends the run with a WorldError instead of
// hanging or crashing it.
#include "worlds/exec_world.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <spawn.h>
#include <sys/prctl.h>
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

// How much of an offending line an error message quotes.
constexpr std::size_t kQuotedLineBytes = 200;
// How often a wait on the world looks at the interrupt.
constexpr int kInterruptPollMs = 100;
// The grace of a world whose answer a stop request cut short: it is silent
// already, and the user asked for a prompt end.
constexpr Millis kInterruptedGraceMs = 200;
// Each world process's environment carries `MARIE_WORLD_TOKEN=<our pid>-<n>`,
// so that its descendants can be found even after they left its group.
constexpr std::string_view kTokenVariable = "MARIE_WORLD_TOKEN=";

std::string excerpt(std::string_view line) {
  if (line.size() <= kQuotedLineBytes) return escapeWorldText(line);
  return escapeWorldText(line.substr(0, kQuotedLineBytes)) + "...";
}

std::string seconds(Millis ms) {
  return fmt::format("{} s", static_cast<double>(ms) / 1000.0);
}

Clock::time_point after(Millis ms) {
  // Saturates: a timeout of days must not overflow the clock.
  constexpr Millis kLongest = Millis{1} << 40;
  return Clock::now() + std::chrono::milliseconds(std::clamp<Millis>(ms, 0, kLongest));
}

int millisUntil(Clock::time_point deadline) {
  auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
  return static_cast<int>(std::clamp<std::int64_t>(left.count(), 0, 1 << 30));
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

// --- The processes of every exec world, for killExecWorlds()

std::mutex registryMutex;
std::unordered_set<pid_t> runningLeaders;  // each a process group id too
std::atomic<std::uint64_t> tokenCounter{0};

// The processes (other than this one) whose environment holds `entry`
// exactly, or, with `prefix`, an entry that starts with it.
std::vector<pid_t> processesWithEnvironment(std::string_view entry, bool prefix) {
  std::vector<pid_t> found;
  std::error_code error;
  for (const auto& proc : std::filesystem::directory_iterator("/proc", error)) {
    const std::string name = proc.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    pid_t pid = static_cast<pid_t>(std::stol(name));
    if (pid == ::getpid()) continue;
    std::ifstream file(proc.path() / "environ", std::ios::binary);
    if (!file) continue;  // gone, or another user's
    for (std::string variable; std::getline(file, variable, '\0');) {
      if (prefix ? variable.starts_with(entry) : variable == entry) {
        found.push_back(pid);
        break;
      }
    }
  }
  return found;
}

// Whether `pid` exists and is not a zombie.
bool alive(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  if (!std::getline(stat, text)) return false;
  std::size_t close = text.rfind(')');
  return close != std::string::npos && close + 2 < text.size() && text[close + 2] != 'Z';
}

// Kills `pids` and reaps those that are this process's children, waiting a
// little for them to die.
void killAndReap(const std::vector<pid_t>& pids) {
  for (pid_t pid : pids) ::kill(pid, SIGKILL);
  std::vector<pid_t> waiting = pids;
  Clock::time_point deadline = after(1000);
  while (!waiting.empty() && Clock::now() < deadline) {
    std::erase_if(waiting, [](pid_t pid) {
      pid_t reaped = ::waitpid(pid, nullptr, WNOHANG);
      if (reaped == pid) return true;
      // Not ours (its parent reaps it) or already reaped: done once it is dead.
      return reaped < 0 && !alive(pid);
    });
    if (!waiting.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

// Copies what the world writes on its standard error to ours, one line at a
// time, with control characters escaped.
class StderrRelay {
 public:
  StderrRelay() = default;
  StderrRelay(const StderrRelay&) = delete;
  StderrRelay& operator=(const StderrRelay&) = delete;
  ~StderrRelay() { stop(); }

  void start(int fd) {
    fd_ = fd;
    stop_.store(false);
    thread_ = std::thread([this] { relay(); });
  }

  // Copies what is left in the pipe and stops, even when an escaped
  // descendant still holds its other end.
  void stop() {
    if (!thread_.joinable()) return;
    stop_.store(true);
    thread_.join();
    ::close(fd_);
    fd_ = -1;
  }

 private:
  static constexpr std::size_t kLongestLine = 4096;

  void relay() {
    std::string pending;
    char chunk[4096];
    for (;;) {
      bool stopping = stop_.load();
      pollfd pfd{fd_, POLLIN, 0};
      int ready = ::poll(&pfd, 1, stopping ? 0 : 50);
      if (ready < 0 && errno == EINTR) continue;
      if (ready <= 0) {
        if (stopping || ready < 0) break;
        continue;
      }
      ssize_t n = ::read(fd_, chunk, sizeof chunk);
      if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
      if (n <= 0) break;
      pending.append(chunk, static_cast<std::size_t>(n));
      std::size_t end = pending.rfind('\n');
      if (end != std::string::npos) {
        write(std::string_view(pending).substr(0, end + 1));
        pending.erase(0, end + 1);
      } else if (pending.size() >= kLongestLine) {
        write(pending + "\n");
        pending.clear();
      }
    }
    if (!pending.empty()) write(pending + "\n");
  }

  static void write(std::string_view text) {
    std::string escaped = escapeWorldText(text);
    std::size_t written = 0;
    while (written < escaped.size()) {
      ssize_t n = ::write(STDERR_FILENO, escaped.data() + written, escaped.size() - written);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return;  // our stderr is gone: nothing to report it on
      written += static_cast<std::size_t>(n);
    }
  }

  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// A wait given up because a stop was requested from outside.
struct Interrupted {};
// No answer to `halt` within the grace.
struct HaltUnanswered {};

class ExecWorld final : public World {
 public:
  ExecWorld(std::string command, const ir::Program& program, ExecWorldOptions options)
      : command_(std::move(command)), program_(&program), options_(std::move(options)) {}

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
    interrupted_ = false;
    pauses_ = false;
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

  StartOutcome start(const OperationStart& start) override {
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
    return StartOutcome::Running;  // its answer's events are reported through finished()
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

  // Only a world that announced `pause` in its hello is told: to the others
  // a held run is only a longer wait for the next `tick`.
  void pause(bool paused) override {
    if (!pauses_) return;
    const char* type = paused ? "pause" : "resume";
    request({{"type", type}, {"t", now_ / 1000.0}, {"ms", now_}}, type, Answer::Pause);
  }

 private:
  // Pause: the answer to `pause` or `resume`, `done` alone.
  enum class Answer { Hello, Events, Pause, Halt };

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
    Json parameters = Json::object();
    for (const auto& [name, text] : options_.parameters) {
      Json number = Json::parse(text, nullptr, false);
      parameters[name] = number.is_number() ? number : Json(text);
    }
    return {{"type", "hello"},
            {"version", kWorldProtocolVersion},
            {"operations", std::move(operations)},
            {"sensors", std::move(sensors)},
            {"seed", options_.seed},
            {"trial", options_.trial},
            {"parameters", std::move(parameters)}};
  }

  bool stopRequested() const {
    return options_.interrupt != nullptr && options_.interrupt->requested();
  }
  bool stopForced() const { return options_.interrupt != nullptr && options_.interrupt->forced(); }

  void warn(const std::string& message) const {
    if (options_.warn) {
      options_.warn(message);
    } else {
      std::cerr << "marie: warning: " << message << "\n";
    }
  }

  // --- The exchange

  // After a stop request interrupted a wait, the world is mid-answer: nothing
  // more is sent, and halt() does not wait for an answer.
  void request(const Json& message, std::string_view what, Answer answer) {
    if (!failure_.empty()) throw WorldError(failure_);
    if (interrupted_) return;
    if (pid_ < 0) fail(fmt::format("world process `{}` is not running", command_));
    Millis timeoutMs = answer == Answer::Hello ? options_.startTimeoutMs : options_.answerTimeoutMs;
    try {
      writeLine(message.dump() + "\n", what, after(options_.answerTimeoutMs),
                options_.answerTimeoutMs);
      readAnswer(what, answer, after(timeoutMs), timeoutMs);
    } catch (const Interrupted&) {
      interrupted_ = true;
    }
  }

  void readAnswer(std::string_view what, Answer answer, Clock::time_point deadline,
                  Millis timeoutMs) {
    bool greeted = answer != Answer::Hello;
    // One deadline and one bound for the whole answer, so that a world cannot
    // stall the run or fill the memory by writing events forever without `done`.
    std::size_t events = 0;
    answerBytes_ = 0;
    for (;;) {
      std::string line = readLine(what, deadline, timeoutMs, answer == Answer::Halt);
      std::string problem;
      std::optional<WorldLine> parsed = parseWorldLine(line, problem);
      if (!parsed) badLine(line, problem);
      if (parsed->kind == WorldLine::Kind::Blank) continue;
      if (++events > options_.maxAnswerEvents) {
        fail(fmt::format(
            "world process `{}` wrote more than {} events in its answer to `{}` at t = {} without "
            "`done` (the limit of one answer){}",
            command_, options_.maxAnswerEvents, what, seconds(now_), lastLineNote()));
      }
      const std::string type = parsed->type;
      if (!greeted) {
        if (parsed->kind != WorldLine::Kind::Hello) badLine(line, "should be the world's `hello`");
        // A version-1 world ignores the seed, trial and parameters; nothing
        // else differs between the versions.
        if (parsed->version != 1 && parsed->version != kWorldProtocolVersion) {
          badLine(line, fmt::format(
                            "speaks protocol version {}, but this runtime speaks versions 1 and {}",
                            parsed->version, kWorldProtocolVersion));
        }
        pauses_ = parsed->pauses;
        greeted = true;
        continue;
      }
      switch (parsed->kind) {
        case WorldLine::Kind::Done:
          return;
        case WorldLine::Kind::Sensor:
          if (answer == Answer::Halt || answer == Answer::Pause) break;
          sensorMessage(*parsed, line);
          continue;
        case WorldLine::Kind::Finished:
          if (answer != Answer::Events) break;
          finishedMessage(*parsed, line);
          continue;
        case WorldLine::Kind::Error:
          badLine(line, fmt::format("reports an error: {}", escapeWorldText(parsed->message)));
        case WorldLine::Kind::Unknown:
          badLine(line, fmt::format("has the unknown message type `{}`", escapeWorldText(type)));
        default:
          break;
      }
      badLine(line, fmt::format("is a `{}` message, which cannot answer `{}`", type, what));
    }
  }

  void sensorMessage(const WorldLine& message, const std::string& line) {
    auto it = sensorsByName_.find(message.flag);
    if (it == sensorsByName_.end()) {
      badLine(line, fmt::format("sets `{}`, which the plan does not declare as a sensor flag",
                                escapeWorldText(message.flag)));
    }
    sensors_.push_back({it->second, message.value, now_});
  }

  void finishedMessage(const WorldLine& message, const std::string& line) {
    OperationHandle handle = message.id;
    if (running_.erase(handle) == 0) {
      badLine(line, fmt::format("finishes operation {}, which is not running", handle));
    }
    finished_.push_back({handle, message.value});
  }

  // --- Lines on the pipes, with deadlines

  // Throws Interrupted when a stop request arrives while the world is slow.
  void checkInterrupt(Clock::time_point waitBegan) const {
    if (stopForced()) throw Interrupted{};
    if (stopRequested() && Clock::now() - waitBegan >= std::chrono::milliseconds(kInterruptPollMs))
      throw Interrupted{};
  }

  void writeLine(const std::string& text, std::string_view what, Clock::time_point deadline,
                 Millis timeoutMs) {
    SigpipeGuard guard;
    const Clock::time_point began = Clock::now();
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
      checkInterrupt(began);
      int left = millisUntil(deadline);
      if (left <= 0) hung(fmt::format("did not read `{}`", what), timeoutMs);
      pollfd pfd{toWorld_, POLLOUT, 0};
      ::poll(&pfd, 1, std::min(left, kInterruptPollMs));
    }
  }

  // The next line; `forHalt`: throws HaltUnanswered at the deadline instead
  // of failing.
  std::string readLine(std::string_view what, Clock::time_point deadline, Millis timeoutMs,
                       bool forHalt) {
    const Clock::time_point began = Clock::now();
    for (;;) {
      std::size_t newline = buffer_.find('\n');
      if (newline != std::string::npos) {
        std::string line = buffer_.substr(0, newline);
        buffer_.erase(0, newline + 1);
        ++linesRead_;
        lastLine_ = line.substr(0, kQuotedLineBytes + 1);
        answerBytes_ += line.size() + 1;
        if (line.size() > options_.maxLineBytes) {
          badLine(line, fmt::format("is longer than {} bytes", options_.maxLineBytes));
        }
        checkAnswerBytes(what);
        return line;
      }
      if (buffer_.size() > options_.maxLineBytes) {
        ++linesRead_;
        lastLine_ = buffer_.substr(0, kQuotedLineBytes + 1);
        badLine(buffer_, fmt::format("is longer than {} bytes", options_.maxLineBytes));
      }
      if (answerBytes_ + buffer_.size() > options_.maxAnswerBytes) checkAnswerBytes(what, true);
      checkInterrupt(began);
      int left = millisUntil(deadline);
      if (left <= 0) {
        if (forHalt) throw HaltUnanswered{};
        hung(fmt::format("did not answer `{}`", what), timeoutMs);
      }
      pollfd pfd{fromWorld_, POLLIN, 0};
      int ready = ::poll(&pfd, 1, std::min(left, kInterruptPollMs));
      if (ready <= 0) continue;  // EINTR, or a slice of the wait without output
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

  void checkAnswerBytes(std::string_view what, bool pendingToo = false) {
    std::size_t bytes = answerBytes_ + (pendingToo ? buffer_.size() : 0);
    if (bytes <= options_.maxAnswerBytes) return;
    fail(fmt::format(
        "world process `{}` wrote more than {} bytes in its answer to `{}` at t = {} without "
        "`done` (the limit of one answer){}",
        command_, options_.maxAnswerBytes, what, seconds(now_), lastLineNote()));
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
    int errors[2];
    if (::pipe2(input, O_CLOEXEC) != 0) {
      fail(fmt::format("cannot start world process `{}`: {}", command_, std::strerror(errno)));
    }
    if (::pipe2(output, O_CLOEXEC) != 0 || ::pipe2(errors, O_CLOEXEC) != 0) {
      int error = errno;
      for (int fd : {input[0], input[1]}) ::close(fd);
      fail(fmt::format("cannot start world process `{}`: {}", command_, std::strerror(error)));
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, input[0], STDIN_FILENO);
    posix_spawn_file_actions_adddup2(&actions, output[1], STDOUT_FILENO);
    posix_spawn_file_actions_adddup2(&actions, errors[1], STDERR_FILENO);
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    // Its own process group, so that stopping the world also stops what the shell started.
    posix_spawnattr_setpgroup(&attributes, 0);
    sigset_t none;
    sigemptyset(&none);
    posix_spawnattr_setsigmask(&attributes, &none);
    sigset_t defaults;
    sigemptyset(&defaults);
    for (int number : {SIGPIPE, SIGINT, SIGTERM, SIGHUP}) sigaddset(&defaults, number);
    posix_spawnattr_setsigdefault(&attributes, &defaults);
    posix_spawnattr_setflags(
        &attributes, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    token_ = fmt::format("{}{}-{}", kTokenVariable, ::getpid(), tokenCounter.fetch_add(1));
    std::vector<char*> environment;
    for (char** variable = environ; *variable != nullptr; ++variable) {
      if (!std::string_view(*variable).starts_with(kTokenVariable))
        environment.push_back(*variable);
    }
    environment.push_back(token_.data());
    environment.push_back(nullptr);
    std::string shell = "/bin/sh";
    std::string dashC = "-c";
    char* argv[] = {shell.data(), dashC.data(), command_.data(), nullptr};
    pid_t pid = -1;
    int spawned;
    {
      // Registered under the lock, so that killExecWorlds() never sees a reaped id.
      std::lock_guard<std::mutex> lock(registryMutex);
      spawned = posix_spawn(&pid, "/bin/sh", &actions, &attributes, argv, environment.data());
      if (spawned == 0) runningLeaders.insert(pid);
    }
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
    ::close(input[0]);
    ::close(output[1]);
    ::close(errors[1]);
    if (spawned != 0) {
      ::close(input[1]);
      ::close(output[0]);
      ::close(errors[0]);
      fail(fmt::format("cannot start world process `{}`: {}", command_, std::strerror(spawned)));
    }
    pid_ = pid;
    toWorld_ = input[1];
    fromWorld_ = output[0];
    ::fcntl(toWorld_, F_SETFL, ::fcntl(toWorld_, F_GETFL) | O_NONBLOCK);
    ::fcntl(fromWorld_, F_SETFL, ::fcntl(fromWorld_, F_GETFL) | O_NONBLOCK);
    ::fcntl(errors[0], F_SETFL, ::fcntl(errors[0], F_GETFL) | O_NONBLOCK);
    stderr_.start(errors[0]);
    buffer_.clear();
    linesRead_ = 0;
    lastLine_.clear();
  }

  // Stops the process: tells it to halt (with `orderly`, waits for its
  // `done`), closes its input and gives it exitGraceMs to exit; then sends
  // SIGTERM to its process group and, termGraceMs later, SIGKILL (with
  // `orderly`, each with a warning); kills what is left of the group and of
  // the processes that carry its token, and reaps it. Never throws. Returns
  // how it ended ("exited with status 3"), or "" when no process ran.
  std::string stopProcess(bool orderly) {
    if (pid_ < 0) return {};
    const Millis graceMs =
        interrupted_ ? std::min(options_.exitGraceMs, kInterruptedGraceMs) : options_.exitGraceMs;
    const Clock::time_point graceEnd = after(graceMs);
    const std::string halt = Json({{"type", "halt"}}).dump() + "\n";
    if (orderly && failure_.empty() && !interrupted_) {
      try {
        writeLine(halt, "halt", graceEnd, graceMs);
        readAnswer("halt", Answer::Halt, graceEnd, graceMs);
      } catch (const WorldError&) {
        return {};  // fail() has stopped the process and recorded why
      } catch (const Interrupted&) {
      } catch (const HaltUnanswered&) {
      }
    } else if (toWorld_ >= 0) {
      // A world that has gone wrong is still told to halt, once, without waiting on it.
      SigpipeGuard guard;
      if (::write(toWorld_, halt.data(), halt.size()) < 0 && errno == EPIPE) guard.raised();
    }
    if (toWorld_ >= 0) ::close(toWorld_);
    toWorld_ = -1;
    std::string how = awaitExit(graceEnd);
    if (how.empty() && stopForced()) {
      how = "was killed at a second stop request";
    } else if (how.empty()) {
      if (orderly) {
        warn(fmt::format("world process `{}` did not exit within {} of `halt`; sending it SIGTERM",
                         command_, seconds(graceMs)));
      }
      ::kill(-pid_, SIGTERM);
      // The shell leading the group may die of SIGTERM while the world ignores it.
      Clock::time_point termEnd = after(options_.termGraceMs);
      how = awaitExit(termEnd);
      while (!how.empty() && groupRunning() && Clock::now() < termEnd && !stopForced()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      if (how.empty() || groupRunning()) {
        if (orderly) {
          warn(fmt::format("world process `{}` did not exit within {} of SIGTERM; killing it",
                           command_, seconds(options_.termGraceMs)));
        }
        how = "did not exit and was killed";
      }
    }
    {
      // The shell may have left children in the group; the unreaped leader keeps its id ours.
      std::lock_guard<std::mutex> lock(registryMutex);
      ::kill(-pid_, SIGKILL);
      runningLeaders.erase(pid_);
    }
    while (::waitpid(pid_, nullptr, 0) < 0 && errno == EINTR) {
    }
    // Descendants that left the group (setsid) still carry the token.
    killAndReap(processesWithEnvironment(token_, false));
    stderr_.stop();
    if (fromWorld_ >= 0) ::close(fromWorld_);
    fromWorld_ = -1;
    pid_ = -1;
    return how;
  }

  // Whether a process of the world's group, other than its unreaped leader, still runs.
  bool groupRunning() const {
    std::error_code error;
    for (const auto& proc : std::filesystem::directory_iterator("/proc", error)) {
      std::ifstream stat(proc.path() / "stat");
      std::string text;
      if (!std::getline(stat, text)) continue;
      std::size_t close = text.rfind(')');
      if (close == std::string::npos || close + 2 >= text.size()) continue;
      std::istringstream rest(text.substr(close + 2));
      char state = 0;
      pid_t parent = 0;
      pid_t group = 0;
      rest >> state >> parent >> group;
      if (group == pid_ && state != 'Z') return true;
    }
    return false;
  }

  // Waits until `deadline` for the process to exit, without reaping it: how
  // it ended, or "" when it still runs. A second stop request ends the wait.
  std::string awaitExit(Clock::time_point deadline) {
    for (;;) {
      siginfo_t info{};
      int waited = ::waitid(P_PID, static_cast<id_t>(pid_), &info, WEXITED | WNOHANG | WNOWAIT);
      if (waited == 0 && info.si_pid == pid_) return howItEnded(info);
      if (waited < 0 && errno != EINTR) return "exited";
      if (Clock::now() >= deadline || stopForced()) return {};
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  // The shell reports a command killed by signal N as exit status 128 + N.
  static std::string howItEnded(const siginfo_t& info) {
    if (info.si_code == CLD_EXITED) {
      int status = info.si_status;
      if (status > 128 && status < 128 + 65 && sigabbrev_np(status - 128) != nullptr) {
        return fmt::format("was killed by {} (its shell exited with status {})",
                           signalName(status - 128), status);
      }
      return fmt::format("exited with status {}", status);
    }
    return fmt::format("was killed by {}", signalName(info.si_status));
  }

  std::string command_;
  const ir::Program* program_;
  ExecWorldOptions options_;

  pid_t pid_ = -1;
  std::string token_;  // `MARIE_WORLD_TOKEN=...` of the running process
  int toWorld_ = -1;
  int fromWorld_ = -1;
  StderrRelay stderr_;
  std::string buffer_;  // bytes read but not yet split into lines
  std::uint64_t linesRead_ = 0;
  std::string lastLine_;
  std::size_t answerBytes_ = 0;  // of the answer being read
  std::string failure_;          // set once the world failed: every later call throws it again
  bool interrupted_ = false;     // a stop request cut an answer short
  bool pauses_ = false;          // its hello announced `pause`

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

std::optional<WorldLine> parseWorldLine(std::string_view line, std::string& problem) {
  WorldLine out;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.find_first_not_of(" \t") == std::string_view::npos)
    return out;  // blank lines are allowed
  Json message = Json::parse(line.begin(), line.end(), nullptr, false);
  if (message.is_discarded()) {
    problem = "is not valid JSON";
    return std::nullopt;
  }
  auto type = message.is_object() ? message.find("type") : message.end();
  if (!message.is_object() || type == message.end() || !type->is_string()) {
    problem = "is not a JSON object with a string `type`";
    return std::nullopt;
  }
  out.type = type->get<std::string>();
  if (out.type == "hello") {
    out.kind = WorldLine::Kind::Hello;
    auto version = message.find("version");
    if (version == message.end() || !version->is_number_integer()) {
      problem = "is a `hello` without an integer `version`";
      return std::nullopt;
    }
    out.version = version->is_number_unsigned() && version->get<std::uint64_t>() > INT64_MAX
                      ? INT64_MAX
                      : version->get<std::int64_t>();
    // The optional requests the world understands; names it does not know are
    // left for later versions of the runtime.
    auto requests = message.find("requests");
    if (requests != message.end()) {
      bool strings =
          requests->is_array() && std::all_of(requests->begin(), requests->end(),
                                              [](const Json& name) { return name.is_string(); });
      if (!strings) {
        problem = "is a `hello` whose `requests` is not an array of strings";
        return std::nullopt;
      }
      out.pauses = std::find(requests->begin(), requests->end(), "pause") != requests->end();
    }
  } else if (out.type == "done") {
    out.kind = WorldLine::Kind::Done;
  } else if (out.type == "sensor") {
    out.kind = WorldLine::Kind::Sensor;
    auto flag = message.find("flag");
    auto value = message.find("value");
    if (flag == message.end() || !flag->is_string() || value == message.end() ||
        !value->is_boolean()) {
      problem = "is a `sensor` message without a string `flag` and a boolean `value`";
      return std::nullopt;
    }
    out.flag = flag->get<std::string>();
    out.value = value->get<bool>();
  } else if (out.type == "finished") {
    out.kind = WorldLine::Kind::Finished;
    auto id = message.find("id");
    auto ok = message.find("ok");
    if (id == message.end() || !id->is_number_unsigned() || ok == message.end() ||
        !ok->is_boolean()) {
      problem = "is a `finished` message without an integer `id` and a boolean `ok`";
      return std::nullopt;
    }
    out.id = id->get<std::uint64_t>();
    out.value = ok->get<bool>();
  } else if (out.type == "error") {
    out.kind = WorldLine::Kind::Error;
    auto text = message.find("message");
    out.message = text != message.end() && text->is_string() ? text->get<std::string>()
                                                             : std::string("(no message)");
  } else {
    out.kind = WorldLine::Kind::Unknown;
  }
  return out;
}

std::string escapeWorldText(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    auto byte = static_cast<unsigned char>(text[i]);
    bool c1 = byte == 0xC2 && i + 1 < text.size() &&
              static_cast<unsigned char>(text[i + 1]) >= 0x80 &&
              static_cast<unsigned char>(text[i + 1]) <= 0x9F;
    if (c1) {
      out += fmt::format("\\x{:02x}\\x{:02x}", byte, static_cast<unsigned char>(text[i + 1]));
      ++i;
    } else if ((byte < 0x20 && byte != '\n' && byte != '\t') || byte == 0x7F) {
      out += fmt::format("\\x{:02x}", byte);
    } else {
      out += static_cast<char>(byte);
    }
  }
  return out;
}

std::string signalName(int number) {
  const char* abbreviation = sigabbrev_np(number);
  if (abbreviation == nullptr) return fmt::format("signal {}", number);
  return fmt::format("SIG{}", abbreviation);
}

void adoptOrphanedDescendants() {
  ::prctl(PR_SET_CHILD_SUBREAPER, 1);
}

void killExecWorlds() {
  {
    std::lock_guard<std::mutex> lock(registryMutex);
    for (pid_t leader : runningLeaders) ::kill(-leader, SIGKILL);
  }
  std::string ours = fmt::format("{}{}-", kTokenVariable, ::getpid());
  for (pid_t pid : processesWithEnvironment(ours, true)) ::kill(pid, SIGKILL);
}

int reapLeftoverChildren() {
  std::vector<pid_t> children;
  std::error_code error;
  for (const auto& proc : std::filesystem::directory_iterator("/proc", error)) {
    std::ifstream stat(proc.path() / "stat");
    std::string text;
    if (!std::getline(stat, text)) continue;
    std::size_t close = text.rfind(')');
    if (close == std::string::npos || close + 2 >= text.size()) continue;
    std::istringstream rest(text.substr(close + 2));
    char state = 0;
    pid_t parent = 0;
    rest >> state >> parent;
    if (parent == ::getpid())
      children.push_back(static_cast<pid_t>(std::stol(proc.path().filename().string())));
  }
  killAndReap(children);
  return static_cast<int>(children.size());
}

}  // namespace marie::worlds
