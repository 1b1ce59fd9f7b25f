// The experiment's report and the run picture, drawn from plain data: a map
// and a run given through runtime::Observable, as any world may show them.
#include <doctest/doctest.h>

#include <string>
#include <vector>

#include "runtime/observable.hpp"
#include "study/report.hpp"

namespace {

using namespace marie;
namespace ex = study::experiment;
namespace report = study::report;

// A 10 m x 5 m yard: 40 pixels a metre and a 20-pixel margin put (x, y) at
// (20 + 40x, 220 - 40y).
runtime::MapDrawing yard() {
  runtime::MapDrawing map;
  map.bounds = {{0, 0}, {10, 5}};
  map.styles = {{"stone", "#123456"}, {"hedge", "#00aa00"}};
  map.areas = {{"lawn", {{1, 1}, {4, 4}}}};
  map.blocks = {{"bench", {{6, 1}, {7, 2}}, 1}};
  map.lines = {{{0, 0}, {10, 0}, 0}};
  map.places = {{"gate", {0.5, 0.5}, true}, {"well", {8, 4}, false}};
  return map;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A run that went from the gate towards the well and hit something on the way.
class Run final : public runtime::Observable {
 public:
  const runtime::ModuleRoles& roles() const override { return roles_; }
  const runtime::MapDrawing& map() const override { return map_; }
  std::string_view regionOf(runtime::MapPoint) const override { return {}; }
  runtime::MapPoint truePosition() const override { return {5, 2}; }
  std::optional<runtime::MapPoint> collision() const override { return runtime::MapPoint{5, 2}; }
  std::vector<runtime::PathSample> trajectory() const override {
    return {{0, {0.5, 0.5}, {0.5, 0.5}}, {1000, {2, 1.5}, {2, 2}}, {2000, {5, 2}, {5, 3}}};
  }
  void recordEchoes(bool on) override { recording = on; }
  std::vector<runtime::RangeEcho> echoes() const override {
    return {{0, {0.5, 0.5}, {3, 0.5}, true, false}, {0, {0.5, 0.5}, {9, 0.5}, false, true}};
  }
  bool recording = false;

 private:
  runtime::ModuleRoles roles_;
  runtime::MapDrawing map_ = yard();
};

// A world that does nothing and shows what `shown` holds.
class StillWorld final : public runtime::World {
 public:
  explicit StillWorld(runtime::Observable* shown) : shown_(shown) {}
  void bind(const ir::Program&, runtime::Random&) override {}
  void initialSensors(std::vector<runtime::SensorChange>&) override {}
  void advance(Millis) override {}
  runtime::StartOutcome start(const runtime::OperationStart&) override {
    return runtime::StartOutcome::Running;
  }
  void abort(runtime::OperationHandle, Millis) override {}
  void sensorChanges(Millis, std::vector<runtime::SensorChange>&) override {}
  void finished(Millis, std::vector<runtime::FinishedOperation>&) override {}
  void halt() override {}
  runtime::Observable* observable() override { return shown_; }

 private:
  runtime::Observable* shown_;
};

}  // namespace

TEST_CASE("report: the map given as a drawing carries every trial's path") {
  runtime::MapDrawing map = yard();
  std::vector<ex::TrialRecord> records(2);
  records[0].strategy = records[1].strategy = "paper";
  records[0].success = true;
  records[0].trajectory = {{0.5f, 0.5f}, {8, 4}};
  records[1].trajectory = {{0.5f, 0.5f}, {5, 2}};
  std::vector<ex::StrategySummary> summaries = ex::summarize({"paper"}, records);
  report::ExperimentReport withMap{"marie experiment yard.plan", summaries, &records, &map};
  std::string html = report::experimentHtml(withMap);

  CHECK(contains(html, "x1=\"20.0\" y1=\"220.0\" x2=\"420.0\" y2=\"220.0\" stroke=\"#123456\""));
  CHECK(contains(html, "fill=\"#00aa00\"><title>bench</title>"));
  CHECK(contains(html, ">lawn</text>"));
  CHECK(contains(html, "cx=\"40.0\" cy=\"200.0\" r=\"6\" fill=\"#2a9d55\""));  // the start
  CHECK(contains(html, "cx=\"340.0\" cy=\"60.0\" r=\"6\" fill=\"#222\""));
  // The legend names every style; the trials' legend follows it.
  CHECK(contains(html, ">stone</text>"));
  CHECK(contains(html, ">hedge</text>"));
  CHECK(contains(html, "<line x1=\"210.0\""));  // after two entries of 95 pixels
  CHECK(contains(html, "<polyline class=\"ok\" points=\"40.0,200.0 340.0,60.0\"/>"));
  CHECK(contains(html, "<polyline class=\"fail\" points=\"40.0,200.0 220.0,140.0\"/>"));
  CHECK(contains(html, "<circle class=\"end\" cx=\"220.0\" cy=\"140.0\""));

  report::ExperimentReport withoutMap{"marie experiment yard.plan", summaries, &records, nullptr};
  CHECK_FALSE(contains(report::experimentHtml(withoutMap), "<polyline"));
}

TEST_CASE("report: a run is drawn from what its world shows") {
  Run run;
  std::vector<report::ReplanRecorder::Mark> marks{{1000, "trip", "rescan"}};
  // The map sits 30 pixels down, under the title.
  std::string svg = report::runSvg(run, marks, "yard run");
  CHECK(contains(svg, "<polyline class=\"truth\" points=\"40.0,200.0 100.0,160.0 220.0,140.0\"/>"));
  CHECK(
      contains(svg, "<polyline class=\"belief\" points=\"40.0,200.0 100.0,140.0 220.0,100.0\"/>"));
  CHECK(contains(svg, "<path d=\"M220.0 140.0l10 10"));               // the collision
  CHECK(contains(svg, "<circle cx=\"100.0\" cy=\"160.0\" r=\"8\""));  // the replan, at 1 s
  CHECK(contains(svg, "1. t = 1.0 s: rescan under trip"));
  // Only readings that ended on something are dots.
  CHECK(contains(svg, "<circle cx=\"140.0\" cy=\"200.0\" r=\"1.3\" fill=\"#e08a2c\""));
  CHECK_FALSE(contains(svg, "cx=\"380.0\" cy=\"200.0\" r=\"1.3\""));

  // `marie run --svg` draws worlds that show their runs, and has them keep their echoes.
  report::RunDrawing drawing;
  std::string error;
  StillWorld plain(nullptr);
  CHECK_FALSE(drawing.attach(plain, error));
  CHECK(contains(error, "--svg"));
  StillWorld shown(&run);
  CHECK(drawing.attach(shown, error));
  CHECK(run.recording);
}
