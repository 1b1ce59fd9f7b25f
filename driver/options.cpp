#include "driver/options.hpp"

#include <cmath>

namespace marie::driver {

void addCompileOptions(CLI::App& command, compiler::CompileOptions& options) {
  command
      .add_option("-I,--include", options.includeDirs,
                  "Also look for imports in DIR (after the importing file's folder)")
      ->type_name("DIR");
  command
      .add_option("--library", options.libraryFiles,
                  "Add the macros of FILE to the planner's library (after the program's own)")
      ->type_name("FILE");
}

std::optional<marie::Millis> parseDuration(const std::string& text, const std::string& bareUnit) {
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  std::string unit = text.substr(used);
  while (!unit.empty() && unit.front() == ' ') unit.erase(0, 1);
  if (unit.empty()) unit = bareUnit;
  double scale = unit == "ms" ? 1 : unit == "s" ? 1000 : unit == "min" ? 60000 : -1;
  if (scale < 0 || !std::isfinite(value) || value < 0 || value * scale > 9.0e15)
    return std::nullopt;
  return static_cast<marie::Millis>(std::llround(value * scale));
}

}  // namespace marie::driver
