// Pictures of runs: the experiment's HTML report (map with every trial's true
// path, strategy comparison, summary table) and the SVG of a single `marie
// run`, drawn from what a world shows through runtime::Observable.
// Self-contained: inline SVG, no external assets.
#pragma once

#include <string>
#include <vector>

#include "runtime/observable.hpp"
#include "runtime/trace.hpp"
#include "runtime/world.hpp"
#include "study/experiment.hpp"

namespace marie::study::report {

struct ExperimentReport {
  std::string command;  // how the experiment was run, shown at the top
  std::vector<experiment::StrategySummary> summaries;
  const std::vector<experiment::TrialRecord>* records = nullptr;
  const runtime::MapDrawing* map = nullptr;  // null: no map to draw on
  // A sweep's points (`--set`): a table per point and, per swept parameter,
  // the success (with its interval) and the median mission time against it.
  std::vector<experiment::PointSummary> points = {};
};

std::string experimentHtml(const ExperimentReport& report);
// Writes DIR/index.html, creating DIR; throws std::runtime_error when it cannot.
void writeExperimentReport(const std::string& dir, const ExperimentReport& report);

// Records where the planner stepped in during one run, for runSvg().
class ReplanRecorder : public TraceSink {
 public:
  struct Mark {
    Millis t;
    std::string node;
    std::string macro;
  };
  void event(const TraceEvent& event) override {
    if (event.kind == EventKind::Replan) marks.push_back({event.t, event.node, event.macro});
  }
  std::vector<Mark> marks;
};

// One run on its map: the true and the estimated path, the range echoes (when
// the world recorded them) and the replan marks at the robot's true position.
std::string runSvg(const runtime::Observable& world, const std::vector<ReplanRecorder::Mark>& marks,
                   const std::string& title);

// `marie run --svg FILE`: arms an observable world to record its echoes,
// collects the replan events, and writes the picture once the run is over.
class RunDrawing {
 public:
  // False (with `error` set) when `world` shows no map and path to draw.
  bool attach(runtime::World& world, std::string& error);
  TraceSink* sink() { return &recorder_; }
  // False (with `error` set) when the file cannot be written.
  bool write(const std::string& path, const std::string& title, std::string& error) const;

 private:
  const runtime::Observable* world_ = nullptr;
  ReplanRecorder recorder_;
};

}  // namespace marie::study::report
