// The experiment's trial runner, its trace classification, the per-strategy
// statistics and the shard files (docs/experiment.md).
#include "study/experiment.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <fmt/format.h>

#include "ir/ir_json.hpp"
#include "runtime/planner.hpp"

namespace marie::study::experiment {

// ---------------------------------------------------------------- plan index

ClassifyOptions classifyOptionsFor(runtime::World& world) {
  ClassifyOptions options;
  if (const runtime::Observable* observable = world.observable())
    options.roles = observable->roles();
  return options;
}

PlanIndex::PlanIndex(const ir::Program& program, const ClassifyOptions& options)
    : program_(program), options_(options), usefulnessRules_(program) {
  namedModules_ = !options_.roles.pathPlanners.empty() || !options_.roles.drivers.empty();
  auto named = [](const std::vector<std::string>& names, std::string_view name) {
    return std::find(names.begin(), names.end(), name) != names.end();
  };
  operationRole_.reserve(program.operations.size());
  for (const ir::Operation& op : program.operations) {
    std::string_view name = program.str(op.name);
    operationRole_.push_back(named(options_.roles.pathPlanners, name) ? Role::PathPlanner
                             : named(options_.roles.drivers, name)    ? Role::Driver
                                                                      : Role::OtherLeaf);
  }
  terminal_.assign(program.flags.size(), false);
  for (ir::FlagId f = 0; f < program.flags.size(); ++f) {
    std::string name(program.str(program.flags[f].name));
    terminal_[f] = program.flags[f].sensor && named(options_.roles.terminalFlags, name);
    flags_.emplace(std::move(name), f);
  }
  for (ir::MacroId m = 0; m < program.macros.size(); ++m) {
    macros_.emplace(std::string(program.str(program.macros[m].name)), m);
  }
}

std::optional<ir::FlagId> PlanIndex::flag(std::string_view name) const {
  auto found = flags_.find(std::string(name));
  if (found == flags_.end()) return std::nullopt;
  return found->second;
}

bool PlanIndex::interruptReason(std::string_view reason) const {
  const auto& reasons = options_.driverInterruptReasons;
  return std::find(reasons.begin(), reasons.end(), reason) != reasons.end();
}

std::vector<std::pair<ir::FlagId, bool>> PlanIndex::macroFinal(std::string_view macro) const {
  std::vector<std::pair<ir::FlagId, bool>> literals;
  auto found = macros_.find(std::string(macro));
  if (found == macros_.end()) return literals;
  program_.forEachLiteral(program_.nodes[program_.macros[found->second].root].final,
                          [&](ir::FlagId flag, bool value) { literals.emplace_back(flag, value); });
  return literals;
}

PlanIndex::NodeInfo PlanIndex::resolve(std::string_view path) const {
  NodeInfo info;
  if (program_.mission == ir::kNone) return info;
  std::size_t slash = path.find('/');
  if (path.substr(0, slash) != program_.str(program_.nodes[program_.mission].name)) return info;
  ir::NodeId node = program_.mission;
  while (slash != std::string_view::npos) {
    std::size_t begin = slash + 1;
    slash = path.find('/', begin);
    std::string_view segment =
        path.substr(begin, slash == std::string_view::npos ? slash : slash - begin);
    ir::NodeId next = ir::kNone;
    for (ir::NodeId c = program_.nodes[node].firstChild; c != ir::kNone;
         c = program_.nodes[c].nextSibling) {
      if (program_.str(program_.nodes[c].name) == segment) {
        next = c;
        break;
      }
    }
    if (next == ir::kNone) {
      // A macro instance: the macro's name, numbered `#k` among its siblings.
      std::string_view base = segment.substr(0, segment.find('#'));
      auto macro = macros_.find(std::string(base));
      if (macro == macros_.end()) return NodeInfo{};
      next = program_.macros[macro->second].root;
      info.inMacro = true;
    }
    node = next;
  }
  const ir::Node& n = program_.nodes[node];
  if (!ir::isLeaf(n.kind)) {
    info.role = Role::Composite;
  } else {
    info.operation = program_.calls[n.call].operation;
    info.role = operationRole_[info.operation];
  }
  return info;
}

// ---------------------------------------------------------------- classification

TrialObserver::TrialObserver(const PlanIndex& index)
    : index_(index), judge_(index.usefulnessRules()), flags_(index.program().flags.size(), false) {
  const ir::Program& program = index.program();
  for (ir::FlagId f = 0; f < program.flags.size(); ++f) flags_[f] = program.flags[f].initial;
  if (program.mission != ir::kNone) missionNode_ = program.str(program.nodes[program.mission].name);
}

std::optional<std::uint32_t> TrialObserver::retryKey(const PlanIndex::NodeInfo& node) const {
  if (index_.namedModules())
    return node.role == PlanIndex::Role::PathPlanner ? std::optional<std::uint32_t>(0)
                                                     : std::nullopt;
  if (node.role == PlanIndex::Role::Composite || node.role == PlanIndex::Role::Unknown)
    return std::nullopt;
  return node.operation;
}

std::optional<std::uint32_t> TrialObserver::stepKey(const PlanIndex::NodeInfo& node) const {
  if (index_.namedModules())
    return node.role == PlanIndex::Role::Driver ? std::optional<std::uint32_t>(0) : std::nullopt;
  return retryKey(node);
}

const PlanIndex::NodeInfo& TrialObserver::info(const std::string& path) {
  auto found = infoCache_.find(path);
  if (found != infoCache_.end()) return found->second;
  return infoCache_.emplace(path, index_.resolve(path)).first->second;
}

void TrialObserver::closeInstance(const std::string& path) {
  for (std::size_t i = open_.size(); i-- > 0;) {
    if (open_[i].path != path) continue;
    bool achieved = false;
    for (const auto& [flag, value] : open_[i].goals) achieved |= flags_[flag] == value;
    if (achieved && !frozen_)
      sinceSuccess_.reset();  // a repair that reached a goal: the plan went on
    open_.erase(open_.begin() + static_cast<std::ptrdiff_t>(i));
    return;
  }
}

void TrialObserver::event(const TraceEvent& e) {
  judge_.event(e);
  // The first node event after a replan is the new instance's.
  bool nodeEvent = e.kind == EventKind::Start || e.kind == EventKind::Success ||
                   e.kind == EventKind::Skip || e.kind == EventKind::Failure;
  if (nodeEvent && !open_.empty() && !open_.back().opened &&
      usefulness::isInstance(e.node, open_.back().path)) {
    open_.back().path = e.node;
    open_.back().opened = true;
    open_.back().started = e.t;
  }
  switch (e.kind) {
    case EventKind::Flag: {
      std::optional<ir::FlagId> flag = index_.flag(e.flag);
      if (!flag) break;
      flags_[*flag] = e.value;
      if (e.value && index_.terminal(*flag) && !frozen_) {
        // Nothing after a collision repairs it: the cause is what fails next.
        frozen_ = true;
        sinceSuccess_.reset();
      }
      break;
    }
    case EventKind::Start:
      break;
    case EventKind::Success:
    case EventKind::Skip: {
      const PlanIndex::NodeInfo& node = info(e.node);
      // Progress of the skeleton plan; inside a macro, only a pick that
      // reaches one of its goals counts (closeInstance).
      if (!frozen_ && !node.inMacro) sinceSuccess_.reset();
      if (std::optional<std::uint32_t> key = retryKey(node))
        retry_ |= planFailedThenReplanned_.contains(*key);
      if (std::optional<std::uint32_t> key = stepKey(node); key && node.inMacro)
        stepByStep_ |= driveInterruptedThenReplanned_.contains(*key);
      closeInstance(e.node);
      break;
    }
    case EventKind::Failure: {
      const PlanIndex::NodeInfo& node = info(e.node);
      bool leaf = node.role != PlanIndex::Role::Composite && node.role != PlanIndex::Role::Unknown;
      if (leaf && !sinceSuccess_) sinceSuccess_ = FailureMark{e.node, e.reason};
      if (std::optional<std::uint32_t> key = retryKey(node); key && e.reason == "operation")
        planFailed_.insert(*key);
      if (std::optional<std::uint32_t> key = stepKey(node); key && index_.interruptReason(e.reason))
        driveInterrupted_.insert(*key);
      closeInstance(e.node);
      break;
    }
    case EventKind::Replan: {
      ++picks_;
      ++macros_[e.macro].inserted;
      planFailedThenReplanned_.insert(planFailed_.begin(), planFailed_.end());
      driveInterruptedThenReplanned_.insert(driveInterrupted_.begin(), driveInterrupted_.end());
      OpenInstance instance;
      instance.path = e.node + "/" + e.macro;
      instance.macro = e.macro;
      // A regression step chose the macro for the unmet preconditions it
      // reaches, which its `final` names; the other steps for the node's goals.
      if (e.step == "regression") {
        instance.goals = index_.macroFinal(e.macro);
      } else {
        for (const std::string& goal : e.goals) {
          bool negated = !goal.empty() && goal[0] == '!';
          std::optional<ir::FlagId> flag = index_.flag(negated ? goal.substr(1) : goal);
          if (flag) instance.goals.emplace_back(*flag, !negated);
        }
      }
      instance.started = e.t;
      open_.push_back(std::move(instance));
      break;
    }
    case EventKind::ReplanFailed:
      lastReplanFailedNode_ = e.node;
      lastReplanFailedWhy_ = e.why;
      break;
    case EventKind::PlannerWait:
      break;
    case EventKind::Mission:
      missionSeen_ = true;
      success_ = e.success;
      cut_ = e.reason;
      end_ = e.t;
      break;
  }
}

void TrialObserver::fill(TrialRecord& record) const {
  record.success = success_;
  record.cut = cut_;
  record.missionTimeMs = end_;
  record.retry = retry_;
  record.stepByStep = stepByStep_;
  record.picks = picks_;
  record.macros = macros_;
  std::vector<std::pair<Millis, Millis>> intervals;
  for (const usefulness::Verdict& verdict : judge_.verdicts()) {
    bool random = verdict.step == "random";
    record.randomPicks += random;
    record.choices.emplace_back(verdict.node, verdict.macro);
    if (verdict.useful) continue;
    ++record.macros[verdict.macro].useless;
    ++record.uselessPicks;
    record.uselessRandomPicks += random;
    intervals.emplace_back(verdict.started, verdict.ended);
  }
  // Useless instances nest (a macro repaired inside a macro): count time once.
  std::sort(intervals.begin(), intervals.end());
  Millis total = 0, coveredUntil = -1;
  for (const auto& [from, to] : intervals) {
    Millis begin = std::max(from, coveredUntil);
    if (to > begin) total += to - begin;
    coveredUntil = std::max(coveredUntil, to);
  }
  record.uselessTimeMs = total;
  if (success_) return;
  if (sinceSuccess_) {
    record.failureNode = sinceSuccess_->node;
    record.failureReason = sinceSuccess_->reason;
  } else if (!lastReplanFailedNode_.empty()) {
    record.failureNode = lastReplanFailedNode_;
    record.failureReason = lastReplanFailedWhy_;
  } else {
    record.failureNode = missionNode_;
    record.failureReason = cut_.empty() ? "exhausted" : cut_;
  }
}

// ---------------------------------------------------------------- trials

namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

}  // namespace

