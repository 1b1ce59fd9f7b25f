// Command-line pieces shared by the subcommands: the options that say how to
// compile a plan, durations, and the checks of numeric options, so that a
// NaN, an infinity, an overflow or a value out of range is a usage error
// (exit 2) naming the option, never a value that wraps around.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "compiler/compile.hpp"
#include "runtime/world.hpp"

namespace marie::driver {

// Adds -I DIR and --library FILE to a subcommand. Each takes one value and
// may be repeated, before or after the positional arguments.
void addCompileOptions(CLI::App& command, compiler::CompileOptions& options);

// The longest duration an option accepts: about 31 years, far beyond any
// mission, and far below where milliseconds would overflow.
inline constexpr marie::Millis kMaxDurationMs = 1'000'000'000'000;

// A duration on the command line: `250ms`, `0.5s`, `2min`, or a bare number
// in `bareUnit` ("ms" or "s"); decimal digits with an optional fraction, at
// most kMaxDurationMs. Returns nullopt for anything else (a sign, an
// exponent, `nan`, `inf`, a value too large).
std::optional<marie::Millis> parseDuration(const std::string& text, const std::string& bareUnit);

// Checks of option values, for CLI::Option::check or ::transform; each
// message says what the option expects and what it found.

// A duration for parseDuration with `bareUnit`; zero only if `allowZero`.
CLI::Validator durationValue(const std::string& bareUnit, bool allowZero);

// A whole number in decimal digits from `min` to `max`. Use it with
// transform(): it rewrites the value without leading zeros, which CLI11
// would otherwise read as octal.
CLI::Validator wholeNumberIn(std::uint64_t min, std::uint64_t max);

// --planner-latency, --predict-budget and --predict-model, which `run` and
// `experiment` share (docs/runtime.md, "Planner latency", "Working ahead").
struct PlannerTimingOptions {
  std::string plannerLatency = "0";
  int predictBudget = 4;
  std::string predictModel;
};

// Adds the three options to `command`; `modelHelp` says where a model comes
// from. Returns --predict-budget, so that a caller can tell it was given.
CLI::Option* addPlannerTimingOptions(CLI::App& command, PlannerTimingOptions& options,
                                     const std::string& modelHelp);

// A decimal number of seconds, at least 0.001 (a millisecond) and at most
// `maxSeconds`.
CLI::Validator secondsValue(double maxSeconds);

// A shard `K/N` with 1 <= K <= N <= maxCount, or `auto` or `auto/N` (K, and
// N unless given, from a scheduler's environment when the command runs).
CLI::Validator shardValue(std::uint64_t maxCount);

}  // namespace marie::driver
