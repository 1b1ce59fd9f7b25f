// `marie experiment`: the paper's experiment rerun many times on worker
// threads, summarised per planner strategy, drawn as an HTML report; shards
// of a large run are merged with `marie experiment merge`.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <unistd.h>

#include "diagnostics/file_read.hpp"
#include "diagnostics/output_file.hpp"
#include "driver/command.hpp"
#include "driver/options.hpp"
#include "driver/setup.hpp"
#include "runtime/planner.hpp"
#include "study/experiment.hpp"
#include "study/report.hpp"
#include "worlds/hallway/parameters.hpp"
#include "worlds/worlds.hpp"

namespace marie::driver {
namespace {

namespace ex = study::experiment;

// Bounds of --trials (and of a --shard's N) and --jobs: beyond them a run
// would never end or the threads would not start.
constexpr std::uint64_t kMaxTrials = 1'000'000'000;
constexpr std::uint64_t kMaxJobs = 1024;
// A shard file of a million trials has some hundred megabytes.
constexpr std::size_t kMaxShardBytes = std::size_t{1} << 30;

struct ExperimentOptions : PlannerTimingOptions {
  std::string plan;
  std::string world;
  std::uint64_t trials = 100;
  std::string planners = "marie2001";
  unsigned jobs = 0;
  std::uint64_t seed = 0;
  std::string format = "text";
  std::string reportDir;
  std::string shard;
  std::string output;
  std::string maxTime = "300s";
  std::string tick = "100ms";
  int maxReplans = 100;
  std::vector<std::string> settings;  // --set NAME=V1,V2,...
  bool listParameters = false;
  std::string learnPath;
  compiler::CompileOptions compile;
};

struct MergeOptions {
  std::vector<std::string> files;
  std::string format = "text";
  std::string reportDir;
};

std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream stream(text);
  std::string part;
  while (std::getline(stream, part, ',')) {
    part.erase(0, part.find_first_not_of(" \t"));
    part.erase(part.find_last_not_of(" \t") + 1);
    if (!part.empty()) parts.push_back(part);
  }
  return parts;
}

// `K/N` with 1 <= K <= N.
bool parseShard(const std::string& text, std::uint64_t& k, std::uint64_t& n) {
  std::size_t slash = text.find('/');
  if (slash == std::string::npos) return false;
  try {
    std::size_t usedK = 0, usedN = 0;
    std::string left = text.substr(0, slash), right = text.substr(slash + 1);
    if (left.empty() || right.empty() || left[0] == '-' || right[0] == '-') return false;
    k = std::stoull(left, &usedK);
    n = std::stoull(right, &usedN);
    return usedK == left.size() && usedN == right.size() && k >= 1 && k <= n;
  } catch (const std::exception&) {
    return false;
  }
}

// A whole number of an environment variable, or nullopt when it is not set;
// `bad` is set when it is set to something else.
std::optional<std::uint64_t> environmentNumber(const char* name, std::string& bad) {
  const char* text = std::getenv(name);
  if (text == nullptr) return std::nullopt;
  std::string value(text);
  if (value.empty() || value.find_first_not_of("0123456789") != std::string::npos ||
      value.size() > 18) {
    bad = fmt::format("{} is `{}`, not a whole number", name, value);
    return std::nullopt;
  }
  return std::stoull(value);
}

// `--shard auto` or `auto/N`: K and N from a Slurm job array
// (SLURM_ARRAY_TASK_ID, _MIN, _STEP, _COUNT, _MAX) or a Kubernetes Indexed
// Job (JOB_COMPLETION_INDEX, which gives no count: N is given). Returns the
// reason when the environment gives no shard.
std::string shardFromEnvironment(const std::string& text, std::uint64_t& k, std::uint64_t& n) {
  std::optional<std::uint64_t> given;
  if (text.starts_with("auto/")) given = std::stoull(text.substr(5));
  std::string bad;
  std::optional<std::uint64_t> id = environmentNumber("SLURM_ARRAY_TASK_ID", bad);
  if (!bad.empty()) return bad;
  if (id) {
    std::optional<std::uint64_t> count = environmentNumber("SLURM_ARRAY_TASK_COUNT", bad);
    std::optional<std::uint64_t> low = environmentNumber("SLURM_ARRAY_TASK_MIN", bad);
    std::optional<std::uint64_t> high = environmentNumber("SLURM_ARRAY_TASK_MAX", bad);
    std::optional<std::uint64_t> step = environmentNumber("SLURM_ARRAY_TASK_STEP", bad);
    if (!bad.empty()) return bad;
    if (!count || !low) return "SLURM_ARRAY_TASK_ID is set without SLURM_ARRAY_TASK_COUNT and _MIN";
    std::uint64_t stride = step && *step > 0 ? *step : 1;
    // An array of `--array=3,5,11` has no step that reaches every index.
    if (*id < *low || (*id - *low) % stride != 0 || (high && (*high - *low) / stride + 1 != *count))
      return fmt::format(
          "the job array's indices are not one range (task {} of {} from {}): submit it with "
          "--array=A-B or --array=A-B:STEP",
          *id, *count, *low);
    k = (*id - *low) / stride + 1;
    n = *count;
    if (given && *given != n)
      return fmt::format("--shard {} names {} shards, but the job array has {} tasks", text, *given,
                         n);
    if (k > n) return fmt::format("task {} lies beyond the job array's {} tasks", *id, n);
    return "";
  }
  std::optional<std::uint64_t> index = environmentNumber("JOB_COMPLETION_INDEX", bad);
  if (!bad.empty()) return bad;
  if (index) {
    if (!given)
      return "a Kubernetes Indexed Job gives no count of shards: write --shard auto/N with N the "
             "Job's `completions`";
    k = *index + 1;
    n = *given;
    if (k > n)
      return fmt::format("JOB_COMPLETION_INDEX {} lies beyond --shard {}'s {} shards", *index, text,
                         n);
    return "";
  }
  return "--shard " + text +
         " found neither a Slurm job array (SLURM_ARRAY_TASK_ID) nor a Kubernetes Indexed Job "
         "(JOB_COMPLETION_INDEX) in the environment";
}

// `--list-parameters`: the parameters --set takes for the world.
ExitStatus listParameters(const std::string& world) {
  if (world.starts_with("exec:")) {
    std::cout << "an exec world takes any parameter: `--set NAME=V1,V2,...` passes each point's\n"
                 "values to the world in its `hello` (docs/world-protocol.md); the world's own\n"
                 "documentation says which it reads\n";
    return ExitStatus::Ok;
  }
  if (world != "hallway" && !world.starts_with("hallway:")) {
    std::cerr << "marie experiment: --list-parameters needs --world hallway (or exec:COMMAND); "
              << (world.empty() ? std::string("the default world") : "`" + world + "`")
              << " takes no parameters\n";
    return ExitStatus::Usage;
  }
  const auto& list = worlds::hallway::namedParameters();
  worlds::hallway::HallwayParameters defaults;
  std::size_t width = 4;
  for (const auto& p : list) width = std::max(width, p.name.size());
  std::cout << fmt::format("{:<{}}  {:<6}  {:>8}  {:<16}  {}\n", "name", width, "unit", "default",
                           "range", "meaning");
  for (const auto& p : list) {
    std::cout << fmt::format("{:<{}}  {:<6}  {:>8}  {:<16}  {}\n", p.name, width, p.unit,
                             fmt::format("{:.6g}", p.get(defaults)),
                             fmt::format("{:g} to {:g}", p.low, p.high), p.meaning);
  }
  return ExitStatus::Ok;
}

// Progress on stderr, redrawn in place: only for a terminal.
class ProgressBar {
 public:
  explicit ProgressBar(std::uint64_t total) : total_(total), began_(Clock::now()) {}
  void draw(std::uint64_t done) const {
    double elapsed = std::chrono::duration<double>(Clock::now() - began_).count();
    double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0;
    constexpr int kWidth = 30;
    int filled = total_ == 0 ? kWidth : static_cast<int>(kWidth * done / total_);
    std::string left = "--";
    if (rate > 0) {
      auto seconds = static_cast<long>(static_cast<double>(total_ - done) / rate + 0.5);
      left = fmt::format("{}:{:02}", seconds / 60, seconds % 60);
    }
    std::fprintf(stderr, "\r[%s%s] %llu/%llu trials  %.1f trials/s  %s left \x1b[K",
                 std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(kWidth - filled), ' ').c_str(),
                 static_cast<unsigned long long>(done), static_cast<unsigned long long>(total_),
                 rate, left.c_str());
    std::fflush(stderr);
  }
  void finish() const { std::fprintf(stderr, "\r\x1b[K"); }

