// libFuzzer target: arbitrary bytes as a `.world` file (docs/worlds.md),
// parsed and checked against a fixed plan, the quick start's delivery plan;
// a world the checker accepts then runs that plan's mission for a bounded
// time. Findings: a crash, a sanitizer report, a diagnostic outside the
// file, an accepted world with an error or a refused one without any.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

#include "compiler/compile.hpp"
#include "runtime/executor.hpp"
#include "runtime/planner.hpp"
#include "worlds/scripted_world.hpp"

namespace {

using namespace marie;

// A finding: libFuzzer reports the input that broke an invariant.
void require(bool holds) {
  if (!holds) __builtin_trap();
}

// The plan every world is checked against, compiled once.
const compiler::Compilation& deliveryPlan() {
  static const compiler::Compilation plan = [] {
    compiler::Compilation compiled =
        compiler::compileFile(MARIE_SOURCE_DIR "/examples/quickstart/delivery.plan");
    if (!compiled.program) std::abort();  // the harness is broken, not the input
    return compiled;
  }();
  return plan;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const compiler::Compilation& plan = deliveryPlan();
  const std::string path = "fuzz.world";
  compiler::CompileOptions options;
  options.overlays[path] = std::string(reinterpret_cast<const char*>(data), size);

  SourceManager sources = plan.sources;  // notes may point at the plan's declarations
  Diagnostics diags;
  compiler::WorldCompilation world =
      compiler::compileWorld(path, &*plan.program, sources, diags, options);
  require(world.file != kNoFile);
  require(world.script.has_value() == !diags.hasErrors());
  for (const Diagnostic& d : diags.all()) {
    if (!d.span.valid()) continue;
    require(d.span.begin <= d.span.end && d.span.end <= sources.file(d.span.file).text.size());
  }
  (void)renderText(sources, diags);  // reads the source lines around every span

  if (world.script) {
    std::unique_ptr<runtime::World> scripted =
        worlds::makeScriptedWorld(*world.script, *plan.program);
    std::unique_ptr<runtime::Planner> planner = runtime::makePlanner("marie2001", *plan.program);
    runtime::RunOptions run;
    run.maxTimeMs = 5000;  // 50 ticks: enough for the rules to fire, bounded per input
    run.maxReplans = 20;
    runtime::runMission(*plan.program, *scripted, *planner, run, nullptr);
  }
  return 0;
}
