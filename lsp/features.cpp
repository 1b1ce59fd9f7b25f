// Diagnostics, hover, go-to-definition, references, document symbols and
// formatting for one analysed document.
#include "lsp/features.hpp"

#include <filesystem>

#include "format/format.hpp"

namespace marie::lsp {
namespace fs = std::filesystem;
using nlohmann::json;

json toJson(const Position& position) {
  return {{"line", position.line}, {"character", position.character}};
}

json toJson(const Range& range) {
  return {{"start", toJson(range.start)}, {"end", toJson(range.end)}};
}

namespace {

json location(const Analysis& analysis, Span span) {
  return {{"uri", analysis.uriOf(span.file)}, {"range", toJson(analysis.range(span))}};
}

int severityOf(Severity severity) {
  switch (severity) {
    case Severity::Error:
      return lsp_kind::kError;
    case Severity::Warning:
      return lsp_kind::kWarning;
    case Severity::Note:
      return lsp_kind::kInformation;
  }
  return lsp_kind::kError;
}

std::string absolutePath(const std::string& path) {
  return fs::absolute(path).lexically_normal().string();
}

}  // namespace

json publishDiagnostics(const Analysis& analysis, std::optional<int> version) {
  const SourceManager& sources = analysis.sources();
  FileId root = analysis.root();
  // Where a diagnostic of an imported file is shown: the import naming that
  // file, else the document's first import.
  auto importSpanFor = [&](FileId file) -> Span {
    Span first;
    if (!analysis.rootFile()) return first;
    std::string path = absolutePath(sources.file(file).path);
    for (const ast::Declaration& d : analysis.rootFile()->declarations) {
      auto* import = std::get_if<ast::Import>(&d);
      if (!import) continue;
      if (!first.valid()) first = import->pathSpan;
      const ImportLink* link = analysis.importAt(root, import->pathSpan.begin);
      if (link && link->target == path) return import->pathSpan;
    }
    return first;
  };

  json items = json::array();
  for (const Diagnostic& d : analysis.compilation().diagnostics.all()) {
    json related = json::array();
    std::string message = d.message;
    Span shownAt = d.span;
    if (d.span.valid() && d.span.file != root) {
      shownAt = importSpanFor(d.span.file);
      message = "in " + sources.file(d.span.file).path + ": " + message;
      related.push_back({{"location", location(analysis, d.span)}, {"message", d.message}});
    }
    for (const DiagNote& note : d.notes) {
      if (note.span.valid()) {
        related.push_back({{"location", location(analysis, note.span)}, {"message", note.message}});
      } else {
        message += "\nnote: " + note.message;
      }
    }
    for (const FixIt& fix : d.fixes) {
      if (fix.span.valid()) {
        related.push_back({{"location", location(analysis, fix.span)}, {"message", fix.message}});
      }
    }
    json item = {{"range", toJson(shownAt.file == root ? analysis.range(shownAt) : Range{})},
                 {"severity", severityOf(d.severity)},
                 {"code", std::string(info(d.kind).code)},
                 {"source", "marie"},
                 {"message", message}};
    if (!related.empty()) item["relatedInformation"] = related;
    items.push_back(std::move(item));
  }
  if (analysis.isWorld() && analysis.worldPlan().empty() && root != kNoFile) {
    // Not a diagnostic of the language: the editor, unlike `marie check`, has no
    // command line to name the plan on (docs/worlds.md, "Checking a world").
    std::string name = fs::path(sources.file(root).path).stem().string();
    items.push_back(
        {{"range", toJson(Range{})},
         {"severity", lsp_kind::kInformation},
         {"source", "marie"},
         {"message", "the rules of this world are not checked: there is no plan for it, `" + name +
                         ".plan` beside it or the only `.plan` file in its folder"}});
  }
  json params = {{"uri", analysis.uri()}, {"diagnostics", items}};
  if (version) params["version"] = *version;
  return params;
}

json codeActions(const Analysis& analysis, const Range& range) {
  json actions = json::array();
  FileId root = analysis.root();
  if (root == kNoFile) return actions;
  auto before = [](const Position& a, const Position& b) {
    return a.line < b.line || (a.line == b.line && a.character < b.character);
  };
  for (const Diagnostic& d : analysis.compilation().diagnostics.all()) {
    if (d.span.file != root || d.fixes.empty()) continue;
    Range shown = analysis.range(d.span);
    if (before(shown.end, range.start) || before(range.end, shown.start)) continue;
    json diagnostic = {{"range", toJson(shown)},
                       {"severity", severityOf(d.severity)},
                       {"code", std::string(info(d.kind).code)},
                       {"source", "marie"},
                       {"message", d.message}};
    for (const FixIt& fix : d.fixes) {
      if (fix.span.file != root) continue;
      json edit = {{"range", toJson(analysis.range(fix.span))}, {"newText", fix.replacement}};
      actions.push_back({{"title", fix.message.empty() ? "apply the fix" : fix.message},
                         {"kind", "quickfix"},
                         {"diagnostics", json::array({diagnostic})},
                         {"isPreferred", d.fixes.size() == 1},
                         {"edit", {{"changes", {{analysis.uri(), json::array({edit})}}}}}});
    }
  }
  return actions;
}

namespace {

std::string flagList(const Analysis& analysis, const std::vector<std::size_t>& nodes) {
  if (nodes.empty()) return "no node";
  std::string text;
  for (std::size_t node : nodes) text += (text.empty() ? "`" : ", `") + analysis.path(node) + "`";
  return text;
}

std::optional<ast::Condition> clauseCondition(ast::List<ast::Clause> clauses,
                                              ast::ClauseKind kind) {
  for (const ast::Clause& clause : clauses) {
    if (clause.kind == kind) return clause.condition();
  }
  return std::nullopt;
}

std::string conditionOrNone(ast::List<ast::Clause> clauses, ast::ClauseKind kind) {
  std::optional<ast::Condition> condition = clauseCondition(clauses, kind);
  if (!condition || condition->literals.empty()) return "none";
  // Built in place: GCC 12 misreports `"`" + std::string` under -O2 (-Wrestrict).
  std::string text = "`";
  text += conditionText(*condition);
  text += '`';
  return text;
}

std::string parameterText(const Analysis& analysis, const ast::Parameter& parameter) {
  std::string text = fmt::format("{}: {}", parameter.name.text(), parameter.type.text());
  if (parameter.defaultValue) {
    text += " = " + std::string(analysis.sources().text(parameter.defaultValue->span));
  }
  return text;
}

std::string signature(const Analysis& analysis, const ast::OperationDeclaration& operation) {
  std::string text = fmt::format("operation {}(", operation.name.text());
  for (std::size_t i = 0; i < operation.parameters.size(); ++i) {
    if (i > 0) text += ", ";
    text += parameterText(analysis, operation.parameters[i]);
  }
  return text + ");";
}

std::string codeBlock(const std::string& code) {
  return "```marie\n" + code + "\n```\n";
}

std::string hoverText(const Analysis& analysis, std::size_t index) {
  const Symbol& symbol = analysis.symbol(index);
  switch (symbol.kind) {
    case SymbolKind::PlanFlag:
      return codeBlock("flags { " + symbol.name + " }") + "plan flag, initially `" +
             (symbol.flag->initial ? "true" : "false") +
             "`\n\nturned on by: " + flagList(analysis, symbol.turnedOnBy) +
             "\n\nturned off by: " + flagList(analysis, symbol.turnedOffBy);
    case SymbolKind::SensorFlag:
      return codeBlock("sensors { " + symbol.name + " }") + "sensor flag, initially `" +
             (symbol.flag->initial ? "true" : "false") +
             "`; written only by the world\n\nturned on by: " +
             flagList(analysis, symbol.turnedOnBy) +
             "\n\nturned off by: " + flagList(analysis, symbol.turnedOffBy);
    case SymbolKind::Enum: {
      std::string values;
      for (std::size_t child : symbol.children) {
        values += (values.empty() ? "" : ", ") + analysis.symbol(child).name;
      }
      std::string text = codeBlock("enum " + symbol.name + " { " + values + " }");
      return symbol.declaration.valid() ? text : text + "built-in enum";
    }
    case SymbolKind::EnumValue:
      return "`" + symbol.name + "`: a value of enum `" + analysis.symbol(symbol.parent).name + "`";
    case SymbolKind::Operation:
      return codeBlock(signature(analysis, *symbol.operation));
    case SymbolKind::Parameter:
      return codeBlock(parameterText(analysis, *symbol.parameter)) + "parameter of operation `" +
             std::string(symbol.operation->name.text()) + "`" +
             (symbol.parameter->defaultValue ? "; may be left out" : "");
    case SymbolKind::Macro:
      return codeBlock("macro " + symbol.name) + "preconditions: initial " +
             conditionOrNone(symbol.tree->clauses, ast::ClauseKind::Initial) + ", during " +
             conditionOrNone(symbol.tree->clauses, ast::ClauseKind::During) +
             "\n\nachieves (final): " +
             conditionOrNone(symbol.tree->clauses, ast::ClauseKind::Final);
    case SymbolKind::Mission:
      return codeBlock("mission " + symbol.name) + "initial " +
             conditionOrNone(symbol.tree->clauses, ast::ClauseKind::Initial) + ", during " +
             conditionOrNone(symbol.tree->clauses, ast::ClauseKind::During) +
             "\n\ngoals (final): " + conditionOrNone(symbol.tree->clauses, ast::ClauseKind::Final);
    case SymbolKind::Node: {
      const ast::Node& node = *symbol.node;
      std::string text =
          codeBlock(std::string(ast::keyword(node.kind)) + " " + analysis.path(index));
      text += "initial " + conditionOrNone(node.clauses, ast::ClauseKind::Initial) + ", during " +
              conditionOrNone(node.clauses, ast::ClauseKind::During) + ", final " +
              conditionOrNone(node.clauses, ast::ClauseKind::Final);
      return text;
    }
  }
  return symbol.name;
}

std::uint32_t offsetIn(const Analysis& analysis, Position position) {
  return analysis.lines(analysis.root()).offset(position);
}

}  // namespace

json hover(const Analysis& analysis, Position position) {
  if (analysis.root() == kNoFile) return nullptr;
  std::uint32_t offset = offsetIn(analysis, position);
  if (const ImportLink* link = analysis.importAt(analysis.root(), offset)) {
    std::string text = link->target.empty() ? "import not found" : "imports `" + link->target + "`";
    return {{"contents", {{"kind", "markdown"}, {"value", text}}},
            {"range", toJson(analysis.range(link->pathSpan))}};
  }
  const Occurrence* occurrence = analysis.occurrenceAt(analysis.root(), offset);
  if (!occurrence) return nullptr;
  return {{"contents", {{"kind", "markdown"}, {"value", hoverText(analysis, occurrence->symbol)}}},
          {"range", toJson(analysis.range(occurrence->span))}};
}

json definition(const Analysis& analysis, Position position) {
  if (analysis.root() == kNoFile) return nullptr;
  std::uint32_t offset = offsetIn(analysis, position);
  if (const ImportLink* link = analysis.importAt(analysis.root(), offset)) {
    if (link->target.empty()) return nullptr;
    return {{"uri", pathToUri(link->target)}, {"range", toJson(Range{})}};
  }
  const Occurrence* occurrence = analysis.occurrenceAt(analysis.root(), offset);
  if (!occurrence) return nullptr;
  const Symbol& symbol = analysis.symbol(occurrence->symbol);
  if (!symbol.declaration.valid()) return nullptr;  // a built-in
  return location(analysis, symbol.declaration);
}

json references(const Analysis& analysis, Position position, bool includeDeclaration) {
  json result = json::array();
  if (analysis.root() == kNoFile) return result;
  const Occurrence* occurrence =
      analysis.occurrenceAt(analysis.root(), offsetIn(analysis, position));
  if (!occurrence) return result;
  for (const Occurrence& found : analysis.occurrencesOf(occurrence->symbol)) {
    if (found.declaration && !includeDeclaration) continue;
    result.push_back(location(analysis, found.span));
  }
  return result;
}

namespace {

// LSP SymbolKind values.
enum : int {
  kFile = 1,
  kModule = 2,
  kNamespace = 3,
  kClass = 5,
  kMethod = 6,
  kEnum = 10,
  kFunction = 12,
  kBoolean = 17,
  kEnumMember = 22,
  kStruct = 23,
};

json documentSymbol(const Analysis& analysis, std::string_view name, const std::string& detail,
                    int kind, Span span, Span selection) {
  if (!selection.valid()) selection = span;
  if (!span.valid()) span = selection;
  // The range must contain the selection, also in a partial tree.
  span.begin = std::min(span.begin, selection.begin);
  span.end = std::max(span.end, selection.end);
  return {{"name", name.empty() ? std::string("?") : std::string(name)},
          {"detail", detail},
          {"kind", kind},
          {"range", toJson(analysis.range(span))},
          {"selectionRange", toJson(analysis.range(selection))},
          {"children", json::array()}};
}

json nodeSymbols(const Analysis& analysis, ast::List<ast::Node> nodes,
                 std::string_view parentPath) {
  json children = json::array();
  std::vector<std::string> names = Analysis::siblingNames(nodes);
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const ast::Node& node = nodes[i];
    std::string path = fmt::format("{}/{}", parentPath, names[i]);
    bool leaf = ast::isLeaf(node.kind);
    json symbol = documentSymbol(
        analysis, names[i], std::string(ast::keyword(node.kind)) + " " + path,
        leaf ? kMethod : kStruct, node.span, node.label() ? node.label()->span : node.keyword());
    symbol["children"] = nodeSymbols(analysis, node.successors(), path);
    children.push_back(std::move(symbol));
  }
  return children;
}

}  // namespace

