// Command-line pieces shared by the subcommands: the options that say how to
// compile a plan, and durations.
#pragma once

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "compiler/compile.hpp"
#include "runtime/world.hpp"

namespace marie::driver {

// Adds -I DIR and --library FILE to a subcommand.
void addCompileOptions(CLI::App& command, compiler::CompileOptions& options);

// A duration on the command line: `250ms`, `0.5s`, `2min`, or a bare number
// in `bareUnit` ("ms" or "s"). Returns nullopt for anything else.
std::optional<marie::Millis> parseDuration(const std::string& text, const std::string& bareUnit);

}  // namespace marie::driver
