// One checked document and what the editor features need from it: the
// compilation (with the document's imports), and an index of every symbol's
// declaration and every place that names it, over the parsed (possibly
// partial) syntax trees, so that a half-typed file still has its symbols.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "compiler/compile.hpp"
#include "lsp/text.hpp"

namespace marie::lsp {

inline constexpr std::size_t kNoSymbol = static_cast<std::size_t>(-1);

enum class SymbolKind {
  PlanFlag,
  SensorFlag,
  Enum,
  EnumValue,
  Operation,
  Parameter,
  Macro,
  Mission,
  Node,
};

struct Symbol {
  SymbolKind kind = SymbolKind::PlanFlag;
  std::string name;
  Span declaration;  // the name where declared; invalid for built-ins
  // EnumValue: its enum; Parameter: its operation; Node: the node, mission or
  // macro it is a successor of.
  std::size_t parent = kNoSymbol;
  std::vector<std::size_t> children;  // Enum: its values; Operation: its parameters
  // What hover shows; the one matching `kind` is set.
  const ast::FlagDeclaration* flag = nullptr;
  const ast::EnumDeclaration* enumeration = nullptr;
  const ast::OperationDeclaration* operation = nullptr;
  const ast::Parameter* parameter = nullptr;
  const ast::Tree* tree = nullptr;
  const ast::Node* node = nullptr;
  // Flags: the nodes (or the mission or macro) whose turn lists name it; see
  // Analysis::path.
  std::vector<std::size_t> turnedOnBy, turnedOffBy;
};

// A place in a source that names a symbol.
struct Occurrence {
  Span span;
  std::size_t symbol = kNoSymbol;
  bool declaration = false;
};

// An import string and the file it names, when that was found.
struct ImportLink {
  Span pathSpan;
  std::string target;  // an absolute path; empty when not found
};

struct AnalysisOptions {
  std::vector<std::string> includeDirs;
  std::string stdlibDir;
  // Every open document by path, so that imports see unsaved text.
  std::map<std::string, std::string> overlays;
};

// The plan an open `.world` file is checked against (docs/worlds.md,
// "Checking a world"): `NAME.plan` beside `NAME.world`, else the only `.plan`
// file in its folder, open documents (`overlays`) counted as files. Empty
// when there is none.
std::string planOfWorld(const std::string& worldPath,
                        const std::map<std::string, std::string>& overlays);

class Analysis {
 public:
  // Compiles the document at `path` (its text among the overlays) and indexes
  // it. A `.world` document is checked against its plan (planOfWorld), whose
  // names it then knows; of the plan's diagnostics only the errors are kept.
  Analysis(std::string uri, std::string path, const AnalysisOptions& options);
  Analysis(const Analysis&) = delete;  // the line indexes point into its sources
  Analysis& operator=(const Analysis&) = delete;

  const std::string& uri() const { return uri_; }
  const compiler::Compilation& compilation() const { return compilation_; }
  const SourceManager& sources() const { return compilation_.sources; }
  // The document's own file id and syntax tree (partial after a syntax error).
  FileId root() const { return root_; }
  const ast::File* rootFile() const { return rootFile_; }
  bool hasSyntaxError() const { return syntaxError_; }
  bool isWorld() const { return isWorld_; }
  // The plan a world document was checked against; empty when it has none.
  const std::string& worldPlan() const { return worldPlan_; }

  const std::vector<Symbol>& symbols() const { return symbols_; }
  const Symbol& symbol(std::size_t index) const { return symbols_[index]; }
  // A declared name of the program's one namespace (flags, enums, operations,
  // macros, the mission), or kNoSymbol.
  std::size_t lookup(std::string_view name) const;
  // The occurrence under `offset` of `file`: the cursor may stand just after it.
  const Occurrence* occurrenceAt(FileId file, std::uint32_t offset) const;
  const ImportLink* importAt(FileId file, std::uint32_t offset) const;
  // Every occurrence of `symbol`, declarations first.
  std::vector<Occurrence> occurrencesOf(std::size_t symbol) const;
  // The path of a node from its mission or macro (`m/go/drive#2`), made when
  // asked for rather than for every node at each re-check; a mission's or
  // macro's is its name.
  std::string path(std::size_t symbol) const;

  // The URI of a source file of the compilation and its positions.
  std::string uriOf(FileId file) const;
  const LineIndex& lines(FileId file) const { return *lines_[file]; }
  Range range(Span span) const;

  // Node names as the language names them: label, else operation or kind;
  // `name#2` for the second sibling of a name.
  static std::vector<std::string> siblingNames(ast::List<ast::Node> nodes);

 private:
  void compileWorld(const AnalysisOptions& options);
  void index();
  void indexWorld(const ast::World& world);
  void indexTree(const ast::Tree& tree, std::size_t treeSymbol);
  void indexSuccessors(ast::List<ast::Node> successors, std::size_t parent);
  void indexNode(const ast::Node& node, std::string name, std::size_t parent);
  void indexClauses(ast::List<ast::Clause> clauses, std::size_t owner);
  void indexCall(const ast::Ident& operation, ast::List<ast::Argument> arguments);
  std::size_t flagSymbol(std::string_view name) const;
  std::size_t add(Symbol&& symbol);
  void mention(Span span, std::size_t symbol, bool declaration = false);
  std::size_t enumValue(std::size_t enumSymbol, std::string_view name) const;
  void resolveImports(const AnalysisOptions& options);

  std::string uri_;
  std::string path_;
  compiler::Compilation compilation_;
  FileId root_ = kNoFile;
  const ast::File* rootFile_ = nullptr;
  bool syntaxError_ = false;
  bool isWorld_ = false;
  std::string worldPlan_;
  std::vector<std::unique_ptr<LineIndex>> lines_;
  std::vector<Symbol> symbols_;
  // The global names, for lookup(): an open-addressing table of symbol
  // indexes with each name's hash, so that a lookup by a view of the sources
  // makes no string and compares a name only when its hash matches.
  struct NameSlot {
    std::uint64_t hash = 0;
    std::size_t symbol = kNoSymbol;
  };
  void enterName(std::size_t symbol);
  std::vector<NameSlot> nameSlots_;
  std::size_t nameCount_ = 0;
  std::vector<Occurrence> occurrences_;
  std::vector<ImportLink> imports_;
};

// `a, !b` as written.
std::string conditionText(const ast::Condition& condition);

}  // namespace marie::lsp