std::uint64_t trialSeed(std::uint64_t experimentSeed, std::uint64_t trial) {
  // Not symmetric in its arguments: seed 0 trial 1 and seed 1 trial 0 differ.
  return splitmix64(splitmix64(experimentSeed) ^ (trial * 0xd1b54a32d192ed03ull + 1));
}

std::vector<Point> simplify(const std::vector<Point>& points, double tolerance) {
  if (points.size() <= 2) return points;
  std::vector<bool> keep(points.size(), false);
  keep.front() = keep.back() = true;
  std::vector<std::pair<std::size_t, std::size_t>> stack{{0, points.size() - 1}};
  while (!stack.empty()) {
    auto [first, last] = stack.back();
    stack.pop_back();
    double ax = points[first].x, ay = points[first].y;
    double dx = points[last].x - ax, dy = points[last].y - ay;
    double length = std::hypot(dx, dy);
    double worst = -1;
    std::size_t worstAt = first;
    for (std::size_t i = first + 1; i < last; ++i) {
      double px = points[i].x - ax, py = points[i].y - ay;
      double distance = length > 1e-9 ? std::abs(dx * py - dy * px) / length : std::hypot(px, py);
      if (distance > worst) {
        worst = distance;
        worstAt = i;
      }
    }
    if (worst > tolerance) {
      keep[worstAt] = true;
      stack.emplace_back(first, worstAt);
      stack.emplace_back(worstAt, last);
    }
  }
  std::vector<Point> kept;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (keep[i]) kept.push_back(points[i]);
  }
  return kept;
}

void keepMemoryBetweenTrials() {
#if defined(__GLIBC__)
  // Blocks up to 32 MiB come from the heap rather than from their own
  // mappings, the heap grows 16 MiB at a time, and it is not trimmed until
  // 64 MiB at its top are free.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TOP_PAD, 16 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
#endif
}

namespace {

// Keeps, per node path, the failures of one trial with the flags that held
// then. A node halted by its ancestor (`aborted`) did not fail of its own.
class FailureRecorder : public TraceSink {
 public:
  FailureRecorder(const ir::Program& program, runtime::FailureModel& into) : into_(into) {
    into_.trials = 1;
    for (const ir::Flag& flag : program.flags) flags_[std::string(program.str(flag.name))] = false;
  }
  void event(const TraceEvent& e) override {
    if (e.kind == EventKind::Flag) {
      flags_[e.flag] = e.value;
    } else if (e.kind == EventKind::Failure && e.reason != "aborted") {
      runtime::NodeFailures& node = into_.nodes[e.node];
      ++node.failed;
      ++node.reasons[e.reason];
      for (const auto& [name, value] : flags_) {
        if (value) ++node.flagsTrue[name];
      }
    }
  }

 private:
  runtime::FailureModel& into_;
  std::map<std::string, bool> flags_;
};

}  // namespace

void learnFailures(const std::vector<TrialRecord>& records, runtime::FailureModel& model) {
  for (const TrialRecord& r : records) {
    ++model.trials;
    for (const auto& [path, failures] : r.failures.nodes) {
      runtime::NodeFailures& node = model.nodes[path];
      node.failed += failures.failed;
      for (const auto& [reason, n] : failures.reasons) node.reasons[reason] += n;
      for (const auto& [flag, n] : failures.flagsTrue) node.flagsTrue[flag] += n;
    }
  }
}

