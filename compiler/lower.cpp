// Lowering: the checked model as an ir::Program. Node ids are kept (the
// model's preorder: the mission tree, then each macro tree in library order),
// siblings get unique names (`name#2`), conditions become bitset pairs.
#include <algorithm>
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
    program_.addCondition(words_.data(), words_.data() + program_.flagWords);  // condition 0
    lowerDeclarations();
    lowerNodes();
    for (std::uint32_t t = 0; t < model_.trees.size(); ++t) {
      const TreeSymbol& tree = model_.trees[t];
      if (tree.ast->isMission)
        program_.mission = tree.root;
      else
        program_.macros.push_back(
            {program_.intern(tree.ast->name.text), tree.root, tree.ast->name.span});
    }
    shrink();
    return std::move(program_);
  }

 private:
  void lowerDeclarations() {
    program_.flags.reserve(model_.flags.size());
    for (const FlagSymbol& flag : model_.flags) {
      program_.flags.push_back({program_.intern(flag.name), flag.sensor, flag.initial, flag.span});
    }
    for (const EnumSymbol& e : model_.enums) {
      ir::Enum lowered{program_.intern(e.name), {}, e.span};
      for (std::string_view value : e.values) lowered.values.push_back(program_.intern(value));
      program_.enums.push_back(std::move(lowered));
    }
    for (const ParameterSymbol& p : model_.parameters) {
      program_.parameters.push_back(
          {program_.intern(p.name), p.type, p.hasDefault, lowerValue(p.defaultValue)});
    }
    for (const OperationSymbol& op : model_.operations) {
      program_.operations.push_back(
          {program_.intern(op.name), op.firstParameter, op.parameterCount, op.span});
    }
  }

  ir::Value lowerValue(ir::Value value) {
    if (value.kind == ir::TypeKind::String && value.text != ir::kNone) {
      value.text = program_.intern(model_.strings[value.text]);
    }
    return value;
  }

  void lowerNodes() {
    program_.nodes.resize(model_.nodes.size());
    program_.nodeSpans.resize(model_.nodes.size());
    for (ir::NodeId n = 0; n < model_.nodes.size(); ++n) {
      const CheckedNode& from = model_.nodes[n];
      ir::Node& to = program_.nodes[n];
      to.kind = from.kind;
      to.concurrencyAny = from.concurrencyAny;
      to.parent = from.parent;
      to.firstChild = from.firstChild;
      to.nextSibling = from.nextSibling;
      to.initial = condition(from.initial);
      to.during = condition(from.during);
      to.final = condition(from.final);
      to.turns = turns(from);
      to.maxRetries = from.maxRetries;
      to.maxReplans = from.maxReplans;
      to.timeoutMs = from.timeoutMs;
      if (from.operation != ir::kNone) to.call = lowerCall(from);
      program_.nodeSpans[n] = from.keyword;
      if (from.parent == ir::kNone) {
        to.name = program_.intern(model_.trees[from.tree].ast->name.text);
        nameChildren(n);
      }
    }
    for (const PlannerBound& bound : model_.plannerBounds) {
      program_.nodes[bound.node].replanOff = bound.replanOff;
      if (!bound.hasMacroList) continue;
      program_.nodes[bound.node].macroList = static_cast<std::uint32_t>(program_.macroLists.size());
      program_.macroLists.push_back(bound.macros);
    }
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

  // Names every node below `root`, siblings numbered from their second use of
  // a name: `go`, `go#2`, `go#3`. Most nodes have a few successors, so the
  // names taken are kept in a short list, scanned linearly.
  void nameChildren(ir::NodeId root) {
    std::vector<ir::NodeId> stack{root};
    std::vector<std::pair<std::string_view, std::uint32_t>> taken;
    std::unordered_map<std::string_view, std::uint32_t> takenMany;
    while (!stack.empty()) {
      ir::NodeId parent = stack.back();
      stack.pop_back();
      taken.clear();
      // clear() costs the map's bucket count, so only a map that was used is cleared.
      if (!takenMany.empty()) takenMany.clear();
      std::uint32_t count = 0;
      for (ir::NodeId c = model_.nodes[parent].firstChild; c != ir::kNone;
           c = model_.nodes[c].nextSibling) {
        std::string_view base = baseName(model_.nodes[c]);
        std::uint32_t uses = ++count <= kShortList ? useShort(taken, base) : ++takenMany[base];
        if (count == kShortList) {  // from now on, look names up in the map
          for (const auto& [name, n] : taken) takenMany[name] = n;
        }
        program_.nodes[c].name =
            uses == 1 ? program_.intern(base) : program_.intern(fmt::format("{}#{}", base, uses));
        if (model_.nodes[c].firstChild != ir::kNone) stack.push_back(c);
      }
    }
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

  static std::string_view baseName(const CheckedNode& node) {
    if (node.ast->label) return node.ast->label->text;
    if (ir::isLeaf(node.kind)) return node.ast->call.operation.text;
    return ir::kindName(node.kind);
  }

  ir::CondId condition(LiteralRange literals) {
    if (literals.empty()) return ir::kEmpty;
    std::fill(words_.begin(), words_.end(), 0);
    for (const Literal* l = model_.begin(literals); l != model_.end(literals); ++l) {
      setBit(l->flag, l->negated);
    }
    return program_.addCondition(words_.data(), words_.data() + program_.flagWords);
  }

  ir::CondId turns(const CheckedNode& node) {
    if (node.turnOn.empty() && node.turnOff.empty()) return ir::kEmpty;
    std::fill(words_.begin(), words_.end(), 0);
    for (const Literal* l = model_.begin(node.turnOn); l != model_.end(node.turnOn); ++l)
      setBit(l->flag, false);
    for (const Literal* l = model_.begin(node.turnOff); l != model_.end(node.turnOff); ++l)
      setBit(l->flag, true);
    return program_.addCondition(words_.data(), words_.data() + program_.flagWords);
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
};

}  // namespace

ir::Program lowerProgram(const Model& model) {
  return Lowering(model).run();
}

}  // namespace marie::compiler