 private:
  using Clock = std::chrono::steady_clock;
  std::uint64_t total_;
  Clock::time_point began_;
};

std::string commandLine(const ExperimentOptions& o) {
  std::string line = fmt::format("marie experiment {}", o.plan);
  if (!o.world.empty()) line += " --world " + o.world;
  line += fmt::format(" --trials {} --planner {} --seed {}", o.trials, o.planners, o.seed);
  for (const std::string& setting : o.settings) line += " --set " + setting;
  if (o.maxTime != "300s") line += " --max-time " + o.maxTime;
  if (!o.shard.empty()) line += " --shard " + o.shard;
  return line;
}

// Whether --report DIR can be written: DIR/index.html, or the first folder
// above DIR that exists, in which writeExperimentReport makes the rest.
// False after saying why not, so that the trials are not run for nothing.
bool reportWritable(const std::string& command, const std::string& dir) {
  if (dir.empty()) return true;
  namespace fs = std::filesystem;
  std::error_code ignored;
  std::string error;
  fs::path path = fs::absolute(dir, ignored);
  if (fs::is_directory(path, ignored)) {
    if (canWriteFile((path / "index.html").string(), error)) return true;
  } else {
    while (!fs::exists(path, ignored) && path.has_relative_path()) path = path.parent_path();
    if (!fs::is_directory(path, ignored)) {
      error = "`" + path.string() + "` is not a directory";
    } else if (::access(path.c_str(), W_OK | X_OK) != 0) {
      error = "`" + path.string() + "`: " + std::strerror(errno);
    } else {
      return true;
    }
  }
  std::cerr << command << ": cannot write the report to `" << dir << "`: " << error << "\n";
  return false;
}

