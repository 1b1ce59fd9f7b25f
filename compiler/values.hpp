// Typed values: an argument or default literal checked against its
// parameter's type and converted to SI units.
#pragma once

#include <string_view>

#include "compiler/model.hpp"

namespace marie::compiler {

// The name of a built-in type (`length`, ...), or empty for an enum.
std::string_view typeName(ir::TypeKind kind);

// Looks a built-in type name up; false when `name` is not one.
bool builtinType(std::string_view name, ir::TypeKind& kind);

// Checks `value` against `type` for the parameter `parameter` and converts it
// into `out`. Reports and returns false on a mismatch.
bool convertValue(Model& model, const ast::Value& value, const ir::Type& type,
                  std::string_view parameter, Diagnostics& diags, ir::Value& out);

}  // namespace marie::compiler