TrialRecord runTrial(const ir::Program& program, const PlanIndex& index,
                     const WorldFactory& makeWorld, const TrialSpec& spec) {
  auto wallStart = std::chrono::steady_clock::now();
  TrialRecord record;
  record.strategy = spec.strategy;
  record.index = spec.index;
  record.seed = trialSeed(spec.experimentSeed, spec.index);
  record.point = spec.point;

  std::unique_ptr<runtime::Planner> planner =
      runtime::makePlanner(spec.strategy, program, spec.planners);
  std::unique_ptr<runtime::World> world = makeWorld(spec);
  if (!world)
    throw runtime::WorldError("the world could not be made for trial " +
                              std::to_string(spec.index));
  TrialObserver observer(index);
  FailureRecorder recorder(program, record.failures);
  TraceFanout sinks;
  sinks.add(&observer);
  if (spec.learn) sinks.add(&recorder);
  runtime::RunOptions options;
  options.plannerLatencyMs = spec.plannerLatencyMs;
  options.predictBudget = spec.predictBudget;
  options.predictModel = spec.predictModel;
  options.seed = record.seed;
  options.tickMs = spec.tickMs;
  options.maxReplans = spec.maxReplans;
  options.maxTimeMs = spec.maxTimeMs;
  runtime::RunResult result = runtime::runMission(program, *world, *planner, options, &sinks);
  observer.fill(record);
  record.plannerSeconds = result.plannerSeconds;
  record.plannerWaitMs = result.plannerWaitMs;
  record.prediction = result.prediction;

  if (const runtime::Observable* seen = world->observable()) {
    record.observed = true;
    std::optional<runtime::MapPoint> collision = seen->collision();
    record.collided = collision.has_value();
    std::vector<runtime::PathSample> samples = seen->trajectory();
    std::vector<Point> path;
    path.reserve(samples.size());
    for (const runtime::PathSample& s : samples) {
      path.push_back({static_cast<float>(s.truth.x), static_cast<float>(s.truth.y)});
    }
    record.trajectory = simplify(path, 0.03);
    if (!record.success) {
      std::string_view region = seen->regionOf(collision ? *collision : seen->truePosition());
      record.failureRegion = region.empty() ? "outside" : std::string(region);
    }
  }
  record.wallSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();
  return record;
}

// ---------------------------------------------------------------- statistics

