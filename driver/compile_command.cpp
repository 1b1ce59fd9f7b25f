// `marie compile FILE --emit ir`: the checked IR as readable, stable JSON, for
// reviewing what a plan compiles to and for diffing two versions of it.
#include <fstream>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "compiler/compile.hpp"
#include "driver/command.hpp"
#include "driver/options.hpp"

namespace marie::driver {
namespace {

using Json = nlohmann::ordered_json;

struct CompileCommandOptions {
  std::string file;
  std::string emit = "ir";
  std::string output;
  compiler::CompileOptions compile;
};

// Quantities are in SI units (m, s, rad, m/s); an enum value by its name.
Json valueJson(const ir::Program& p, const ir::Type& type, const ir::Value& value) {
  switch (type.kind) {
    case ir::TypeKind::Bool:
      return value.boolean;
    case ir::TypeKind::Int:
      return value.integer;
    case ir::TypeKind::String:
      return std::string(p.str(value.text));
    case ir::TypeKind::Enum:
      return std::string(p.str(p.enums[type.enumId].values[value.enumValue]));
    default:
      return value.number;
  }
}

// A condition as literals in flag order: ["a", "!b"].
Json literals(const ir::Program& p, ir::CondId c, bool trueHalf = true, bool falseHalf = true) {
  Json out = Json::array();
  for (ir::FlagId f = 0; f < p.flags.size(); ++f) {
    std::uint64_t bit = std::uint64_t{1} << (f % 64);
    if (trueHalf && (p.mustTrue(c)[f / 64] & bit))
      out.push_back(std::string(p.str(p.flags[f].name)));
    if (falseHalf && (p.mustFalse(c)[f / 64] & bit))
      out.push_back("!" + std::string(p.str(p.flags[f].name)));
  }
  return out;
}

Json turnList(const ir::Program& p, ir::CondId c, bool on) {
  Json out = Json::array();
  for (ir::FlagId f = 0; f < p.flags.size(); ++f) {
    std::uint64_t bit = std::uint64_t{1} << (f % 64);
    if ((on ? p.mustTrue(c) : p.mustFalse(c))[f / 64] & bit)
      out.push_back(std::string(p.str(p.flags[f].name)));
  }
  return out;
}

Json nodeJson(const ir::Program& p, ir::NodeId id) {
  const ir::Node& n = p.nodes[id];
  Json out;
  out["id"] = id;
  out["path"] = p.path(id);
  out["kind"] = std::string(ir::kindName(n.kind));
  out["parent"] = n.parent == ir::kNone ? Json(nullptr) : Json(n.parent);
  Json children = Json::array();
  for (ir::NodeId c = n.firstChild; c != ir::kNone; c = p.nodes[c].nextSibling)
    children.push_back(c);
  out["children"] = std::move(children);
  out["initial"] = literals(p, n.initial);
  out["during"] = literals(p, n.during);
  out["final"] = literals(p, n.final);
  out["turn_on"] = turnList(p, n.turns, true);
  out["turn_off"] = turnList(p, n.turns, false);
  if (n.call != ir::kNone) {
    const ir::Call& call = p.calls[n.call];
    const ir::Operation& op = p.operations[call.operation];
    Json arguments = Json::object();
    for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
      const ir::Parameter& param = p.parameters[op.firstParameter + i];
      arguments[std::string(p.str(param.name))] =
          valueJson(p, param.type, p.arguments[call.firstArgument + i]);
    }
    out["call"] = {{"operation", std::string(p.str(op.name))}, {"arguments", std::move(arguments)}};
  }
  if (n.kind == ir::NodeKind::Or)
    out["max_retries"] = n.maxRetries == ir::kNoRetryLimit ? Json(nullptr) : Json(n.maxRetries);
  if (n.kind == ir::NodeKind::And || n.kind == ir::NodeKind::Or) out["max_replans"] = n.maxReplans;
  if (n.kind == ir::NodeKind::Action) out["concurrency"] = n.concurrencyAny ? "any" : "all";
  if (ir::isLeaf(n.kind))
    out["timeout_ms"] = n.timeoutMs == ir::kNoTimeout ? Json(nullptr) : Json(n.timeoutMs);
  return out;
}

Json programJson(const ir::Program& p) {
  Json out;
  Json flags = Json::array();
  for (const ir::Flag& f : p.flags) {
    flags.push_back(
        {{"name", std::string(p.str(f.name))}, {"sensor", f.sensor}, {"initial", f.initial}});
  }
  out["flags"] = std::move(flags);
  Json enums = Json::array();
  for (const ir::Enum& e : p.enums) {
    Json values = Json::array();
    for (ir::StringId v : e.values) values.push_back(std::string(p.str(v)));
    enums.push_back({{"name", std::string(p.str(e.name))}, {"values", std::move(values)}});
  }
  out["enums"] = std::move(enums);
  Json operations = Json::array();
  for (const ir::Operation& op : p.operations) {
    Json parameters = Json::array();
    for (std::uint32_t i = 0; i < op.parameterCount; ++i) {
      const ir::Parameter& param = p.parameters[op.firstParameter + i];
      Json one = {{"name", std::string(p.str(param.name))}, {"type", p.typeName(param.type)}};
      if (param.hasDefault) one["default"] = valueJson(p, param.type, param.defaultValue);
      parameters.push_back(std::move(one));
    }
    operations.push_back(
        {{"name", std::string(p.str(op.name))}, {"parameters", std::move(parameters)}});
  }
  out["operations"] = std::move(operations);
  out["mission"] = p.mission == ir::kNone ? Json(nullptr) : Json(p.mission);
  Json nodes = Json::array();
  for (ir::NodeId id = 0; id < p.nodes.size(); ++id) nodes.push_back(nodeJson(p, id));
  out["nodes"] = std::move(nodes);
  Json macros = Json::array();
  for (const ir::Macro& m : p.macros)
    macros.push_back({{"name", std::string(p.str(m.name))}, {"root", m.root}});
  out["macros"] = std::move(macros);
  return out;
}

int runCompile(const CompileCommandOptions& options) {
  std::optional<compiler::Compilation> compilation =
      compileAndReport(options.file, options.compile);
  if (!compilation) return 1;
  std::string text = programJson(*compilation->program).dump(2) + "\n";
  if (options.output.empty() || options.output == "-") {
    std::cout << text;
    return 0;
  }
  std::ofstream out(options.output, std::ios::binary);
  out << text;
  out.close();
  if (!out) {
    std::cerr << "marie compile: cannot write `" << options.output << "`\n";
    return 1;
  }
  return 0;
}

const RegisterCommand registration{
    "compile", "Compile a plan and print its checked IR", 30,
    [](CLI::App& command) -> std::function<int()> {
      auto options = std::make_shared<CompileCommandOptions>();
      command.description(
          "Check FILE and print what it compiles to. `--emit ir` prints the plan-tree IR as\n"
          "JSON: flags, enums, operations, every node with its path, conditions, turn lists,\n"
          "call (arguments in SI units) and limits, and the macros. Exit status 1 when the\n"
          "file does not compile (the diagnostics go to stderr).");
      command.add_option("file", options->file, "The .plan or .macro file to compile")->required();
      command.add_option("--emit", options->emit, "What to print: ir")
          ->check(CLI::IsMember({"ir"}))
          ->required();
      command.add_option("-o,--output", options->output, "Write to OUT instead of stdout")
          ->type_name("OUT");
      addCompileOptions(command, options->compile);
      return [options] { return runCompile(*options); };
    }};

}  // namespace
}  // namespace marie::driver
