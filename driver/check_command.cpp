// `marie check FILE...`: every static check of the language reference on each
// file, diagnostics as text on stderr or as one JSON object on stdout. A world
// is checked against a plan: `--plan PLAN`, or the plan named before it.
#include <algorithm>
#include <iostream>
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "compiler/check.hpp"
#include "compiler/compile.hpp"
#include "diagnostics/output_file.hpp"
#include "driver/command.hpp"
#include "driver/options.hpp"

namespace marie::driver {
namespace {

struct CheckOptions {
  std::vector<std::string> files;
  std::string plan;  // --plan: what every world is checked against
  std::string format = "text";
  bool werror = false;
  compiler::CompileOptions compile;
};

bool isWorld(const std::string& path) {
  return path.ends_with(".world");
}

// Renders each file's diagnostics as it is checked, and counts them.
class Report {
 public:
  explicit Report(const CheckOptions& options)
      : werror_(options.werror), json_(options.format == "json") {
    render_.werror = werror_;
    render_.colour = !json_ && colourStderr();
  }

  void add(const SourceManager& sources, const Diagnostics& diags) {
    errors_ += diags.errorCount() + (werror_ ? diags.warningCount() : 0);
    warnings_ += werror_ ? 0 : diags.warningCount();
    if (json_) {
      nlohmann::json one = nlohmann::json::parse(renderJson(sources, diags, render_));
      for (auto& item : one["diagnostics"]) all_.push_back(std::move(item));
    } else {
      for (const Diagnostic& d : diags.all()) std::cerr << renderText(sources, d, render_);
    }
  }

  // The JSON object, or the count of errors and warnings; whether there was
  // an error. False in `written` after saying that standard output failed.
  bool finish(bool& written) {
    written = true;
    if (json_) {
      nlohmann::json out = {{"diagnostics", std::move(all_)}};
      std::cout << out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
      std::string error;
      if (!flushStandardOutput(error)) {
        std::cerr << "marie check: cannot write standard output: " << error << "\n";
        written = false;
      }
    } else if (errors_ + warnings_ > 0) {
      std::cerr << fmt::format("{} error{}, {} warning{}\n", errors_, errors_ == 1 ? "" : "s",
                               warnings_, warnings_ == 1 ? "" : "s");
    }
    return errors_ > 0;
  }

 private:
  bool werror_;
  bool json_;
  RenderOptions render_;
  nlohmann::json all_ = nlohmann::json::array();
  std::size_t errors_ = 0, warnings_ = 0;
};

ExitStatus runCheck(const CheckOptions& options) {
  Report report(options);
  // A plan's IR is only needed to check the worlds against it.
  bool lower = std::any_of(options.files.begin(), options.files.end(), isWorld);
  // The plan of the worlds that follow. A world's diagnostics are rendered
  // with its plan's sources, since some of their notes point into the plan.
  std::optional<compiler::Compilation> plan;
  bool worldWithoutPlan = false;
  for (const std::string& file : options.files) {
    if (!isWorld(file)) {
      compiler::Compilation compilation = lower ? compiler::compileFile(file, options.compile)
                                                : compiler::checkFile(file, options.compile);
      report.add(compilation.sources, compilation.diagnostics);
      if (options.plan.empty() && file.ends_with(".plan")) plan = std::move(compilation);
      continue;
    }
    if (!options.plan.empty() && !plan) {
      // `--plan` is not checked itself, but why its worlds are not must be seen.
      plan = compiler::compileFile(options.plan, options.compile);
      if (plan->diagnostics.hasErrors()) report.add(plan->sources, plan->diagnostics);
    }
    if (plan && plan->program) {
      Diagnostics diags;
      compiler::compileWorld(file, &*plan->program, plan->sources, diags, options.compile);
      diags.sort();
      report.add(plan->sources, diags);
      continue;
    }
    // No program to check the rules against: the file's syntax and form only.
    compiler::Compilation alone = compiler::compileFile(file, options.compile);
    report.add(alone.sources, alone.diagnostics);
    if (!plan && !alone.diagnostics.hasErrors()) {
      std::cerr << "marie check: `" << file
                << "` is a world, whose rules are checked against a plan: name the plan before "
                   "it (`marie check PLAN "
                << file << "`) or with `--plan PLAN`\n";
      worldWithoutPlan = true;
    }
  }
  bool written = true;
  bool errors = report.finish(written);
  if (!written) return ExitStatus::OutputError;
  if (errors) return ExitStatus::Failed;
  return worldWithoutPlan ? ExitStatus::Usage : ExitStatus::Ok;
}

}  // namespace

CommandRun setupCheck(CLI::App& command) {
  auto options = std::make_shared<CheckOptions>();
  command.description(
      "Run every static check on each FILE: names, types, tree structure, conditions,\n"
      "goal reachability, and the warnings. A .world FILE is checked against the plan\n"
      "given with --plan, else against the last .plan FILE before it. Exit status: 0\n"
      "when there is no error (warnings allowed, unless --werror), 1 otherwise, 2 for a\n"
      "bad command line (a world without a plan to check it against), 4 when the\n"
      "--format json output could not be written.");
  command.add_option("files", options->files, "The .plan, .macro or .world files to check")
      ->required();
  command
      .add_option("--plan", options->plan,
                  "Check every .world FILE against PLAN (PLAN itself is not reported on, "
                  "unless it has errors)")
      ->type_name("PLAN");
  command.add_option("--format", options->format, "How to print diagnostics: text or json")
      ->check(CLI::IsMember({"text", "json"}));
  command.add_flag("--werror", options->werror, "Count warnings as errors");
  addCompileOptions(command, options->compile);
  return [options] { return runCheck(*options); };
}

}  // namespace marie::driver