ExitStatus printSummary(const std::vector<std::string>& strategies, const ex::Sweep& sweep,
                        const std::vector<ex::TrialRecord>& records, const std::string& format,
                        const std::string& reportDir, const std::string& world,
                        const std::string& command) {
  std::vector<ex::StrategySummary> summaries = ex::summarize(strategies, records);
  std::vector<ex::PointSummary> points;
  if (!sweep.parameters.empty()) points = ex::summarizePoints(strategies, sweep, records);
  if (format == "json") {
    std::cout << (points.empty() ? ex::summaryJson(summaries) : ex::pointsJson(points)).dump(2)
              << "\n";
  } else {
    std::cout << (points.empty() ? ex::summaryText(summaries) : ex::pointsText(points));
  }
  ExitStatus status = ExitStatus::Ok;
  std::string error;
  if (!flushStandardOutput(error)) {
    std::cerr << "marie experiment: cannot write the summary to standard output: " << error << "\n";
    status = ExitStatus::OutputError;
  }
  if (!reportDir.empty()) {
    try {
      std::optional<runtime::MapDrawing> map = worlds::mapDrawing(world);
      study::report::ExperimentReport report{command, summaries, &records, map ? &*map : nullptr,
                                             points};
      study::report::writeExperimentReport(reportDir, report);
    } catch (const std::exception& e) {
      std::cerr << "marie experiment: cannot write the report: " << e.what() << "\n";
      status = ExitStatus::OutputError;
    }
  }
  return status;
}

