// The compiler pipeline: every pass, in order. Each pass is a named function
// in its own file (see passes.hpp); they share the checked model.
#include "compiler/compile.hpp"
#include "compiler/check.hpp"

#include <algorithm>
#include <future>
#include <optional>
#include <system_error>
#include <thread>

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

// The passes that make the model: lowering needs nothing more.
void resolveProgram(Model& model, Diagnostics& diags) {
  declareSymbols(model, diags);
  resolveTrees(model, diags);
  checkPlannerBounds(model, diags);
}

// The passes that only read the model and report.
void checkWholeProgram(const Model& model, Diagnostics& diags) {
  // After a syntax error the declarations that parsed are checked, but not
  // what depends on the whole program (docs/reference.md, "Syntax errors"):
  // the part that did not parse may reach a goal or use a declaration.
  bool whole = !hasSyntaxErrors(model);
  if (whole) checkReachability(model, diags);
  checkFlow(model, diags);
  if (whole) checkUsage(model, diags);
  dropWarningsAtErrors(diags);
}

// Below this many nodes the lowering takes less time than starting a thread.
constexpr std::size_t kConcurrentLoweringNodes = 4096;

// The model checked and, when no error stands, lowered. The lowering reads
// only what resolution made and the passes after it only read the model, so
// on a large program the two run at the same time on two cores; the IR is
// dropped if those passes find an error.
std::optional<ir::Program> checkAndLower(Model& model, Diagnostics& diags) {
  resolveProgram(model, diags);
  std::future<ir::Program> lowered;
  if (!diags.hasErrors() && model.nodes.size() >= kConcurrentLoweringNodes &&
      std::thread::hardware_concurrency() > 1) {
    try {
      lowered = std::async(std::launch::async, [&model] { return lowerProgram(model); });
    } catch (const std::system_error&) {
      // No thread to be had: the lowering runs after the checks instead.
    }
  }
  // A future from std::async waits for its thread when destroyed, so the
  // model outlives the lowering even if a check throws.
  checkWholeProgram(model, diags);
  std::optional<ir::Program> program;
  if (lowered.valid()) program = lowered.get();
  if (diags.hasErrors()) return std::nullopt;
  if (!program) program = lowerProgram(model);
  return program;
}

}  // namespace

void checkProgram(Model& model, Diagnostics& diags) {
  resolveProgram(model, diags);
  checkWholeProgram(model, diags);
}

namespace {

Compilation compile(const std::string& path, const CompileOptions& options, bool lower) {
  Compilation compilation;
  Diagnostics& diags = compilation.diagnostics;
  Model model;
  // Semantic checks run on a program whose files all loaded, syntax errors
  // aside: the parser recovers from those (docs/reference.md, "Syntax errors").
  if (loadProgram(path, options, compilation, model)) {
    if (lower)
      compilation.program = checkAndLower(model, diags);
    else
      checkProgram(model, diags);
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
