// The IR's JSON form, written and read back. The reader trusts nothing: a
// file from another machine (or another version) gets the same structural
// checks that the compiler's lowering guarantees by construction.
#include "ir/ir_json.hpp"

#include <algorithm>
#include <unordered_map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "ir/value_json.hpp"

namespace marie::ir {
namespace {

using Json = nlohmann::ordered_json;

// The deepest tree a program read here may hold: the parser's nesting limit
// (grammar::kMaxNesting), since the compiler never lowers a deeper one and
// the executor descends trees recursively.
constexpr std::size_t kMaxTreeDepth = 200;

// ---------------------------------------------------------------- writing

// A condition as literals in flag order: ["a", "!b"].
Json literalsJson(const Program& p, CondId c) {
  Json out = Json::array();
  p.forEachLiteral(c, [&](FlagId flag, bool value) {
    std::string text = value ? "" : "!";
    text += p.str(p.flags[flag].name);
    out.push_back(std::move(text));
  });
  return out;
}

Json turnListJson(const Program& p, CondId c, bool on) {
  Json out = Json::array();
  p.forEachLiteral(c, [&](FlagId flag, bool value) {
    if (value == on) out.push_back(std::string(p.str(p.flags[flag].name)));
  });
  return out;
}

Json nodeJson(const Program& p, NodeId id) {
  const Node& n = p.nodes[id];
  Json out;
  out["id"] = id;
  out["path"] = p.path(id);
  out["kind"] = std::string(kindName(n.kind));
  out["parent"] = n.parent == kNone ? Json(nullptr) : Json(n.parent);
  Json children = Json::array();
  for (NodeId c = n.firstChild; c != kNone; c = p.nodes[c].nextSibling) children.push_back(c);
  out["children"] = std::move(children);
  out["initial"] = literalsJson(p, n.initial);
  out["during"] = literalsJson(p, n.during);
  out["final"] = literalsJson(p, n.final);
  out["turn_on"] = turnListJson(p, n.turns, true);
  out["turn_off"] = turnListJson(p, n.turns, false);
  if (n.call != kNone) {
    const Call& call = p.calls[n.call];
    const Operation& op = p.operations[call.operation];
    Json arguments = Json::object();
    for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
      const Parameter& param = p.parameters[op.firstParameter + i];
      arguments[std::string(p.str(param.name))] =
          valueJson<Json>(p, param.type, p.arguments[call.firstArgument + i]);
    }
    out["call"] = {{"operation", std::string(p.str(op.name))}, {"arguments", std::move(arguments)}};
  }
  if (n.kind == NodeKind::Or)
    out["max_retries"] = n.maxRetries == kNoRetryLimit ? Json(nullptr) : Json(n.maxRetries);
  if (n.kind == NodeKind::And || n.kind == NodeKind::Or) out["max_replans"] = n.maxReplans;
  if (n.kind == NodeKind::Action) out["concurrency"] = n.concurrencyAny ? "any" : "all";
  if (isLeaf(n.kind))
    out["timeout_ms"] = n.timeoutMs == kNoTimeout ? Json(nullptr) : Json(n.timeoutMs);
  // The planner bounds only when given, so that a program without them prints as before.
  if (n.replanOff) out["replan"] = "off";
  if (n.macroList != kNone) {
    Json names = Json::array();
    for (MacroId m : p.macroLists[n.macroList])
      names.push_back(std::string(p.str(p.macros[m].name)));
    out["macros"] = std::move(names);
  }
  return out;
}

// ---------------------------------------------------------------- reading

// A problem in the document, with where it is (`nodes[3].call`).
struct ReadError {
  std::string message;
};

[[noreturn]] void fail(std::string message) {
  throw ReadError{std::move(message)};
}

const Json& member(const Json& object, const char* key, const std::string& where) {
  auto found = object.find(key);
  if (found == object.end()) fail(fmt::format("{} has no `{}`", where, key));
  return *found;
}

const Json& array(const Json& object, const char* key, const std::string& where) {
  const Json& value = member(object, key, where);
  if (!value.is_array()) fail(fmt::format("{}.{} is not an array", where, key));
  return value;
}

std::string text(const Json& value, const std::string& where) {
  if (!value.is_string()) fail(fmt::format("{} is not a string", where));
  return value.get<std::string>();
}

bool boolean(const Json& value, const std::string& where) {
  if (!value.is_boolean()) fail(fmt::format("{} is not true or false", where));
  return value.get<bool>();
}

// A whole number in [low, high].
std::int64_t integer(const Json& value, const std::string& where, std::int64_t low,
                     std::int64_t high) {
  if (!value.is_number_integer()) fail(fmt::format("{} is not a whole number", where));
  const bool inRange = value.is_number_unsigned()
                           ? value.get<std::uint64_t>() <= static_cast<std::uint64_t>(high)
                           : value.get<std::int64_t>() >= low && value.get<std::int64_t>() <= high;
  if (!inRange) fail(fmt::format("{} is out of range [{}, {}]", where, low, high));
  return value.get<std::int64_t>();
}

class ProgramReader {
 public:
  Program read(const Json& document) {
    if (!document.is_object()) fail("the document is not a JSON object");
    readFlags(array(document, "flags", "the program"));
    readEnums(array(document, "enums", "the program"));
    readOperations(array(document, "operations", "the program"));
    readNodes(array(document, "nodes", "the program"));
    readMacros(array(document, "macros", "the program"));
    readMacroLists();
    readMission(member(document, "mission", "the program"));
    checkRoots();
    program_.conditionWords.shrink_to_fit();
    return std::move(program_);
  }

