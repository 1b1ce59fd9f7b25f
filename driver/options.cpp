#include "driver/options.hpp"

#include <charconv>
#include <cmath>
#include <string_view>

namespace marie::driver {

namespace {

bool isDigit(char c) {
  return c >= '0' && c <= '9';
}

// The length of the decimal number at the start of `text` (`12`, `0.5`,
// `.5`, `3.`), or 0 when there is none.
std::size_t decimalLength(std::string_view text) {
  std::size_t at = 0, digits = 0;
  while (at < text.size() && isDigit(text[at])) ++at, ++digits;
  if (at < text.size() && text[at] == '.') {
    ++at;
    while (at < text.size() && isDigit(text[at])) ++at, ++digits;
  }
  return digits == 0 ? 0 : at;
}

// A whole number made of decimal digits only; nullopt when it is empty, has
// anything else (a sign, spaces, `0x`) or does not fit 64 bits.
std::optional<std::uint64_t> parseWholeNumber(std::string_view text) {
  if (text.empty()) return std::nullopt;
  for (char c : text) {
    if (!isDigit(c)) return std::nullopt;
  }
  std::uint64_t value = 0;
  auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc{} || end != text.data() + text.size()) return std::nullopt;
  return value;
}

std::string backticked(const std::string& text) {
  return "`" + text + "`";
}

}  // namespace

void addCompileOptions(CLI::App& command, compiler::CompileOptions& options) {
  // allow_extra_args(false): a vector option would otherwise take every word
  // after it, the plan's path included.
  command
      .add_option("-I,--include", options.includeDirs,
                  "Also look for imports in DIR (after the importing file's folder); repeatable")
      ->type_name("DIR")
      ->allow_extra_args(false);
  command
      .add_option("--library", options.libraryFiles,
                  "Add the macros of FILE to the planner's library (after the program's own); "
                  "repeatable")
      ->type_name("FILE")
      ->allow_extra_args(false);
}

std::optional<marie::Millis> parseDuration(const std::string& text, const std::string& bareUnit) {
  std::size_t used = decimalLength(text);
  if (used == 0) return std::nullopt;
  double value = 0;
  auto [end, error] = std::from_chars(text.data(), text.data() + used, value);
  if (error != std::errc{} || end != text.data() + used) return std::nullopt;
  std::string unit = text.substr(used);
  while (!unit.empty() && unit.front() == ' ') unit.erase(0, 1);
  if (unit.empty()) unit = bareUnit;
  double scale = unit == "ms" ? 1 : unit == "s" ? 1000 : unit == "min" ? 60000 : -1;
  if (scale < 0) return std::nullopt;
  double millis = value * scale;
  if (!std::isfinite(millis) || millis > static_cast<double>(kMaxDurationMs)) return std::nullopt;
  return static_cast<marie::Millis>(std::llround(millis));
}

CLI::Validator durationValue(const std::string& bareUnit, bool allowZero) {
  std::string example = bareUnit == "ms" ? "`100ms` or `0.5s`" : "`120s` or `2min`";
  return CLI::Validator(
      [bareUnit, allowZero, example](std::string& value) -> std::string {
        std::optional<marie::Millis> parsed = parseDuration(value, bareUnit);
        if (parsed && (allowZero || *parsed > 0)) return "";
        return "expects " + std::string(allowZero ? "a" : "a positive") + " duration such as " +
               example + " (a bare number is " + bareUnit + ", at most " +
               std::to_string(kMaxDurationMs / 1000) + " s), found " + backticked(value);
      },
      "");
}

CLI::Validator wholeNumberIn(std::uint64_t min, std::uint64_t max) {
  return CLI::Validator(
      [min, max](std::string& value) -> std::string {
        std::optional<std::uint64_t> parsed = parseWholeNumber(value);
        if (parsed && *parsed >= min && *parsed <= max) {
          value = std::to_string(*parsed);
          return "";
        }
        return "expects a whole number from " + std::to_string(min) + " to " + std::to_string(max) +
               ", found " + backticked(value);
      },
      // Help shows the range, except the full range of a seed.
      min == 0 && max == UINT64_MAX ? ""
                                    : "[" + std::to_string(min) + ", " + std::to_string(max) + "]");
}

CLI::Validator secondsValue(double maxSeconds) {
  return CLI::Validator(
      [maxSeconds](std::string& value) -> std::string {
        std::size_t used = decimalLength(value);
        double seconds = 0;
        if (used != 0 && used == value.size()) {
          auto [end, error] = std::from_chars(value.data(), value.data() + used, seconds);
          // At least a millisecond: the consumers count in milliseconds.
          if (error == std::errc{} && end == value.data() + used && seconds >= 0.001 &&
              seconds <= maxSeconds)
            return "";
        }
        return "expects a number of seconds from 0.001 to " +
               std::to_string(static_cast<long long>(maxSeconds)) +
               ", such as `10` or `0.5`, found " + backticked(value);
      },
      "");
}

CLI::Validator shardValue(std::uint64_t maxCount) {
  return CLI::Validator(
      [maxCount](std::string& value) -> std::string {
        // `auto` and `auto/N` take K (and N) from a scheduler's environment
        // when the command runs (`marie experiment --shard auto`).
        if (value == "auto") return "";
        if (value.starts_with("auto/")) {
          std::optional<std::uint64_t> n = parseWholeNumber(std::string_view(value).substr(5));
          if (n && *n >= 1 && *n <= maxCount) {
            value = "auto/" + std::to_string(*n);
            return "";
          }
          return "expects auto/N with 1 <= N <= " + std::to_string(maxCount) + ", found " +
                 backticked(value);
        }
        std::size_t slash = value.find('/');
        if (slash != std::string::npos) {
          std::optional<std::uint64_t> k =
              parseWholeNumber(std::string_view(value).substr(0, slash));
          std::optional<std::uint64_t> n =
              parseWholeNumber(std::string_view(value).substr(slash + 1));
          if (k && n && *k >= 1 && *k <= *n && *n <= maxCount) {
            value = std::to_string(*k) + "/" + std::to_string(*n);
            return "";
          }
        }
        return "expects K/N with 1 <= K <= N <= " + std::to_string(maxCount) +
               ", such as `2/4`, or `auto`, found " + backticked(value);
      },
      "");
}

CLI::Option* addPlannerTimingOptions(CLI::App& command, PlannerTimingOptions& options,
                                     const std::string& modelHelp) {
  command
      .add_option("--planner-latency", options.plannerLatency,
                  "Each planner answer arrives this much simulated time after the request "
                  "(default 0; a bare number is s)")
      ->type_name("DURATION");
  CLI::Option* budget =
      command
          .add_option("--predict-budget", options.predictBudget,
                      "+predict: preparations kept at once, asked or answered (default 4)")
          ->transform(wholeNumberIn(1, 1000));
  command.add_option("--predict-model", options.predictModel, modelHelp)->type_name("FILE");
  return budget;
}

}  // namespace marie::driver
