// Lowering: the checked model as an ir::Program. Node ids are kept (the
// model's preorder: the mission tree, then each macro tree in library order),
// siblings get unique names (`name#2`), conditions become bitset pairs.
#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <memory>
#include <unordered_map>

#include <fmt/format.h>

#include "compiler/passes.hpp"

namespace marie::compiler {
namespace {

class Lowering {
 public:
  explicit Lowering(const Model& model) : model_(model) {}

  ir::Program run() {
    program_.flagWords = std::max<std::uint32_t>(1, (model_.flags.size() + 63) / 64);
    words_.assign(2 * program_.flagWords, 0);
    singles_.assign(2 * model_.flags.size(), ir::kNone);
    program_.conditionWords.assign(words_.size(), 0);  // condition 0, the empty one
    lowerDeclarations();
    lowerNodes();
    for (std::uint32_t t = 0; t < model_.trees.size(); ++t) {
      const TreeSymbol& tree = model_.trees[t];
      if (tree.ast->isMission)
        program_.mission = tree.root;
      else
        program_.macros.push_back({intern(tree.ast->name.text()), tree.root, tree.ast->name.span});
    }
    shrink();
    return std::move(program_);
  }

 private:
  void lowerDeclarations() {
    program_.flags.reserve(model_.flags.size());
    for (const FlagSymbol& flag : model_.flags) {
      program_.flags.push_back({intern(flag.name), flag.sensor, flag.initial, flag.span});
    }
    for (const EnumSymbol& e : model_.enums) {
      ir::Enum lowered{intern(e.name), {}, e.span};
      for (std::string_view value : e.values) lowered.values.push_back(intern(value));
      program_.enums.push_back(std::move(lowered));
    }
    for (const ParameterSymbol& p : model_.parameters) {
      program_.parameters.push_back(
          {intern(p.name), p.type, p.hasDefault, lowerValue(p.defaultValue)});
    }
    for (const OperationSymbol& op : model_.operations) {
      program_.operations.push_back(
          {intern(op.name), op.firstParameter, op.parameterCount, op.span});
    }
  }

  // Program::intern with an index of the program's strings by hash (an
  // open-addressing table of ids, each string's hash kept beside it), so that
  // a name is never copied to be looked up, a different one is told apart by
  // its hash, and the table grows without hashing a string again.
  ir::StringId intern(std::string_view text) {
    if (2 * (program_.strings.size() + 1) > stringSlots_.size()) growStrings();
    std::uint64_t hash = nameHash(text);
    std::size_t mask = stringSlots_.size() - 1;
    std::size_t i = hash & mask;
    for (; stringSlots_[i] != ir::kNone; i = (i + 1) & mask) {
      ir::StringId known = stringSlots_[i];
      if (stringHashes_[known] == hash && sameText(program_.strings[known], text)) return known;
    }
    auto id = static_cast<ir::StringId>(program_.strings.size());
    program_.strings.emplace_back(text);
    stringHashes_.push_back(hash);
    stringSlots_[i] = id;
    return id;
  }

  void growStrings() {
    stringSlots_.assign(stringSlots_.empty() ? 256 : 2 * stringSlots_.size(), ir::kNone);
    std::size_t mask = stringSlots_.size() - 1;
    for (std::size_t id = 0; id < stringHashes_.size(); ++id) {
      std::size_t i = stringHashes_[id] & mask;
      while (stringSlots_[i] != ir::kNone) i = (i + 1) & mask;
      stringSlots_[i] = static_cast<ir::StringId>(id);
    }
  }

  ir::Value lowerValue(ir::Value value) {
    if (value.kind == ir::TypeKind::String && value.text != ir::kNone) {
      value.text = intern(model_.strings[value.text]);
    }
    return value;
  }