 private:
  void readFlags(const Json& flags) {
    for (std::size_t i = 0; i < flags.size(); ++i) {
      const std::string where = fmt::format("flags[{}]", i);
      const Json& flag = flags[i];
      if (!flag.is_object()) fail(where + " is not an object");
      const std::string name = text(member(flag, "name", where), where + ".name");
      if (name.empty()) fail(where + ".name is empty");
      if (!flagIds_.emplace(name, static_cast<FlagId>(i)).second)
        fail(fmt::format("{}: flag `{}` is declared twice", where, name));
      program_.flags.push_back({program_.intern(name),
                                boolean(member(flag, "sensor", where), where + ".sensor"),
                                boolean(member(flag, "initial", where), where + ".initial"),
                                {}});
    }
    program_.flagWords =
        std::max<std::uint32_t>(1, static_cast<std::uint32_t>((program_.flags.size() + 63) / 64));
    program_.conditionWords.assign(2 * program_.flagWords, 0);  // condition 0: empty
  }

  void readEnums(const Json& enums) {
    for (std::size_t i = 0; i < enums.size(); ++i) {
      const std::string where = fmt::format("enums[{}]", i);
      if (!enums[i].is_object()) fail(where + " is not an object");
      const std::string name = text(member(enums[i], "name", where), where + ".name");
      if (!enumIds_.emplace(name, static_cast<EnumId>(i)).second)
        fail(fmt::format("{}: enum `{}` is declared twice", where, name));
      Enum lowered{program_.intern(name), {}, {}};
      const Json& values = array(enums[i], "values", where);
      for (std::size_t v = 0; v < values.size(); ++v) {
        lowered.values.push_back(
            program_.intern(text(values[v], fmt::format("{}.values[{}]", where, v))));
      }
      if (lowered.values.empty()) fail(where + " has no values");
      program_.enums.push_back(std::move(lowered));
    }
  }

  Type typeNamed(const std::string& name, const std::string& where) {
    for (TypeKind kind : {TypeKind::Bool, TypeKind::Int, TypeKind::Number, TypeKind::String,
                          TypeKind::Length, TypeKind::Duration, TypeKind::Angle, TypeKind::Speed}) {
      if (typeKindName(kind) == name) return Type{kind, kNone};
    }
    auto found = enumIds_.find(name);
    if (found == enumIds_.end()) fail(fmt::format("{}: unknown type `{}`", where, name));
    return Type{TypeKind::Enum, found->second};
  }

