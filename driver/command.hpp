// The subcommands of `marie`, one file each. main.cpp lists them, in the
// order of `marie --help`, with these functions.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

#include "driver/exit_status.hpp"

namespace marie::driver {

// What runs a subcommand once its command line is parsed.
using CommandRun = std::function<ExitStatus()>;

// Each adds its subcommand's options (and description) to `command` and
// returns what runs it.
CommandRun setupCheck(CLI::App& command);       // check_command.cpp
CommandRun setupFmt(CLI::App& command);         // fmt_command.cpp
CommandRun setupCompile(CLI::App& command);     // compile_command.cpp
CommandRun setupRun(CLI::App& command);         // run_command.cpp
CommandRun setupGraph(CLI::App& command);       // graph_command.cpp
CommandRun setupExperiment(CLI::App& command);  // experiment_command.cpp
CommandRun setupPlanner(CLI::App& command);     // planner_command.cpp
CommandRun setupLsp(CLI::App& command);         // lsp_command.cpp
CommandRun setupMonitor(CLI::App& command);     // monitor_command.cpp

// Whether standard output / error should be coloured: a terminal, and no NO_COLOR.
bool colourStdout();
bool colourStderr();

}  // namespace marie::driver
