#include "ir/value_text.hpp"

#include <numbers>

#include <fmt/format.h>

namespace marie::ir {

std::string valueText(const Program& program, const Type& type, const Value& value) {
  switch (type.kind) {
    case TypeKind::Bool:
      return value.boolean ? "true" : "false";
    case TypeKind::Int:
      return fmt::format("{}", value.integer);
    case TypeKind::Number:
      return fmt::format("{:g}", value.number);
    case TypeKind::String:
      return value.text == kNone ? "\"\"" : fmt::format("\"{}\"", program.str(value.text));
    case TypeKind::Length:
      return fmt::format("{:g} m", value.number);
    case TypeKind::Duration:
      return fmt::format("{:g} s", value.number);
    case TypeKind::Angle:
      return fmt::format("{:g} deg", value.number * 180.0 / std::numbers::pi);
    case TypeKind::Speed:
      return fmt::format("{:g} m/s", value.number);
    case TypeKind::Enum: {
      if (type.enumId >= program.enums.size()) return fmt::format("{}", value.enumValue);
      const Enum& e = program.enums[type.enumId];
      if (value.enumValue >= e.values.size()) return fmt::format("{}", value.enumValue);
      return std::string(program.str(e.values[value.enumValue]));
    }
  }
  return {};
}

}  // namespace marie::ir
