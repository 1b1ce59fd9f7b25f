#include "ir/ir.hpp"

#include <algorithm>
#include <cstring>

namespace marie::ir {

std::string_view kindName(NodeKind kind) {
  switch (kind) {
    case NodeKind::And:
      return "and";
    case NodeKind::Or:
      return "or";
    case NodeKind::Action:
      return "action";
    case NodeKind::Simple:
      return "simple";
    case NodeKind::Elementary:
      return "elementary";
  }
  return "and";
}

std::string_view typeKindName(TypeKind kind) {
  switch (kind) {
    case TypeKind::Bool:
      return "bool";
    case TypeKind::Int:
      return "int";
    case TypeKind::Number:
      return "number";
    case TypeKind::String:
      return "string";
    case TypeKind::Length:
      return "length";
    case TypeKind::Duration:
      return "duration";
    case TypeKind::Angle:
      return "angle";
    case TypeKind::Speed:
      return "speed";
    case TypeKind::Enum:
      return "";
  }
  return "";
}

std::string Program::typeName(const Type& type) const {
  if (type.kind != TypeKind::Enum) return std::string(typeKindName(type.kind));
  return type.enumId < enums.size() ? std::string(str(enums[type.enumId].name)) : "enum";
}

bool Program::empty(CondId c) const {
  const std::uint64_t* t = mustTrue(c);
  const std::uint64_t* f = mustFalse(c);
  for (std::uint32_t w = 0; w < flagWords; ++w) {
    if (t[w] != 0 || f[w] != 0) return false;
  }
  return true;
}

std::vector<std::uint64_t> Program::initialStatus() const {
  std::vector<std::uint64_t> status(flagWords, 0);
  for (FlagId f = 0; f < flags.size(); ++f) {
    if (flags[f].initial) status[f / 64] |= std::uint64_t{1} << (f % 64);
  }
  return status;
}

StringId Program::intern(std::string_view text) {
  // A producer that interned with its own index (the compiler's lowering)
  // leaves this one behind; it is rebuilt on first use.
  if (stringIndex.size() != strings.size()) {
    stringIndex.clear();
    for (std::size_t i = 0; i < strings.size(); ++i)
      stringIndex.try_emplace(strings[i], static_cast<StringId>(i));
  }
  auto [it, inserted] =
      stringIndex.try_emplace(std::string(text), static_cast<StringId>(strings.size()));
  if (inserted) strings.emplace_back(text);
  return it->second;
}

CondId Program::addCondition(const std::vector<FlagId>& mustBeTrue,
                             const std::vector<FlagId>& mustBeFalse) {
  std::vector<std::uint64_t> words(2 * flagWords, 0);
  for (FlagId f : mustBeTrue) words[f / 64] |= std::uint64_t{1} << (f % 64);
  for (FlagId f : mustBeFalse) words[flagWords + f / 64] |= std::uint64_t{1} << (f % 64);
  return addCondition(words.data(), words.data() + flagWords);
}

namespace {

std::uint64_t conditionHash(const std::uint64_t* mustBeTrue, const std::uint64_t* mustBeFalse,
                            std::uint32_t flagWords) {
  std::uint64_t hash = 1469598103934665603ull;
  for (std::uint32_t w = 0; w < flagWords; ++w) {
    hash = (hash ^ mustBeTrue[w]) * 1099511628211ull;
    hash = (hash ^ mustBeFalse[w]) * 1099511628211ull;
  }
  return hash;
}

}  // namespace

CondId Program::addCondition(const std::uint64_t* mustBeTrue, const std::uint64_t* mustBeFalse) {
  if (conditionWords.empty()) conditionWords.assign(2 * flagWords, 0);  // condition 0: empty
  // As for intern(): a producer with its own index (the compiler's lowering)
  // leaves this one behind, and it is rebuilt on first use.
  if (conditionIndex.size() + 1 != conditionCount()) {
    conditionIndex.clear();
    for (CondId c = 1; c < conditionCount(); ++c)
      conditionIndex.emplace(conditionHash(mustTrue(c), mustFalse(c), flagWords), c);
  }
  std::uint64_t hash = conditionHash(mustBeTrue, mustBeFalse, flagWords);
  auto sameAs = [&](CondId c) {
    return std::memcmp(mustTrue(c), mustBeTrue, flagWords * 8) == 0 &&
           std::memcmp(mustFalse(c), mustBeFalse, flagWords * 8) == 0;
  };
  if (sameAs(kEmpty)) return kEmpty;
  auto [first, last] = conditionIndex.equal_range(hash);
  for (auto it = first; it != last; ++it) {
    if (sameAs(it->second)) return it->second;
  }
  CondId id = conditionCount();
  conditionWords.insert(conditionWords.end(), mustBeTrue, mustBeTrue + flagWords);
  conditionWords.insert(conditionWords.end(), mustBeFalse, mustBeFalse + flagWords);
  conditionIndex.emplace(hash, id);
  return id;
}

std::string Program::path(NodeId node) const {
  std::vector<NodeId> chain;
  for (NodeId n = node; n != kNone; n = nodes[n].parent) chain.push_back(n);
  std::string out;
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
    if (!out.empty()) out += '/';
    out += str(nodes[*it].name);
  }
  return out;
}

std::size_t Program::memoryBytes() const {
  std::size_t bytes = 0;
  for (const std::string& s : strings) bytes += s.capacity() + sizeof(std::string);
  bytes += flags.capacity() * sizeof(Flag);
  bytes += conditionWords.capacity() * sizeof(std::uint64_t);
  for (const Enum& e : enums) bytes += sizeof(Enum) + e.values.capacity() * sizeof(StringId);
  bytes += operations.capacity() * sizeof(Operation);
  bytes += parameters.capacity() * sizeof(Parameter);
  bytes += calls.capacity() * sizeof(Call);
  bytes += arguments.capacity() * sizeof(Value);
  bytes += nodes.capacity() * sizeof(Node);
  bytes += nodeSpans.capacity() * sizeof(Span);
  bytes += macros.capacity() * sizeof(Macro);
  for (const std::vector<MacroId>& list : macroLists)
    bytes += sizeof(list) + list.capacity() * sizeof(MacroId);
  return bytes;
}

}  // namespace marie::ir