  Value value(const Json& json, const Type& type, const std::string& where) {
    Value out;
    out.kind = type.kind;
    switch (type.kind) {
      case TypeKind::Bool:
        out.boolean = boolean(json, where);
        break;
      case TypeKind::Int:
        out.integer = integer(json, where, INT64_MIN, INT64_MAX);
        break;
      case TypeKind::String:
        out.text = program_.intern(text(json, where));
        break;
      case TypeKind::Enum: {
        const std::string name = text(json, where);
        const Enum& e = program_.enums[type.enumId];
        auto found = std::find_if(e.values.begin(), e.values.end(),
                                  [&](StringId v) { return program_.str(v) == name; });
        if (found == e.values.end())
          fail(fmt::format("{}: `{}` is not a value of `{}`", where, name, program_.str(e.name)));
        out.enumValue = static_cast<std::uint32_t>(found - e.values.begin());
        break;
      }
      default:
        if (!json.is_number()) fail(where + " is not a number");
        out.number = json.get<double>();
        break;
    }
    return out;
  }

  void readOperations(const Json& operations) {
    for (std::size_t i = 0; i < operations.size(); ++i) {
      const std::string where = fmt::format("operations[{}]", i);
      const Json& op = operations[i];
      if (!op.is_object()) fail(where + " is not an object");
      const std::string name = text(member(op, "name", where), where + ".name");
      if (!operationIds_.emplace(name, static_cast<OperationId>(i)).second)
        fail(fmt::format("{}: operation `{}` is declared twice", where, name));
      Operation lowered{
          program_.intern(name), static_cast<std::uint32_t>(program_.parameters.size()), 0, {}};
      const Json& parameters = array(op, "parameters", where);
      for (std::size_t k = 0; k < parameters.size(); ++k) {
        const std::string at = fmt::format("{}.parameters[{}]", where, k);
        const Json& param = parameters[k];
        if (!param.is_object()) fail(at + " is not an object");
        Parameter lowered_param;
        lowered_param.name = program_.intern(text(member(param, "name", at), at + ".name"));
        lowered_param.type = typeNamed(text(member(param, "type", at), at + ".type"), at);
        if (auto found = param.find("default"); found != param.end()) {
          lowered_param.hasDefault = true;
          lowered_param.defaultValue = value(*found, lowered_param.type, at + ".default");
        }
        program_.parameters.push_back(lowered_param);
      }
      lowered.parameterCount = static_cast<std::uint32_t>(parameters.size());
      program_.operations.push_back(lowered);
    }
  }

  CondId condition(const Json& literals, const std::string& where) {
    if (!literals.is_array()) fail(where + " is not an array");
    std::vector<FlagId> mustTrue, mustFalse;
    for (std::size_t i = 0; i < literals.size(); ++i) {
      std::string name = text(literals[i], fmt::format("{}[{}]", where, i));
      const bool negated = !name.empty() && name[0] == '!';
      if (negated) name.erase(0, 1);
      (negated ? mustFalse : mustTrue).push_back(flagNamed(name, where));
    }
    return program_.addCondition(mustTrue, mustFalse);
  }

  CondId turns(const Json& node, const std::string& where) {
    std::vector<FlagId> on, off;
    for (auto [key, list] : {std::pair{"turn_on", &on}, std::pair{"turn_off", &off}}) {
      const Json& names = array(node, key, where);
      for (std::size_t i = 0; i < names.size(); ++i) {
        list->push_back(
            flagNamed(text(names[i], fmt::format("{}.{}[{}]", where, key, i)), where + "." + key));
      }
    }
    return program_.addCondition(on, off);
  }

  FlagId flagNamed(const std::string& name, const std::string& where) {
    auto found = flagIds_.find(name);
    if (found == flagIds_.end()) fail(fmt::format("{}: unknown flag `{}`", where, name));
    return found->second;
  }

  static NodeKind kindNamed(const std::string& name, const std::string& where) {
    for (NodeKind kind :
         {NodeKind::And, NodeKind::Or, NodeKind::Action, NodeKind::Simple, NodeKind::Elementary}) {
      if (kindName(kind) == name) return kind;
    }
    fail(fmt::format("{}: unknown node kind `{}`", where, name));
  }