Interval wilson95(std::uint64_t successes, std::uint64_t trials) {
  if (trials == 0) return {0, 1};
  constexpr double z = 1.959963984540054;
  double n = static_cast<double>(trials);
  double p = static_cast<double>(successes) / n;
  double denominator = 1 + z * z / n;
  double centre = (p + z * z / (2 * n)) / denominator;
  double half = z / denominator * std::sqrt(p * (1 - p) / n + z * z / (4 * n * n));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

namespace {

std::optional<double> median(std::vector<Millis> values) {
  if (values.empty()) return std::nullopt;
  std::sort(values.begin(), values.end());
  std::size_t mid = values.size() / 2;
  double m = values.size() % 2 == 1 ? static_cast<double>(values[mid])
                                    : (static_cast<double>(values[mid - 1]) + values[mid]) / 2;
  return m / 1000;
}

double share(double part, double whole) {
  return whole > 0 ? part / whole : 0;
}

// Pairs the k-th pick at a node in one run with the k-th pick at the same
// node in the other (docs/experiment.md, "Choosing differently"): how many
// pairs there are, and in how many the macros differ.
std::pair<std::uint64_t, std::uint64_t> compareChoices(
    const std::vector<std::pair<std::string, std::string>>& mine,
    const std::vector<std::pair<std::string, std::string>>& theirs) {
  std::map<std::string, std::vector<const std::string*>> theirsByNode;
  for (const auto& [node, macro] : theirs) theirsByNode[node].push_back(&macro);
  std::map<std::string, std::size_t> seen;
  std::uint64_t paired = 0, different = 0;
  for (const auto& [node, macro] : mine) {
    std::size_t k = seen[node]++;
    auto other = theirsByNode.find(node);
    if (other == theirsByNode.end() || k >= other->second.size()) continue;
    ++paired;
    different += *other->second[k] != macro;
  }
  return {paired, different};
}

StrategySummary summarizeOne(const std::string& name, std::vector<const TrialRecord*>& trials) {
  // Index order makes the floating-point sums independent of thread timing.
  std::sort(trials.begin(), trials.end(),
            [](const TrialRecord* a, const TrialRecord* b) { return a->index < b->index; });
  StrategySummary s;
  s.name = name;
  std::vector<Millis> successTimes, allTimes;
  for (const TrialRecord* t : trials) {
    ++s.trials;
    allTimes.push_back(t->missionTimeMs);
    s.missionTimeMs += t->missionTimeMs;
    s.picks += static_cast<std::uint64_t>(t->picks);
    s.uselessPicks += static_cast<std::uint64_t>(t->uselessPicks);
    s.randomPicks += static_cast<std::uint64_t>(t->randomPicks);
    s.uselessRandomPicks += static_cast<std::uint64_t>(t->uselessRandomPicks);
    s.uselessTimeMs += t->uselessTimeMs;
    s.plannerSeconds += t->plannerSeconds;
    s.wallSeconds += t->wallSeconds;
    s.plannerWaitS += static_cast<double>(t->plannerWaitMs) / 1000;
    s.prediction.made += t->prediction.made;
    s.prediction.used += t->prediction.used;
    s.prediction.discarded += t->prediction.discarded;
    s.maxTimeCuts += t->cut == "max_time";
    s.collisions += t->collided;
    s.observed |= t->observed;
    for (const auto& [macro, use] : t->macros) {
      MacroSummary& m = s.macros[macro];
      m.inserted += static_cast<std::uint64_t>(use.inserted);
      m.useless += static_cast<std::uint64_t>(use.useless);
      m.inSuccesses += t->success && use.inserted > 0;
    }
    if (t->success) {
      ++s.successes;
      successTimes.push_back(t->missionTimeMs);
      if (t->retry && t->stepByStep) {
        ++s.both;
      } else if (t->retry) {
        ++s.retry;
      } else if (t->stepByStep) {
        ++s.stepByStep;
      } else {
        ++s.none;
      }
    } else {
      if (!t->failureRegion.empty()) ++s.failuresByRegion[t->failureRegion];
      ++s.failuresByNode[t->failureNode][t->failureReason];
    }
  }
  s.successRate = share(static_cast<double>(s.successes), static_cast<double>(s.trials));
  s.successCi95 = wilson95(s.successes, s.trials);
  s.uselessPickShare = share(static_cast<double>(s.uselessPicks), static_cast<double>(s.picks));
  s.uselessRandomPickShare =
      share(static_cast<double>(s.uselessRandomPicks), static_cast<double>(s.randomPicks));
  s.uselessTimeShare =
      share(static_cast<double>(s.uselessTimeMs), static_cast<double>(s.missionTimeMs));
  s.medianMissionTimeS = median(std::move(successTimes));
  s.medianMissionTimeAllS = median(std::move(allTimes));
  if (s.trials > 0) s.plannerWaitS /= static_cast<double>(s.trials);
  s.predictionHitRate = share(static_cast<double>(s.prediction.used), static_cast<double>(s.picks));
  return s;
}

}  // namespace

std::vector<StrategySummary> summarize(const std::vector<std::string>& strategies,
                                       std::vector<TrialRecord> records) {
  std::vector<std::string> order = strategies;
  for (const TrialRecord& r : records) {
    if (std::find(order.begin(), order.end(), r.strategy) == order.end())
      order.push_back(r.strategy);
  }
  std::vector<StrategySummary> summaries;
  std::vector<std::map<std::uint64_t, const TrialRecord*>> byTrial;
  for (const std::string& name : order) {
    std::vector<const TrialRecord*> trials;
    for (const TrialRecord& r : records) {
      if (r.strategy == name) trials.push_back(&r);
    }
    summaries.push_back(summarizeOne(name, trials));
    byTrial.emplace_back();
    for (const TrialRecord* r : trials) byTrial.back().emplace(r->index, r);
  }
  for (std::size_t a = 0; a < summaries.size(); ++a) {
    for (std::size_t b = 0; b < summaries.size(); ++b) {
      if (a == b) continue;
      StrategySummary::ChoiceComparison comparison;
      comparison.other = summaries[b].name;
      for (const auto& [index, mine] : byTrial[a]) {
        auto theirs = byTrial[b].find(index);
        if (theirs == byTrial[b].end()) continue;
        auto [paired, different] = compareChoices(mine->choices, theirs->second->choices);
        comparison.pairedPicks += paired;
        comparison.differentPicks += different;
      }
      comparison.share = share(static_cast<double>(comparison.differentPicks),
                               static_cast<double>(comparison.pairedPicks));
      summaries[a].choosingDifferently.push_back(std::move(comparison));
    }
  }
  return summaries;
}

nlohmann::ordered_json summaryJson(const std::vector<StrategySummary>& summaries) {
  nlohmann::ordered_json strategies = nlohmann::ordered_json::object();
  for (const StrategySummary& s : summaries) {
    nlohmann::ordered_json j;
    j["trials"] = s.trials;
    j["successes"] = s.successes;
    j["failures"] = s.trials - s.successes;
    j["success_rate"] = s.successRate;
    j["success_ci95"] = {s.successCi95.low, s.successCi95.high};
    j["max_time_cuts"] = s.maxTimeCuts;
    // Figures of a world that shows its runs (the hallway); absent otherwise.
    if (s.observed) {
      j["collisions"] = s.collisions;
      j["failures_by_region"] = s.failuresByRegion;
    }
    j["failures_by_node"] = s.failuresByNode;
    j["success_classes"] = {
        {"retry", s.retry}, {"step_by_step", s.stepByStep}, {"both", s.both}, {"none", s.none}};
    j["picks"] = s.picks;
    j["useless_picks"] = s.uselessPicks;
    j["useless_pick_share"] = s.uselessPickShare;
    j["random_picks"] = s.randomPicks;
    j["useless_random_picks"] = s.uselessRandomPicks;
    j["useless_random_pick_share"] = s.uselessRandomPickShare;
    nlohmann::ordered_json different = nlohmann::ordered_json::object();
    for (const auto& c : s.choosingDifferently) {
      different[c.other] = {
          {"paired_picks", c.pairedPicks}, {"different", c.differentPicks}, {"share", c.share}};
    }
    j["choosing_differently"] = std::move(different);
    j["useless_time_s"] = static_cast<double>(s.uselessTimeMs) / 1000;
    j["mission_time_s"] = static_cast<double>(s.missionTimeMs) / 1000;
    j["useless_time_share"] = s.uselessTimeShare;
    j["median_mission_time_s"] =
        s.medianMissionTimeS ? nlohmann::ordered_json(*s.medianMissionTimeS) : nullptr;
    j["median_mission_time_all_s"] =
        s.medianMissionTimeAllS ? nlohmann::ordered_json(*s.medianMissionTimeAllS) : nullptr;
    nlohmann::ordered_json macros = nlohmann::ordered_json::object();
    for (const auto& [name, m] : s.macros)
      macros[name] = {
          {"inserted", m.inserted}, {"useless", m.useless}, {"in_successes", m.inSuccesses}};
    j["macros"] = std::move(macros);
    j["planner_time_s"] = s.plannerSeconds;
    j["wall_time_s"] = s.wallSeconds;
    j["planner_wait_s"] = s.plannerWaitS;
    j["prediction"] = {{"made", s.prediction.made},
                       {"used", s.prediction.used},
                       {"discarded", s.prediction.discarded},
                       {"hit_rate", s.predictionHitRate}};
    strategies[s.name] = std::move(j);
  }
  nlohmann::ordered_json document;
  document["strategies"] = std::move(strategies);
  return document;
}

std::vector<SummaryRow> summaryRows(const std::vector<StrategySummary>& summaries) {
  auto percent = [](double v) { return fmt::format("{:.1f}%", 100 * v); };
  std::vector<SummaryRow> rows;
  auto row = [&](std::string label, auto cell) {
    std::vector<std::string> cells;
    for (const StrategySummary& s : summaries) cells.push_back(cell(s));
    rows.push_back({std::move(label), std::move(cells)});
  };
  auto ofSuccesses = [&](std::uint64_t n, const StrategySummary& s) {
    return fmt::format("{} ({})", n, percent(share(double(n), double(s.successes))));
  };
  row("trials", [](const StrategySummary& s) { return std::to_string(s.trials); });
  row("successes", [&](const StrategySummary& s) {
    return fmt::format("{} ({})", s.successes, percent(s.successRate));
  });
  row("95% interval", [&](const StrategySummary& s) {
    return fmt::format("{} - {}", percent(s.successCi95.low), percent(s.successCi95.high));
  });
  row("max-time cuts", [](const StrategySummary& s) { return std::to_string(s.maxTimeCuts); });
  row("retry only", [&](const StrategySummary& s) { return ofSuccesses(s.retry, s); });
  row("step by step only", [&](const StrategySummary& s) { return ofSuccesses(s.stepByStep, s); });
  row("both", [&](const StrategySummary& s) { return ofSuccesses(s.both, s); });
  row("neither", [&](const StrategySummary& s) { return ofSuccesses(s.none, s); });
  row("picks", [](const StrategySummary& s) { return std::to_string(s.picks); });
  row("useless picks", [&](const StrategySummary& s) {
    return fmt::format("{} ({})", s.uselessPicks, percent(s.uselessPickShare));
  });
  row("useless random picks", [&](const StrategySummary& s) {
    return fmt::format("{} of {} ({})", s.uselessRandomPicks, s.randomPicks,
                       percent(s.uselessRandomPickShare));
  });
  for (const StrategySummary& other : summaries) {
    row(fmt::format("choosing unlike {}", other.name), [&](const StrategySummary& s) {
      for (const auto& c : s.choosingDifferently) {
        if (c.other == other.name)
          return fmt::format("{} of {} ({})", c.differentPicks, c.pairedPicks, percent(c.share));
      }
      return std::string("-");
    });
  }
  row("useless time", [&](const StrategySummary& s) {
    return fmt::format("{:.1f} s ({})", double(s.uselessTimeMs) / 1000,
                       percent(s.uselessTimeShare));
  });
  row("median time (successes)", [](const StrategySummary& s) {
    return s.medianMissionTimeS ? fmt::format("{:.1f} s", *s.medianMissionTimeS) : std::string("-");
  });
  row("planner time",
      [](const StrategySummary& s) { return fmt::format("{:.3f} s", s.plannerSeconds); });
  row("wall time", [](const StrategySummary& s) { return fmt::format("{:.1f} s", s.wallSeconds); });
  // Only where a planner took time or worked ahead, which keeps the other summaries as they were.
  bool ahead = std::any_of(summaries.begin(), summaries.end(), [](const StrategySummary& s) {
    return s.plannerWaitS > 0 || s.prediction.made > 0;
  });
  if (ahead) {
    row("planner wait",
        [](const StrategySummary& s) { return fmt::format("{:.2f} s per trial", s.plannerWaitS); });
    row("prepared: used, discarded", [&](const StrategySummary& s) {
      return fmt::format("{} of {}, {} ({} of picks)", s.prediction.used, s.prediction.made,
                         s.prediction.discarded, percent(s.predictionHitRate));
    });
  }
  return rows;
}

std::string summaryText(const std::vector<StrategySummary>& summaries) {
  std::vector<SummaryRow> rows = summaryRows(summaries);

  std::size_t labelWidth = 0;
  for (const auto& [label, cells] : rows) labelWidth = std::max(labelWidth, label.size());
  std::vector<std::size_t> widths;
  for (const StrategySummary& s : summaries) widths.push_back(s.name.size());
  for (const auto& [label, cells] : rows) {
    for (std::size_t i = 0; i < cells.size(); ++i) widths[i] = std::max(widths[i], cells[i].size());
  }
  std::string out = fmt::format("{:<{}}", "", labelWidth);
  for (std::size_t i = 0; i < summaries.size(); ++i)
    out += fmt::format("  {:>{}}", summaries[i].name, widths[i]);
  out += '\n';
  for (const auto& [label, cells] : rows) {
    out += fmt::format("{:<{}}", label, labelWidth);
    for (std::size_t i = 0; i < cells.size(); ++i)
      out += fmt::format("  {:>{}}", cells[i], widths[i]);
    out += '\n';
  }
  for (const StrategySummary& s : summaries) {
    if (s.trials == s.successes) continue;
    out += fmt::format("\n{}: failures by node (and reason)\n", s.name);
    std::vector<std::pair<std::uint64_t, std::string>> nodes;
    for (const auto& [node, reasons] : s.failuresByNode) {
      std::uint64_t n = 0;
      for (const auto& [reason, count] : reasons) n += count;
      nodes.emplace_back(n, node);
    }
    std::sort(nodes.begin(), nodes.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    for (const auto& [n, node] : nodes) {
      std::string reasons;
      for (const auto& [reason, count] : s.failuresByNode.at(node))
        reasons += fmt::format("{}{} {}", reasons.empty() ? "" : ", ", reason, count);
      out += fmt::format("  {:>6}  {}  ({})\n", n, node, reasons);
    }
  }
  for (const StrategySummary& s : summaries) {
    if (s.macros.empty()) continue;
    std::size_t width = std::string_view("macro").size();
    for (const auto& [name, m] : s.macros) width = std::max(width, name.size());
    out += fmt::format("\n{}: macros\n  {:<{}}  {:>8}  {:>8}  {:>12}\n", s.name, "macro", width,
                       "inserted", "useless", "in successes");
    for (const auto& [name, m] : s.macros)
      out += fmt::format("  {:<{}}  {:>8}  {:>8}  {:>12}\n", name, width, m.inserted, m.useless,
                         m.inSuccesses);
  }
  // What only a world that shows its runs gives (the hallway).
  bool observed = std::any_of(summaries.begin(), summaries.end(),
                              [](const StrategySummary& s) { return s.observed; });
  if (observed) {
    out += "\nthe world's figures\n";
    for (const StrategySummary& s : summaries) {
      out += fmt::format("{}: collisions {}; failures by region", s.name, s.collisions);
      if (s.failuresByRegion.empty()) out += " -";
      for (const auto& [region, n] : s.failuresByRegion) out += fmt::format("  {} {}", region, n);
      out += '\n';
    }
  }
  return out;
}

// ---------------------------------------------------------------- sweeps

std::size_t Sweep::points() const {
  std::size_t n = 1;
  for (const SweepParameter& p : parameters) n *= p.values.size();
  return n;
}

std::vector<std::pair<std::string, std::string>> Sweep::point(std::size_t p) const {
  std::vector<std::pair<std::string, std::string>> values(parameters.size());
  for (std::size_t i = parameters.size(); i-- > 0;) {
    std::size_t count = parameters[i].values.size();
    values[i] = {parameters[i].name, parameters[i].values[p % count]};
    p /= count;
  }
  return values;
}

SweepParameter parseSetting(const std::string& text) {
  std::size_t equals = text.find('=');
  SweepParameter parameter;
  parameter.name = text.substr(0, equals);
  auto isNameChar = [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  };
  if (equals == std::string::npos || parameter.name.empty() ||
      !std::all_of(parameter.name.begin(), parameter.name.end(), isNameChar))
    throw std::invalid_argument(
        fmt::format("expects NAME=V1,V2,... with a NAME of letters, digits and `_`, such as "
                    "`look_ahead=0.6,0.75`, found `{}`",
                    text));
  std::string rest = text.substr(equals + 1);
  std::size_t begin = 0;
  for (;;) {
    std::size_t comma = rest.find(',', begin);
    std::string value = rest.substr(begin, comma == std::string::npos ? comma : comma - begin);
    if (value.empty())
      throw std::invalid_argument(
          fmt::format("`{}` has an empty value in `{}`", parameter.name, text));
    if (std::find(parameter.values.begin(), parameter.values.end(), value) !=
        parameter.values.end())
      throw std::invalid_argument(
          fmt::format("`{}` is given the value `{}` twice", parameter.name, value));
    parameter.values.push_back(std::move(value));
    if (comma == std::string::npos) break;
    begin = comma + 1;
  }
  return parameter;
}

std::vector<PointSummary> summarizePoints(const std::vector<std::string>& strategies,
                                          const Sweep& sweep,
                                          const std::vector<TrialRecord>& records) {
  std::vector<std::vector<TrialRecord>> byPoint(sweep.points());
  for (const TrialRecord& r : records) {
    if (r.point < byPoint.size()) byPoint[r.point].push_back(r);
  }
  std::vector<PointSummary> points;
  for (std::size_t p = 0; p < byPoint.size(); ++p)
    points.push_back({sweep.point(p), summarize(strategies, std::move(byPoint[p]))});
  return points;
}

nlohmann::ordered_json pointsJson(const std::vector<PointSummary>& points) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const PointSummary& point : points) {
    nlohmann::ordered_json parameters = nlohmann::ordered_json::object();
    for (const auto& [name, value] : point.parameters) parameters[name] = value;
    nlohmann::ordered_json j;
    j["parameters"] = std::move(parameters);
    j["strategies"] = summaryJson(point.strategies)["strategies"];
    list.push_back(std::move(j));
  }
  nlohmann::ordered_json document;
  document["points"] = std::move(list);
  return document;
}

