// An argument value as JSON, written once for the IR's JSON form (`marie
// compile --emit ir`) and the `exec:` world protocol (docs/world-protocol.md):
// a quantity as a number in SI units (m, s, rad, m/s), an enum value by its
// name. A template on the JSON type, so that the IR's headers need no JSON
// library: each user instantiates it with its own (nlohmann::ordered_json).
#pragma once

#include <string>

#include "ir/ir.hpp"

namespace marie::ir {

// An id out of range of `program` (no such string or enum value) is written
// as what it holds rather than read out of bounds.
template <typename Json>
Json valueJson(const Program& program, const Type& type, const Value& value) {
  switch (type.kind) {
    case TypeKind::Bool:
      return value.boolean;
    case TypeKind::Int:
      return value.integer;
    case TypeKind::String:
      return value.text < program.strings.size() ? std::string(program.str(value.text))
                                                 : std::string();
    case TypeKind::Enum:
      if (type.enumId < program.enums.size() &&
          value.enumValue < program.enums[type.enumId].values.size()) {
        return std::string(program.str(program.enums[type.enumId].values[value.enumValue]));
      }
      return value.enumValue;
    default:  // number and the quantities
      return value.kind == TypeKind::Int ? static_cast<double>(value.integer) : value.number;
  }
}

}  // namespace marie::ir
