// The passes of the compiler, in the order compile.cpp runs them. Each reads
// the model built so far, reports into `diags` and adds its own results.
#pragma once

#include <optional>
#include <string>

#include "compiler/compile.hpp"
#include "compiler/model.hpp"

namespace marie::compiler {

// Reads and parses the root file, its imports (depth first, each file once)
// and the --library files; checks what kind of file holds what. Returns false
// when a file could not be loaded, or the parser refused it or stopped early:
// the later passes would only report the consequences. Syntax errors the
// parser recovered from do not stop the checks.
bool loadProgram(const std::string& rootPath, const CompileOptions& options,
                 Compilation& compilation, Model& model);

// Enters flags, sensors, enums, operations, macros and the mission into the
// one namespace, and resolves parameter types and defaults.
void declareSymbols(Model& model, Diagnostics& diags);

// Flattens every mission and macro tree into Model::nodes, resolving flags in
// conditions and turn lists, operations and their arguments. Each node is
// checked as it is made, with checkNodeStructure and checkNodeConditions, so
// that the nodes are not walked again for them.
void resolveTrees(Model& model, Diagnostics& diags);

// Which node may stand where, and which clause belongs to which node kind.
void checkNodeStructure(const Model& model, const CheckedNode& node, Diagnostics& diags);

// The clauses checkNodeStructure judges.
inline constexpr std::uint16_t kJudgedClauses =
    clauseBit(ast::ClauseKind::MaxRetries) | clauseBit(ast::ClauseKind::Concurrency) |
    clauseBit(ast::ClauseKind::MaxReplans) | clauseBit(ast::ClauseKind::Timeout);

// Whether checkNodeStructure can find anything in `node`: a clause it may
// report (`judged`: name resolution decides that as it reads each clause),
// or a node where it may not stand (an `elementary` leaf stands in an
// `action` and nothing else does). Decided inline, so that the nodes with
// nothing to report, most of them, cost no call.
inline bool mayReportStructure(const Model& model, const CheckedNode& node, bool judged) {
  if (judged) return true;
  if (!node.ast) return false;
  bool inAction = model.nodes[node.parent].kind == ir::NodeKind::Action;
  return (node.kind == ir::NodeKind::Elementary) != inAction;
}

// "an `and` node", "a mission", ... for messages.
std::string describeNode(const Model& model, const CheckedNode& node);

// `replan:` and `macros:`: where they may stand, the macro names, and a list
// that can achieve nothing of its node's final; fills Model::plannerBounds.
void checkPlannerBounds(Model& model, Diagnostics& diags);

// Turn lists and conditions of one node, whose literals are `parts`: sensor
// flags, both lists, self-contradiction, an `initial` against an inherited
// `during` (looked for only when `initialMayClash`).
void checkNodeConditions(const Model& model, const CheckedNode& node,
                         const Model::NodeLiterals& parts, bool initialMayClash,
                         Diagnostics& diags);

// Whether a condition can contradict itself: two literals of one flag.
inline bool mayContradict(const Model& model, LiteralRange condition) {
  if (condition.size() != 2) return condition.size() > 2;
  return model.literals[condition.begin].flag == model.literals[condition.begin + 1].flag;
}

// Whether checkNodeConditions can find anything: a turn list of more than
// one flag or of a sensor, a condition that may contradict itself, an
// `initial` that may clash with an inherited `during` (`initialMayClash`).
// Decided inline, as for mayReportStructure.
inline bool mayReportConditions(const Model& model, const Model::NodeLiterals& parts,
                                bool initialMayClash) {
  if (initialMayClash) return true;
  if (mayContradict(model, parts[LiteralPart::Initial]) ||
      mayContradict(model, parts[LiteralPart::During]) ||
      mayContradict(model, parts[LiteralPart::Final]))
    return true;
  LiteralRange turns = parts.turns();
  if (turns.size() > 1) return true;
  if (turns.empty()) return false;
  const Literal& entry = model.literals[turns.begin];
  return entry.flag != ir::kNone && model.flags[entry.flag].sensor;
}

// Relaxed reachability of every mission and macro goal.
void checkReachability(const Model& model, Diagnostics& diags);

// Warnings from three-valued flag analysis along `and` lists, and shadowed
// `or` successors.
void checkFlow(const Model& model, Diagnostics& diags);

// Unused declarations of the root file; macros that achieve nothing.
void checkUsage(const Model& model, Diagnostics& diags);

// Every pass after loading, declareSymbols to checkUsage, in order, on a
// program loadProgram read; after a syntax error, without the passes that
// judge the whole program (reachability, usage).
void checkProgram(Model& model, Diagnostics& diags);

// The checked model as an IR program; only called when there is no error.
ir::Program lowerProgram(const Model& model);

// --- Worlds (compileWorld): read, the file's form, then checkWorld.

// Reads the `.world` file at `path` (options.overlays first) into `sources`.
// Reports and returns nullopt when it cannot be read or is too large.
std::optional<FileId> readWorldFile(const std::string& path, const CompileOptions& options,
                                    SourceManager& sources, Diagnostics& diags);

// A `.world` file holds exactly one `world` and nothing else: reports every
// declaration besides the first world (and a file without one, when it
// parsed). Returns that world, or null when there was no world or more.
const ast::World* worldOfFile(const ast::File& file, bool parsed, Diagnostics& diags);

}  // namespace marie::compiler