  void readCall(const Json& call, Node& node, const std::string& where) {
    if (!call.is_object()) fail(where + " is not an object");
    const std::string name = text(member(call, "operation", where), where + ".operation");
    auto found = operationIds_.find(name);
    if (found == operationIds_.end()) fail(fmt::format("{}: unknown operation `{}`", where, name));
    const Operation& op = program_.operations[found->second];
    const Json& arguments = member(call, "arguments", where);
    if (!arguments.is_object()) fail(where + ".arguments is not an object");
    if (arguments.size() != op.parameterCount)
      fail(fmt::format("{}: `{}` takes {} arguments, found {}", where, name, op.parameterCount,
                       arguments.size()));
    Call lowered{found->second, static_cast<std::uint32_t>(program_.arguments.size())};
    for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
      const Parameter& param = program_.parameters[op.firstParameter + i];
      const std::string paramName(program_.str(param.name));
      auto argument = arguments.find(paramName);
      if (argument == arguments.end())
        fail(fmt::format("{}: no argument for parameter `{}`", where, paramName));
      program_.arguments.push_back(
          value(*argument, param.type, fmt::format("{}.arguments.{}", where, paramName)));
    }
    node.call = static_cast<std::uint32_t>(program_.calls.size());
    program_.calls.push_back(lowered);
  }

  void readNodes(const Json& nodes) {
    const std::size_t count = nodes.size();
    if (count >= kNone) fail("the program has too many nodes");
    program_.nodes.resize(count);
    program_.nodeSpans.resize(count);
    std::vector<std::vector<NodeId>> children(count);
    for (std::size_t i = 0; i < count; ++i) {
      const std::string where = fmt::format("nodes[{}]", i);
      const Json& json = nodes[i];
      if (!json.is_object()) fail(where + " is not an object");
      if (integer(member(json, "id", where), where + ".id", 0, kNone - 1) !=
          static_cast<std::int64_t>(i))
        fail(where + ".id is not its index");
      Node& node = program_.nodes[i];
      node.kind = kindNamed(text(member(json, "kind", where), where + ".kind"), where);
      const std::string path = text(member(json, "path", where), where + ".path");
      const std::string name = path.substr(path.rfind('/') + 1);
      if (name.empty()) fail(where + ".path does not end in a name");
      node.name = program_.intern(name);
      const Json& parent = member(json, "parent", where);
      node.parent = parent.is_null()
                        ? kNone
                        : static_cast<NodeId>(integer(parent, where + ".parent", 0,
                                                      static_cast<std::int64_t>(count) - 1));
      const Json& list = array(json, "children", where);
      for (std::size_t c = 0; c < list.size(); ++c) {
        children[i].push_back(
            static_cast<NodeId>(integer(list[c], fmt::format("{}.children[{}]", where, c), 0,
                                        static_cast<std::int64_t>(count) - 1)));
      }
      node.initial = condition(member(json, "initial", where), where + ".initial");
      node.during = condition(member(json, "during", where), where + ".during");
      node.final = condition(member(json, "final", where), where + ".final");
      node.turns = turns(json, where);
      readLimits(json, node, where);
      readBounds(json, static_cast<NodeId>(i), where);
      if (isLeaf(node.kind)) {
        readCall(member(json, "call", where), node, where + ".call");
        if (!children[i].empty()) fail(where + " is a leaf with children");
      }
    }
    linkChildren(children);
  }

  void readLimits(const Json& json, Node& node, const std::string& where) {
    constexpr std::int64_t kLimit = INT32_MAX;
    if (node.kind == NodeKind::Or) {
      const Json& retries = member(json, "max_retries", where);
      node.maxRetries =
          retries.is_null()
              ? kNoRetryLimit
              : static_cast<std::int32_t>(integer(retries, where + ".max_retries", 0, kLimit));
    }
    if (node.kind == NodeKind::And || node.kind == NodeKind::Or) {
      node.maxReplans = static_cast<std::int32_t>(
          integer(member(json, "max_replans", where), where + ".max_replans", 0, kLimit));
    }
    if (node.kind == NodeKind::Action) {
      const std::string concurrency =
          text(member(json, "concurrency", where), where + ".concurrency");
      if (concurrency != "any" && concurrency != "all")
        fail(fmt::format("{}.concurrency is `{}`, not `any` or `all`", where, concurrency));
      node.concurrencyAny = concurrency == "any";
    }
    if (isLeaf(node.kind)) {
      const Json& timeout = member(json, "timeout_ms", where);
      node.timeoutMs = timeout.is_null() ? kNoTimeout
                                         : static_cast<std::uint32_t>(integer(
                                               timeout, where + ".timeout_ms", 0, kNoTimeout - 1));
    }
  }

