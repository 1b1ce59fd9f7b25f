// `marie check FILE...`: every static check of the language reference on each
// file, diagnostics as text on stderr or as one JSON object on stdout.
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "compiler/compile.hpp"
#include "driver/command.hpp"
#include "driver/options.hpp"

namespace marie::driver {
namespace {

struct CheckOptions {
  std::vector<std::string> files;
  std::string format = "text";
  bool werror = false;
  compiler::CompileOptions compile;
};

int runCheck(const CheckOptions& options) {
  RenderOptions render;
  render.werror = options.werror;
  bool json = options.format == "json";
  render.colour = !json && colourStderr();
  nlohmann::json all = nlohmann::json::array();
  std::size_t errors = 0, warnings = 0;
  for (const std::string& file : options.files) {
    compiler::Compilation compilation = compiler::compileFile(file, options.compile);
    const Diagnostics& diags = compilation.diagnostics;
    errors += diags.errorCount() + (options.werror ? diags.warningCount() : 0);
    warnings += options.werror ? 0 : diags.warningCount();
    if (json) {
      nlohmann::json one = nlohmann::json::parse(renderJson(compilation.sources, diags, render));
      for (auto& item : one["diagnostics"]) all.push_back(std::move(item));
    } else {
      for (const Diagnostic& d : diags.all())
        std::cerr << renderText(compilation.sources, d, render);
    }
  }
  if (json) {
    nlohmann::json out = {{"diagnostics", std::move(all)}};
    std::cout << out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  } else if (errors + warnings > 0) {
    std::cerr << fmt::format("{} error{}, {} warning{}\n", errors, errors == 1 ? "" : "s", warnings,
                             warnings == 1 ? "" : "s");
  }
  return errors > 0 ? 1 : 0;
}

const RegisterCommand registration{
    "check", "Check plans and macro libraries without running them", 10,
    [](CLI::App& command) -> std::function<int()> {
      auto options = std::make_shared<CheckOptions>();
      command.description(
          "Run every static check on each FILE: names, types, tree structure, conditions,\n"
          "goal reachability, and the warnings. Exit status: 0 when there is no error\n"
          "(warnings allowed, unless --werror), 1 otherwise, 2 for a bad command line.");
      command.add_option("files", options->files, "The .plan or .macro files to check")->required();
      command.add_option("--format", options->format, "How to print diagnostics: text or json")
          ->check(CLI::IsMember({"text", "json"}));
      command.add_flag("--werror", options->werror, "Count warnings as errors");
      addCompileOptions(command, options->compile);
      return [options] { return runCheck(*options); };
    }};

}  // namespace
}  // namespace marie::driver
