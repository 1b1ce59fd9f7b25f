#include "driver/setup.hpp"

#include <csignal>
#include <iostream>
#include <stdexcept>

#include "driver/command.hpp"
#include "remote/remote_planner.hpp"

namespace marie::driver {
namespace {

std::atomic<bool> ctrlCPressed{false};

extern "C" void onCtrlC(int) {
  ctrlCPressed.store(true);
  std::signal(SIGINT, SIG_DFL);
}

}  // namespace

void reportDiagnostics(const SourceManager& sources, const Diagnostics& diags) {
  if (diags.all().empty()) return;
  RenderOptions render;
  render.colour = colourStderr();
  std::cerr << renderText(sources, diags, render);
}

std::optional<compiler::Compilation> compilePlan(const std::string& planPath,
                                                 const compiler::CompileOptions& options) {
  compiler::Compilation compilation = compiler::compileFile(planPath, options);
  reportDiagnostics(compilation.sources, compilation.diagnostics);
  if (compilation.diagnostics.hasErrors() || !compilation.program) return std::nullopt;
  return compilation;
}

Made<compiler::Compilation> compileMission(std::string_view command, const std::string& planPath,
                                           const compiler::CompileOptions& options) {
  std::optional<compiler::Compilation> plan = compilePlan(planPath, options);
  if (!plan) return ExitStatus::DidNotCompile;
  if (plan->program->mission == ir::kNone) {
    std::cerr << "marie " << command << ": `" << planPath
              << "` has no mission to run (is it a macro library?)\n";
    return ExitStatus::DidNotCompile;
  }
  return std::move(*plan);
}

std::vector<runtime::PlannerMaker> plannerMakers() {
  return {remote::remotePlannerMaker()};
}

Made<std::unique_ptr<runtime::Planner>> makePlannerFor(std::string_view command,
                                                       const std::string& name,
                                                       const ir::Program& program) {
  try {
    return runtime::makePlanner(name, program, plannerMakers());
  } catch (const std::invalid_argument& e) {
    std::cerr << "marie " << command << ": " << e.what() << "\n";
    return ExitStatus::Usage;
  }
}

Made<std::unique_ptr<runtime::World>> makeWorldFor(const std::string& spec,
                                                   compiler::Compilation& plan,
                                                   const worlds::WorldOptions& options) {
  Diagnostics diags;
  std::unique_ptr<runtime::World> world =
      worlds::makeWorld(spec, *plan.program, plan.sources, diags, options);
  reportDiagnostics(plan.sources, diags);
  if (!world) return ExitStatus::WorldError;
  return world;
}

CatchCtrlC::CatchCtrlC() {
  ctrlCPressed.store(false);
  std::signal(SIGINT, onCtrlC);
}

CatchCtrlC::~CatchCtrlC() {
  std::signal(SIGINT, SIG_DFL);
}

const std::atomic<bool>& CatchCtrlC::pressed() {
  return ctrlCPressed;
}

}  // namespace marie::driver
