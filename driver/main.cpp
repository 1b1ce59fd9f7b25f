// `marie`: one binary, one subcommand per tool (check, fmt, compile, run,
// graph, experiment, lsp). Each subcommand lives in its own file.
#include <algorithm>
#include <cstdlib>
#include <iostream>

#include <unistd.h>

#include <marie/version.hpp>

#include "driver/command.hpp"

namespace marie::driver {

std::vector<CommandInfo>& commands() {
  static std::vector<CommandInfo> registered;
  return registered;
}

static bool colourFor(int fd) {
  return std::getenv("NO_COLOR") == nullptr && isatty(fd) != 0;
}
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

  auto& registered = commands();
  std::stable_sort(registered.begin(), registered.end(),
                   [](const CommandInfo& a, const CommandInfo& b) { return a.order < b.order; });
  std::vector<std::pair<CLI::App*, CommandRun>> runners;
  for (CommandInfo& command : registered) {
    CLI::App* sub = app.add_subcommand(command.name, command.description);
    runners.emplace_back(sub, command.setup(*sub));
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
  for (auto& [sub, run] : runners) {
    if (sub->parsed()) return exitCode(run());
  }
  return exitCode(ExitStatus::Usage);
}