std::string pointLabel(const std::vector<std::pair<std::string, std::string>>& parameters) {
  std::string label;
  for (const auto& [name, value] : parameters)
    label += fmt::format("{}{}={}", label.empty() ? "" : " ", name, value);
  return label;
}

std::string pointsText(const std::vector<PointSummary>& points) {
  std::string out = "the sweep: success [95% interval] and median time of the successes\n";
  for (std::size_t p = 0; p < points.size(); ++p) {
    out += fmt::format("  {:>3}  {}\n", p + 1, pointLabel(points[p].parameters));
    for (const StrategySummary& s : points[p].strategies) {
      out += fmt::format(
          "         {:<12} {:5.1f}% [{:.1f}, {:.1f}]  {}\n", s.name, 100 * s.successRate,
          100 * s.successCi95.low, 100 * s.successCi95.high,
          s.medianMissionTimeS ? fmt::format("{:.1f} s", *s.medianMissionTimeS) : std::string("-"));
    }
  }
  for (std::size_t p = 0; p < points.size(); ++p) {
    out += fmt::format("\n== point {}: {}\n", p + 1, pointLabel(points[p].parameters));
    out += summaryText(points[p].strategies);
  }
  return out;
}

// ---------------------------------------------------------------- shard files

std::string planDigest(const ir::Program& program) {
  // FNV-1a, 64 bits, over the checked IR: the plan and every macro it
  // imported, without file names or positions.
  std::uint64_t hash = 0xcbf29ce484222325ull;
  for (unsigned char c : ir::writeProgramJson(program)) {
    hash ^= c;
    hash *= 0x100000001b3ull;
  }
  return fmt::format("fnv1a64:{:016x}", hash);
}

