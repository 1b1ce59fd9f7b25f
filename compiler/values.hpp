// Typed values: an argument or default literal checked against its
// parameter's type and converted to SI units.
#pragma once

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

// The unit named `name`, or null when the language has none of that name.
const Unit* findUnit(std::string_view name);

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

// Checks `value` against `type` for the parameter `parameter` and converts it
// into `out`. Reports and returns false on a mismatch.
bool convertValue(Model& model, const ast::Value& value, const ir::Type& type,
                  std::string_view parameter, Diagnostics& diags, ir::Value& out);

}  // namespace marie::compiler
