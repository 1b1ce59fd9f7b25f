// Typed values: an argument or default literal checked against its
// parameter's type and converted to SI units.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <numbers>
#include <string>
#include <string_view>

#include "compiler/model.hpp"

namespace marie::compiler {

// A unit of a quantity type, with the factor to its SI unit.
struct Unit {
  std::string_view name;
  ir::TypeKind dimension;
  double toSi;
};

// Every unit of the language (docs/reference.md, "Types and values").
inline constexpr std::array kUnits = {
    Unit{"m", ir::TypeKind::Length, 1.0},
    Unit{"cm", ir::TypeKind::Length, 0.01},
    Unit{"mm", ir::TypeKind::Length, 0.001},
    Unit{"s", ir::TypeKind::Duration, 1.0},
    Unit{"ms", ir::TypeKind::Duration, 0.001},
    Unit{"min", ir::TypeKind::Duration, 60.0},
    Unit{"deg", ir::TypeKind::Angle, std::numbers::pi / 180.0},
    Unit{"rad", ir::TypeKind::Angle, 1.0},
    Unit{"m/s", ir::TypeKind::Speed, 1.0},
};

// A unit's name of up to three bytes as one number, its length in the top
// byte: the units are compared as numbers, with no loads of their names.
constexpr std::uint32_t unitKey(std::string_view name) {
  std::uint32_t key = static_cast<std::uint32_t>(name.size()) << 24;
  for (std::size_t i = 0; i < name.size(); ++i)
    key |= static_cast<std::uint32_t>(static_cast<unsigned char>(name[i])) << (8 * i);
  return key;
}

inline constexpr auto kUnitKeys = [] {
  std::array<std::uint32_t, kUnits.size()> keys{};
  for (std::size_t i = 0; i < kUnits.size(); ++i) keys[i] = unitKey(kUnits[i].name);
  return keys;
}();

static_assert(std::all_of(kUnits.begin(), kUnits.end(),
                          [](const Unit& unit) { return unit.name.size() <= 3; }));

// The unit named `name`, or null when the language has none of that name.
// Inline: every quantity of a plan comes here.
inline const Unit* findUnit(std::string_view name) {
  if (name.empty() || name.size() > 3) return nullptr;
  std::uint32_t key = unitKey(name);
  for (std::size_t i = 0; i < kUnitKeys.size(); ++i) {
    if (kUnitKeys[i] == key) return &kUnits[i];
  }
  return nullptr;
}

// `m, cm, mm`: the units of a dimension, for messages.
std::string unitList(ir::TypeKind dimension);

// What a value is, for a type mismatch: `the integer `3``, `the name `p2``.
std::string foundValue(const ast::Value& value);

// The name of a built-in type (`length`, ...), or empty for an enum.
std::string_view typeName(ir::TypeKind kind);

// What a value of `type` must be, as messages say it: "an `int`", "a
// `length` (m, cm, mm)", "a value of enum `side`" (`enumName` is the enum's
// name, empty when it is unknown).
std::string expectedType(const ir::Type& type, std::string_view enumName);

// The name with its article, as a message says it: `a length`, `an angle`.
std::string withArticle(std::string_view name);

// Looks a built-in type name up; false when `name` is not one.
bool builtinType(std::string_view name, ir::TypeKind& kind);

// Converts `value` into `out` when it checks against `type` without a word:
// a `bool`, an `int`, a quantity in a unit of the type's dimension, an enum
// value. False for every other value, which convertValue converts or reports.
// Inline: most values of a plan are of these.
inline bool convertQuietly(const Model& model, const ast::Value& value, const ir::Type& type,
                           ir::Value& out) {
  using Kind = ast::Value::Kind;
  out = ir::Value{};
  out.kind = type.kind;
  switch (type.kind) {
    case ir::TypeKind::Bool:
      if (value.kind != Kind::Bool) return false;
      out.boolean = value.boolean;
      return true;
    case ir::TypeKind::Int:
      if (value.kind != Kind::Int) return false;
      out.integer = value.integer();
      return true;
    case ir::TypeKind::Length:
    case ir::TypeKind::Duration:
    case ir::TypeKind::Angle:
    case ir::TypeKind::Speed: {
      if (value.kind != Kind::Quantity) return false;
      const Unit* unit = findUnit(value.text());
      if (unit == nullptr || unit->dimension != type.kind) return false;
      out.number = value.number() * unit->toSi;
      return true;
    }
    case ir::TypeKind::Enum: {
      if (value.kind != Kind::Name) return false;
      const EnumSymbol& symbol = model.enums[type.enumId];
      for (std::size_t i = 0; i < symbol.values.size(); ++i) {
        if (!sameText(symbol.values[i], value.text())) continue;
        out.enumValue = static_cast<std::uint32_t>(i);
        return true;
      }
      return false;
    }
    default:
      return false;
  }
}

// convertValue for the values convertQuietly leaves: every case, and the
// diagnostics (compiler/values.cpp).
bool convertOrReportValue(Model& model, const ast::Value& value, const ir::Type& type,
                          std::string_view parameter, Diagnostics& diags, ir::Value& out);

// Checks `value` against `type` for the parameter `parameter` and converts it
// into `out`. Reports and returns false on a mismatch.
inline bool convertValue(Model& model, const ast::Value& value, const ir::Type& type,
                         std::string_view parameter, Diagnostics& diags, ir::Value& out) {
  return convertQuietly(model, value, type, out) ||
         convertOrReportValue(model, value, type, parameter, diags, out);
}

}  // namespace marie::compiler
