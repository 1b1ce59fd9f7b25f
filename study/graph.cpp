// Builds the drawn tree (the mission, plus the macro instances a trace says
// were inserted, each a copy of its macro's tree), marks each node with its
// outcome from the trace, and writes it and the library macros as DOT.
#include "study/graph.hpp"

#include <unordered_map>
#include <unordered_set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "ir/value_text.hpp"

namespace marie::study {
namespace {

// --- reading traces

std::string requireString(const nlohmann::json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_string()) {
    throw std::runtime_error(fmt::format("the event has no string `{}`", key));
  }
  return it->get<std::string>();
}

std::vector<std::string> stringList(const nlohmann::json& j, const char* key) {
  std::vector<std::string> out;
  auto it = j.find(key);
  if (it == j.end()) return out;
  if (!it->is_array()) throw std::runtime_error(fmt::format("`{}` is not a list", key));
  for (const auto& item : *it) {
    if (!item.is_string()) throw std::runtime_error(fmt::format("`{}` holds a non-string", key));
    out.push_back(item.get<std::string>());
  }
  return out;
}

TraceEvent readEvent(const nlohmann::json& j) {
  if (!j.is_object()) throw std::runtime_error("a trace line must be a JSON object");
  TraceEvent e;
  auto t = j.find("t");
  if (t == j.end() || !t->is_number()) throw std::runtime_error("the event has no number `t`");
  e.t = static_cast<Millis>(t->get<double>() * 1000.0 + 0.5);
  std::string name = requireString(j, "event");
  if (name == "start" || name == "success" || name == "skip") {
    e.kind = name == "start" ? EventKind::Start
                             : (name == "success" ? EventKind::Success : EventKind::Skip);
    e.node = requireString(j, "node");
  } else if (name == "failure") {
    e.kind = EventKind::Failure;
    e.node = requireString(j, "node");
    e.reason = requireString(j, "reason");
  } else if (name == "replan") {
    e.kind = EventKind::Replan;
    e.node = requireString(j, "node");
    e.macro = requireString(j, "macro");
    e.goals = stringList(j, "goals");
    if (j.contains("step")) e.step = requireString(j, "step");
    if (j.contains("strategy")) e.strategy = requireString(j, "strategy");
  } else if (name == "replan_failed") {
    e.kind = EventKind::ReplanFailed;
    e.node = requireString(j, "node");
    e.goals = stringList(j, "goals");
    if (j.contains("why")) e.why = requireString(j, "why");
  } else if (name == "flag") {
    e.kind = EventKind::Flag;
    e.flag = requireString(j, "flag");
    e.value = j.value("value", false);
    if (j.contains("by")) e.by = requireString(j, "by");
  } else if (name == "mission") {
    e.kind = EventKind::Mission;
    e.success = requireString(j, "outcome") == "success";
    e.replans = j.value("replans", 0);
    if (j.contains("reason")) e.reason = requireString(j, "reason");
    auto flags = j.find("flags");
    if (flags != j.end() && flags->is_object()) {
      for (const auto& [flag, value] : flags->items()) {
        e.flags.emplace_back(flag, value.is_boolean() && value.get<bool>());
      }
    }
  } else {
    throw std::runtime_error(fmt::format("unknown event `{}`", name));
  }
  return e;
}

// --- the drawn tree

enum class Outcome : std::uint8_t { NotStarted, Running, Success, Skip, Failure };

struct DrawnNode {
  ir::NodeId source = ir::kNone;  // the IR node it shows
  std::string name;
  std::string path;     // in the mission, or (for library macros) in its macro
  bool traced = false;  // in the mission: the trace's events can name it
  std::vector<std::size_t> children;
  std::string insertion;  // for a macro instance: how the planner chose it
  Outcome outcome = Outcome::NotStarted;
  std::string reason;  // Failure
  Millis endedAt = 0;
  std::vector<std::string> replanFailures;
};

class GraphBuilder {
 public:
  explicit GraphBuilder(const ir::Program& program) : program_(program) {
    for (ir::MacroId m = 0; m < program.macros.size(); ++m) {
      macroByName_.emplace(program.str(program.macros[m].name), m);
    }
  }

