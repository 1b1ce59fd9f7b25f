// `marie experiment`: runs a mission many times, each trial with its own
// world, planner and seed, classifies every trial from its trace (outcome,
// where it failed, the paper's success classes, useless picks) and
// summarises the trials per planner strategy. docs/experiment.md defines
// every quantity.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>  // the summary and shard files are JSON documents

#include "ir/ir.hpp"
#include "runtime/executor.hpp"
#include "runtime/observable.hpp"
#include "runtime/planner.hpp"
#include "runtime/trace.hpp"
#include "runtime/world.hpp"
#include "study/usefulness.hpp"

namespace marie::study::experiment {

// How trials are classified. The world names the operations that play the
// paper's modules and the flags that end every repair; in a world that names
// no modules every operation plays both, each matched with itself
// (docs/experiment.md, "Success classes in any plan"), and no flag ends the
// repairs.
struct ClassifyOptions {
  runtime::ModuleRoles roles;
  // Failure reasons of a driver leaf that mean "interrupted on the way": its
  // during condition broke (docs/experiment.md, "step by step").
  std::vector<std::string> driverInterruptReasons{"during"};
};
// The options for trials in worlds like `world`: its roles when it is
// observable (runtime::Observable::roles()), none otherwise.
ClassifyOptions classifyOptionsFor(runtime::World& world);

// A point of a trajectory, in metres.
struct Point {
  float x = 0;
  float y = 0;
};

// What one macro did in one trial.
struct MacroUse {
  int inserted = 0;  // replan events that chose it
  int useless = 0;   // of those, the useless picks
};

// Everything one trial yields; small, so that thousands fit in memory.
struct TrialRecord {
  std::string strategy;
  std::uint64_t index = 0;  // trial number i, from 0
  std::uint32_t point = 0;  // the sweep's point it ran at (Sweep::point), 0 without a sweep
  std::uint64_t seed = 0;   // the run's --seed, derived from the experiment's seed and i
  bool success = false;
  std::string cut;  // `max_time` when the run was stopped; empty otherwise
  Millis missionTimeMs = 0;
  std::string failureNode;    // failed trials: see docs/experiment.md
  std::string failureReason;  // the reason of that node's failure event
  std::string failureRegion;  // map region of the end (or collision) point; empty without a map
  bool observed = false;      // the world showed its run (collisions, regions, trajectory)
  bool collided = false;
  bool retry = false;
  bool stepByStep = false;
  int picks = 0;
  int uselessPicks = 0;  // by the one rule of study/usefulness.hpp
  int randomPicks = 0;   // picks of the planner's random step
  int uselessRandomPicks = 0;
  Millis uselessTimeMs = 0;
  // Each pick's node and macro, in pick order: to pair with another
  // strategy's picks at the same seed (docs/experiment.md, "Choosing differently").
  std::vector<std::pair<std::string, std::string>> choices;
  double plannerSeconds = 0;
  double wallSeconds = 0;
  Millis plannerWaitMs = 0;  // simulated time nodes waited for planner answers
  runtime::PredictionCounts prediction;
  // With TrialSpec::learn: its failures by node path (docs/experiment.md,
  // "Learning where a plan fails"); trials is 1.
  runtime::FailureModel failures;
  std::map<std::string, MacroUse> macros;  // by macro name: those inserted at least once
  std::vector<Point> trajectory;  // the true path, simplified; empty when the world has none
};

// What a program's node paths stand for: resolved once, shared read-only
// between threads.
class PlanIndex {
 public:
  PlanIndex(const ir::Program& program, const ClassifyOptions& options);

  enum class Role : std::uint8_t { Composite, PathPlanner, Driver, OtherLeaf, Unknown };
  struct NodeInfo {
    Role role = Role::Unknown;
    bool inMacro = false;                  // the path runs through a macro instance
    std::uint32_t operation = UINT32_MAX;  // a leaf's operation (ir::OperationId)
  };
  // Resolves a trace path (`mission/go/scan_macro#2/plan_path`) to its IR node.
  NodeInfo resolve(std::string_view path) const;

