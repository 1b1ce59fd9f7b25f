// A value as the language writes it (`0.5 m/s`, `"room 2"`, `left`), for
// labels and messages that show a call's arguments.
#pragma once

#include <string>

#include "ir/ir.hpp"

namespace marie::ir {

// Quantities in m, s, deg and m/s (docs/reference.md, section 2), numbers in
// their shortest form. An enum value out of range of `program` is written as
// its number.
std::string valueText(const Program& program, const Type& type, const Value& value);

}  // namespace marie::ir
