// The hallway world's cost: the example mission (examples/hallway) run to its
// end with the paper's planner, reported per simulated minute, and its parts:
// one sonar beam, one map update, one physics step.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "compiler/compile.hpp"
#include "runtime/executor.hpp"
#include "runtime/planner.hpp"
#include "study/experiment.hpp"
#include "worlds/hallway/hallway_world.hpp"

using namespace marie;

namespace {

const compiler::Compilation& examplePlan() {
  static const compiler::Compilation compilation = [] {
    compiler::CompileOptions options;
    options.stdlibDir = std::string(MARIE_SOURCE_DIR) + "/stdlib_macros";
    compiler::Compilation c = compiler::compileFile(
        std::string(MARIE_SOURCE_DIR) + "/examples/hallway/hallway.plan", options);
    if (!c.program) {
      std::fputs(renderText(c.sources, c.diagnostics).c_str(), stderr);
      std::abort();
    }
    return c;
  }();
  return compilation;
}

// Whole missions, seed after seed; the counter is CPU time per simulated minute.
void BM_HallwayMission(benchmark::State& state) {
  const ir::Program& program = *examplePlan().program;
  study::experiment::keepMemoryBetweenTrials();  // as `marie experiment` runs its trials
  std::uint64_t seed = 1;
  double simulatedSeconds = 0;
  for (auto _ : state) {
    std::unique_ptr<runtime::World> world = worlds::makeHallwayWorld("");
    std::unique_ptr<runtime::Planner> planner = runtime::makePlanner("marie2001", program);
    runtime::RunOptions options;
    options.seed = seed++;
    options.maxTimeMs = 300000;
    runtime::RunResult result = runtime::runMission(program, *world, *planner, options, nullptr);
    simulatedSeconds += double(result.endTimeMs) / 1000;
    benchmark::DoNotOptimize(result.success);
  }
  state.counters["simulated_s_per_mission"] =
      benchmark::Counter(simulatedSeconds / double(state.iterations()));
  state.counters["missions_per_s"] =
      benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_HallwayMission)->Unit(benchmark::kMillisecond)->MinTime(3.0);

// Making one trial's world: the course read and indexed, the grid seeded.
void BM_MakeWorld(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(worlds::makeHallwayWorld(""));
}
BENCHMARK(BM_MakeWorld)->Unit(benchmark::kMicrosecond);

// One wide beam (5 rays, mirror bounces) from the lab towards the door.
void BM_SonarBeam(benchmark::State& state) {
  std::unique_ptr<worlds::hallway::HallwayWorld> world = worlds::hallway::makeHallway("");
  const worlds::hallway::HallwayParameters& p = world->parameters();
  worlds::hallway::Pose sensor{1.55, -2.55, worlds::hallway::kPi / 2};
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        worlds::hallway::traceBeam(world->map(), sensor, p.wideBeam, p.acoustics));
  }
}
BENCHMARK(BM_SonarBeam);

// Wide and narrow beams along the course's route, in eight headings each: a
// ray cast's cost depends on how far it goes and how many walls it passes.
void BM_SonarSweep(benchmark::State& state) {
  using worlds::hallway::Pose;
  std::unique_ptr<worlds::hallway::HallwayWorld> world = worlds::hallway::makeHallway("");
  const worlds::hallway::HallwayParameters& p = world->parameters();
  const worlds::hallway::BeamTracer wide(p.wideBeam, p.acoustics);
  const worlds::hallway::BeamTracer narrow(p.narrowBeam, p.acoustics);
  std::vector<Pose> poses;
  auto along = [&](double x0, double y0, double x1, double y1) {
    for (double f = 0; f <= 1; f += 0.05) {
      for (int h = 0; h < 8; ++h)
        poses.push_back({x0 + f * (x1 - x0), y0 + f * (y1 - y0), h * worlds::hallway::kPi / 4});
    }
  };
  along(1.55, -3.3, 1.55, 0.8);  // out of the lab
  along(1.55, 0.8, 18.0, 0.8);   // the main hallway
  along(18.0, 0.8, 20.0, 3.4);   // into the hall
  for (auto _ : state) {
    double sum = 0;
    for (const Pose& pose : poses)
      sum += wide.trace(world->map(), pose) + narrow.trace(world->map(), pose);
    benchmark::DoNotOptimize(sum);
  }
  state.counters["beams"] = benchmark::Counter(double(2 * poses.size()));
}
BENCHMARK(BM_SonarSweep)->Unit(benchmark::kMicrosecond);

// One wide reading integrated into the occupancy grid, the beam turned by a
// sixteenth of a circle each time (a diagonal cone covers more of its box).
// Reading a cell makes the grid integrate what it holds back.
void BM_GridIntegrate(benchmark::State& state) {
  std::unique_ptr<worlds::hallway::HallwayWorld> world = worlds::hallway::makeHallway("");
  worlds::hallway::OccupancyGrid grid = world->grid();
  const double halfBeam = world->parameters().wideBeam.halfBeam;
  int turn = 0;
  for (auto _ : state) {
    worlds::hallway::Pose sensor{1.55, -2.55, (turn++ % 16) * worlds::hallway::kPi / 8};
    grid.integrate(sensor, halfBeam, 2.4, 10.7);
    benchmark::DoNotOptimize(grid.logOdds(0, 0));
  }
}
BENCHMARK(BM_GridIntegrate);

}  // namespace
