// `marie`: one binary, one subcommand per tool, each in its own file. This is
// the one list of them: a subcommand is added here and in command.hpp.
#include <cstdlib>
#include <iostream>
#include <vector>

#include <unistd.h>

#include <marie/version.hpp>

#include "driver/command.hpp"

namespace marie::driver {
namespace {

struct Subcommand {
  const char* name;
  const char* description;  // a subcommand's setup may replace it with a longer one
  CommandRun (*setup)(CLI::App& command);
};

// In the order of `marie --help`.
constexpr Subcommand kSubcommands[] = {
    {"check", "Check plans, macro libraries and worlds without running them", setupCheck},
    {"fmt", "Format .plan, .macro and .world files in the canonical layout", setupFmt},
    {"compile", "Compile a plan and print its checked IR", setupCompile},
    {"run", "Run a plan's mission against a world, with the on-line planner", setupRun},
    {"graph", "Draw a plan tree (and what a run's trace did to it) with Graphviz", setupGraph},
    {"experiment", "Run a mission many times and summarise it per planner strategy",
     setupExperiment},
    {"planner", "Serve the on-line planner over the network (`planner serve`)", setupPlanner},
    {"monitor", "Replay a run's trace in the monitor's page (live: `run --monitor`)", setupMonitor},
    {"lsp", "Run the language server over standard input and output (for editors)", setupLsp},
};

bool colourFor(int fd) {
  return std::getenv("NO_COLOR") == nullptr && isatty(fd) != 0;
}

}  // namespace

bool colourStdout() {
  return colourFor(STDOUT_FILENO);
}
bool colourStderr() {
  return colourFor(STDERR_FILENO);
}

}  // namespace marie::driver

int main(int argc, char** argv) {
  using namespace marie::driver;
  CLI::App app{
      "marie: the toolchain of the MARIE robot plan language.\n"
      "Write plan trees that repair themselves while they run: check them, format them,\n"
      "run them against a simulated world with the on-line planner, and study them.",
      "marie"};
  app.set_version_flag("--version", std::string("marie ") + MARIE_VERSION_STRING);
  app.require_subcommand(1);
  app.fallthrough(false);

  std::vector<std::pair<CLI::App*, CommandRun>> runners;
  for (const Subcommand& subcommand : kSubcommands) {
    CLI::App* command = app.add_subcommand(subcommand.name, subcommand.description);
    runners.emplace_back(command, subcommand.setup(*command));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "marie: " << e.what() << "\n(run `marie --help`, or `marie COMMAND --help`)\n";
    return exitCode(ExitStatus::Usage);
  }
  for (auto& [command, run] : runners) {
    if (command->parsed()) return exitCode(run());
  }
  return exitCode(ExitStatus::Usage);
}