  PlanGraph build(const std::vector<TraceEvent>* trace) {
    if (program_.mission != ir::kNone) {
      missionRoot_ = copyTree(program_.mission, std::string(name(program_.mission)), "", true);
    }
    for (const ir::Macro& macro : program_.macros) {
      macroRoots_.push_back(copyTree(macro.root, std::string(program_.str(macro.name)), "", false));
    }
    if (trace != nullptr) {
      for (const TraceEvent& event : *trace) apply(event);
    }
    return {write(), std::move(unknown_)};
  }

 private:
  std::string_view name(ir::NodeId node) const { return program_.str(program_.nodes[node].name); }

  // Copies the IR subtree at `root` as a node named `rootName`; with `traced`
  // the copies can be found by the paths the trace's events name.
  std::size_t copyTree(ir::NodeId root, std::string rootName, const std::string& parentPath,
                       bool traced) {
    std::size_t index = nodes_.size();
    nodes_.push_back({});
    DrawnNode& drawn = nodes_.back();
    drawn.source = root;
    drawn.name = std::move(rootName);
    drawn.path = parentPath.empty() ? drawn.name : parentPath + "/" + drawn.name;
    drawn.traced = traced;
    if (traced) byPath_.emplace(drawn.path, index);
    std::string path = nodes_[index].path;
    for (ir::NodeId child = program_.nodes[root].firstChild; child != ir::kNone;
         child = program_.nodes[child].nextSibling) {
      std::size_t copy = copyTree(child, std::string(name(child)), path, traced);
      nodes_[index].children.push_back(copy);
    }
    return index;
  }

  DrawnNode* find(const std::string& path) {
    auto it = byPath_.find(path);
    if (it != byPath_.end()) return &nodes_[it->second];
    if (reported_.insert(path).second) unknown_.push_back(path);
    return nullptr;
  }

  // The name of a new successor called `base` among the children of `parent`:
  // `base`, else `base#2`, `base#3`, ... whichever is free first.
  std::string freshName(const DrawnNode& parent, const std::string& base) const {
    std::unordered_set<std::string> taken;
    for (std::size_t child : parent.children) taken.insert(nodes_[child].name);
    if (!taken.contains(base)) return base;
    for (int n = 2;; ++n) {
      std::string candidate = fmt::format("{}#{}", base, n);
      if (!taken.contains(candidate)) return candidate;
    }
  }

  void insertInstance(const TraceEvent& event) {
    auto it = byPath_.find(event.node);
    if (it == byPath_.end()) {
      find(event.node);
      return;
    }
    std::size_t parent = it->second;
    auto macro = macroByName_.find(event.macro);
    if (macro == macroByName_.end()) {
      std::string what =
          fmt::format("{} (macro `{}` is not in the library)", event.node, event.macro);
      if (reported_.insert(what).second) unknown_.push_back(what);
      return;
    }
    std::string instanceName = freshName(nodes_[parent], event.macro);
    std::size_t instance =
        copyTree(program_.macros[macro->second].root, instanceName, event.node, true);
    nodes_[parent].children.push_back(instance);
    std::string goals;
    for (const std::string& goal : event.goals) goals += (goals.empty() ? "" : ", ") + goal;
    nodes_[instance].insertion = event.step.empty()
                                     ? fmt::format("replan for {}", goals)
                                     : fmt::format("replan ({}) for {}", event.step, goals);
  }

  void apply(const TraceEvent& event) {
    switch (event.kind) {
      case EventKind::Start:
        if (DrawnNode* n = find(event.node); n && n->outcome == Outcome::NotStarted) {
          n->outcome = Outcome::Running;
        }
        break;
      case EventKind::Success:
      case EventKind::Skip:
      case EventKind::Failure:
        if (DrawnNode* n = find(event.node)) {
          n->outcome = event.kind == EventKind::Success
                           ? Outcome::Success
                           : (event.kind == EventKind::Skip ? Outcome::Skip : Outcome::Failure);
          n->reason = event.reason;
          n->endedAt = event.t;
        }
        break;
      case EventKind::Replan:
        insertInstance(event);
        break;
      case EventKind::ReplanFailed:
        if (DrawnNode* n = find(event.node)) {
          n->replanFailures.push_back(event.why.empty() ? "replan failed"
                                                        : "replan failed: " + event.why);
        }
        break;
      case EventKind::Mission:
        missionSummary_ =
            fmt::format("mission {}, {} replan{}", event.success ? "success" : "failure",
                        event.replans, event.replans == 1 ? "" : "s");
        if (!event.reason.empty()) missionSummary_ += " (" + event.reason + ")";
        break;
      case EventKind::PlannerWait:  // the node stays running
        break;
      case EventKind::Flag:
        break;
    }
  }