  // One pass over the model's nodes, which name resolution numbered in
  // preorder and linked: each node is lowered where it stands, and a
  // composite names its successors when it is reached, so that names and
  // conditions are made in the same order as a walk of the syntax would.
  void lowerNodes() {
    const std::size_t count = model_.nodes.size();
    program_.nodes.reserve(count);
    program_.nodeSpans.reserve(count);
    lowerArguments();
    program_.calls.reserve(count);  // at most one per node; shrink() gives back the rest
    // Each node's name, given when its parent is reached; left uninitialised,
    // as every slot but the roots' is written before it is read.
    names_ = std::make_unique_for_overwrite<ir::StringId[]>(count);
    operationNames_.reserve(program_.operations.size());
    for (const ir::Operation& op : program_.operations) operationNames_.push_back(op.name);
    std::size_t nextLimits = 0;
    const CheckedNode* nodes = model_.nodes.data();
    for (ir::NodeId n = 0; n < count; ++n) {
      const CheckedNode& from = nodes[n];
      // The syntax of the nodes ahead, read for their keywords and names: in
      // preorder it is not in the order of its arena, so no hardware
      // prefetcher finds it in time.
      if (n + kPrefetchAhead < count) __builtin_prefetch(nodes[n + kPrefetchAhead].ast);
      // Its fields are made first and the node in place at the end, each
      // field written once: a node made in the vector, or copied into it,
      // would be written with the defaults first.
      ir::NodeId firstChild = model_.firstChild(n);
      ir::CondId initial = ir::kEmpty, during = ir::kEmpty, final = ir::kEmpty,
                 turnLists = ir::kEmpty;
      if (model_.hasLiterals(from)) {  // most nodes have none
        Model::NodeLiterals parts = model_.literalsOf(from);
        initial = condition(parts[LiteralPart::Initial]);
        during = condition(parts[LiteralPart::During]);
        final = condition(parts[LiteralPart::Final]);
        turnLists = turns(parts[LiteralPart::TurnOn], parts[LiteralPart::TurnOff]);
      }
      // Model::limits is in node order: the next entry is this node's when it has one.
      NodeLimits limits;
      if (from.clauseKinds & Model::kLimitClauses) limits = model_.limits[nextLimits++];
      std::uint32_t call = from.operation != ir::kNone ? lowerCall(from) : ir::kNone;
      ir::StringId name;
      if (from.ast != nullptr) {
        name = names_[n];
        program_.nodeSpans.push_back(from.ast->keyword());
      } else {
        const ast::Tree& tree = *model_.trees[model_.treeOf(n)].ast;
        name = intern(tree.name.text());
        program_.nodeSpans.push_back(tree.keyword);
      }
      program_.nodes.emplace_back(from.kind, from.concurrencyAny, false, from.parent, firstChild,
                                  from.nextSibling, name, initial, during, final, turnLists,
                                  limits.maxRetries, limits.maxReplans, limits.timeoutMs, call,
                                  ir::kNone);
      if (firstChild != ir::kNone) nameSuccessors(n, firstChild);
    }
    for (const PlannerBound& bound : model_.plannerBounds) {
      program_.nodes[bound.node].replanOff = bound.replanOff;
      if (!bound.hasMacroList) continue;
      program_.nodes[bound.node].macroList = static_cast<std::uint32_t>(program_.macroLists.size());
      program_.macroLists.push_back(bound.macros);
    }
  }

  // The calls' arguments, in one block: name resolution appended each
  // call's, one per parameter, in node order, the order of the lowering's
  // calls, so that a call's arguments begin at the same index in both. The
  // strings among them are interned by lowerCall, in the order of the calls.
  void lowerArguments() {
    // Each value written once, as it is converted: a resize would write
    // every one with the defaults first.
    program_.arguments.reserve(model_.arguments.size());
    for (const ResolvedValue& value : model_.arguments) program_.arguments.push_back(value.value());
    stringParameters_.reserve(model_.operations.size());
    for (const OperationSymbol& op : model_.operations) {
      bool any = false;
      for (std::uint32_t i = 0; i < op.parameterCount; ++i)
        any |= model_.parameters[op.firstParameter + i].type.kind == ir::TypeKind::String;
      stringParameters_.push_back(any);
    }
  }

  std::uint32_t lowerCall(const CheckedNode& node) {
    const std::uint32_t first = node.firstArgument;
    if (stringParameters_[node.operation]) {
      const OperationSymbol& op = model_.operations[node.operation];
      for (std::uint32_t i = first; i < first + op.parameterCount; ++i) {
        ir::Value& v = program_.arguments[i];
        if (v.kind == ir::TypeKind::String) v = lowerValue(v);
      }
    }
    auto id = static_cast<std::uint32_t>(program_.calls.size());
    program_.calls.push_back({node.operation, first});
    return id;
  }

  // Names the successors of `parent`, numbered from their second use of a
  // name: `go`, `go#2`, `go#3`. A name's uses are counted by its string id,
  // stamped with the parent whose list counted them last, so that nothing is
  // hashed or cleared for a list whose names differ.
  void nameSuccessors(ir::NodeId parent, ir::NodeId first) {
    const CheckedNode* nodes = model_.nodes.data();
    for (ir::NodeId c = first; c != ir::kNone; c = nodes[c].nextSibling) {
      ir::StringId base = baseName(nodes[c]);
      if (base >= nameUses_.size())
        nameUses_.resize(std::max<std::size_t>(2 * program_.strings.size(), 64));
      NameUses& known = nameUses_[base];
      std::uint32_t uses = known.parent == parent ? ++known.uses : (known.uses = 1);
      known.parent = parent;
      if (uses == 1) {
        names_[c] = base;
      } else if (uses == 2) {  // the most common repeat, kept with the name's counts
        if (known.second == ir::kNone) known.second = numberedName(base, 2);
        names_[c] = known.second;
      } else {
        names_[c] = numberedName(base, uses);
      }
    }
  }