  // `replan` and `macros`, present only on nodes that have them; the macro
  // names are resolved once the macros are read (readMacroLists).
  void readBounds(const Json& json, NodeId id, const std::string& where) {
    Node& node = program_.nodes[id];
    const bool replans = node.kind == NodeKind::And || node.kind == NodeKind::Or;
    auto replan = json.find("replan");
    if (replan != json.end()) {
      if (!replans) fail(where + ".replan: only `and` and `or` nodes have one");
      if (text(*replan, where + ".replan") != "off")
        fail(fmt::format("{}.replan is `{}`, not `off`", where, replan->get<std::string>()));
      node.replanOff = true;
    }
    auto macros = json.find("macros");
    if (macros == json.end()) return;
    if (!macros->is_array()) fail(where + ".macros is not an array");
    if (!replans) fail(where + ".macros: only `and` and `or` nodes have one");
    PendingList pending{id, where, {}};
    for (std::size_t m = 0; m < macros->size(); ++m)
      pending.names.push_back(text((*macros)[m], fmt::format("{}.macros[{}]", where, m)));
    pendingLists_.push_back(std::move(pending));
  }

  void readMacroLists() {
    std::unordered_map<std::string_view, MacroId> ids;
    for (MacroId m = 0; m < program_.macros.size(); ++m)
      ids.emplace(program_.str(program_.macros[m].name), m);
    for (const PendingList& pending : pendingLists_) {
      std::vector<MacroId> list;
      for (std::size_t i = 0; i < pending.names.size(); ++i) {
        auto found = ids.find(pending.names[i]);
        if (found == ids.end())
          fail(
              fmt::format("{}.macros[{}]: unknown macro `{}`", pending.where, i, pending.names[i]));
        list.push_back(found->second);
      }
      std::sort(list.begin(), list.end());
      list.erase(std::unique(list.begin(), list.end()), list.end());
      program_.nodes[pending.node].macroList =
          static_cast<std::uint32_t>(program_.macroLists.size());
      program_.macroLists.push_back(std::move(list));
    }
  }

  // Children lists and parent links must tell the same tree, with every
  // leaf kind where the language allows it (an `elementary` only in an action).
  void linkChildren(const std::vector<std::vector<NodeId>>& children) {
    std::vector<bool> seen(children.size(), false);
    for (NodeId n = 0; n < children.size(); ++n) {
      NodeId previous = kNone;
      for (NodeId c : children[n]) {
        if (seen[c] || program_.nodes[c].parent != n)
          fail(fmt::format("nodes[{}]: child {} does not name it as its parent", n, c));
        seen[c] = true;
        const bool inAction = program_.nodes[n].kind == NodeKind::Action;
        if (inAction != (program_.nodes[c].kind == NodeKind::Elementary))
          fail(fmt::format("nodes[{}]: {} node under {} node", c, kindName(program_.nodes[c].kind),
                           kindName(program_.nodes[n].kind)));
        (previous == kNone ? program_.nodes[n].firstChild : program_.nodes[previous].nextSibling) =
            c;
        previous = c;
      }
    }
    for (NodeId n = 0; n < children.size(); ++n) {
      if (program_.nodes[n].parent != kNone && !seen[n])
        fail(fmt::format("nodes[{}] is not among its parent's children", n));
    }
  }

  void readMacros(const Json& macros) {
    for (std::size_t i = 0; i < macros.size(); ++i) {
      const std::string where = fmt::format("macros[{}]", i);
      if (!macros[i].is_object()) fail(where + " is not an object");
      Macro macro;
      macro.name = program_.intern(text(member(macros[i], "name", where), where + ".name"));
      macro.root = rootNode(member(macros[i], "root", where), where + ".root");
      program_.macros.push_back(macro);
    }
  }

  void readMission(const Json& mission) {
    program_.mission = mission.is_null() ? kNone : rootNode(mission, "mission");
  }

  NodeId rootNode(const Json& json, const std::string& where) {
    const auto n = static_cast<NodeId>(
        integer(json, where, 0, static_cast<std::int64_t>(program_.nodes.size()) - 1));
    if (program_.nodes[n].parent != kNone) fail(fmt::format("{}: node {} is not a root", where, n));
    if (program_.nodes[n].kind != NodeKind::And)
      fail(fmt::format("{}: node {} is not an `and` node", where, n));
    return n;
  }