json documentSymbols(const Analysis& analysis) {
  json result = json::array();
  const ast::File* file = analysis.rootFile();
  if (!file) return result;
  for (const ast::Declaration& declaration : file->declarations) {
    if (auto* import = std::get_if<ast::Import>(&declaration)) {
      result.push_back(
          documentSymbol(analysis, import->path, "import", kFile, import->span, import->pathSpan));
    } else if (auto* block = std::get_if<ast::FlagBlock>(&declaration)) {
      json symbol = documentSymbol(analysis, block->sensors ? "sensors" : "flags", "", kNamespace,
                                   block->span, block->keyword);
      for (const ast::FlagDeclaration& flag : block->flags) {
        Span span = flag.name.span;
        if (flag.initialSpan) span.end = flag.initialSpan->end;
        symbol["children"].push_back(
            documentSymbol(analysis, flag.name.text(),
                           std::string(block->sensors ? "sensor" : "plan") +
                               " flag = " + (flag.initial ? "true" : "false"),
                           kBoolean, span, flag.name.span));
      }
      result.push_back(std::move(symbol));
    } else if (auto* enumeration = std::get_if<ast::EnumDeclaration>(&declaration)) {
      json symbol = documentSymbol(analysis, enumeration->name.text(), "enum", kEnum,
                                   enumeration->span, enumeration->name.span);
      for (const ast::Ident& value : enumeration->values) {
        symbol["children"].push_back(
            documentSymbol(analysis, value.text(), "", kEnumMember, value.span, value.span));
      }
      result.push_back(std::move(symbol));
    } else if (auto* operation = std::get_if<ast::OperationDeclaration>(&declaration)) {
      result.push_back(documentSymbol(analysis, operation->name.text(),
                                      signature(analysis, *operation), kFunction, operation->span,
                                      operation->name.span));
    } else if (auto* tree = std::get_if<ast::Tree>(&declaration)) {
      json symbol =
          documentSymbol(analysis, tree->name.text(), tree->isMission ? "mission" : "macro",
                         tree->isMission ? kModule : kClass, tree->span, tree->name.span);
      symbol["children"] = nodeSymbols(analysis, tree->successors, tree->name.text());
      result.push_back(std::move(symbol));
    } else if (auto* world = std::get_if<ast::World>(&declaration)) {
      result.push_back(documentSymbol(analysis, world->name.text(), "world", kNamespace,
                                      world->span, world->name.span));
    }
  }
  return result;
}

json formatDocument(const std::string& path, const std::string& text) {
  SourceManager sources;
  FileId file = sources.add(path, text);
  Diagnostics diags;
  std::optional<std::string> formatted = format::formatSource(sources, file, diags);
  json edits = json::array();
  if (!formatted || *formatted == text) return edits;
  LineIndex lines(text);
  Range whole{{0, 0}, lines.position(static_cast<std::uint32_t>(text.size()))};
  edits.push_back({{"range", toJson(whole)}, {"newText", *formatted}});
  return edits;
}

}  // namespace marie::lsp
