// `marie compile FILE --emit ir`: the checked IR as readable, stable JSON, for
// reviewing what a plan compiles to and for diffing two versions of it.
#include <fstream>
#include <iostream>
#include <memory>

#include "compiler/compile.hpp"
#include "driver/command.hpp"
#include "driver/options.hpp"
#include "driver/setup.hpp"
#include "ir/ir_json.hpp"

namespace marie::driver {
namespace {

struct CompileCommandOptions {
  std::string file;
  std::string emit = "ir";
  std::string output;
  compiler::CompileOptions compile;
};

ExitStatus runCompile(const CompileCommandOptions& options) {
  std::optional<compiler::Compilation> compilation = compilePlan(options.file, options.compile);
  if (!compilation) return ExitStatus::Failed;
  std::string text = ir::writeProgramJson(*compilation->program) + "\n";
  if (options.output.empty() || options.output == "-") {
    std::cout << text;
    return ExitStatus::Ok;
  }
  std::ofstream out(options.output, std::ios::binary);
  out << text;
  out.close();
  if (!out) {
    std::cerr << "marie compile: cannot write `" << options.output << "`\n";
    return ExitStatus::Failed;
  }
  return ExitStatus::Ok;
}

}  // namespace

CommandRun setupCompile(CLI::App& command) {
  auto options = std::make_shared<CompileCommandOptions>();
  command.description(
      "Check FILE and print what it compiles to. `--emit ir` prints the plan-tree IR as\n"
      "JSON: flags, enums, operations, every node with its path, conditions, turn lists,\n"
      "call (arguments in SI units) and limits, and the macros. Exit status 1 when the\n"
      "file does not compile (the diagnostics go to stderr).");
  command.add_option("file", options->file, "The .plan or .macro file to compile")->required();
  command.add_option("--emit", options->emit, "What to print: ir")
      ->check(CLI::IsMember({"ir"}))
      ->required();
  command.add_option("-o,--output", options->output, "Write to OUT instead of stdout")
      ->type_name("OUT");
  addCompileOptions(command, options->compile);
  return [options] { return runCompile(*options); };
}

}  // namespace marie::driver
