// The value printers of the IR: as the language writes a value (labels of
// `marie graph`) and as JSON (the IR's JSON form and the `exec:` world
// protocol), for every type and for an enum value the program does not have.
#include <doctest/doctest.h>

#include <numbers>
#include <string>

#include <nlohmann/json.hpp>

#include "ir/value_json.hpp"
#include "ir/value_text.hpp"

namespace {

using namespace marie;

struct Printed {
  std::string text;
  std::string json;
};

Printed print(const ir::Program& program, ir::Type type, ir::Value value) {
  value.kind = type.kind;
  return {ir::valueText(program, type, value),
          ir::valueJson<nlohmann::ordered_json>(program, type, value).dump()};
}

ir::Value number(double n) {
  ir::Value value;
  value.number = n;
  return value;
}

TEST_CASE("values: text as the language writes them, JSON in SI units") {
  ir::Program program;
  ir::Enum side{program.intern("side"), {program.intern("left"), program.intern("right")}, {}};
  program.enums.push_back(side);
  ir::Value yes, seven, room, right, outside;
  yes.boolean = true;
  seven.integer = 7;
  room.text = program.intern("room 2");
  right.enumValue = 1;
  outside.enumValue = 5;

  auto check = [&](ir::TypeKind kind, ir::Value value, std::string text, std::string json) {
    Printed printed = print(program, {kind, kind == ir::TypeKind::Enum ? 0u : ir::kNone}, value);
    CHECK(printed.text == text);
    CHECK(printed.json == json);
  };
  check(ir::TypeKind::Bool, yes, "true", "true");
  check(ir::TypeKind::Int, seven, "7", "7");
  check(ir::TypeKind::Number, number(0.25), "0.25", "0.25");
  check(ir::TypeKind::String, room, "\"room 2\"", "\"room 2\"");
  check(ir::TypeKind::Length, number(1.5), "1.5 m", "1.5");
  check(ir::TypeKind::Duration, number(3), "3 s", "3.0");
  check(ir::TypeKind::Angle, number(std::numbers::pi / 2), "90 deg", "1.5707963267948966");
  check(ir::TypeKind::Speed, number(0.5), "0.5 m/s", "0.5");
  check(ir::TypeKind::Enum, right, "right", "\"right\"");
  check(ir::TypeKind::Enum, outside, "5", "5");
}

TEST_CASE("values: a string never set is empty") {
  ir::Program program;
  Printed printed = print(program, {ir::TypeKind::String, ir::kNone}, ir::Value{});
  CHECK(printed.text == "\"\"");
  CHECK(printed.json == "\"\"");
}

}  // namespace