  const ir::Program& program() const { return program_; }
  // Whether the world named the operations of the paper's modules; without,
  // every operation plays both (ClassifyOptions).
  bool namedModules() const { return namedModules_; }
  std::optional<ir::FlagId> flag(std::string_view name) const;
  bool terminal(ir::FlagId flag) const { return terminal_[flag]; }
  bool interruptReason(std::string_view reason) const;
  // The literals of a library macro's `final` (empty for an unknown name).
  std::vector<std::pair<ir::FlagId, bool>> macroFinal(std::string_view macro) const;
  const usefulness::Rules& usefulnessRules() const { return usefulnessRules_; }

 private:
  const ir::Program& program_;
  ClassifyOptions options_;
  bool namedModules_ = false;
  std::vector<Role> operationRole_;  // by OperationId
  std::unordered_map<std::string, ir::FlagId> flags_;
  std::vector<bool> terminal_;  // by FlagId
  std::unordered_map<std::string, ir::MacroId> macros_;
  usefulness::Rules usefulnessRules_;
};

// A trace sink that classifies one trial as its events arrive, keeping only
// the state it needs (the flags, the open macro instances, a few markers).
class TrialObserver : public TraceSink {
 public:
  explicit TrialObserver(const PlanIndex& index);
  void event(const TraceEvent& event) override;

  // Fills the trace-derived fields of `record` (outcome, failure node,
  // classes, picks, useless picks and time). Call after the mission event.
  void fill(TrialRecord& record) const;

 private:
  struct OpenInstance {
    std::string path;
    std::string macro;
    std::vector<std::pair<ir::FlagId, bool>> goals;
    Millis started = 0;
    bool opened = false;  // its first event was seen
  };
  struct FailureMark {
    std::string node;
    std::string reason;
  };

  const PlanIndex::NodeInfo& info(const std::string& path);
  // What a leaf is matched by for a retry and for a step by step: its module
  // when the world names them, else its operation; nullopt when it plays no part.
  std::optional<std::uint32_t> retryKey(const PlanIndex::NodeInfo& node) const;
  std::optional<std::uint32_t> stepKey(const PlanIndex::NodeInfo& node) const;
  void closeInstance(const std::string& path);

