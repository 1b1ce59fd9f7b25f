// The compiler pipeline: every pass, in order. Each pass is a named function
// in its own file (see passes.hpp); they share the checked model.
#include "compiler/compile.hpp"

#include "compiler/passes.hpp"

namespace marie::compiler {

void checkProgram(Model& model, Diagnostics& diags) {
  declareSymbols(model, diags);
  resolveTrees(model, diags);
  checkStructure(model, diags);
  checkConditions(model, diags);
  checkReachability(model, diags);
  checkFlow(model, diags);
  checkUsage(model, diags);
}

Compilation compileFile(const std::string& path, const CompileOptions& options) {
  Compilation compilation;
  Diagnostics& diags = compilation.diagnostics;
  Model model;
  // Semantic checks run only on a program that loaded and parsed completely:
  // on a partial one they would mostly report the consequences.
  if (loadProgram(path, options, compilation, model)) {
    checkProgram(model, diags);
    if (!diags.hasErrors()) compilation.program = lowerProgram(model);
  }
  diags.sort();
  return compilation;
}

}  // namespace marie::compiler
