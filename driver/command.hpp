// Subcommands of `marie` register themselves here, one file each, so that
// main.cpp stays a short list-free dispatcher.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "driver/exit_status.hpp"

namespace marie::driver {

// What runs a subcommand once its command line is parsed.
using CommandRun = std::function<ExitStatus()>;

// Configures the subcommand's options and returns what runs it.
using CommandSetup = std::function<CommandRun(CLI::App& command)>;

struct CommandInfo {
  std::string name;
  std::string description;
  int order;  // position in `marie --help`
  CommandSetup setup;
};

std::vector<CommandInfo>& commands();

struct RegisterCommand {
  RegisterCommand(std::string name, std::string description, int order, CommandSetup setup) {
    commands().push_back({std::move(name), std::move(description), order, std::move(setup)});
  }
};

// Whether standard output / error should be coloured: a terminal, and no NO_COLOR.
bool colourStdout();
bool colourStderr();

}  // namespace marie::driver