  // --- labels

  std::string flagName(ir::FlagId flag) const {
    return std::string(program_.str(program_.flags[flag].name));
  }

  // The literals of condition `c`, in flag declaration order: `a, !b`.
  std::string conditionText(ir::CondId c, bool positive, bool negative) const {
    std::string out;
    program_.forEachLiteral(c, [&](ir::FlagId f, bool value) {
      if (!(value ? positive : negative)) return;
      if (!out.empty()) out += ", ";
      if (!value) out += '!';
      out += flagName(f);
    });
    return out;
  }

  std::string turnList(ir::CondId c, bool on) const {
    std::string out;
    program_.forEachLiteral(c, [&](ir::FlagId f, bool value) {
      if (value != on) return;
      if (!out.empty()) out += ", ";
      out += flagName(f);
    });
    return out;
  }

  std::string callText(std::uint32_t callIndex) const {
    const ir::Call& call = program_.calls[callIndex];
    const ir::Operation& operation = program_.operations[call.operation];
    std::string out = fmt::format("{}(", program_.str(operation.name));
    for (std::uint32_t i = 0; i < operation.parameterCount; ++i) {
      const ir::Parameter& parameter = program_.parameters[operation.firstParameter + i];
      if (i > 0) out += ", ";
      out += fmt::format(
          "{}: {}", program_.str(parameter.name),
          ir::valueText(program_, parameter.type, program_.arguments[call.firstArgument + i]));
    }
    return out + ")";
  }

  std::vector<std::string> labelLines(const DrawnNode& drawn) const {
    const ir::Node& n = program_.nodes[drawn.source];
    std::vector<std::string> lines{drawn.name};
    std::string kind(ir::kindName(n.kind));
    if (n.kind == ir::NodeKind::Action) kind += n.concurrencyAny ? " (any)" : " (all)";
    if (!drawn.insertion.empty()) kind += ", macro instance";
    lines.push_back(kind);
    if (ir::isLeaf(n.kind) && n.call != ir::kNone) lines.push_back(callText(n.call));
    auto add = [&](std::string_view what, const std::string& text) {
      if (!text.empty()) lines.push_back(fmt::format("{}: {}", what, text));
    };
    add("initial", conditionText(n.initial, true, true));
    add("during", conditionText(n.during, true, true));
    add("final", conditionText(n.final, true, true));
    add("turn_on", turnList(n.turns, true));
    add("turn_off", turnList(n.turns, false));
    if (n.maxRetries != ir::kNoRetryLimit) add("max_retries", std::to_string(n.maxRetries));
    if (!ir::isLeaf(n.kind) && n.kind != ir::NodeKind::Action &&
        n.maxReplans != ir::kDefaultMaxReplans) {
      add("max_replans", std::to_string(n.maxReplans));
    }
    if (n.timeoutMs != ir::kNoTimeout) add("timeout", fmt::format("{:g} s", n.timeoutMs / 1000.0));
    if (n.replanOff) add("replan", "off");
    if (n.macroList != ir::kNone) {
      std::string names;
      for (ir::MacroId m : program_.macroLists[n.macroList])
        names += (names.empty() ? "" : ", ") + std::string(program_.str(program_.macros[m].name));
      add("macros", names);
    }
    double seconds = static_cast<double>(drawn.endedAt) / 1000.0;
    switch (drawn.outcome) {
      case Outcome::NotStarted:
        break;
      case Outcome::Running:
        lines.push_back("started, never ended");
        break;
      case Outcome::Success:
        lines.push_back(fmt::format("success at {:g} s", seconds));
        break;
      case Outcome::Skip:
        lines.push_back(fmt::format("skip at {:g} s", seconds));
        break;
      case Outcome::Failure:
        lines.push_back(fmt::format("failure: {} at {:g} s", drawn.reason, seconds));
        break;
    }
    for (const std::string& failure : drawn.replanFailures) lines.push_back(failure);
    return lines;
  }

  static std::string quote(std::string_view text) {
    std::string out = "\"";
    for (char c : text) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    return out + '"';
  }

  static std::string_view fillColour(Outcome outcome) {
    switch (outcome) {
      case Outcome::NotStarted:
        return "white";
      case Outcome::Running:
        return "lightyellow";
      case Outcome::Success:
        return "palegreen";
      case Outcome::Skip:
        return "lightgrey";
      case Outcome::Failure:
        return "lightcoral";
    }
    return "white";
  }

