// Conditions and turn lists: what can never hold or never be written. A
// sensor flag in a turn list, a flag in both lists or twice in one, a
// condition that contradicts itself, an `initial` against an inherited `during`.
#include <fmt/format.h>

#include "compiler/passes.hpp"

namespace marie::compiler {
namespace {

void checkTurnList(const Model& model, LiteralRange list, std::string_view clause,
                   Diagnostics& diags) {
  for (std::uint32_t i = list.begin; i < list.end; ++i) {
    const Literal& entry = model.literals[i];
    if (entry.flag == ir::kNone) continue;
    const FlagSymbol& flag = model.flags[entry.flag];
    if (flag.sensor) diags.sensor_in_turn_list(entry.span(), flag.name, clause);
    for (std::uint32_t j = list.begin; j < i; ++j) {
      if (model.literals[j].flag == entry.flag) {
        diags.duplicate_flag_in_list(entry.span(), flag.name);
        break;
      }
    }
  }
}

// Whether checkTurnList can find anything: a list of one flag only when it
// is a sensor.
bool mayReportTurnList(const Model& model, LiteralRange list) {
  if (list.size() != 1) return !list.empty();
  const Literal& entry = model.literals[list.begin];
  return entry.flag != ir::kNone && model.flags[entry.flag].sensor;
}

// Reported once per flag, at its occurrence in whichever list comes later.
void checkBothLists(const Model& model, LiteralRange turnOn, LiteralRange turnOff,
                    Diagnostics& diags) {
  if (turnOn.empty() || turnOff.empty()) return;
  bool onFirst =
      model.literals[turnOn.begin].span().begin < model.literals[turnOff.begin].span().begin;
  LiteralRange earlier = onFirst ? turnOn : turnOff;
  LiteralRange later = onFirst ? turnOff : turnOn;
  for (std::uint32_t i = later.begin; i < later.end; ++i) {
    const Literal& entry = model.literals[i];
    if (entry.flag == ir::kNone) continue;
    bool repeated = false;
    for (std::uint32_t j = later.begin; j < i; ++j)
      repeated |= model.literals[j].flag == entry.flag;
    if (repeated) continue;
    for (std::uint32_t j = earlier.begin; j < earlier.end; ++j) {
      if (model.literals[j].flag == entry.flag) {
        diags.flag_in_both_turn_lists(entry.span(), model.flags[entry.flag].name);
        break;
      }
    }
  }
}

// `a, !a`: reported at the later literal, once per flag.
void checkSelfContradiction(const Model& model, LiteralRange condition, Diagnostics& diags) {
  if (condition.size() < 2) return;  // the common case: nothing to contradict
  for (std::uint32_t i = condition.begin; i < condition.end; ++i) {
    const Literal& literal = model.literals[i];
    if (literal.flag == ir::kNone) continue;
    bool seenTrue = false, seenFalse = false;
    for (std::uint32_t j = condition.begin; j < i; ++j) {
      if (model.literals[j].flag != literal.flag) continue;
      (model.literals[j].negated ? seenFalse : seenTrue) = true;
    }
    bool opposite = literal.negated ? seenTrue : seenFalse;
    bool reported = seenTrue && seenFalse;
    if (opposite && !reported)
      diags.contradictory_condition(literal.span(), model.flags[literal.flag].name);
  }
}

// An `initial` literal against the `during` of an ancestor within the same
// mission or macro tree: the nearest such ancestor is named.
void checkInheritedDuring(const Model& model, const CheckedNode& node, Diagnostics& diags) {
  if (node.enclosingDuring == ir::kNone) return;
  LiteralRange initial = model.initial(node);
  for (std::uint32_t i = initial.begin; i < initial.end; ++i) {
    const Literal& literal = model.literals[i];
    if (literal.flag == ir::kNone) continue;
    const Literal* clash = nullptr;
    for (ir::NodeId a = node.enclosingDuring; a != ir::kNone && !clash;
         a = model.nodes[a].enclosingDuring) {
      LiteralRange during = model.during(model.nodes[a]);
      for (const Literal* d = model.begin(during); d != model.end(during); ++d) {
        if (d->flag == literal.flag && d->negated != literal.negated) {
          clash = d;
          break;
        }
      }
    }
    if (!clash) continue;
    diags
        .initial_contradicts_during(literal.span(), literalText(model, literal),
                                    literalText(model, *clash))
        .note(clash->span(),
              fmt::format("the enclosing `during` requires `{}` here", literalText(model, *clash)));
  }
}

}  // namespace

void checkNodeConditions(const Model& model, const CheckedNode& node,
                         const Model::NodeLiterals& parts, bool initialMayClash,
                         Diagnostics& diags) {
  // Most nodes have short lists or none: each check is called only when its
  // list can hold what it looks for.
  LiteralRange turnOn = parts[LiteralPart::TurnOn], turnOff = parts[LiteralPart::TurnOff];
  if (mayReportTurnList(model, turnOn)) checkTurnList(model, turnOn, "turn_on", diags);
  if (mayReportTurnList(model, turnOff)) checkTurnList(model, turnOff, "turn_off", diags);
  if (!turnOn.empty() && !turnOff.empty()) checkBothLists(model, turnOn, turnOff, diags);
  LiteralRange initial = parts[LiteralPart::Initial], during = parts[LiteralPart::During];
  if (mayContradict(model, initial)) checkSelfContradiction(model, initial, diags);
  if (mayContradict(model, during)) checkSelfContradiction(model, during, diags);
  LiteralRange final = parts[LiteralPart::Final];
  if (mayContradict(model, final)) checkSelfContradiction(model, final, diags);
  if (initialMayClash && !initial.empty() && node.enclosingDuring != ir::kNone)
    checkInheritedDuring(model, node, diags);
}

}  // namespace marie::compiler