  const PlanIndex& index_;
  usefulness::Judge judge_;
  std::unordered_map<std::string, PlanIndex::NodeInfo> infoCache_;
  std::vector<bool> flags_;
  std::vector<OpenInstance> open_;
  std::optional<FailureMark> sinceSuccess_;  // first leaf failure since the plan last went on
  bool frozen_ = false;                      // a terminal flag rose: no more resets
  std::string lastReplanFailedNode_, lastReplanFailedWhy_;
  std::string missionNode_;
  // Keys (retryKey, stepKey) of the leaves that failed, and of those that
  // failed before a replan.
  std::set<std::uint32_t> planFailed_, planFailedThenReplanned_;
  std::set<std::uint32_t> driveInterrupted_, driveInterruptedThenReplanned_;
  std::map<std::string, MacroUse> macros_;
  bool retry_ = false, stepByStep_ = false;
  int picks_ = 0;
  bool missionSeen_ = false, success_ = false;
  std::string cut_;
  Millis end_ = 0;
};

// The seed of trial i: a function of the experiment's seed and i only, so that
// every strategy and every shard sees the same seed for the same trial.
std::uint64_t trialSeed(std::uint64_t experimentSeed, std::uint64_t trial);

struct TrialSpec;
// Makes a fresh world for one trial (its seed, trial number and point are in
// the spec); called from several threads at once.
using WorldFactory = std::function<std::unique_ptr<runtime::World>(const TrialSpec&)>;

struct TrialSpec {
  std::string strategy;
  std::uint64_t index = 0;
  std::uint32_t point = 0;  // of the sweep
  std::uint64_t experimentSeed = 0;
  Millis maxTimeMs = 300000;
  Millis tickMs = 100;
  int maxReplans = 100;
  // Strategies beyond the runtime's own (`remote:`), as runtime::makePlanner takes them.
  std::vector<runtime::PlannerMaker> planners;
  Millis plannerLatencyMs = 0;                          // runtime::RunOptions
  int predictBudget = 4;                                // runtime::RunOptions
  const runtime::FailureModel* predictModel = nullptr;  // runtime::RunOptions
  bool learn = false;                                   // fill TrialRecord::failures
};

// Adds the failures of `records` to `model` (one trial each).
void learnFailures(const std::vector<TrialRecord>& records, runtime::FailureModel& model);

// Has the allocator keep freed memory for the next trial instead of handing
// it back to the system: each trial builds and drops a world of a few hundred
// kilobytes, and every fresh page costs a fault (with glibc; elsewhere this
// does nothing). Call once, before the trials start.
void keepMemoryBetweenTrials();

// Runs one trial with its own world and planner. Throws runtime::WorldError when the
// world fails and std::invalid_argument for an unknown strategy.
TrialRecord runTrial(const ir::Program& program, const PlanIndex& index,
                     const WorldFactory& makeWorld, const TrialSpec& spec);

// Simplifies a polyline (Ramer-Douglas-Peucker): every dropped point lies
// within `tolerance` metres of the kept line.
std::vector<Point> simplify(const std::vector<Point>& points, double tolerance);

// --- statistics

struct Interval {
  double low = 0;
  double high = 0;
};
// The Wilson score interval for `successes` out of `trials` at 95 %.
Interval wilson95(std::uint64_t successes, std::uint64_t trials);

// Per macro, over a strategy's trials.
struct MacroSummary {
  std::uint64_t inserted = 0;     // replan events that chose it
  std::uint64_t useless = 0;      // of those, useless picks
  std::uint64_t inSuccesses = 0;  // successful trials in which it was inserted
};

struct StrategySummary {
  std::string name;
  bool observed = false;  // a trial's world showed collisions and regions (the hallway)
  std::uint64_t trials = 0;
  std::uint64_t successes = 0;
  double successRate = 0;
  Interval successCi95;
  std::uint64_t maxTimeCuts = 0;
  std::uint64_t collisions = 0;
  std::map<std::string, std::uint64_t> failuresByRegion;
  std::map<std::string, std::map<std::string, std::uint64_t>>
      failuresByNode;  // node -> reason -> n
  std::map<std::string, MacroSummary> macros;
  std::uint64_t retry = 0, stepByStep = 0, both = 0, none = 0;  // successes by class
  std::uint64_t picks = 0;
  std::uint64_t uselessPicks = 0;
  double uselessPickShare = 0;
  std::uint64_t randomPicks = 0;  // the paper's "random choices"
  std::uint64_t uselessRandomPicks = 0;
  double uselessRandomPickShare = 0;
  // How often this strategy chose otherwise than each other one, in paired
  // picks (docs/experiment.md, "Choosing differently"), in `strategies` order.
  struct ChoiceComparison {
    std::string other;
    std::uint64_t pairedPicks = 0;
    std::uint64_t differentPicks = 0;
    double share = 0;
  };
  std::vector<ChoiceComparison> choosingDifferently;
  Millis uselessTimeMs = 0;
  Millis missionTimeMs = 0;  // summed over all trials
  double uselessTimeShare = 0;
  std::optional<double> medianMissionTimeS;     // successful trials
  std::optional<double> medianMissionTimeAllS;  // every trial
  double plannerSeconds = 0;
  double wallSeconds = 0;
  double plannerWaitS = 0;               // mean per trial, simulated
  runtime::PredictionCounts prediction;  // summed over the trials
  double predictionHitRate = 0;          // prepared choices used per pick
};

// Summaries in `strategies` order; records may come in any order.
std::vector<StrategySummary> summarize(const std::vector<std::string>& strategies,
                                       std::vector<TrialRecord> records);

// The rows of the summary table (label, one cell per strategy), shared by the
// text output and the HTML report.
struct SummaryRow {
  std::string label;
  std::vector<std::string> cells;
};
std::vector<SummaryRow> summaryRows(const std::vector<StrategySummary>& summaries);

nlohmann::ordered_json summaryJson(const std::vector<StrategySummary>& summaries);
std::string summaryText(const std::vector<StrategySummary>& summaries);

// --- parameter sweeps: `--set NAME=V1,V2,...`, the cartesian product

struct SweepParameter {
  std::string name;
  std::vector<std::string> values;  // as given on the command line
  bool operator==(const SweepParameter&) const = default;
};
struct Sweep {
  std::vector<SweepParameter> parameters;  // in command-line order; empty: one point
  // The number of points: the product of the value counts (1 without parameters).
  std::size_t points() const;
  // Point p's value of each parameter; the last parameter varies fastest.
  std::vector<std::pair<std::string, std::string>> point(std::size_t p) const;
  bool operator==(const Sweep&) const = default;
};
// Parses one `NAME=V1,V2,...`; throws std::invalid_argument saying what is wrong.
SweepParameter parseSetting(const std::string& text);

struct PointSummary {
  std::vector<std::pair<std::string, std::string>> parameters;
  std::vector<StrategySummary> strategies;
};
// One summary per point of `sweep`, strategies in `strategies` order.
std::vector<PointSummary> summarizePoints(const std::vector<std::string>& strategies,
                                          const Sweep& sweep,
                                          const std::vector<TrialRecord>& records);
// `{"points": [{"parameters": {...}, "strategies": {...}}, ...]}`.
nlohmann::ordered_json pointsJson(const std::vector<PointSummary>& points);
// A table per point after one line of success and median time per point.
std::string pointsText(const std::vector<PointSummary>& points);
// `name=value` pairs, space-separated: how a point is named in texts.
std::string pointLabel(const std::vector<std::pair<std::string, std::string>>& parameters);

// --- shard files: the per-trial records of a run, to be merged

// The longest --max-time, and so the bound of every time in a shard file:
// far beyond any mission (about three years of simulated time), and small
// enough that the sums over millions of trials stay exact in 64 bits.
inline constexpr Millis kLongestMaxTimeMs = 100'000'000'000;

struct ExperimentHeader {
  std::string plan;
  std::string world;
  std::vector<std::string> strategies;
  std::uint64_t seed = 0;
  std::uint64_t trials = 0;
  Millis maxTimeMs = 300000;
  Millis tickMs = 100;
  int maxReplans = 100;
  std::uint64_t shardIndex = 1;  // K of K/N, from 1
  std::uint64_t shardCount = 1;  // N
  std::string planDigest;        // planDigest() of the program; empty in files that predate it
  Sweep sweep;                   // the points; a shard holds units u = point * trials + trial
                                 // with u % N == K-1
};

// What the trials ran, as a short text (`fnv1a64:` and 16 hex digits): a
// hash of the checked IR, which holds the plan and the macros of every
// library it imports but no file name, so that shards of one plan agree
// wherever they ran and disagree when a file changed in between.
std::string planDigest(const ir::Program& program);

nlohmann::ordered_json shardJson(const ExperimentHeader& header,
                                 const std::vector<TrialRecord>& records);

struct Shard {
  std::string file;  // where it was read, for messages; set by the caller
  ExperimentHeader header;
  std::vector<TrialRecord> records;
};
// Reads a shard document; throws std::runtime_error with a message naming
// the first key that is missing or malformed: a number out of its range (a
// mission time beyond --max-time, a negative count, a fraction where a whole
// number belongs), a strategy the header does not list, a trial of another
// shard or a seed that is not the trial's.
Shard parseShard(const nlohmann::json& document);

struct Merged {
  ExperimentHeader header;  // shardIndex/shardCount describe the inputs' split
  std::vector<TrialRecord> records;
  std::vector<std::uint64_t> missingShards;  // the first K values not among the inputs
  std::uint64_t missingShardCount = 0;       // all of them
};
// Merges shards of one experiment; throws std::runtime_error, naming the
// files, when they disagree on the experiment (its plan digest included),
// when a shard is given twice, or when a shard lacks a trial of a strategy or
// holds one twice.
Merged merge(std::vector<Shard> shards);

}  // namespace marie::study::experiment