  // A node's name before numbering: its label, else its operation (interned
  // with the declarations), else its keyword (interned once).
  ir::StringId baseName(const CheckedNode& node) {
    const ast::Node& syntax = *node.ast;
    if (syntax.label()) return intern(syntax.label()->text());
    if (node.operation != ir::kNone) return operationNames_[node.operation];
    if (ast::isLeaf(syntax.kind)) return intern(syntax.call().operation.text());
    ir::StringId& known = keywordNames_[static_cast<std::size_t>(syntax.kind)];
    if (known == ir::kNone) known = intern(ast::keyword(syntax.kind));
    return known;
  }

  // The id of `base#uses`, made once: a repeated name usually repeats in
  // many lists (every `action` of two `sense` leaves has its `sense#2`).
  ir::StringId numberedName(ir::StringId base, std::uint32_t uses) {
    auto [it, inserted] = numberedNames_.try_emplace((std::uint64_t{base} << 32) | uses, ir::kNone);
    if (inserted) it->second = intern(numbered(program_.strings[base], uses));
    return it->second;
  }

  // `base#uses`, in a buffer kept from one call to the next.
  std::string_view numbered(std::string_view base, std::uint32_t uses) {
    numbered_.assign(base);
    numbered_ += '#';
    char digits[16];
    auto [end, error] = std::to_chars(digits, digits + sizeof digits, uses);
    numbered_.append(digits, end);
    return numbered_;
  }

  ir::CondId condition(LiteralRange literals) {
    if (literals.empty()) return ir::kEmpty;
    if (literals.size() == 1)
      return single(model_.begin(literals)->flag, model_.begin(literals)->negated);
    if (literals.size() == 2) return pair(model_.begin(literals)[0], model_.begin(literals)[1]);
    std::fill(words_.begin(), words_.end(), 0);
    for (const Literal* l = model_.begin(literals); l != model_.end(literals); ++l) {
      setBit(l->flag, l->negated);
    }
    return addCondition();
  }

  ir::CondId turns(LiteralRange turnOn, LiteralRange turnOff) {
    if (turnOn.empty() && turnOff.empty()) return ir::kEmpty;
    if (turnOn.size() + turnOff.size() == 1) {
      bool on = turnOn.size() == 1;
      return single(model_.begin(on ? turnOn : turnOff)->flag, !on);
    }
    std::fill(words_.begin(), words_.end(), 0);
    for (const Literal* l = model_.begin(turnOn); l != model_.end(turnOn); ++l)
      setBit(l->flag, false);
    for (const Literal* l = model_.begin(turnOff); l != model_.end(turnOff); ++l)
      setBit(l->flag, true);
    return addCondition();
  }

  // The condition of one literal, the most common kind, kept by flag and half
  // once added: addCondition would find the same one, after a hash and a compare.
  ir::CondId single(ir::FlagId flag, bool falseHalf) {
    ir::CondId& known = singles_[2 * flag + (falseHalf ? 1 : 0)];
    if (known == ir::kNone) {
      std::fill(words_.begin(), words_.end(), 0);
      setBit(flag, falseHalf);
      known = addCondition();
    }
    return known;
  }

  // The condition of two literals, the next most common kind, kept by the
  // pair in an open-addressing table once added: addCondition would find the
  // same one, after filling, hashing and comparing its words.
  [[gnu::noinline]] ir::CondId pair(const Literal& first, const Literal& second) {
    std::uint64_t key = (std::uint64_t{2 * first.flag + first.negated + 1} << 32) |
                        (2 * second.flag + second.negated + 1);
    if (2 * (pairCount_ + 1) > pairSlots_.size()) growPairs();
    std::size_t mask = pairSlots_.size() - 1;
    std::size_t i = (key * 0x9e3779b97f4a7c15ull) >> pairShift_;
    for (; pairSlots_[i].key != 0; i = (i + 1) & mask) {
      if (pairSlots_[i].key == key) return pairSlots_[i].condition;
    }
    std::fill(words_.begin(), words_.end(), 0);
    setBit(first.flag, first.negated);
    setBit(second.flag, second.negated);
    ir::CondId condition = addCondition();
    pairSlots_[i] = PairSlot{key, condition};
    ++pairCount_;
    return condition;
  }

  void growPairs() {
    std::vector<PairSlot> old = std::move(pairSlots_);
    pairSlots_.assign(old.empty() ? 256 : 2 * old.size(), PairSlot{});
    pairShift_ = 64 - static_cast<unsigned>(std::countr_zero(pairSlots_.size()));
    std::size_t mask = pairSlots_.size() - 1;
    for (const PairSlot& slot : old) {
      if (slot.key == 0) continue;
      std::size_t i = (slot.key * 0x9e3779b97f4a7c15ull) >> pairShift_;
      while (pairSlots_[i].key != 0) i = (i + 1) & mask;
      pairSlots_[i] = slot;
    }
  }