ExitStatus runExperiment(const ExperimentOptions& o) {
  if (o.listParameters) return listParameters(o.world);
  if (o.plan.empty()) {
    std::cerr
        << "marie experiment: a PLAN to run is required (or `marie experiment merge FILE...`)\n";
    return ExitStatus::Usage;
  }
  std::vector<std::string> strategies = splitList(o.planners);
  if (strategies.empty()) {
    std::cerr << "marie experiment: --planner expects one or more strategies, such as "
                 "`none,marie2001,regress`\n";
    return ExitStatus::Usage;
  }
  ex::Sweep sweep;
  for (const std::string& setting : o.settings) {
    try {
      sweep.parameters.push_back(ex::parseSetting(setting));
    } catch (const std::invalid_argument& e) {
      std::cerr << "marie experiment: --set " << e.what() << "\n";
      return ExitStatus::Usage;
    }
    for (std::size_t i = 0; i + 1 < sweep.parameters.size(); ++i) {
      if (sweep.parameters[i].name == sweep.parameters.back().name) {
        std::cerr << "marie experiment: --set names `" << sweep.parameters.back().name
                  << "` twice: give all its values in one --set, separated by commas\n";
        return ExitStatus::Usage;
      }
    }
  }
  if (!sweep.parameters.empty() && !worlds::takesParameters(o.world)) {
    std::cerr << "marie experiment: --set needs a world that takes parameters (--world hallway "
                 "or exec:COMMAND); "
              << (o.world.empty() ? std::string("the default world") : "`" + o.world + "`")
              << " takes none\n";
    return ExitStatus::Usage;
  }
  if (sweep.points() > 1'000'000) {
    std::cerr << "marie experiment: --set gives " << sweep.points()
              << " points, more than the 1,000,000 a run may have\n";
    return ExitStatus::Usage;
  }
  const std::uint64_t units = sweep.points() * o.trials;  // (point, trial) pairs
  std::uint64_t shardIndex = 1, shardCount = 1;
  std::string shardText = o.shard;
  if (o.shard.starts_with("auto")) {
    std::string why = shardFromEnvironment(o.shard, shardIndex, shardCount);
    if (!why.empty()) {
      std::cerr << "marie experiment: --shard " << o.shard << ": " << why << "\n";
      return ExitStatus::Usage;
    }
    shardText = fmt::format("{}/{}", shardIndex, shardCount);
  } else if (!o.shard.empty() && !parseShard(o.shard, shardIndex, shardCount)) {
    std::cerr << "marie experiment: --shard expects K/N with 1 <= K <= N, such as `2/4`, found `"
              << o.shard << "`\n";
    return ExitStatus::Usage;
  }
  if (shardCount > units) {
    std::cerr << "marie experiment: --shard " << shardText << " splits " << units
              << (sweep.points() > 1 ? " trials (of all points)" : " trials") << " into "
              << shardCount << " shards: N can be at most --trials"
              << (sweep.points() > 1 ? " times the points" : "") << "\n";
    return ExitStatus::Usage;
  }
  std::optional<marie::Millis> maxTime = parseDuration(o.maxTime, "s");
  if (!maxTime || *maxTime <= 0 || *maxTime > ex::kLongestMaxTimeMs) {
    std::cerr << "marie experiment: --max-time expects a positive duration such as `300s` or "
                 "`5min`, at most "
              << ex::kLongestMaxTimeMs / 1000 << "s, found `" << o.maxTime << "`\n";
    return ExitStatus::Usage;
  }
  std::optional<marie::Millis> tick = parseDuration(o.tick, "ms");
  if (!tick || *tick <= 0 || *tick > ex::kLongestMaxTimeMs) {
    std::cerr << "marie experiment: --tick expects a positive duration such as `100ms`, found `"
              << o.tick << "`\n";
    return ExitStatus::Usage;
  }

  std::optional<marie::Millis> latency = parsePlannerLatency("experiment", o.plannerLatency);
  if (!latency) return ExitStatus::Usage;
  std::optional<runtime::FailureModel> model;
  if (!o.predictModel.empty()) {
    model = readFailureModel("experiment", o.predictModel);
    if (!model) return ExitStatus::Usage;
  }
  if (std::string error; !o.learnPath.empty() && !canWriteFile(o.learnPath, error)) {
    std::cerr << "marie experiment: cannot write --learn `" << o.learnPath << "`: " << error
              << "\n";
    return ExitStatus::Usage;
  }

  Made<compiler::Compilation> plan = compileMission("experiment", o.plan, o.compile);
  if (!plan) return plan.status();
  const ir::Program& program = *plan->program;
  for (const std::string& strategy : strategies) {
    Made<std::unique_ptr<runtime::Planner>> planner =
        makePlannerFor("experiment", strategy, program);
    if (!planner) return planner.status();
  }
  // Made once here so that a bad spec is reported once, with its diagnostics;
  // it names the operations the trials are classified by.
  // Each point's world is made once, so that a value the world does not take
  // is reported before any trial runs.
  ex::ClassifyOptions classify;
  for (std::size_t p = 0; p < sweep.points(); ++p) {
    worlds::WorldOptions pointOptions;
    pointOptions.parameters = sweep.point(p);
    Made<std::unique_ptr<runtime::World>> world = makeWorldFor(o.world, *plan, pointOptions);
    if (!world) return world.status();
    if (p == 0) classify = ex::classifyOptionsFor(**world);
  }
  // Refused now rather than after the trials; written whole at the end, so
  // that an interrupted or failed run leaves a file of an earlier run intact.
  if (std::string error; !o.output.empty() && !canWriteFile(o.output, error)) {
    std::cerr << "marie experiment: cannot write `" << o.output << "`: " << error << "\n";
    return ExitStatus::Usage;
  }
  if (!reportWritable("marie experiment", o.reportDir)) return ExitStatus::Usage;

  ex::PlanIndex index(program, classify);
  // A signal cuts the wait on a silent world short.
  worlds::WorldOptions worldOptions;
  worldOptions.exec.interrupt = &CatchStopSignals::interrupt();
  std::vector<std::vector<std::pair<std::string, std::string>>> pointValues;
  for (std::size_t p = 0; p < sweep.points(); ++p) pointValues.push_back(sweep.point(p));
  ex::WorldFactory makeWorld = [&](const ex::TrialSpec& spec) -> std::unique_ptr<runtime::World> {
    SourceManager sources;  // each trial reads its own copy of a world file
    Diagnostics diags;
    worlds::WorldOptions options = worldOptions;
    options.seed = ex::trialSeed(spec.experimentSeed, spec.index);
    options.trial = spec.index;
    options.parameters = pointValues[spec.point];
    return worlds::makeWorld(o.world, program, sources, diags, options);
  };
  struct Job {
    std::size_t strategy;
    std::uint64_t trial;
    std::uint32_t point;
  };
  // A shard holds the units u = point * trials + trial with u % N == K-1.
  std::vector<Job> jobs;
  for (std::uint64_t u = shardIndex - 1; u < units; u += shardCount) {
    for (std::size_t s = 0; s < strategies.size(); ++s)
      jobs.push_back({s, u % o.trials, static_cast<std::uint32_t>(u / o.trials)});
  }

  ex::keepMemoryBetweenTrials();
  unsigned threads = o.jobs > 0 ? o.jobs : std::max(1u, std::thread::hardware_concurrency());
  threads =
      static_cast<unsigned>(std::min<std::size_t>(threads, std::max<std::size_t>(1, jobs.size())));
  const std::vector<runtime::PlannerMaker> planners = plannerMakers();
  std::vector<ex::TrialRecord> records(jobs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<std::uint64_t> done{0};
  std::atomic<bool> failed{false};
  std::mutex errorMutex;
  std::string error;

  std::optional<CatchStopSignals> signals(std::in_place);
  const runtime::Interrupt& interrupt = CatchStopSignals::interrupt();
  auto began = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (;;) {
      if (failed.load() || interrupt.requested()) return;
      std::size_t j = next.fetch_add(1);
      if (j >= jobs.size()) return;
      ex::TrialSpec spec;
      spec.strategy = strategies[jobs[j].strategy];
      spec.index = jobs[j].trial;
      spec.point = jobs[j].point;
      spec.experimentSeed = o.seed;
      spec.maxTimeMs = *maxTime;
      spec.tickMs = *tick;
      spec.maxReplans = o.maxReplans;
      spec.planners = planners;
      spec.plannerLatencyMs = *latency;
      spec.predictBudget = o.predictBudget;
      spec.predictModel = model ? &*model : nullptr;
      spec.learn = !o.learnPath.empty();
      try {
        records[j] = ex::runTrial(program, index, makeWorld, spec);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(errorMutex);
        if (error.empty())
          error = fmt::format("trial {}{} of `{}`: {}", spec.index,
                              sweep.points() > 1
                                  ? " at point " + ex::pointLabel(pointValues[spec.point])
                                  : std::string(),
                              spec.strategy, e.what());
        failed.store(true);
        return;
      }
      done.fetch_add(1);
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < threads; ++t) pool.emplace_back(worker);
  std::optional<ProgressBar> bar;
  if (isatty(STDERR_FILENO) != 0) bar.emplace(jobs.size());
  while (done.load() < jobs.size() && !failed.load() && !interrupt.requested()) {
    if (bar) bar->draw(done.load());
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
  }
  for (std::thread& t : pool) t.join();
  worlds::reapLeftoverChildren();
  signals.reset();  // the trials are over: a signal ends the process again
  if (bar) bar->finish();
  double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();

  if (failed.load()) {
    std::cerr << "marie experiment: world error in " << error << "\n";
    return ExitStatus::WorldError;
  }
  if (interrupt.requested()) {
    std::cerr << "marie experiment: " << CatchStopSignals::describe() << " after " << done.load()
              << " of " << jobs.size() << " trials\n";
    return static_cast<ExitStatus>(CatchStopSignals::exitCode());
  }
  if (bar) {
    std::fprintf(stderr, "%zu trials in %.1f s on %u threads\n", jobs.size(), elapsed, threads);
  }
  if (!o.learnPath.empty()) {
    runtime::FailureModel learned;
    ex::learnFailures(records, learned);
    if (std::string error;
        !writeWholeFile(o.learnPath, runtime::failureModelJson(learned), error)) {
      std::cerr << "marie experiment: cannot write --learn `" << o.learnPath << "`: " << error
                << "\n";
      return ExitStatus::OutputError;
    }
  }
  if (!o.output.empty()) {
    ex::ExperimentHeader header{o.plan,
                                o.world,
                                strategies,
                                o.seed,
                                o.trials,
                                *maxTime,
                                *tick,
                                o.maxReplans,
                                shardIndex,
                                shardCount,
                                ex::planDigest(program),
                                sweep};
    std::string text = ex::shardJson(header, records).dump() + "\n";
    if (std::string error; !writeWholeFile(o.output, text, error)) {
      std::cerr << "marie experiment: cannot write `" << o.output << "`: " << error << "\n";
      return ExitStatus::OutputError;
    }
  }
  return printSummary(strategies, sweep, records, o.format, o.reportDir, o.world, commandLine(o));
}

ExitStatus runMerge(const MergeOptions& o) {
  if (!reportWritable("marie experiment merge", o.reportDir)) return ExitStatus::Usage;
  std::vector<ex::Shard> shards;
  for (const std::string& path : o.files) {
    // A regular file under a limit: a FIFO would block, /dev/zero fill the memory.
    FileRead file = readBoundedFile(path, kMaxShardBytes);
    if (!file.ok()) {
      std::cerr << "marie experiment merge: cannot read `" << path
                << "`: " << file.why(kMaxShardBytes) << "\n";
      return ExitStatus::Usage;
    }
    try {
      shards.push_back(ex::parseShard(nlohmann::json::parse(file.text)));
      shards.back().file = path;
    } catch (const nlohmann::json::parse_error& e) {
      // The library's own text names its internals, not the file.
      std::cerr << "marie experiment merge: " << path << ": not a JSON document (byte " << e.byte
                << ")\n";
      return ExitStatus::Usage;
    } catch (const nlohmann::json::exception&) {
      std::cerr << "marie experiment merge: " << path << ": not a shard file of `marie experiment`"
                << "\n";
      return ExitStatus::Usage;
    } catch (const std::exception& e) {
      std::string message = e.what();
      if (message.starts_with("shard file")) message.erase(0, std::string("shard file: ").size());
      std::cerr << "marie experiment merge: " << path << ": " << message << "\n";
      return ExitStatus::Usage;
    }
  }
  ex::Merged merged;
  try {
    merged = ex::merge(std::move(shards));
  } catch (const std::exception& e) {
    std::cerr << "marie experiment merge: " << e.what() << "\n";
    return ExitStatus::Usage;
  }
  if (merged.missingShardCount > 0) {
    std::string missing;
    for (std::uint64_t k : merged.missingShards)
      missing += fmt::format("{}{}/{}", missing.empty() ? "" : ", ", k, merged.header.shardCount);
    if (merged.missingShardCount > merged.missingShards.size())
      missing +=
          fmt::format(" and {} more", merged.missingShardCount - merged.missingShards.size());
    std::cerr << "marie experiment merge: warning: "
              << (merged.missingShardCount == 1 ? "shard " : "shards ") << missing
              << (merged.missingShardCount == 1 ? " is" : " are")
              << " missing; the summary covers the others only\n";
  }
  const ex::ExperimentHeader& h = merged.header;
  std::string settings;
  for (const ex::SweepParameter& p : h.sweep.parameters) {
    settings += " --set " + p.name + "=";
    for (std::size_t i = 0; i < p.values.size(); ++i) settings += (i ? "," : "") + p.values[i];
  }
  std::string command =
      fmt::format("marie experiment merge (of {} --world {} --trials {} --seed {}{})", h.plan,
                  h.world, h.trials, h.seed, settings);
  return printSummary(h.strategies, h.sweep, merged.records, o.format, o.reportDir, h.world,
                      command);
}

}  // namespace

