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

bool hasSyntaxErrors(const Model& model) {
  return std::any_of(model.files.begin(), model.files.end(),
                     [](const LoadedFile& f) { return f.ast->syntaxErrors > 0; });
}

}  // namespace

void checkProgram(Model& model, Diagnostics& diags) {
  // After a syntax error the declarations that parsed are checked, but not
  // what depends on the whole program (docs/reference.md, "Syntax errors"):
  // the part that did not parse may reach a goal or use a declaration.
  bool whole = !hasSyntaxErrors(model);
  declareSymbols(model, diags);
  resolveTrees(model, diags);
  checkPlannerBounds(model, diags);
  if (whole) checkReachability(model, diags);
  checkFlow(model, diags);
  if (whole) checkUsage(model, diags);
  dropWarningsAtErrors(diags);
}

namespace {

Compilation compile(const std::string& path, const CompileOptions& options, bool lower) {
  Compilation compilation;
  Diagnostics& diags = compilation.diagnostics;
  Model model;
  // Semantic checks run on a program whose files all loaded, syntax errors
  // aside: the parser recovers from those (docs/reference.md, "Syntax errors").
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
  std::size_t parseErrors = diags.errorCount() - errorsBefore;
  bool parsed = parseErrors == 0;
  const ast::World* block = worldOfFile(world.syntax, parsed, diags);
  // As for plans: the rules that parsed are checked after a syntax error the
  // parser recovered from.
  if (program != nullptr && block != nullptr && world.syntax.complete &&
      diags.errorCount() == errorsBefore + parseErrors) {
    world.script = checkWorld(*block, *program, diags);
    if (parseErrors > 0) world.script.reset();  // checked, but not a world to run
  }
  return world;
}

}  // namespace marie::compiler
