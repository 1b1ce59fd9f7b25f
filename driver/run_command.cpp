// `marie run`: compiles a plan and runs its mission against a world with the
// on-line planner, writing the trace and a live view.
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <optional>

#include "diagnostics/output_file.hpp"
#include "driver/command.hpp"
#include "driver/live_view.hpp"
#include "driver/options.hpp"
#include "driver/setup.hpp"
#include "monitor/monitor.hpp"
#include "runtime/executor.hpp"
#include "study/report.hpp"
#include "worlds/worlds.hpp"

namespace marie::driver {
namespace {

// --world-timeout: a day is far beyond any world's answer.
constexpr double kMaxWorldTimeoutSeconds = 86400;

struct RunCommandOptions : PlannerTimingOptions {
  std::string plan;
  std::string world;
  std::string planner = "marie2001";
  std::uint64_t seed = 0;
  std::string tick = "100ms";
  int maxReplans = 100;
  std::string maxTime;
  std::string tracePath;
  std::string svgPath;
  bool realtime = false;
  bool quiet = false;
  bool explain = false;
  double worldTimeoutSeconds = 10;
  bool worldTimeoutGiven = false;  // then it bounds the wait for `hello` too
  std::string monitorAddress;      // --monitor [HOST:]PORT
  bool monitorControl = false;
  bool monitorPaused = false;
  std::vector<std::string> settings;  // --set NAME=VALUE: the world's parameters
  bool predictBudgetGiven = false;
  compiler::CompileOptions compile;
};

// The executor's options from the command line; nullopt after saying which
// duration is malformed.
std::optional<runtime::RunOptions> runOptions(const RunCommandOptions& o) {
  std::optional<marie::Millis> tick = parseDuration(o.tick, "ms");
  if (!tick || *tick <= 0) {
    std::cerr << "marie run: --tick expects a positive duration such as `100ms` or `0.05s`, found `"
              << o.tick << "`\n";
    return std::nullopt;
  }
  runtime::RunOptions run;
  run.seed = o.seed;
  run.tickMs = *tick;
  run.maxReplans = o.maxReplans;
  run.realtime = o.realtime;
  run.interrupt = &CatchStopSignals::interrupt();
  std::optional<marie::Millis> latency = parsePlannerLatency("run", o.plannerLatency);
  if (!latency) return std::nullopt;
  run.plannerLatencyMs = *latency;
  run.predictBudget = o.predictBudget;
  if (!o.maxTime.empty()) {
    std::optional<marie::Millis> limit = parseDuration(o.maxTime, "s");
    if (!limit) {
      std::cerr << "marie run: --max-time expects a duration such as `120s` or `2min`, found `"
                << o.maxTime << "`\n";
      return std::nullopt;
    }
    run.maxTimeMs = *limit;
  }
  return run;
}

// Where the events of a run go: the --trace file, the --svg drawing and the
// live view.
class RunOutputs {
 public:
  explicit RunOutputs(const RunCommandOptions& o) : o_(o) {}
  RunOutputs(const RunOutputs&) = delete;
  RunOutputs& operator=(const RunOutputs&) = delete;
  ~RunOutputs() {
    if (traceFile_ != nullptr && traceFile_ != stdout) std::fclose(traceFile_);
  }

  // Attaches the drawing to `world` and opens the trace: Usage after saying
  // why one cannot be.
  ExitStatus open(runtime::World& world) {
    std::string error;
    if (!o_.svgPath.empty() && !drawing_.attach(world, error)) {
      std::cerr << "marie run: " << error << "\n";
      return ExitStatus::Usage;
    }
    if (!o_.svgPath.empty() && !canWriteFile(o_.svgPath, error)) {
      std::cerr << "marie run: cannot write the picture to `" << o_.svgPath << "`: " << error
                << "\n";
      return ExitStatus::Usage;
    }
    if (!o_.tracePath.empty()) {
      traceFile_ = o_.tracePath == "-" ? stdout : std::fopen(o_.tracePath.c_str(), "w");
      if (traceFile_ == nullptr) {
        std::cerr << "marie run: cannot write the trace to `" << o_.tracePath
                  << "`: " << std::strerror(errno) << "\n";
        return ExitStatus::Usage;
      }
      traceWriter_ = std::make_unique<marie::JsonTraceWriter>(traceFile_);
      sinks_.add(traceWriter_.get());
    }
    if (!o_.svgPath.empty()) sinks_.add(drawing_.sink());
    if (!o_.quiet && o_.tracePath != "-") {
      live_ = std::make_unique<LiveView>(stdout, colourStdout(), o_.explain);
      sinks_.add(live_.get());
    }
    if (traceWriter_ || live_) sinks_.add(&stopWhenBlind_);
    return ExitStatus::Ok;
  }

