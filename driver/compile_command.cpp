// `marie compile FILE --emit ir`: the checked IR as readable, stable JSON, for
// reviewing what a plan compiles to and for diffing two versions of it.
#include <iostream>
#include <memory>

#include "compiler/compile.hpp"
#include "diagnostics/output_file.hpp"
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
  std::string error;
  if (options.output.empty() || options.output == "-") {
    std::cout << text;
    if (flushStandardOutput(error)) return ExitStatus::Ok;
    std::cerr << "marie compile: cannot write standard output: " << error << "\n";
    return ExitStatus::OutputError;
  }
  if (!writeWholeFile(options.output, text, error)) {
    std::cerr << "marie compile: cannot write `" << options.output << "`: " << error << "\n";
    return ExitStatus::OutputError;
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
      "file does not compile (the diagnostics go to stderr), 2 for a bad command line,\n"
      "4 when the IR could not be written (-o OUT appears whole or not at all).");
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
