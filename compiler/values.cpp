// Type checking of one literal value against a parameter type (section 2 of
// the language reference), with quantities converted to SI.
#include "compiler/values.hpp"

#include <fmt/format.h>

namespace marie::compiler {

std::string unitList(ir::TypeKind dimension) {
  std::string out;
  for (const Unit& unit : kUnits) {
    if (unit.dimension != dimension) continue;
    if (!out.empty()) out += ", ";
    out += unit.name;
  }
  return out;
}

std::string foundValue(const ast::Value& value) {
  switch (value.kind) {
    case ast::Value::Kind::Bool:
      return fmt::format("`{}`", value.boolean ? "true" : "false");
    case ast::Value::Kind::Int:
      return fmt::format("the integer `{}`", value.integer());
    case ast::Value::Kind::Number:
      return fmt::format("the number `{}` without a unit", value.number());
    case ast::Value::Kind::String:
      return "a string";
    case ast::Value::Kind::Name:
      return fmt::format("the name `{}`", value.text());
    case ast::Value::Kind::Quantity:
      if (const Unit* unit = findUnit(value.text()))
        return fmt::format("the {} `{} {}`", typeName(unit->dimension), value.number(),
                           value.text());
      return fmt::format("`{} {}`", value.number(), value.text());
  }
  return "a value";
}

std::string expectedType(const ir::Type& type, std::string_view enumName) {
  switch (type.kind) {
    case ir::TypeKind::Bool:
      return "a `bool` (`true` or `false`)";
    case ir::TypeKind::Int:
      return "an `int`";
    case ir::TypeKind::Number:
      return "a `number`";
    case ir::TypeKind::String:
      return "a `string`";
    case ir::TypeKind::Enum:
      return enumName.empty() ? std::string("an enum value")
                              : fmt::format("a value of enum `{}`", enumName);
    default:
      return fmt::format("a `{}` ({})", typeName(type.kind), unitList(type.kind));
  }
}

std::string_view typeName(ir::TypeKind kind) {
  return ir::typeKindName(kind);
}

std::string withArticle(std::string_view name) {
  const bool vowel =
      !name.empty() && std::string_view("aeiou").find(name[0]) != std::string_view::npos;
  return (vowel ? "an " : "a ") + std::string(name);
}

bool builtinType(std::string_view name, ir::TypeKind& kind) {
  for (ir::TypeKind k :
       {ir::TypeKind::Bool, ir::TypeKind::Int, ir::TypeKind::Number, ir::TypeKind::String,
        ir::TypeKind::Length, ir::TypeKind::Duration, ir::TypeKind::Angle, ir::TypeKind::Speed}) {
    if (typeName(k) == name) {
      kind = k;
      return true;
    }
  }
  return false;
}

bool convertOrReportValue(Model& model, const ast::Value& value, const ir::Type& type,
                          std::string_view parameter, Diagnostics& diags, ir::Value& out) {
  out = ir::Value{};
  out.kind = type.kind;
  using Kind = ast::Value::Kind;
  auto mismatch = [&] {
    diags.type_mismatch(
        value.span,
        expectedType(type, type.kind == ir::TypeKind::Enum ? model.enums[type.enumId].name : ""),
        parameter, foundValue(value));
    return false;
  };
  const Unit* unit = value.kind == Kind::Quantity ? findUnit(value.text()) : nullptr;
  if (value.kind == Kind::Quantity && !unit) {
    diags.unknown_unit(value.unitSpan(), value.text());
    return false;
  }
  switch (type.kind) {
    case ir::TypeKind::Bool:
      if (value.kind != Kind::Bool) return mismatch();
      out.boolean = value.boolean;
      return true;
    case ir::TypeKind::Int:
      if (value.kind != Kind::Int) return mismatch();
      out.integer = value.integer();
      return true;
    case ir::TypeKind::Number:
      if (value.kind == Kind::Int)
        out.number = static_cast<double>(value.integer());
      else if (value.kind == Kind::Number)
        out.number = value.number();
      else
        return mismatch();
      return true;
    case ir::TypeKind::String:
      if (value.kind != Kind::String) return mismatch();
      out.text = static_cast<ir::StringId>(model.strings.size());
      model.strings.push_back(value.text());
      return true;
    case ir::TypeKind::Enum: {
      if (value.kind != Kind::Name) return mismatch();
      const EnumSymbol& symbol = model.enums[type.enumId];
      for (std::size_t i = 0; i < symbol.values.size(); ++i) {
        if (sameText(symbol.values[i], value.text())) {
          out.enumValue = static_cast<std::uint32_t>(i);
          return true;
        }
      }
      Diagnostic& d = diags.undeclared_enum_value(value.span, value.text(), symbol.name);
      std::string close = closestName(value.text(), symbol.values);
      if (!close.empty()) d.fix(value.span, close, fmt::format("did you mean `{}`?", close));
      return false;
    }
    default:
      break;
  }
  // A quantity. A bare number is offered with the dimension's first unit:
  // `timeout: 5` becomes `timeout: 5 s`.
  if (value.kind == Kind::Int || value.kind == Kind::Number) {
    mismatch();
    for (const Unit& offered : kUnits) {
      if (offered.dimension != type.kind) continue;
      std::string number = value.kind == Kind::Int ? fmt::format("{}", value.integer())
                                                   : fmt::format("{}", value.number());
      std::string written = fmt::format("{} {}", number, offered.name);
      diags.all().back().fix(value.span, written, fmt::format("write `{}`", written));
      break;
    }
    return false;
  }
  if (value.kind != Kind::Quantity) return mismatch();
  if (unit->dimension != type.kind) {
    diags.wrong_dimension(value.span, fmt::format("{} {}", value.number(), value.text()),
                          withArticle(typeName(unit->dimension)), parameter,
                          withArticle(typeName(type.kind)), unitList(type.kind));
    return false;
  }
  out.number = value.number() * unit->toSi;
  return true;
}

}  // namespace marie::compiler