  marie::TraceSink* sink() { return sinks_.empty() ? nullptr : &sinks_; }

  // Starts the --monitor server, which then receives every event: Usage
  // after saying why it cannot listen.
  ExitStatus openMonitor(const ir::Program& program, runtime::World& world,
                         runtime::RunOptions& run) {
    if (o_.monitorAddress.empty()) return ExitStatus::Ok;
    monitor::MonitorOptions options;
    std::string error;
    if (!monitor::parseListenAddress(o_.monitorAddress, options, error)) {
      std::cerr << "marie run: --monitor " << error << "\n";
      return ExitStatus::Usage;
    }
    options.control = o_.monitorControl;
    options.startPaused = o_.monitorPaused;
    options.title = o_.plan;
    options.interrupt = &CatchStopSignals::interrupt();
    monitor_ = std::make_unique<monitor::Monitor>(&program, options);
    monitor_->watchWorld(world.observable());
    // The page's stop is Ctrl-C's: the trace stays complete, the exit is 130.
    monitor_->onStop([] { CatchStopSignals::requestStop(SIGINT); });
    // A --realtime world may run on a clock of its own: it is told to halt
    // what it does while the page holds the run (docs/world-protocol.md).
    if (run.realtime) monitor_->onHold([&world](bool held) { world.pause(held); });
    if (!monitor_->listen(error)) {
      std::cerr << "marie run: --monitor: " << error << "\n";
      return ExitStatus::Usage;
    }
    std::cerr << "marie run: monitor at " << monitor_->url()
              << (o_.monitorPaused ? " (paused: resume or step from the page)" : "") << "\n";
    sinks_.add(monitor_.get());
    run.tickHook = monitor_.get();
    return ExitStatus::Ok;
  }

  // Whether the trace or the live view could not be written: the run has no
  // use in going on blind.
  bool failed() const {
    return (traceWriter_ && traceWriter_->failed()) || (live_ && live_->failed());
  }

  // Closes the trace and draws the run, unless the world failed; the run's
  // status, or OutputError after saying which output could not be written
  // (a world error or a signal keeps its own status).
  ExitStatus finish(ExitStatus status) {
    if (monitor_) monitor_->close();  // the last events reach the pages first
    bool written = closeTrace();
    // A reader of standard output that went away is SIGPIPE's, which ends
    // the run quietly.
    if (live_ && live_->failed() && live_->error() != EPIPE) {
      std::cerr << "marie run: cannot write the live view to standard output: "
                << std::strerror(live_->error()) << "\n";
      written = false;
    }
    if (!o_.svgPath.empty() && status != ExitStatus::WorldError) {
      std::string title = o_.plan + " (" + o_.planner + ", seed " + std::to_string(o_.seed) + ")";
      std::string error;
      if (!drawing_.write(o_.svgPath, title, error)) {
        std::cerr << "marie run: " << error << "\n";
        written = false;
      }
    }
    if (!written &&
        (stopWhenBlind_.stopped() || status == ExitStatus::Ok || status == ExitStatus::Failed)) {
      return ExitStatus::OutputError;
    }
    return status;
  }

 private:
  // Closes the trace file; false after saying why it is not complete.
  bool closeTrace() {
    if (traceFile_ == nullptr) return true;
    int error = traceWriter_->error();
    if (traceFile_ != stdout && std::fclose(traceFile_) != 0 && error == 0) error = errno;
    traceFile_ = nullptr;
    if (error == 0 || (error == EPIPE && o_.tracePath == "-")) return true;
    std::string where = o_.tracePath == "-" ? "standard output" : "`" + o_.tracePath + "`";
    std::cerr << "marie run: cannot write the trace to " << where << ": " << std::strerror(error)
              << "\n";
    return false;
  }

  // The last sink: once the trace or the live view failed, asks the run to
  // stop as a signal does (every running node halted, the world stopped, a
  // `mission` event for the outputs that still work), rather than run blind.
  class StopWhenBlind : public marie::TraceSink {
   public:
    explicit StopWhenBlind(const RunOutputs& outputs) : outputs_(outputs) {}
    void event(const marie::TraceEvent&) override { stopIfBlind(); }
    // The trace is written at the end of each tick: that is when it fails.
    void flush() override { stopIfBlind(); }
    bool stopped() const { return stopped_; }

   private:
    void stopIfBlind() {
      if (stopped_ || !outputs_.failed()) return;
      // SIGPIPE, raised by the write to a closed pipe, has asked already.
      if (CatchStopSignals::interrupt().requested()) return;
      stopped_ = true;
      CatchStopSignals::requestStop(runtime::Interrupt::kOutputFailed);
    }