  // --- DOT

  void writeNodes(std::size_t index, std::string& out) const {
    const DrawnNode& drawn = nodes_[index];
    std::string label;
    for (const std::string& line : labelLines(drawn)) {
      if (!label.empty()) label += '\n';
      label += line;
    }
    // DOT reads `\n` in a quoted string as a centred line break.
    std::string quoted = quote(label);
    std::string dotLabel;
    for (char c : quoted) {
      if (c == '\n') {
        dotLabel += "\\n";
      } else {
        dotLabel += c;
      }
    }
    std::string style = drawn.insertion.empty() ? "rounded,filled" : "rounded,filled,dashed";
    if (ir::isLeaf(program_.nodes[drawn.source].kind))
      style = drawn.insertion.empty() ? "filled" : "filled,dashed";
    // The tooltip names the node's path: SVG viewers show it on hover.
    out += fmt::format("    n{} [label={}, tooltip={}, style=\"{}\", fillcolor={}];\n", index,
                       dotLabel, quote(drawn.traced ? drawn.path : "macro " + drawn.path), style,
                       fillColour(drawn.outcome));
    for (std::size_t child : drawn.children) writeNodes(child, out);
  }

  void writeEdges(std::size_t index, std::string& out) const {
    for (std::size_t child : nodes_[index].children) {
      if (nodes_[child].insertion.empty()) {
        out += fmt::format("  n{} -> n{};\n", index, child);
      } else {
        out += fmt::format("  n{} -> n{} [style=dashed, label={}];\n", index, child,
                           quote(nodes_[child].insertion));
      }
    }
    for (std::size_t child : nodes_[index].children) writeEdges(child, out);
  }

  std::string write() const {
    std::string out = "digraph marie {\n";
    out += "  graph [rankdir=TB, ordering=out, fontname=\"Helvetica\"";
    if (!missionSummary_.empty())
      out += fmt::format(", label={}, labelloc=t", quote(missionSummary_));
    out += "];\n";
    out += "  node [shape=box, fontname=\"Helvetica\", fontsize=10];\n";
    out += "  edge [fontname=\"Helvetica\", fontsize=9];\n";
    if (missionRoot_ != kNoRoot) {
      out += fmt::format("  subgraph cluster_mission {{\n    label={};\n",
                         quote("mission " + nodes_[missionRoot_].name));
      writeNodes(missionRoot_, out);
      out += "  }\n";
    }
    for (std::size_t m = 0; m < macroRoots_.size(); ++m) {
      out += fmt::format("  subgraph cluster_macro_{} {{\n    label={};\n    style=dashed;\n", m,
                         quote("macro " + nodes_[macroRoots_[m]].name));
      writeNodes(macroRoots_[m], out);
      out += "  }\n";
    }
    if (missionRoot_ != kNoRoot) writeEdges(missionRoot_, out);
    for (std::size_t root : macroRoots_) writeEdges(root, out);
    out += "}\n";
    return out;
  }

  static constexpr std::size_t kNoRoot = static_cast<std::size_t>(-1);

  const ir::Program& program_;
  std::vector<DrawnNode> nodes_;
  std::unordered_map<std::string, std::size_t> byPath_;
  std::unordered_map<std::string, ir::MacroId> macroByName_;
  std::size_t missionRoot_ = kNoRoot;
  std::vector<std::size_t> macroRoots_;
  std::string missionSummary_;
  std::vector<std::string> unknown_;
  std::unordered_set<std::string> reported_;
};

}  // namespace

std::vector<TraceEvent> parseTraceJsonLines(std::string_view text) {
  std::vector<TraceEvent> events;
  std::size_t lineNumber = 0;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(begin, end - begin);
    begin = end + 1;
    ++lineNumber;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    try {
      events.push_back(readEvent(nlohmann::json::parse(line)));
    } catch (const nlohmann::json::exception& e) {
      throw TraceReadError(lineNumber, fmt::format("not a JSON object: {}", e.what()));
    } catch (const std::runtime_error& e) {
      throw TraceReadError(lineNumber, e.what());
    }
  }
  return events;
}

PlanGraph planGraph(const ir::Program& program, const std::vector<TraceEvent>* trace) {
  return GraphBuilder(program).build(trace);
}

}  // namespace marie::study