namespace {

// Version 2 added the sweep (`parameters`, a record's `point`), `observed`
// and `macros`; version 1 files still read.
constexpr int kShardFormatVersion = 2;
// Ten thousand kilometres: a trajectory point beyond is no robot's.
constexpr long kMaxTrajectoryCm = 1'000'000'000;

nlohmann::ordered_json recordJson(const TrialRecord& r) {
  nlohmann::ordered_json j;
  j["strategy"] = r.strategy;
  j["trial"] = r.index;
  j["point"] = r.point;
  j["seed"] = r.seed;
  j["success"] = r.success;
  j["cut"] = r.cut;
  j["mission_time_ms"] = r.missionTimeMs;
  j["failure_node"] = r.failureNode;
  j["failure_reason"] = r.failureReason;
  j["failure_region"] = r.failureRegion;
  j["observed"] = r.observed;
  j["collided"] = r.collided;
  j["retry"] = r.retry;
  j["step_by_step"] = r.stepByStep;
  j["picks"] = r.picks;
  j["useless_picks"] = r.uselessPicks;
  j["random_picks"] = r.randomPicks;
  j["useless_random_picks"] = r.uselessRandomPicks;
  j["useless_time_ms"] = r.uselessTimeMs;
  nlohmann::ordered_json choices = nlohmann::ordered_json::array();
  for (const auto& [node, macro] : r.choices) choices.push_back({node, macro});
  j["choices"] = std::move(choices);
  j["planner_s"] = r.plannerSeconds;
  j["wall_s"] = r.wallSeconds;
  // Only where the planner took time or worked ahead: other files stay as they were.
  if (r.plannerWaitMs > 0 || r.prediction.made > 0) {
    j["planner_wait_ms"] = r.plannerWaitMs;
    j["prediction"] = {r.prediction.made, r.prediction.used, r.prediction.discarded};
  }
  nlohmann::ordered_json macros = nlohmann::ordered_json::object();
  for (const auto& [name, use] : r.macros) macros[name] = {use.inserted, use.useless};
  j["macros"] = std::move(macros);
  // Centimetres as integers keep the files small.
  std::vector<long> cm;
  cm.reserve(2 * r.trajectory.size());
  for (const Point& p : r.trajectory) {
    cm.push_back(std::lround(p.x * 100));
    cm.push_back(std::lround(p.y * 100));
  }
  j["trajectory_cm"] = std::move(cm);
  return j;
}

const nlohmann::json& field(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object()) throw std::runtime_error(where + ": not a JSON object");
  auto found = j.find(key);
  if (found == j.end()) throw std::runtime_error(where + ": missing key `" + key + "`");
  return *found;
}

std::runtime_error wrongType(const char* key, const std::string& where, const char* expected) {
  return std::runtime_error(where + ": `" + key + "` must be " + expected);
}

// JSON numbers are read strictly: an integer field takes no fraction, no
// exponent and nothing outside its range (no silent wrapping or rounding).
// `highName` says what the upper bound is, when it is not a plain limit.
std::int64_t integerIn(const nlohmann::json& value, const char* key, const std::string& where,
                       std::int64_t low, std::int64_t high, const char* highName = nullptr) {
  std::string range = fmt::format("a whole number from {} to {}", low, high);
  if (!value.is_number_integer()) throw wrongType(key, where, range.c_str());
  std::string shown = value.dump();
  bool tooHigh = value.is_number_unsigned() ? value.get<std::uint64_t>() > std::uint64_t(high)
                                            : value.get<std::int64_t>() > high;
  if (tooHigh && highName != nullptr)
    throw std::runtime_error(
        fmt::format("{}: `{}` is {}, beyond {} ({})", where, key, shown, highName, high));
  if (tooHigh || (!value.is_number_unsigned() && value.get<std::int64_t>() < low))
    throw std::runtime_error(
        fmt::format("{}: `{}` is {}, outside {} to {}", where, key, shown, low, high));
  return value.get<std::int64_t>();
}

std::int64_t integerField(const nlohmann::json& j, const char* key, const std::string& where,
                          std::int64_t low, std::int64_t high, const char* highName = nullptr) {
  return integerIn(field(j, key, where), key, where, low, high, highName);
}

std::uint64_t unsignedIn(const nlohmann::json& value, const char* key, const std::string& where,
                         std::uint64_t low, std::uint64_t high) {
  std::string range = fmt::format("a whole number from {} to {}", low, high);
  if (!value.is_number_integer() || (!value.is_number_unsigned() && value.get<std::int64_t>() < 0))
    throw wrongType(key, where, range.c_str());
  auto n = value.get<std::uint64_t>();
  if (n < low || n > high)
    throw std::runtime_error(
        fmt::format("{}: `{}` is {}, outside {} to {}", where, key, n, low, high));
  return n;
}

std::uint64_t unsignedField(const nlohmann::json& j, const char* key, const std::string& where,
                            std::uint64_t low = 0,
                            std::uint64_t high = std::numeric_limits<std::uint64_t>::max()) {
  return unsignedIn(field(j, key, where), key, where, low, high);
}

std::string stringField(const nlohmann::json& j, const char* key, const std::string& where) {
  const nlohmann::json& value = field(j, key, where);
  if (!value.is_string()) throw wrongType(key, where, "a string");
  return value.get<std::string>();
}

bool boolField(const nlohmann::json& j, const char* key, const std::string& where) {
  const nlohmann::json& value = field(j, key, where);
  if (!value.is_boolean()) throw wrongType(key, where, "true or false");
  return value.get<bool>();
}

double secondsField(const nlohmann::json& j, const char* key, const std::string& where) {
  const nlohmann::json& value = field(j, key, where);
  if (!value.is_number()) throw wrongType(key, where, "a number of seconds");
  double seconds = value.get<double>();
  if (!std::isfinite(seconds) || seconds < 0 || seconds > 1e9)
    throw std::runtime_error(
        fmt::format("{}: `{}` is {}, outside 0 to 1e9 seconds", where, key, value.dump()));
  return seconds;
}

