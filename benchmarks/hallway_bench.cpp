// The hallway world's cost: the example mission (examples/hallway) run to its
// end with the paper's planner, reported per simulated minute, and its parts:
// one sonar beam, one map update, one physics step.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "compiler/compile.hpp"
#include "runtime/executor.hpp"
#include "runtime/hallway/hallway_world.hpp"
#include "runtime/planner.hpp"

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
  std::uint64_t seed = 1;
  double simulatedSeconds = 0;
  for (auto _ : state) {
    std::unique_ptr<runtime::World> world = runtime::makeHallwayWorld("");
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
  for (auto _ : state) benchmark::DoNotOptimize(runtime::makeHallwayWorld(""));
}
BENCHMARK(BM_MakeWorld)->Unit(benchmark::kMicrosecond);

// One wide beam (5 rays, mirror bounces) from the lab towards the door.
void BM_SonarBeam(benchmark::State& state) {
  std::unique_ptr<runtime::hallway::HallwayWorld> world = runtime::hallway::makeHallway("");
  const runtime::hallway::HallwayParameters& p = world->parameters();
  runtime::hallway::Pose sensor{1.55, -2.55, runtime::hallway::kPi / 2};
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        runtime::hallway::traceBeam(world->map(), sensor, p.wideBeam, p.acoustics));
  }
}
BENCHMARK(BM_SonarBeam);

// One wide reading integrated into the occupancy grid.
void BM_GridIntegrate(benchmark::State& state) {
  std::unique_ptr<runtime::hallway::HallwayWorld> world = runtime::hallway::makeHallway("");
  runtime::hallway::OccupancyGrid grid = world->grid();
  runtime::hallway::Pose sensor{1.55, -2.55, runtime::hallway::kPi / 2};
  const double halfBeam = world->parameters().wideBeam.halfBeam;
  for (auto _ : state) {
    grid.integrate(sensor, halfBeam, 2.4, 10.7);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_GridIntegrate);

}  // namespace