  // Program::addCondition for the condition in words_, with an index of its
  // own: an open-addressing table of condition ids by the words' hash. The
  // Program's index is left behind, to be rebuilt if it is ever used.
  ir::CondId addCondition() {
    const std::size_t width = words_.size();
    std::uint64_t any = 0;
    for (std::uint64_t word : words_) any |= word;
    if (any == 0) return ir::kEmpty;
    auto count = static_cast<ir::CondId>(program_.conditionWords.size() / width);
    if (2 * (count + 1) > conditionSlots_.size()) growConditions(count);
    std::size_t mask = conditionSlots_.size() - 1;
    std::size_t i = conditionHash(words_.data(), width) & mask;
    for (; conditionSlots_[i] != ir::kNone; i = (i + 1) & mask) {
      const std::uint64_t* known = &program_.conditionWords[conditionSlots_[i] * width];
      if (std::equal(words_.begin(), words_.end(), known)) return conditionSlots_[i];
    }
    program_.conditionWords.insert(program_.conditionWords.end(), words_.begin(), words_.end());
    conditionSlots_[i] = count;
    return count;
  }

  // The slot of a condition's words. Each word is mixed down into the low
  // bits that pick the slot: a flag's bit stays where the flag is, and the
  // products of a plain multiplicative hash would keep the low bits of the
  // low flags only, so that conditions over the other flags share slots.
  static std::uint64_t conditionHash(const std::uint64_t* words, std::size_t width) {
    std::uint64_t hash = 1469598103934665603ull;
    for (std::size_t w = 0; w < width; ++w) {
      hash = (hash ^ words[w]) * 0x9e3779b97f4a7c15ull;
      hash ^= hash >> 32;
    }
    hash *= 0xff51afd7ed558ccdull;
    return hash ^ (hash >> 29);
  }

  void growConditions(ir::CondId count) {
    conditionSlots_.assign(conditionSlots_.empty() ? 256 : 2 * conditionSlots_.size(), ir::kNone);
    const std::size_t width = words_.size();
    std::size_t mask = conditionSlots_.size() - 1;
    for (ir::CondId c = 1; c < count; ++c) {
      std::size_t i = conditionHash(&program_.conditionWords[c * width], width) & mask;
      while (conditionSlots_[i] != ir::kNone) i = (i + 1) & mask;
      conditionSlots_[i] = c;
    }
  }

  void setBit(ir::FlagId flag, bool falseHalf) {
    words_[(falseHalf ? program_.flagWords : 0) + flag / 64] |= std::uint64_t{1} << (flag % 64);
  }

  void shrink() {
    // Condition 0, the empty one, exists even in a program without conditions.
    if (program_.conditionWords.empty()) program_.conditionWords.assign(2 * program_.flagWords, 0);
    program_.conditionWords.shrink_to_fit();
    program_.arguments.shrink_to_fit();
    program_.calls.shrink_to_fit();
    program_.strings.shrink_to_fit();
  }

  static constexpr std::size_t kPrefetchAhead = 16;  // nodes

  const Model& model_;
  ir::Program program_;
  std::vector<std::uint64_t> words_;
  std::vector<ir::CondId> singles_;  // see single()
  // See pair(): the two literals' flags and signs, each plus one (0: an empty slot).
  struct PairSlot {
    std::uint64_t key = 0;
    ir::CondId condition = ir::kNone;
  };
  std::vector<PairSlot> pairSlots_;
  std::size_t pairCount_ = 0;
  unsigned pairShift_ = 64;
  std::vector<ir::StringId> stringSlots_;    // see intern()
  std::vector<std::uint64_t> stringHashes_;  // by string id
  std::string numbered_;
  std::vector<ir::CondId> conditionSlots_;    // see addCondition()
  std::unique_ptr<ir::StringId[]> names_;     // by node; see lowerNodes()
  std::vector<ir::StringId> operationNames_;  // by operation: its interned name
  std::vector<bool> stringParameters_;        // by operation: whether it has a string parameter
  std::array<ir::StringId, 5> keywordNames_{ir::kNone, ir::kNone, ir::kNone, ir::kNone, ir::kNone};
  // By string id: the parent whose successors last used it as a name, and how often.
  struct NameUses {
    ir::NodeId parent = ir::kNone;
    std::uint32_t uses = 0;
    ir::StringId second = ir::kNone;  // `name#2`, once made
  };
  std::vector<NameUses> nameUses_;
  std::unordered_map<std::uint64_t, ir::StringId> numberedNames_;  // see numberedName()
};

}  // namespace

ir::Program lowerProgram(const Model& model) {
  return Lowering(model).run();
}

}  // namespace marie::compiler
