// Pictures of hallway runs: the experiment's HTML report (map with every
// trial's true path, strategy comparison, summary table) and the SVG of a
// single `marie run`. Self-contained: inline SVG, no external assets.
#pragma once

#include <string>
#include <vector>

#include "study/experiment.hpp"
#include "worlds/hallway/hallway_world.hpp"
#include "runtime/trace.hpp"

namespace marie::study::report {

struct ExperimentReport {
  std::string command;  // how the experiment was run, shown at the top
  std::vector<experiment::StrategySummary> summaries;
  const std::vector<experiment::TrialRecord>* records = nullptr;
  const worlds::hallway::Map* map = nullptr;  // null: no map to draw on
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

// One run on its map: the true and the estimated path, the sonar echoes (when
// the world recorded them) and the replan marks at the robot's true position.
std::string runSvg(const worlds::hallway::HallwayWorld& world,
                   const std::vector<ReplanRecorder::Mark>& marks, const std::string& title);

// `marie run --svg FILE`: arms a hallway world to record its echoes, collects
// the replan events, and writes the picture once the run is over.
class RunDrawing {
 public:
  // False (with `error` set) when `world` is not the hallway simulation.
  bool attach(runtime::World& world, std::string& error);
  TraceSink* sink() { return &recorder_; }
  // False (with `error` set) when the file cannot be written.
  bool write(const std::string& path, const std::string& title, std::string& error) const;

 private:
  const worlds::hallway::HallwayWorld* world_ = nullptr;
  ReplanRecorder recorder_;
};

}  // namespace marie::study::report