    const RunOutputs& outputs_;
    bool stopped_ = false;
  };

  const RunCommandOptions& o_;
  StopWhenBlind stopWhenBlind_{*this};
  study::report::RunDrawing drawing_;
  std::FILE* traceFile_ = nullptr;
  std::unique_ptr<marie::JsonTraceWriter> traceWriter_;
  std::unique_ptr<LiveView> live_;
  std::unique_ptr<monitor::Monitor> monitor_;
  marie::TraceFanout sinks_;
};

// Runs the mission, a signal (Ctrl-C, SIGTERM, SIGHUP, SIGPIPE) ending it
// with a complete trace and the world stopped: how it ended.
ExitStatus runInterruptible(const ir::Program& program, runtime::World& world,
                            runtime::Planner& planner, const runtime::RunOptions& run,
                            marie::TraceSink* sink) {
  ExitStatus status = ExitStatus::Ok;
  {
    CatchStopSignals signals;
    try {
      runtime::RunResult result = runtime::runMission(program, world, planner, run, sink);
      status = result.success ? ExitStatus::Ok : ExitStatus::Failed;
    } catch (const runtime::WorldError& e) {
      world.halt();
      std::cerr << "marie run: world error: " << e.what() << "\n";
      status = ExitStatus::WorldError;
    }
    worlds::reapLeftoverChildren();
  }  // the signals have their own dispositions again
  const runtime::Interrupt& interrupt = CatchStopSignals::interrupt();
  // A stop that is no signal (a failed output) keeps the run's own status.
  if (interrupt.signal.load() <= 0 || status == ExitStatus::WorldError) return status;
  // The reader of standard output has gone: what is still written there is lost, quietly.
  if (interrupt.signal.load() == SIGPIPE) std::signal(SIGPIPE, SIG_IGN);
  return static_cast<ExitStatus>(CatchStopSignals::exitCode());
}

ExitStatus runPlan(const RunCommandOptions& o) {
  std::optional<runtime::RunOptions> run = runOptions(o);
  if (!run) return ExitStatus::Usage;
  Made<compiler::Compilation> plan = compileMission("run", o.plan, o.compile);
  if (!plan) return plan.status();
  Made<std::unique_ptr<runtime::Planner>> planner =
      makePlannerFor("run", o.planner, *plan->program);
  if (!planner) return planner.status();
  if ((**planner).preparer() == nullptr && (!o.predictModel.empty() || o.predictBudgetGiven)) {
    std::cerr << "marie run: --predict-model and --predict-budget need a strategy that works "
                 "ahead, such as `"
              << o.planner << "+predict`\n";
    return ExitStatus::Usage;
  }
  std::optional<runtime::FailureModel> model;
  if (!o.predictModel.empty()) {
    model = readFailureModel("run", o.predictModel);
    if (!model) return ExitStatus::Usage;
    run->predictModel = &*model;
  }
  worlds::WorldOptions worldOptions;
  worldOptions.exec.answerTimeoutMs = static_cast<marie::Millis>(o.worldTimeoutSeconds * 1000);
  if (o.worldTimeoutGiven) worldOptions.exec.startTimeoutMs = worldOptions.exec.answerTimeoutMs;
  worldOptions.exec.interrupt = &CatchStopSignals::interrupt();
  worldOptions.seed = o.seed;  // an exec world's `hello` carries it
  for (const std::string& setting : o.settings) {
    std::size_t equals = setting.find('=');
    if (equals == 0 || equals == std::string::npos || equals + 1 == setting.size() ||
        setting.find(',') != std::string::npos) {
      std::cerr << "marie run: --set expects NAME=VALUE, one value (a sweep of several is `marie "
                   "experiment --set NAME=V1,V2`), found `"
                << setting << "`\n";
      return ExitStatus::Usage;
    }
    worldOptions.parameters.emplace_back(setting.substr(0, equals), setting.substr(equals + 1));
  }
  Made<std::unique_ptr<runtime::World>> world = makeWorldFor(o.world, *plan, worldOptions);
  if (!world) return world.status();

  if (o.monitorPaused && !o.monitorControl) {
    std::cerr << "marie run: --monitor-paused needs --monitor-control: only the page can resume\n";
    return ExitStatus::Usage;
  }
  if ((o.monitorControl || o.monitorPaused) && o.monitorAddress.empty()) {
    std::cerr << "marie run: --monitor-control and --monitor-paused need --monitor [HOST:]PORT\n";
    return ExitStatus::Usage;
  }
  RunOutputs outputs(o);
  if (ExitStatus opened = outputs.open(**world); opened != ExitStatus::Ok) return opened;
  if (ExitStatus opened = outputs.openMonitor(*plan->program, **world, *run);
      opened != ExitStatus::Ok) {
    return opened;
  }
  return outputs.finish(runInterruptible(*plan->program, **world, **planner, *run, outputs.sink()));
}

}  // namespace

CommandRun setupRun(CLI::App& command) {
  auto options = std::make_shared<RunCommandOptions>();
  command.description(
      "Run the mission of PLAN tick by tick against a world. The on-line planner inserts\n"
      "macros when a node runs out of successors before its final condition holds.\n"
      "Exit status: 0 mission succeeded, 1 mission failed, 2 the plan did not compile,\n"
      "3 a world error, 4 the trace, the live view or the --svg picture could not be\n"
      "written (a full disk: the run stops), 130 interrupted (Ctrl-C; the trace stays\n"
      "complete), 128+N stopped by signal N the same way (143 SIGTERM, 129 SIGHUP,\n"
      "141 SIGPIPE: standard output's reader went away).");
  command.add_option("plan", options->plan, "The .plan file to run")->required();
  command
      .add_option("--world", options->world,
                  "FILE.world (scripted), hallway[:MAP], or exec:COMMAND; default: every "
                  "operation succeeds at once")
      ->type_name("SPEC");
  command
      .add_option("--planner", options->planner,
                  "marie2001 (default), first, regress, none, or remote:HOST:PORT; any of them "
                  "with +predict works ahead (docs/runtime.md, \"Working ahead\")")
      ->type_name("NAME");
  CLI::Option* budget = addPlannerTimingOptions(
      command, *options, "+predict: rank what to prepare by FILE of `marie experiment --learn`");
  command.add_option("--seed", options->seed, "Seed of the one random generator (default 0)")
      ->transform(wholeNumberIn(0, UINT64_MAX));
  command
      .add_option("--set", options->settings,
                  "A parameter of the hallway model or of an exec world; repeatable")
      ->type_name("NAME=VALUE")
      ->allow_extra_args(false);
  command
      .add_option("--tick", options->tick,
                  "Length of a tick: 100ms (default), 0.05s; a bare number is ms")
      ->type_name("DURATION")
      ->check(durationValue("ms", /*allowZero=*/false));
  command
      .add_option("--max-replans", options->maxReplans,
                  "Macros the planner may insert in the whole mission (default 100)")
      ->transform(wholeNumberIn(0, INT_MAX));
  command
      .add_option("--max-time", options->maxTime,
                  "Stop the mission after this much simulated time (a bare number is s)")
      ->type_name("DURATION")
      ->check(durationValue("s", /*allowZero=*/true));
  command
      .add_option("--trace", options->tracePath,
                  "Write the JSON-lines trace to FILE (`-`: standard output)")
      ->type_name("FILE");
  command
      .add_option("--svg", options->svgPath,
                  "Draw the run (hallway world) as an SVG picture in FILE")
      ->type_name("FILE");
  CLI::Option* worldTimeout = command
                                  .add_option("--world-timeout", options->worldTimeoutSeconds,
                                              "exec: worlds: seconds to wait for each answer, "
                                              "`hello` included (default 10, at most a day)")
                                  ->check(secondsValue(kMaxWorldTimeoutSeconds));
  command.add_flag("--realtime", options->realtime, "Pace the ticks by the wall clock");
  command.add_flag("-q,--quiet", options->quiet, "No live view of the tree");
  command.add_flag("--explain", options->explain,
                   "Under each planner line of the live view, a line of why: the candidates, "
                   "the goal or precondition the macro is for, or what was missing "
                   "(docs/runtime.md, \"The trace\")");
  command
      .add_option("--monitor", options->monitorAddress,
                  "Serve a live page of the run on [HOST:]PORT (loopback unless HOST is given; "
                  "0: a free port, named on stderr); see docs/monitor.md")
      ->type_name("[HOST:]PORT");
  command.add_flag("--monitor-control", options->monitorControl,
                   "Let the --monitor page pause, step and stop the run");
  command.add_flag("--monitor-paused", options->monitorPaused,
                   "Start paused before the first tick, for the page to resume or step "
                   "(with --monitor-control)");
  addCompileOptions(command, options->compile);
  return [options, worldTimeout, budget] {
    options->worldTimeoutGiven = worldTimeout->count() > 0;
    options->predictBudgetGiven = budget->count() > 0;
    return runPlan(*options);
  };
}

}  // namespace marie::driver
