// Lowering: the checked model as an ir::Program. Node ids are kept (the
// model's preorder: the mission tree, then each macro tree in library order),
// siblings get unique names (`name#2`), conditions become bitset pairs.
#include <algorithm>
#include <charconv>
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
    program_.addCondition(words_.data(), words_.data() + program_.flagWords);  // condition 0
    lowerDeclarations();
    lowerNodes();
    for (std::uint32_t t = 0; t < model_.trees.size(); ++t) {
      const TreeSymbol& tree = model_.trees[t];
      if (tree.ast->isMission)
        program_.mission = tree.root;
      else
        program_.macros.push_back({intern(tree.ast->name.text), tree.root, tree.ast->name.span});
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
  // open-addressing table of ids), so that a name is never copied to be looked
  // up and a new one costs no allocation beyond its own string.
  ir::StringId intern(std::string_view text) {
    if (2 * (program_.strings.size() + 1) > stringSlots_.size()) growStrings();
    std::size_t mask = stringSlots_.size() - 1;
    std::size_t i = stringHash(text) & mask;
    for (; stringSlots_[i] != ir::kNone; i = (i + 1) & mask) {
      if (program_.strings[stringSlots_[i]] == text) return stringSlots_[i];
    }
    auto id = static_cast<ir::StringId>(program_.strings.size());
    program_.strings.emplace_back(text);
    stringSlots_[i] = id;
    return id;
  }

  static std::size_t stringHash(std::string_view text) {
    std::uint64_t h = 14695981039346656037ull;  // FNV-1a
    for (char c : text) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
    return static_cast<std::size_t>(h ^ (h >> 29));
  }

  void growStrings() {
    stringSlots_.assign(stringSlots_.empty() ? 256 : 2 * stringSlots_.size(), ir::kNone);
    std::size_t mask = stringSlots_.size() - 1;
    for (std::size_t id = 0; id < program_.strings.size(); ++id) {
      std::size_t i = stringHash(program_.strings[id]) & mask;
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

  // Walks each tree's syntax in preorder, the order in which name resolution
  // numbered the nodes: the links and names come from the syntax, and from
  // the model only what resolution found (literals, counts, the call).
  void lowerNodes() {
    program_.nodes.resize(model_.nodes.size());
    program_.nodeSpans.resize(model_.nodes.size());
    for (const TreeSymbol& tree : model_.trees) {
      lowerNode(tree.root, ir::NodeKind::And, ir::kNone, tree.ast->keyword);
      program_.nodes[tree.root].name = intern(tree.ast->name.text);
      next_ = tree.root + 1;
      lowerSuccessors(tree.root, tree.ast->successors);
    }
    for (const PlannerBound& bound : model_.plannerBounds) {
      program_.nodes[bound.node].replanOff = bound.replanOff;
      if (!bound.hasMacroList) continue;
      program_.nodes[bound.node].macroList = static_cast<std::uint32_t>(program_.macroLists.size());
      program_.macroLists.push_back(bound.macros);
    }
  }

  void lowerSuccessors(ir::NodeId parent, ast::List<ast::Node> successors) {
    std::size_t names = siblingNames_.size();
    nameSiblings(successors);
    ir::NodeId previous = ir::kNone;
    for (std::size_t i = 0; i < successors.size(); ++i) {
      const ast::Node& successor = successors[i];
      ir::NodeId id = next_++;
      lowerNode(id, irKind(successor.kind), parent, successor.keyword);
      program_.nodes[id].name = siblingNames_[names + i];
      if (previous == ir::kNone)
        program_.nodes[parent].firstChild = id;
      else
        program_.nodes[previous].nextSibling = id;
      previous = id;
      lowerSuccessors(id, successor.successors);
    }
    siblingNames_.resize(names);
  }

  void lowerNode(ir::NodeId n, ir::NodeKind kind, ir::NodeId parent, Span keyword) {
    const CheckedNode& from = model_.nodes[n];
    ir::Node& to = program_.nodes[n];
    to.kind = kind;
    to.concurrencyAny = from.concurrencyAny;
    to.parent = parent;
    to.initial = condition(from.initial);
    to.during = condition(from.during);
    to.final = condition(from.final);
    to.turns = turns(from);
    to.maxRetries = from.maxRetries;
    to.maxReplans = from.maxReplans;
    to.timeoutMs = from.timeoutMs;
    if (from.operation != ir::kNone) to.call = lowerCall(from);
    program_.nodeSpans[n] = keyword;
  }

  std::uint32_t lowerCall(const CheckedNode& node) {
    const OperationSymbol& op = model_.operations[node.operation];
    auto first = static_cast<std::uint32_t>(program_.arguments.size());
    for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
      program_.arguments.push_back(lowerValue(model_.arguments[node.firstArgument + i]));
    }
    program_.calls.push_back({node.operation, first});
    return static_cast<std::uint32_t>(program_.calls.size() - 1);
  }

  // Appends the names of `successors` to siblingNames_, numbered from their
  // second use of a name: `go`, `go#2`, `go#3`. Most nodes have a few
  // successors, so the names taken are kept in a short list, scanned linearly.
  void nameSiblings(ast::List<ast::Node> successors) {
    taken_.clear();
    // clear() costs the map's bucket count, so only a map that was used is cleared.
    if (!takenMany_.empty()) takenMany_.clear();
    std::uint32_t count = 0;
    for (const ast::Node& successor : successors) {
      std::string_view base = baseName(successor);
      std::uint32_t uses = ++count <= kShortList ? useShort(taken_, base) : ++takenMany_[base];
      if (count == kShortList) {  // from now on, look names up in the map
        for (const auto& [name, n] : taken_) takenMany_[name] = n;
      }
      siblingNames_.push_back(uses == 1 ? intern(base) : intern(numbered(base, uses)));
    }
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

  static constexpr std::uint32_t kShortList = 16;

  static std::uint32_t useShort(std::vector<std::pair<std::string_view, std::uint32_t>>& taken,
                                std::string_view name) {
    for (auto& [takenName, uses] : taken) {
      if (takenName == name) return ++uses;
    }
    taken.emplace_back(name, 1);
    return 1;
  }

  static std::string_view baseName(const ast::Node& node) {
    if (node.label) return node.label->text;
    if (ast::isLeaf(node.kind)) return node.call.operation.text;
    return ast::keyword(node.kind);
  }

  ir::CondId condition(LiteralRange literals) {
    if (literals.empty()) return ir::kEmpty;
    if (literals.size() == 1)
      return single(model_.begin(literals)->flag, model_.begin(literals)->negated);
    std::fill(words_.begin(), words_.end(), 0);
    for (const Literal* l = model_.begin(literals); l != model_.end(literals); ++l) {
      setBit(l->flag, l->negated);
    }
    return program_.addCondition(words_.data(), words_.data() + program_.flagWords);
  }

  ir::CondId turns(const CheckedNode& node) {
    if (node.turnOn.empty() && node.turnOff.empty()) return ir::kEmpty;
    if (node.turnOn.size() + node.turnOff.size() == 1) {
      bool on = node.turnOn.size() == 1;
      return single(model_.begin(on ? node.turnOn : node.turnOff)->flag, !on);
    }
    std::fill(words_.begin(), words_.end(), 0);
    for (const Literal* l = model_.begin(node.turnOn); l != model_.end(node.turnOn); ++l)
      setBit(l->flag, false);
    for (const Literal* l = model_.begin(node.turnOff); l != model_.end(node.turnOff); ++l)
      setBit(l->flag, true);
    return program_.addCondition(words_.data(), words_.data() + program_.flagWords);
  }

  // The condition of one literal, the most common kind, kept by flag and half
  // once added: addCondition would find the same one, after a hash and a compare.
  ir::CondId single(ir::FlagId flag, bool falseHalf) {
    ir::CondId& known = singles_[2 * flag + (falseHalf ? 1 : 0)];
    if (known == ir::kNone) {
      std::fill(words_.begin(), words_.end(), 0);
      setBit(flag, falseHalf);
      known = program_.addCondition(words_.data(), words_.data() + program_.flagWords);
    }
    return known;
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

  const Model& model_;
  ir::Program program_;
  std::vector<std::uint64_t> words_;
  std::vector<ir::CondId> singles_;        // see single()
  std::vector<ir::StringId> stringSlots_;  // see intern()
  std::string numbered_;
  ir::NodeId next_ = 0;                     // the id of the next node in preorder
  std::vector<ir::StringId> siblingNames_;  // a stack of sibling lists being lowered
  std::vector<std::pair<std::string_view, std::uint32_t>> taken_;
  std::unordered_map<std::string_view, std::uint32_t> takenMany_;
};

}  // namespace

ir::Program lowerProgram(const Model& model) {
  return Lowering(model).run();
}

}  // namespace marie::compiler