TrialRecord parseRecord(const nlohmann::json& j, const ExperimentHeader& h, int version,
                        const std::string& where) {
  TrialRecord r;
  r.strategy = stringField(j, "strategy", where);
  if (std::find(h.strategies.begin(), h.strategies.end(), r.strategy) == h.strategies.end())
    throw std::runtime_error(
        fmt::format("{}: strategy `{}` is not among the file's `strategies`", where, r.strategy));
  r.index = unsignedField(j, "trial", where, 0, h.trials - 1);
  std::size_t points = h.sweep.points();
  if (version >= 2)
    r.point = static_cast<std::uint32_t>(unsignedField(j, "point", where, 0, points - 1));
  if ((r.point * h.trials + r.index) % h.shardCount != h.shardIndex - 1)
    throw std::runtime_error(
        fmt::format("{}: trial {}{} does not belong to shard {}/{}", where, r.index,
                    points > 1 ? fmt::format(" of point {}", r.point + 1) : std::string(),
                    h.shardIndex, h.shardCount));
  r.seed = unsignedField(j, "seed", where);
  if (r.seed != trialSeed(h.seed, r.index))
    throw std::runtime_error(
        fmt::format("{}: the seed of trial {} is not the one the experiment's seed {} gives", where,
                    r.index, h.seed));
  r.success = boolField(j, "success", where);
  r.cut = stringField(j, "cut", where);
  // The executor stops a trial at the first tick at or past --max-time.
  r.missionTimeMs = integerField(j, "mission_time_ms", where, 0, h.maxTimeMs + h.tickMs,
                                 "`max_time_ms` and one tick");
  r.failureNode = stringField(j, "failure_node", where);
  r.failureReason = stringField(j, "failure_reason", where);
  r.failureRegion = stringField(j, "failure_region", where);
  r.observed = version >= 2 ? boolField(j, "observed", where) : !r.failureRegion.empty();
  r.collided = boolField(j, "collided", where);
  r.retry = boolField(j, "retry", where);
  r.stepByStep = boolField(j, "step_by_step", where);
  constexpr std::int64_t kMaxInt = std::numeric_limits<int>::max();
  r.picks = static_cast<int>(integerField(j, "picks", where, 0, kMaxInt));
  r.uselessPicks = static_cast<int>(integerField(j, "useless_picks", where, 0, r.picks, "`picks`"));
  r.uselessTimeMs =
      integerField(j, "useless_time_ms", where, 0, r.missionTimeMs, "`mission_time_ms`");
  if (version >= 2) {
    r.randomPicks = static_cast<int>(integerField(j, "random_picks", where, 0, r.picks, "`picks`"));
    r.uselessRandomPicks = static_cast<int>(integerField(j, "useless_random_picks", where, 0,
                                                         std::min(r.randomPicks, r.uselessPicks),
                                                         "`random_picks` and `useless_picks`"));
    const nlohmann::json& choices = field(j, "choices", where);
    if (!choices.is_array() || choices.size() != static_cast<std::size_t>(r.picks))
      throw wrongType("choices", where, "an array of one [node, macro] pair per pick");
    for (const nlohmann::json& choice : choices) {
      if (!choice.is_array() || choice.size() != 2 || !choice[0].is_string() ||
          !choice[1].is_string())
        throw wrongType("choices", where, "an array of one [node, macro] pair per pick");
      r.choices.emplace_back(choice[0].get<std::string>(), choice[1].get<std::string>());
    }
  }
  r.plannerSeconds = secondsField(j, "planner_s", where);
  r.wallSeconds = secondsField(j, "wall_s", where);
  if (j.contains("planner_wait_ms"))
    r.plannerWaitMs =
        integerField(j, "planner_wait_ms", where, 0, r.missionTimeMs, "`mission_time_ms`");
  if (j.contains("prediction")) {
    const nlohmann::json& p = j["prediction"];
    if (!p.is_array() || p.size() != 3)
      throw wrongType("prediction", where, "an array [made, used, discarded]");
    r.prediction.made = static_cast<int>(integerIn(p[0], "prediction", where, 0, kMaxInt));
    r.prediction.used =
        static_cast<int>(integerIn(p[1], "prediction", where, 0, r.prediction.made));
    r.prediction.discarded = static_cast<int>(
        integerIn(p[2], "prediction", where, 0, r.prediction.made - r.prediction.used));
  }
  if (version >= 2) {
    const nlohmann::json& macros = field(j, "macros", where);
    const char* shape = "an object of macro names and [inserted, useless] pairs";
    if (!macros.is_object()) throw wrongType("macros", where, shape);
    for (const auto& [name, use] : macros.items()) {
      if (!use.is_array() || use.size() != 2) throw wrongType("macros", where, shape);
      MacroUse& m = r.macros[name];
      m.inserted = static_cast<int>(integerIn(use[0], "macros", where, 1, r.picks, "`picks`"));
      m.useless = static_cast<int>(
          integerIn(use[1], "macros", where, 0, m.inserted, "the macro's insertions"));
    }
  }
  const nlohmann::json& cm = field(j, "trajectory_cm", where);
  if (!cm.is_array()) throw wrongType("trajectory_cm", where, "an array of whole centimetres");
  if (cm.size() % 2 != 0) throw std::runtime_error(where + ": `trajectory_cm` has an odd length");
  r.trajectory.reserve(cm.size() / 2);
  for (std::size_t i = 0; i + 1 < cm.size(); i += 2) {
    auto x = integerIn(cm[i], "trajectory_cm", where, -kMaxTrajectoryCm, kMaxTrajectoryCm);
    auto y = integerIn(cm[i + 1], "trajectory_cm", where, -kMaxTrajectoryCm, kMaxTrajectoryCm);
    r.trajectory.push_back({static_cast<float>(x) / 100, static_cast<float>(y) / 100});
  }
  return r;
}

// How many units u < `units` have u % n == k - 1.
std::uint64_t unitsOfShard(std::uint64_t units, std::uint64_t k, std::uint64_t n) {
  return k - 1 < units ? (units - (k - 1) - 1) / n + 1 : 0;
}

// Lists at most `shown` items, then how many more there are.
std::string listed(const std::vector<std::string>& items, std::uint64_t total) {
  std::string out;
  for (const std::string& item : items) out += (out.empty() ? "" : "; ") + item;
  if (total > items.size()) out += fmt::format("; and {} more", total - items.size());
  return out;
}

}  // namespace

nlohmann::ordered_json shardJson(const ExperimentHeader& h,
                                 const std::vector<TrialRecord>& records) {
  nlohmann::ordered_json j;
  j["marie_experiment_shard"] = kShardFormatVersion;
  j["plan"] = h.plan;
  j["plan_digest"] = h.planDigest;
  j["world"] = h.world;
  j["strategies"] = h.strategies;
  j["seed"] = h.seed;
  j["trials"] = h.trials;
  j["max_time_ms"] = h.maxTimeMs;
  j["tick_ms"] = h.tickMs;
  j["max_replans"] = h.maxReplans;
  nlohmann::ordered_json parameters = nlohmann::ordered_json::array();
  for (const SweepParameter& p : h.sweep.parameters)
    parameters.push_back({{"name", p.name}, {"values", p.values}});
  j["parameters"] = std::move(parameters);
  j["shard"] = {h.shardIndex, h.shardCount};
  std::vector<const TrialRecord*> sorted;
  for (const TrialRecord& r : records) sorted.push_back(&r);
  std::sort(sorted.begin(), sorted.end(), [](const TrialRecord* a, const TrialRecord* b) {
    if (a->point != b->point) return a->point < b->point;
    return a->index != b->index ? a->index < b->index : a->strategy < b->strategy;
  });
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const TrialRecord* r : sorted) list.push_back(recordJson(*r));
  j["records"] = std::move(list);
  return j;
}