CommandRun setupExperiment(CLI::App& command) {
  auto options = std::make_shared<ExperimentOptions>();
  auto mergeOptions = std::make_shared<MergeOptions>();
  command.description(
      "Run the mission of PLAN --trials times per strategy, each trial with its own world,\n"
      "planner and seed (derived from --seed and the trial number), on --jobs threads.\n"
      "Prints the summary per strategy (docs/experiment.md defines every figure).\n"
      "--set NAME=V1,V2,... (repeatable) sweeps world parameters: every point of the\n"
      "cartesian product runs the trials; --list-parameters --world hallway lists them.\n"
      "--shard auto takes K/N from a Slurm job array or (auto/N) a Kubernetes Indexed Job.\n"
      "`marie experiment merge FILE...` merges the --output files of --shard runs.\n"
      "Exit status: 0 every trial ran, 2 a bad command line or plan (merge: a shard file\n"
      "that is malformed or does not fit the others), 3 a world error, 4 the records,\n"
      "the report or the summary could not be written (--output and --report appear\n"
      "whole or not at all), 130 interrupted (an earlier --output file stays intact),\n"
      "128+N stopped by signal N the same way (143 SIGTERM, 129 SIGHUP).");
  command.add_option("plan", options->plan, "The .plan file to run");
  command.add_option("--world", options->world, "hallway[:MAP], FILE.world or exec:COMMAND")
      ->type_name("SPEC");
  command.add_option("--trials", options->trials, "Trials per strategy (default 100)")
      ->transform(wholeNumberIn(1, kMaxTrials));
  command
      .add_option("--planner", options->planners,
                  "Strategies, comma-separated: none,marie2001,regress (default marie2001); "
                  "S+predict works ahead")
      ->type_name("S[,S...]");
  addPlannerTimingOptions(command, *options,
                          "+predict: rank what to prepare by FILE of --learn (docs/experiment.md)");
  command
      .add_option("--learn", options->learnPath,
                  "Write per node path how often it failed, why and with which flags (JSON)")
      ->type_name("FILE");
  command.add_option("-j,--jobs", options->jobs, "Worker threads (default: the cores)")
      ->transform(wholeNumberIn(1, kMaxJobs));
  command.add_option("--seed", options->seed, "Seed of the experiment (default 0)")
      ->transform(wholeNumberIn(0, UINT64_MAX));
  command.add_option("--format", options->format, "text (default) or json")
      ->check(CLI::IsMember({"text", "json"}));
  command.add_option("--report", options->reportDir, "Write DIR/index.html with maps and charts")
      ->type_name("DIR");
  command
      .add_option("--shard", options->shard,
                  "Run only trials i (point p: p * trials + i) with i % N == K-1; `auto`: K and N "
                  "from a Slurm job array, `auto/N`: K from a Kubernetes Indexed Job (use with "
                  "--output, then merge)")
      ->type_name("K/N|auto[/N]")
      ->transform(shardValue(kMaxTrials));
  command.add_option("-o,--output", options->output, "Write the per-trial records to FILE (JSON)")
      ->type_name("FILE");
  command
      .add_option("--max-time", options->maxTime,
                  "Simulated time limit per trial (default 300s; a bare number is s)")
      ->type_name("DURATION")
      ->check(durationValue("s", /*allowZero=*/false));
  command.add_option("--tick", options->tick, "Length of a tick (default 100ms)")
      ->type_name("DURATION")
      ->check(durationValue("ms", /*allowZero=*/false));
  command
      .add_option("--max-replans", options->maxReplans,
                  "Macros the planner may insert per mission (default 100)")
      ->transform(wholeNumberIn(0, INT_MAX));
  command
      .add_option("--set", options->settings,
                  "A world parameter's values, comma-separated; repeat for more parameters "
                  "(every combination runs)")
      ->type_name("NAME=V1,V2,...")
      ->allow_extra_args(false);
  command.add_flag("--list-parameters", options->listParameters,
                   "List the parameters --set takes for --world, with units and defaults");
  addCompileOptions(command, options->compile);

  CLI::App* merge = command.add_subcommand("merge", "Merge the --output files of --shard runs");
  merge->add_option("files", mergeOptions->files, "Shard files")->required();
  merge->add_option("--format", mergeOptions->format, "text (default) or json")
      ->check(CLI::IsMember({"text", "json"}));
  merge->add_option("--report", mergeOptions->reportDir, "Write DIR/index.html")->type_name("DIR");
  return [options, mergeOptions, merge] {
    return merge->parsed() ? runMerge(*mergeOptions) : runExperiment(*options);
  };
}

}  // namespace marie::driver