  // Each tree is the mission's or one macro's, once; every node reaches its
  // root within the nesting the language allows, which also rules out cycles
  // (the executor descends trees recursively).
  void checkRoots() {
    std::vector<std::uint32_t> depth(program_.nodes.size(), 0);  // 0: not known yet
    for (NodeId n = 0; n < program_.nodes.size(); ++n) {
      std::vector<NodeId> chain;
      NodeId at = n;
      while (at != kNone && depth[at] == 0) {
        chain.push_back(at);
        if (chain.size() > kMaxTreeDepth)
          fail(fmt::format("nodes[{}] is nested deeper than {} levels, or in a cycle", n,
                           kMaxTreeDepth));
        at = program_.nodes[at].parent;
      }
      std::uint32_t d = at == kNone ? 0 : depth[at];
      for (auto it = chain.rbegin(); it != chain.rend(); ++it) depth[*it] = ++d;
      if (d > kMaxTreeDepth)
        fail(fmt::format("nodes[{}] is nested deeper than {} levels", n, kMaxTreeDepth));
    }
    std::vector<int> owners(program_.nodes.size(), 0);
    if (program_.mission != kNone) ++owners[program_.mission];
    for (const Macro& macro : program_.macros) ++owners[macro.root];
    for (NodeId n = 0; n < program_.nodes.size(); ++n) {
      if (program_.nodes[n].parent == kNone && owners[n] != 1)
        fail(fmt::format("nodes[{}] is a root of {} trees, not 1", n, owners[n]));
    }
  }

  struct PendingList {
    NodeId node;
    std::string where;
    std::vector<std::string> names;
  };

  Program program_;
  std::vector<PendingList> pendingLists_;
  std::unordered_map<std::string, FlagId> flagIds_;
  std::unordered_map<std::string, EnumId> enumIds_;
  std::unordered_map<std::string, OperationId> operationIds_;
};

}  // namespace

std::string writeProgramJson(const Program& p) {
  Json out;
  Json flags = Json::array();
  for (const Flag& f : p.flags) {
    flags.push_back(
        {{"name", std::string(p.str(f.name))}, {"sensor", f.sensor}, {"initial", f.initial}});
  }
  out["flags"] = std::move(flags);
  Json enums = Json::array();
  for (const Enum& e : p.enums) {
    Json values = Json::array();
    for (StringId v : e.values) values.push_back(std::string(p.str(v)));
    enums.push_back({{"name", std::string(p.str(e.name))}, {"values", std::move(values)}});
  }
  out["enums"] = std::move(enums);
  Json operations = Json::array();
  for (const Operation& op : p.operations) {
    Json parameters = Json::array();
    for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
      const Parameter& param = p.parameters[op.firstParameter + i];
      Json one = {{"name", std::string(p.str(param.name))}, {"type", p.typeName(param.type)}};
      if (param.hasDefault) one["default"] = valueJson<Json>(p, param.type, param.defaultValue);
      parameters.push_back(std::move(one));
    }
    operations.push_back(
        {{"name", std::string(p.str(op.name))}, {"parameters", std::move(parameters)}});
  }
  out["operations"] = std::move(operations);
  out["mission"] = p.mission == kNone ? Json(nullptr) : Json(p.mission);
  Json nodes = Json::array();
  for (NodeId id = 0; id < p.nodes.size(); ++id) nodes.push_back(nodeJson(p, id));
  out["nodes"] = std::move(nodes);
  Json macros = Json::array();
  for (const Macro& m : p.macros)
    macros.push_back({{"name", std::string(p.str(m.name))}, {"root", m.root}});
  out["macros"] = std::move(macros);
  return out.dump(2, ' ', false, Json::error_handler_t::replace);
}

std::optional<Program> readProgramJson(std::string_view text, std::string& error) {
  Json document;
  try {
    document = Json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    error = fmt::format("not valid JSON (at byte {})", e.byte);
    return std::nullopt;
  } catch (const nlohmann::json::exception&) {
    // The parser's other refusal: a number too large for any C++ type.
    error = "not valid JSON: a number is out of range";
    return std::nullopt;
  }
  try {
    return ProgramReader().read(document);
  } catch (const ReadError& e) {
    error = e.message;
    return std::nullopt;
  }
}

}  // namespace marie::ir