Shard parseShard(const nlohmann::json& j) {
  const std::string where = "shard file";
  if (!j.is_object() || !j.contains("marie_experiment_shard"))
    throw std::runtime_error(
        "not a shard file of `marie experiment` (no `marie_experiment_shard` key)");
  const nlohmann::json& versionField = j["marie_experiment_shard"];
  if (versionField != 1 && versionField != kShardFormatVersion)
    throw std::runtime_error(
        fmt::format("shard format version {} is not supported (expected 1 to {})",
                    versionField.dump(), kShardFormatVersion));
  const int version = versionField.get<int>();
  Shard shard;
  ExperimentHeader& h = shard.header;
  h.plan = stringField(j, "plan", where);
  // Files of marie before the digest have none; merge compares it when given.
  if (j.contains("plan_digest")) h.planDigest = stringField(j, "plan_digest", where);
  h.world = stringField(j, "world", where);
  const nlohmann::json& strategies = field(j, "strategies", where);
  if (!strategies.is_array() || strategies.empty())
    throw wrongType("strategies", where, "a list of strategy names");
  for (const nlohmann::json& name : strategies) {
    if (!name.is_string()) throw wrongType("strategies", where, "a list of strategy names");
    if (std::find(h.strategies.begin(), h.strategies.end(), name.get<std::string>()) !=
        h.strategies.end())
      throw std::runtime_error(
          fmt::format("{}: `strategies` names `{}` twice", where, name.get<std::string>()));
    h.strategies.push_back(name.get<std::string>());
  }
  h.seed = unsignedField(j, "seed", where);
  h.trials = unsignedField(j, "trials", where, 1);
  h.maxTimeMs = integerField(j, "max_time_ms", where, 1, kLongestMaxTimeMs);
  h.tickMs = integerField(j, "tick_ms", where, 1, kLongestMaxTimeMs);
  h.maxReplans =
      static_cast<int>(integerField(j, "max_replans", where, 0, std::numeric_limits<int>::max()));
  if (version >= 2) {
    const nlohmann::json& parameters = field(j, "parameters", where);
    const char* shape = "a list of {\"name\", \"values\"} objects";
    if (!parameters.is_array()) throw wrongType("parameters", where, shape);
    for (const nlohmann::json& p : parameters) {
      SweepParameter parameter;
      parameter.name = stringField(p, "name", where + ": `parameters`");
      const nlohmann::json& values = field(p, "values", where + ": `parameters`");
      if (!values.is_array() || values.empty()) throw wrongType("parameters", where, shape);
      for (const nlohmann::json& v : values) {
        if (!v.is_string()) throw wrongType("parameters", where, shape);
        parameter.values.push_back(v.get<std::string>());
      }
      h.sweep.parameters.push_back(std::move(parameter));
    }
    // A bound that keeps point * trials + trial within 64 bits.
    if (h.sweep.points() > 1'000'000 || h.sweep.points() * h.trials > (std::uint64_t{1} << 62))
      throw std::runtime_error(where + ": `parameters` give too many points");
  }
  const std::uint64_t units = h.sweep.points() * h.trials;
  const nlohmann::json& split = field(j, "shard", where);
  if (!split.is_array() || split.size() != 2)
    throw wrongType("shard", where, "[K, N] with 1 <= K <= N <= `trials` times the points");
  h.shardCount = unsignedIn(split[1], "shard", where, 1, units);
  h.shardIndex = unsignedIn(split[0], "shard", where, 1, h.shardCount);
  const nlohmann::json& records = field(j, "records", where);
  if (!records.is_array()) throw wrongType("records", where, "an array of trial records");
  std::size_t i = 0;
  for (const nlohmann::json& r : records) {
    shard.records.push_back(parseRecord(r, h, version, fmt::format("{}: record {}", where, i++)));
  }
  return shard;
}

Merged merge(std::vector<Shard> shards) {
  if (shards.empty()) throw std::runtime_error("no shard files to merge");
  for (std::size_t i = 0; i < shards.size(); ++i) {
    if (shards[i].file.empty()) shards[i].file = fmt::format("shard file {}", i + 1);
  }
  Merged merged;
  merged.header = shards.front().header;
  const std::string& firstFile = shards.front().file;
  std::map<std::uint64_t, std::string> fileOfShard;
  for (Shard& shard : shards) {
    const ExperimentHeader& a = merged.header;
    const ExperimentHeader& b = shard.header;
    auto disagree = [&](const char* what) {
      return std::runtime_error(
          fmt::format("{} and {} belong to different experiments: their {} differ", firstFile,
                      shard.file, what));
    };
    if (a.plan != b.plan) throw disagree("plans");
    if (a.planDigest != b.planDigest) {
      if (a.planDigest.empty() || b.planDigest.empty())
        throw std::runtime_error(fmt::format(
            "{} and {} cannot be compared: {} has no `plan_digest` (written by an older marie); "
            "rerun it",
            firstFile, shard.file, a.planDigest.empty() ? firstFile : shard.file));
      throw std::runtime_error(fmt::format(
          "{} and {} ran different plans: `{}` (or a library it imports) changed between them "
          "(plan digests {} and {})",
          firstFile, shard.file, a.plan, a.planDigest, b.planDigest));
    }
    if (a.world != b.world) throw disagree("worlds");
    if (a.strategies != b.strategies) throw disagree("lists of strategies");
    if (a.seed != b.seed) throw disagree("seeds");
    if (a.trials != b.trials) throw disagree("numbers of trials");
    if (a.maxTimeMs != b.maxTimeMs) throw disagree("--max-time values");
    if (a.tickMs != b.tickMs) throw disagree("ticks");
    if (a.maxReplans != b.maxReplans) throw disagree("--max-replans values");
    if (!(a.sweep == b.sweep)) throw disagree("parameter sweeps (--set)");
    if (a.shardCount != b.shardCount) throw disagree("numbers of shards");
    auto [given, fresh] = fileOfShard.emplace(b.shardIndex, shard.file);
    if (!fresh)
      throw std::runtime_error(fmt::format("shard {}/{} is given twice: {} and {}", b.shardIndex,
                                           b.shardCount, given->second, shard.file));

    // Every unit (point, trial) of the shard, for every strategy, exactly once.
    const std::uint64_t units = b.sweep.points() * b.trials;
    const bool swept = b.sweep.points() > 1;
    auto unitName = [&](std::uint64_t u) {
      return swept ? fmt::format("trial {} of point {}", u % b.trials, u / b.trials + 1)
                   : fmt::format("trial {}", u);
    };
    std::vector<std::set<std::uint64_t>> seen(b.strategies.size());
    std::vector<std::string> doubled;
    std::uint64_t doubledCount = 0;
    for (const TrialRecord& r : shard.records) {
      auto s = static_cast<std::size_t>(
          std::find(b.strategies.begin(), b.strategies.end(), r.strategy) - b.strategies.begin());
      std::uint64_t u = r.point * b.trials + r.index;
      if (!seen[s].insert(u).second && doubledCount++ < 5)
        doubled.push_back(
            fmt::format("{} of `{}` appears twice in {}", unitName(u), r.strategy, shard.file));
    }
    if (doubledCount > 0) throw std::runtime_error(listed(doubled, doubledCount));
    std::uint64_t expected = unitsOfShard(units, b.shardIndex, b.shardCount);
    std::vector<std::string> missing;
    std::uint64_t missingCount = 0;
    for (std::size_t s = 0; s < b.strategies.size(); ++s) {
      std::uint64_t absent = expected - seen[s].size();
      if (absent == 0) continue;
      missingCount += absent;
      // Stops at the first few: a file may claim far more trials than it holds.
      for (std::uint64_t u = b.shardIndex - 1, found = 0; found < absent && missing.size() < 5;
           u += b.shardCount) {
        if (!seen[s].contains(u)) {
          ++found;
          missing.push_back(fmt::format("{} of `{}` is missing from {}", unitName(u),
                                        b.strategies[s], shard.file));
        }
        if (units - u <= b.shardCount) break;  // the shard's last unit (u + N would wrap)
      }
    }
    if (missingCount > 0) throw std::runtime_error(listed(missing, missingCount));
    for (TrialRecord& r : shard.records) merged.records.push_back(std::move(r));
  }
  // Shards beyond the unit count would hold no trial: only those that hold
  // some can be missing.
  std::uint64_t holding =
      std::min(merged.header.shardCount, merged.header.sweep.points() * merged.header.trials);
  merged.missingShardCount = holding - fileOfShard.size();
  for (std::uint64_t k = 1; k <= holding && merged.missingShards.size() < 10; ++k) {
    if (!fileOfShard.contains(k)) merged.missingShards.push_back(k);
  }
  return merged;
}

}  // namespace marie::study::experiment
