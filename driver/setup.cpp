#include "driver/setup.hpp"

#include <cerrno>
#include <chrono>
#include <csignal>
#include <iostream>
#include <stdexcept>
#include <thread>

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include "diagnostics/file_read.hpp"
#include "driver/command.hpp"
#include "driver/options.hpp"
#include "remote/remote_planner.hpp"
#include "worlds/exec_world.hpp"

namespace marie::driver {
namespace {

constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP, SIGPIPE};

runtime::Interrupt stopRequest;
volatile sig_atomic_t sawBrokenPipe = 0;
// Wakes the watchdog: `f` when a second signal arrived, `q` when the run is over.
int watchdogPipe[2] = {-1, -1};
struct sigaction savedActions[std::size(kStopSignals)];
std::thread watchdog;

extern "C" void onStopSignal(int number) {
  if (number == SIGPIPE) {
    if (sawBrokenPipe != 0) return;
    sawBrokenPipe = 1;
  }
  int savedErrno = errno;
  stopRequest.request(number);
  if (stopRequest.forced()) {
    char byte = 'f';
    if (::write(watchdogPipe[1], &byte, 1) < 0) {
      // Nothing to do in a signal handler: the runs still see forced().
    }
  }
  errno = savedErrno;
}

// After a second signal, the run has one second to end by itself; then the
// worlds are killed and the process ends.
void watch() {
  using Clock = std::chrono::steady_clock;
  std::optional<Clock::time_point> deadline;
  for (;;) {
    int timeout = -1;
    if (deadline) {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(*deadline - Clock::now());
      timeout = static_cast<int>(std::max<std::int64_t>(left.count(), 0));
    }
    pollfd pfd{watchdogPipe[0], POLLIN, 0};
    int ready = ::poll(&pfd, 1, timeout);
    if (ready < 0 && errno == EINTR) continue;
    if (ready < 0) return;
    if (ready == 0) {
      worlds::killExecWorlds();
      ::_exit(CatchStopSignals::exitCode());
    }
    char byte = 0;
    ssize_t n = ::read(watchdogPipe[0], &byte, 1);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0 || byte == 'q') return;
    if (!deadline) deadline = Clock::now() + std::chrono::seconds(1);
  }
}

}  // namespace

void reportDiagnostics(const SourceManager& sources, const Diagnostics& diags) {
  if (diags.all().empty()) return;
  RenderOptions render;
  render.colour = colourStderr();
  std::cerr << renderText(sources, diags, render);
}

std::optional<compiler::Compilation> compilePlan(const std::string& planPath,
                                                 const compiler::CompileOptions& options) {
  compiler::Compilation compilation = compiler::compileFile(planPath, options);
  reportDiagnostics(compilation.sources, compilation.diagnostics);
  if (compilation.diagnostics.hasErrors() || !compilation.program) return std::nullopt;
  return compilation;
}

Made<compiler::Compilation> compileMission(std::string_view command, const std::string& planPath,
                                           const compiler::CompileOptions& options) {
  std::optional<compiler::Compilation> plan = compilePlan(planPath, options);
  if (!plan) return ExitStatus::DidNotCompile;
  if (plan->program->mission == ir::kNone) {
    std::cerr << "marie " << command << ": `" << planPath
              << "` has no mission to run (is it a macro library?)\n";
    return ExitStatus::DidNotCompile;
  }
  return std::move(*plan);
}

std::vector<runtime::PlannerMaker> plannerMakers() {
  return {remote::remotePlannerMaker()};
}

std::optional<marie::Millis> parsePlannerLatency(std::string_view command,
                                                 const std::string& text) {
  std::optional<marie::Millis> latency = parseDuration(text, "s");
  if (!latency || *latency < 0) {
    std::cerr << "marie " << command
              << ": --planner-latency expects a duration of 0 or more such as `0.5s` or `2s` (a "
                 "bare number is s), found `"
              << text << "`\n";
    return std::nullopt;
  }
  return latency;
}

std::optional<runtime::FailureModel> readFailureModel(std::string_view command,
                                                      const std::string& path) {
  constexpr std::size_t kMaxModelBytes = std::size_t{256} << 20;
  FileRead file = readBoundedFile(path, kMaxModelBytes);
  if (!file.ok()) {
    std::cerr << "marie " << command << ": cannot read the --predict-model `" << path
              << "`: " << file.why(kMaxModelBytes) << "\n";
    return std::nullopt;
  }
  try {
    return runtime::parseFailureModel(file.text);
  } catch (const std::exception& e) {
    std::cerr << "marie " << command << ": --predict-model `" << path
              << "` is not a failure model of `marie experiment --learn`: " << e.what() << "\n";
    return std::nullopt;
  }
}

Made<std::unique_ptr<runtime::Planner>> makePlannerFor(std::string_view command,
                                                       const std::string& name,
                                                       const ir::Program& program) {
  try {
    return runtime::makePlanner(name, program, plannerMakers());
  } catch (const std::invalid_argument& e) {
    std::cerr << "marie " << command << ": " << e.what() << "\n";
    return ExitStatus::Usage;
  }
}

Made<std::unique_ptr<runtime::World>> makeWorldFor(const std::string& spec,
                                                   compiler::Compilation& plan,
                                                   const worlds::WorldOptions& options) {
  Diagnostics diags;
  std::unique_ptr<runtime::World> world =
      worlds::makeWorld(spec, *plan.program, plan.sources, diags, options);
  reportDiagnostics(plan.sources, diags);
  if (!world) return ExitStatus::WorldError;
  worlds::adoptOrphanedDescendants();
  return world;
}

CatchStopSignals::CatchStopSignals() {
  stopRequest.signal.store(0);
  stopRequest.count.store(0);
  sawBrokenPipe = 0;
  if (::pipe2(watchdogPipe, O_CLOEXEC) == 0) {
    watchdog = std::thread(watch);
  } else {
    watchdogPipe[0] = watchdogPipe[1] = -1;  // a second signal still skips the graces
  }
  struct sigaction action {};
  action.sa_handler = onStopSignal;
  action.sa_flags = SA_RESTART;
  sigemptyset(&action.sa_mask);
  for (std::size_t i = 0; i < std::size(kStopSignals); ++i) {
    ::sigaction(kStopSignals[i], &action, &savedActions[i]);
  }
}

CatchStopSignals::~CatchStopSignals() {
  for (std::size_t i = 0; i < std::size(kStopSignals); ++i) {
    ::sigaction(kStopSignals[i], &savedActions[i], nullptr);
  }
  if (watchdog.joinable()) {
    char byte = 'q';
    while (::write(watchdogPipe[1], &byte, 1) < 0 && errno == EINTR) {
    }
    watchdog.join();
  }
  for (int& fd : watchdogPipe) {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }
}

const runtime::Interrupt& CatchStopSignals::interrupt() {
  return stopRequest;
}

void CatchStopSignals::requestStop(int reason) {
  stopRequest.request(reason);
}

int CatchStopSignals::exitCode() {
  int number = stopRequest.signal.load();
  return number <= 0 ? driver::exitCode(ExitStatus::Ok) : signalExitCode(number);
}

std::string CatchStopSignals::describe() {
  int number = stopRequest.signal.load();
  if (number == SIGINT) return "interrupted";
  return "stopped by " + worlds::signalName(number);
}

}  // namespace marie::driver
