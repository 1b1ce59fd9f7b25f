// `marie run`: compiles a plan and runs its mission against a world with the
// on-line planner, writing the trace and a live view.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>

#include "driver/command.hpp"
#include "driver/live_view.hpp"
#include "driver/options.hpp"
#include "runtime/executor.hpp"
#include "study/report.hpp"
#include "worlds/worlds.hpp"

namespace marie::driver {
namespace {

std::atomic<bool> interrupted{false};

extern "C" void onInterrupt(int) {
  interrupted.store(true);
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the process at once
}

struct RunCommandOptions {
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
  double worldTimeoutSeconds = 10;
  compiler::CompileOptions compile;
};

ExitStatus runPlan(const RunCommandOptions& o) {
  std::optional<marie::Millis> tick = parseDuration(o.tick, "ms");
  if (!tick || *tick <= 0) {
    std::cerr << "marie run: --tick expects a positive duration such as `100ms` or `0.05s`, found `"
              << o.tick << "`\n";
    return ExitStatus::Usage;
  }
  runtime::RunOptions run;
  run.seed = o.seed;
  run.tickMs = *tick;
  run.maxReplans = o.maxReplans;
  run.realtime = o.realtime;
  run.interrupt = &interrupted;
  if (!o.maxTime.empty()) {
    std::optional<marie::Millis> limit = parseDuration(o.maxTime, "s");
    if (!limit) {
      std::cerr << "marie run: --max-time expects a duration such as `120s` or `2min`, found `"
                << o.maxTime << "`\n";
      return ExitStatus::Usage;
    }
    run.maxTimeMs = *limit;
  }

  std::optional<compiler::Compilation> compilation = compileAndReport(o.plan, o.compile);
  if (!compilation) return ExitStatus::DidNotCompile;
  const ir::Program& program = *compilation->program;
  if (program.mission == ir::kNone) {
    std::cerr << "marie run: `" << o.plan << "` has no mission to run (is it a macro library?)\n";
    return ExitStatus::DidNotCompile;
  }

  std::unique_ptr<runtime::Planner> planner;
  try {
    planner = runtime::makePlanner(o.planner, program);
  } catch (const std::invalid_argument& e) {
    std::cerr << "marie run: " << e.what() << "\n";
    return ExitStatus::Usage;
  }

  Diagnostics worldDiags;
  worlds::WorldOptions worldOptions;
  worldOptions.exec.answerTimeoutMs = static_cast<marie::Millis>(o.worldTimeoutSeconds * 1000);
  std::unique_ptr<runtime::World> world =
      worlds::makeWorld(o.world, program, compilation->sources, worldDiags, worldOptions);
  if (!worldDiags.all().empty()) {
    RenderOptions render;
    render.colour = colourStderr();
    std::cerr << renderText(compilation->sources, worldDiags, render);
  }
  if (!world) return ExitStatus::WorldError;

  study::report::RunDrawing drawing;  // --svg: the map, both paths, echoes, replans
  if (!o.svgPath.empty()) {
    std::string error;
    if (!drawing.attach(*world, error)) {
      std::cerr << "marie run: " << error << "\n";
      return ExitStatus::Usage;
    }
  }
  marie::TraceFanout sinks;
  std::unique_ptr<marie::JsonTraceWriter> traceWriter;
  std::FILE* traceFile = nullptr;
  if (!o.tracePath.empty()) {
    traceFile = o.tracePath == "-" ? stdout : std::fopen(o.tracePath.c_str(), "w");
    if (traceFile == nullptr) {
      std::cerr << "marie run: cannot write the trace to `" << o.tracePath
                << "`: " << std::strerror(errno) << "\n";
      return ExitStatus::Usage;
    }
    traceWriter = std::make_unique<marie::JsonTraceWriter>(traceFile);
    sinks.add(traceWriter.get());
  }
  if (!o.svgPath.empty()) sinks.add(drawing.sink());
  std::unique_ptr<LiveView> live;
  if (!o.quiet && o.tracePath != "-") {
    live = std::make_unique<LiveView>(stdout, colourStdout());
    sinks.add(live.get());
  }

  std::signal(SIGINT, onInterrupt);
  ExitStatus status = ExitStatus::Ok;
  try {
    runtime::RunResult result =
        runtime::runMission(program, *world, *planner, run, sinks.empty() ? nullptr : &sinks);
    status = result.reason == "interrupted" ? ExitStatus::Interrupted
             : result.success               ? ExitStatus::Ok
                                            : ExitStatus::Failed;
  } catch (const runtime::WorldError& e) {
    world->halt();
    std::cerr << "marie run: world error: " << e.what() << "\n";
    status = ExitStatus::WorldError;
  }
  std::signal(SIGINT, SIG_DFL);
  if (traceFile != nullptr && traceFile != stdout) std::fclose(traceFile);
  if (!o.svgPath.empty() && status != ExitStatus::WorldError) {
    std::string error;
    if (!drawing.write(o.svgPath,
                       o.plan + " (" + o.planner + ", seed " + std::to_string(o.seed) + ")",
                       error)) {
      std::cerr << "marie run: " << error << "\n";
      if (status == ExitStatus::Ok) status = ExitStatus::Usage;
    }
  }
  return status;
}

}  // namespace

CommandRun setupRun(CLI::App& command) {
  auto options = std::make_shared<RunCommandOptions>();
  command.description(
      "Run the mission of PLAN tick by tick against a world. The on-line planner inserts\n"
      "macros when a node runs out of successors before its final condition holds.\n"
      "Exit status: 0 mission succeeded, 1 mission failed, 2 the plan did not compile,\n"
      "3 a world error, 130 interrupted (Ctrl-C; the trace stays complete).");
  command.add_option("plan", options->plan, "The .plan file to run")->required();
  command
      .add_option("--world", options->world,
                  "FILE.world (scripted), hallway[:MAP], or exec:COMMAND; default: every "
                  "operation succeeds at once")
      ->type_name("SPEC");
  command
      .add_option("--planner", options->planner,
                  "marie2001 (default), first, regress, none, or remote:HOST:PORT")
      ->type_name("NAME");
  command.add_option("--seed", options->seed, "Seed of the one random generator (default 0)");
  command
      .add_option("--tick", options->tick,
                  "Length of a tick: 100ms (default), 0.05s; a bare number is ms")
      ->type_name("DURATION");
  command
      .add_option("--max-replans", options->maxReplans,
                  "Macros the planner may insert in the whole mission (default 100)")
      ->check(CLI::NonNegativeNumber);
  command
      .add_option("--max-time", options->maxTime,
                  "Stop the mission after this much simulated time (a bare number is s)")
      ->type_name("DURATION");
  command
      .add_option("--trace", options->tracePath,
                  "Write the JSON-lines trace to FILE (`-`: standard output)")
      ->type_name("FILE");
  command
      .add_option("--svg", options->svgPath,
                  "Draw the run (hallway world) as an SVG picture in FILE")
      ->type_name("FILE");
  command
      .add_option("--world-timeout", options->worldTimeoutSeconds,
                  "exec: worlds: seconds to wait for each answer (default 10)")
      ->check(CLI::PositiveNumber);
  command.add_flag("--realtime", options->realtime, "Pace the ticks by the wall clock");
  command.add_flag("-q,--quiet", options->quiet, "No live view of the tree");
  addCompileOptions(command, options->compile);
  return [options] { return runPlan(*options); };
}

}  // namespace marie::driver
