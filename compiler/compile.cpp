// The compiler pipeline: every pass, in order. Each pass is a named function
// in its own file (see passes.hpp); they share the checked model.
#include "compiler/compile.hpp"
#include "compiler/check.hpp"

#include <algorithm>

#include "compiler/passes.hpp"
#include "grammar/parse.hpp"

namespace marie::compiler {

namespace {

// A warning where an error already stands only repeats what must be fixed
// first (docs/reference.md, "Warnings"): it is dropped.
void dropWarningsAtErrors(Diagnostics& diags) {
  std::vector<Diagnostic>& all = diags.all();
  std::vector<Span> errors;
  for (const Diagnostic& d : all) {
    if (d.severity == Severity::Error && d.span.valid()) errors.push_back(d.span);
  }
  if (errors.empty()) return;
  auto atError = [&](const Diagnostic& d) {
    if (d.severity != Severity::Warning || !d.span.valid()) return false;
    for (const Span& e : errors) {
      bool overlap = d.span.begin < e.end && e.begin < d.span.end;
      if (e.file == d.span.file && (overlap || d.span.begin == e.begin)) return true;
    }
    return false;
  };
  all.erase(std::remove_if(all.begin(), all.end(), atError), all.end());
}

}  // namespace

void checkProgram(Model& model, Diagnostics& diags) {
  declareSymbols(model, diags);
  resolveTrees(model, diags);
  checkStructure(model, diags);
  checkPlannerBounds(model, diags);
  checkConditions(model, diags);
  checkReachability(model, diags);
  checkFlow(model, diags);
  checkUsage(model, diags);
  dropWarningsAtErrors(diags);
}

namespace {

Compilation compile(const std::string& path, const CompileOptions& options, bool lower) {
  Compilation compilation;
  Diagnostics& diags = compilation.diagnostics;
  Model model;
  // Semantic checks run only on a program that loaded and parsed completely:
  // on a partial one they would mostly report the consequences.
  if (loadProgram(path, options, compilation, model)) {
    checkProgram(model, diags);
    if (!diags.hasErrors() && lower) compilation.program = lowerProgram(model);
  }
  diags.sort();
  return compilation;
}

}  // namespace

Compilation compileFile(const std::string& path, const CompileOptions& options) {
  return compile(path, options, true);
}

Compilation checkFile(const std::string& path, const CompileOptions& options) {
  return compile(path, options, false);
}

WorldCompilation compileWorld(const std::string& path, const ir::Program* program,
                              SourceManager& sources, Diagnostics& diags,
                              const CompileOptions& options) {
  WorldCompilation world;
  std::optional<FileId> file = readWorldFile(path, options, sources, diags);
  if (!file) return world;
  world.file = *file;
  std::size_t errorsBefore = diags.errorCount();
  world.syntax = grammar::parse(sources, *file, diags);
  world.syntax.file = *file;
  bool parsed = diags.errorCount() == errorsBefore;
  const ast::World* block = worldOfFile(world.syntax, parsed, diags);
  // As for plans: rules checked in a partial file would mostly report the consequences.
  if (program != nullptr && block != nullptr && diags.errorCount() == errorsBefore)
    world.script = checkWorld(*block, *program, diags);
  return world;
}

}  // namespace marie::compiler
