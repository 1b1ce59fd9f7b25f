// Compiling one open document and indexing its symbols for the editor features.
#include "lsp/analysis.hpp"

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <map>
#include <set>
#include <unordered_map>

#include "compiler/check.hpp"
#include "compiler/model.hpp"

namespace marie::lsp {
namespace fs = std::filesystem;

std::string conditionText(const ast::Condition& condition) {
  std::string text;
  for (const ast::Literal& literal : condition.literals) {
    if (!text.empty()) text += ", ";
    if (literal.negated()) text += '!';
    text += literal.flag.text();
  }
  return text;
}

std::vector<std::string> Analysis::siblingNames(ast::List<ast::Node> nodes) {
  std::vector<std::string> names;
  names.reserve(nodes.size());
  // Uses so far of each name; most nodes have a few successors, so a short
  // list scanned linearly, and a map only for a long one.
  std::vector<std::pair<std::string_view, int>> seen;
  std::unordered_map<std::string_view, int> seenMany;
  for (const ast::Node& node : nodes) {
    std::string_view name;
    if (node.label()) {
      name = node.label()->text();
    } else if (ast::isLeaf(node.kind)) {
      name = node.call().operation.text();
    } else {
      name = ast::keyword(node.kind);
    }
    int count = 0;
    if (seenMany.empty()) {
      auto it =
          std::find_if(seen.begin(), seen.end(), [&](const auto& s) { return s.first == name; });
      count = it == seen.end() ? seen.emplace_back(name, 1).second : ++it->second;
      if (seen.size() > 16) seenMany.insert(seen.begin(), seen.end());
    } else {
      count = ++seenMany[name];
    }
    std::string& named = names.emplace_back(name);
    if (count > 1) {
      char digits[16];
      auto [end, error] = std::to_chars(digits, digits + sizeof digits, count);
      named += '#';
      named.append(digits, end);
    }
  }
  return names;
}

std::string planOfWorld(const std::string& worldPath,
                        const std::map<std::string, std::string>& overlays) {
  fs::path world(worldPath);
  if (!world.is_absolute()) return {};  // an unsaved buffer has no folder
  auto exists = [&](const fs::path& path) {
    std::error_code error;
    return overlays.count(path.string()) > 0 || fs::is_regular_file(path, error);
  };
  fs::path sameName = fs::path(world).replace_extension(".plan");
  if (exists(sameName)) return sameName.string();
  std::set<std::string> plans;
  fs::path folder = world.parent_path();
  for (const auto& [path, text] : overlays) {
    fs::path open(path);
    if (open.parent_path() == folder && open.extension() == ".plan") plans.insert(open.string());
  }
  std::error_code error;
  for (fs::directory_iterator it(folder, error), end; !error && it != end; it.increment(error)) {
    std::error_code ignored;
    if (it->path().extension() == ".plan" && it->is_regular_file(ignored))
      plans.insert(it->path().string());
  }
  return plans.size() == 1 ? *plans.begin() : std::string();
}

namespace {

compiler::CompileOptions compileOptionsOf(const AnalysisOptions& options) {
  compiler::CompileOptions compile;
  compile.includeDirs = options.includeDirs;
  compile.stdlibDir = options.stdlibDir;
  compile.overlays = options.overlays;
  return compile;
}

}  // namespace

Analysis::Analysis(std::string uri, std::string path, const AnalysisOptions& options)
    : uri_(std::move(uri)), path_(std::move(path)), isWorld_(path_.ends_with(".world")) {
  if (isWorld_) {
    compileWorld(options);
  } else {
    // Only a world's plan needs its IR.
    compilation_ = compiler::checkFile(path_, compileOptionsOf(options));
    // The root is read and parsed first, so it is the first file when it was read at all.
    if (!compilation_.files.empty() && compilation_.files.front().file != kNoFile &&
        compilation_.sources.file(compilation_.files.front().file).path == path_) {
      rootFile_ = &compilation_.files.front();
      root_ = rootFile_->file;
    }
  }
  for (std::size_t id = 0; id < compilation_.sources.size(); ++id) {
    lines_.push_back(
        std::make_unique<LineIndex>(compilation_.sources.file(static_cast<FileId>(id)).text));
  }
  for (const Diagnostic& d : compilation_.diagnostics.all()) {
    if (d.kind == DiagKind::syntax_error && d.span.file == root_) syntaxError_ = true;
  }
  index();
  resolveImports(options);
}

void Analysis::compileWorld(const AnalysisOptions& options) {
  compiler::CompileOptions compile = compileOptionsOf(options);
  worldPlan_ = planOfWorld(path_, options.overlays);
  if (!worldPlan_.empty()) {
    compilation_ = compiler::compileFile(worldPlan_, compile);
    // The plan is not the document being edited: only its errors, which keep
    // the world's rules from being checked, are the world's business.
    std::erase_if(compilation_.diagnostics.all(),
                  [](const Diagnostic& d) { return d.severity != Severity::Error; });
  }
  const ir::Program* program = compilation_.program ? &*compilation_.program : nullptr;
  compiler::WorldCompilation world = compiler::compileWorld(path_, program, compilation_.sources,
                                                            compilation_.diagnostics, compile);
  compilation_.diagnostics.sort();
  if (world.file == kNoFile) return;
  // Last, so that the plan's files keep their places and the world sees their names.
  compilation_.files.push_back(std::move(world.syntax));
  rootFile_ = &compilation_.files.back();
  root_ = world.file;
}

std::size_t Analysis::add(Symbol&& symbol) {
  symbols_.push_back(std::move(symbol));
  std::size_t index = symbols_.size() - 1;
  const Symbol& added = symbols_.back();
  bool global = added.kind != SymbolKind::EnumValue && added.kind != SymbolKind::Parameter &&
                added.kind != SymbolKind::Node;
  if (global) enterName(index);
  if (added.declaration.valid()) mention(added.declaration, index, true);
  return index;
}

void Analysis::mention(Span span, std::size_t symbol, bool declaration) {
  if (span.valid() && symbol != kNoSymbol) occurrences_.push_back({span, symbol, declaration});
}

std::size_t Analysis::lookup(std::string_view name) const {
  if (nameSlots_.empty()) return kNoSymbol;
  std::uint64_t hash = compiler::nameHash(name);
  std::size_t mask = nameSlots_.size() - 1;
  for (std::size_t i = hash & mask; nameSlots_[i].symbol != kNoSymbol; i = (i + 1) & mask) {
    if (nameSlots_[i].hash == hash && symbols_[nameSlots_[i].symbol].name == name)
      return nameSlots_[i].symbol;
  }
  return kNoSymbol;
}

// Enters a global symbol's name; a redeclaration keeps the first.
void Analysis::enterName(std::size_t symbol) {
  if (2 * (nameCount_ + 1) > nameSlots_.size()) {
    std::vector<NameSlot> old = std::move(nameSlots_);
    nameSlots_.assign(old.empty() ? 64 : 2 * old.size(), NameSlot{});
    std::size_t mask = nameSlots_.size() - 1;
    for (const NameSlot& slot : old) {
      if (slot.symbol == kNoSymbol) continue;
      std::size_t i = slot.hash & mask;
      while (nameSlots_[i].symbol != kNoSymbol) i = (i + 1) & mask;
      nameSlots_[i] = slot;
    }
  }
  const std::string& name = symbols_[symbol].name;
  std::uint64_t hash = compiler::nameHash(name);
  std::size_t mask = nameSlots_.size() - 1;
  std::size_t i = hash & mask;
  for (; nameSlots_[i].symbol != kNoSymbol; i = (i + 1) & mask) {
    if (nameSlots_[i].hash == hash && symbols_[nameSlots_[i].symbol].name == name) return;
  }
  nameSlots_[i] = {hash, symbol};
  ++nameCount_;
}

std::size_t Analysis::enumValue(std::size_t enumSymbol, std::string_view name) const {
  if (enumSymbol == kNoSymbol || symbols_[enumSymbol].kind != SymbolKind::Enum) return kNoSymbol;
  for (std::size_t value : symbols_[enumSymbol].children) {
    if (symbols_[value].name == name) return value;
  }
  return kNoSymbol;
}

namespace {

// The symbols and (an upper bound of) the mentions of nodes and their clauses.
struct IndexSizes {
  std::size_t symbols = 0;
  std::size_t mentions = 0;
};

void countClauses(ast::List<ast::Clause> clauses, IndexSizes& sizes) {
  for (const ast::Clause& clause : clauses)
    sizes.mentions += clause.condition().literals.size() + clause.flags().size() + 1;
}

void countNodes(ast::List<ast::Node> nodes, IndexSizes& sizes) {
  for (const ast::Node& node : nodes) {
    sizes.symbols += 1;
    sizes.mentions += 3 + 2 * node.call().arguments.size();  // keyword, label, operation
    countClauses(node.clauses, sizes);
    countNodes(node.successors(), sizes);
  }
}

}  // namespace

void Analysis::index() {
  // Sized up front: a symbol per declaration, name and node, and about as
  // many mentions as names written in the trees.
  IndexSizes sizes;
  sizes.symbols = 3;  // the built-in `side`
  for (const ast::File& file : compilation_.files) {
    for (const ast::Declaration& declaration : file.declarations) {
      if (auto* block = std::get_if<ast::FlagBlock>(&declaration)) {
        sizes.symbols += block->flags.size();
      } else if (auto* enumeration = std::get_if<ast::EnumDeclaration>(&declaration)) {
        sizes.symbols += 1 + enumeration->values.size();
      } else if (auto* operation = std::get_if<ast::OperationDeclaration>(&declaration)) {
        sizes.symbols += 1 + operation->parameters.size();
        sizes.mentions += operation->parameters.size();
      } else if (auto* tree = std::get_if<ast::Tree>(&declaration)) {
        sizes.symbols += 1;
        countClauses(tree->clauses, sizes);
        countNodes(tree->successors, sizes);
      }
    }
  }
  symbols_.reserve(sizes.symbols);
  occurrences_.reserve(sizes.symbols + sizes.mentions);
  // The symbol of each mission and macro, in the order walked below.
  std::vector<std::size_t> treeSymbols;
  // Declarations first: a name may be used above the line that declares it.
  for (const ast::File& file : compilation_.files) {
    for (const ast::Declaration& declaration : file.declarations) {
      if (auto* block = std::get_if<ast::FlagBlock>(&declaration)) {
        for (const ast::FlagDeclaration& flag : block->flags) {
          Symbol symbol;
          symbol.kind = block->sensors ? SymbolKind::SensorFlag : SymbolKind::PlanFlag;
          symbol.name = flag.name.text();
          symbol.declaration = flag.name.span;
          symbol.flag = &flag;
          add(std::move(symbol));
        }
      } else if (auto* enumeration = std::get_if<ast::EnumDeclaration>(&declaration)) {
        Symbol symbol;
        symbol.kind = SymbolKind::Enum;
        symbol.name = enumeration->name.text();
        symbol.declaration = enumeration->name.span;
        symbol.enumeration = enumeration;
        std::size_t owner = add(std::move(symbol));
        for (const ast::Ident& value : enumeration->values) {
          Symbol member;
          member.kind = SymbolKind::EnumValue;
          member.name = value.text();
          member.declaration = value.span;
          member.parent = owner;
          member.enumeration = enumeration;
          std::size_t index = add(std::move(member));
          symbols_[owner].children.push_back(index);
        }
      } else if (auto* operation = std::get_if<ast::OperationDeclaration>(&declaration)) {
        Symbol symbol;
        symbol.kind = SymbolKind::Operation;
        symbol.name = operation->name.text();
        symbol.declaration = operation->name.span;
        symbol.operation = operation;
        std::size_t owner = add(std::move(symbol));
        for (const ast::Parameter& parameter : operation->parameters) {
          Symbol member;
          member.kind = SymbolKind::Parameter;
          member.name = parameter.name.text();
          member.declaration = parameter.name.span;
          member.parent = owner;
          member.operation = operation;
          member.parameter = &parameter;
          std::size_t index = add(std::move(member));
          symbols_[owner].children.push_back(index);
        }
      } else if (auto* tree = std::get_if<ast::Tree>(&declaration)) {
        Symbol symbol;
        symbol.kind = tree->isMission ? SymbolKind::Mission : SymbolKind::Macro;
        symbol.name = tree->name.text();
        symbol.declaration = tree->name.span;
        symbol.tree = tree;
        treeSymbols.push_back(add(std::move(symbol)));
      }
    }
  }
  // The built-in `enum side { left, right }`, unless the program has its own.
  if (lookup("side") == kNoSymbol) {
    Symbol side;
    side.kind = SymbolKind::Enum;
    side.name = "side";
    std::size_t owner = add(std::move(side));
    for (const char* name : {"left", "right"}) {
      Symbol member;
      member.kind = SymbolKind::EnumValue;
      member.name = name;
      member.parent = owner;
      std::size_t index = add(std::move(member));
      symbols_[owner].children.push_back(index);
    }
  }

  std::size_t trees = 0;
  for (const ast::File& file : compilation_.files) {
    for (const ast::Declaration& declaration : file.declarations) {
      if (auto* operation = std::get_if<ast::OperationDeclaration>(&declaration)) {
        for (const ast::Parameter& parameter : operation->parameters) {
          std::size_t type = lookup(parameter.type.text());
          if (type == kNoSymbol || symbols_[type].kind != SymbolKind::Enum) continue;
          mention(parameter.type.span, type);
          if (parameter.defaultValue && parameter.defaultValue->kind == ast::Value::Kind::Name) {
            mention(parameter.defaultValue->span, enumValue(type, parameter.defaultValue->text()));
          }
        }
      } else if (auto* tree = std::get_if<ast::Tree>(&declaration)) {
        indexTree(*tree, treeSymbols[trees++]);
      } else if (auto* world = std::get_if<ast::World>(&declaration)) {
        indexWorld(*world);
      }
    }
  }
  auto before = [](const Occurrence& a, const Occurrence& b) {
    if (a.span.file != b.span.file) return a.span.file < b.span.file;
    return a.span.begin < b.span.begin;
  };
  // Usually in order already: a file that declares before it uses is walked in source order.
  if (!std::is_sorted(occurrences_.begin(), occurrences_.end(), before))
    std::stable_sort(occurrences_.begin(), occurrences_.end(), before);
}

void Analysis::indexTree(const ast::Tree& tree, std::size_t treeSymbol) {
  indexClauses(tree.clauses, treeSymbol);
  indexSuccessors(tree.successors, treeSymbol);
}

void Analysis::indexSuccessors(ast::List<ast::Node> successors, std::size_t parent) {
  if (successors.empty()) return;
  std::vector<std::string> names = siblingNames(successors);
  for (std::size_t i = 0; i < successors.size(); ++i) {
    indexNode(successors[i], std::move(names[i]), parent);
  }
}

void Analysis::indexNode(const ast::Node& node, std::string name, std::size_t parent) {
  // Mentions in source order (keyword, label, call, clauses), so that the
  // sort at the end of index() finds them in place.
  std::size_t self = symbols_.size();
  if (node.label()) mention(node.keyword(), self);
  // Made in place, as add() would: a node's name is not global.
  Symbol& symbol = symbols_.emplace_back();
  symbol.kind = SymbolKind::Node;
  symbol.name = std::move(name);
  symbol.declaration = node.label() ? node.label()->span : node.keyword();
  symbol.parent = parent;
  symbol.node = &node;
  mention(symbol.declaration, self, true);
  if (ast::isLeaf(node.kind)) indexCall(node.call().operation, node.call().arguments);
  indexClauses(node.clauses, self);
  indexSuccessors(node.successors(), self);
}

std::string Analysis::path(std::size_t symbol) const {
  const Symbol& of = symbols_[symbol];
  if (of.kind != SymbolKind::Node || of.parent == kNoSymbol) return of.name;
  return path(of.parent) + "/" + of.name;
}

std::size_t Analysis::flagSymbol(std::string_view name) const {
  std::size_t symbol = lookup(name);
  if (symbol == kNoSymbol) return kNoSymbol;
  SymbolKind kind = symbols_[symbol].kind;
  return kind == SymbolKind::PlanFlag || kind == SymbolKind::SensorFlag ? symbol : kNoSymbol;
}

// A world names the plan's operations, parameters, enum values and flags.
void Analysis::indexWorld(const ast::World& world) {
  for (const ast::WorldItem& item : world.items) {
    const ast::List<ast::SensorAssignment>* assignments = nullptr;
    if (auto* rule = std::get_if<ast::OperationRule>(&item)) {
      indexCall(rule->operation, rule->arguments);
    } else if (auto* init = std::get_if<ast::InitRule>(&item)) {
      assignments = &init->assignments;
    } else if (auto* timed = std::get_if<ast::TimedRule>(&item)) {
      if (timed->operation) indexCall(*timed->operation, {});
      assignments = &timed->assignments;
    }
    if (assignments == nullptr) continue;
    for (const ast::SensorAssignment& assignment : *assignments)
      mention(assignment.flag.span, flagSymbol(assignment.flag.text()));
  }
}

void Analysis::indexClauses(ast::List<ast::Clause> clauses, std::size_t owner) {
  for (const ast::Clause& clause : clauses) {
    switch (clause.kind) {
      case ast::ClauseKind::Initial:
      case ast::ClauseKind::During:
      case ast::ClauseKind::Final:
        for (const ast::Literal& literal : clause.condition().literals) {
          mention(literal.flag.span, flagSymbol(literal.flag.text()));
        }
        break;
      case ast::ClauseKind::TurnOn:
      case ast::ClauseKind::TurnOff:
        for (const ast::Ident& flag : clause.flags()) {
          std::size_t symbol = flagSymbol(flag.text());
          if (symbol == kNoSymbol) continue;
          mention(flag.span, symbol);
          auto& by = clause.kind == ast::ClauseKind::TurnOn ? symbols_[symbol].turnedOnBy
                                                            : symbols_[symbol].turnedOffBy;
          by.push_back(owner);
        }
        break;
      case ast::ClauseKind::Macros:  // the names in `macros:` link to their macros
        for (const ast::Ident& name : clause.macroNames()) {
          std::size_t symbol = lookup(name.text());
          if (symbol != kNoSymbol && symbols_[symbol].kind == SymbolKind::Macro)
            mention(name.span, symbol);
        }
        break;
      default:
        break;
    }
  }
}

void Analysis::indexCall(const ast::Ident& name, ast::List<ast::Argument> arguments) {
  std::size_t operation = lookup(name.text());
  if (operation != kNoSymbol && symbols_[operation].kind != SymbolKind::Operation) {
    operation = kNoSymbol;
  }
  mention(name.span, operation);
  for (const ast::Argument& argument : arguments) {
    std::size_t parameter = kNoSymbol;
    if (operation != kNoSymbol) {
      for (std::size_t child : symbols_[operation].children) {
        if (symbols_[child].name == argument.name.text()) parameter = child;
      }
    }
    mention(argument.name.span, parameter);
    if (argument.value.kind != ast::Value::Kind::Name) continue;
    std::size_t value = kNoSymbol;
    if (parameter != kNoSymbol) {
      value = enumValue(lookup(symbols_[parameter].parameter->type.text()), argument.value.text());
    } else {
      // An unknown operation or parameter: any enum value of that name.
      for (std::size_t i = 0; i < symbols_.size() && value == kNoSymbol; ++i) {
        if (symbols_[i].kind == SymbolKind::EnumValue && symbols_[i].name == argument.value.text())
          value = i;
      }
    }
    mention(argument.value.span, value);
  }
}

void Analysis::resolveImports(const AnalysisOptions& options) {
  auto exists = [&](const fs::path& candidate) {
    if (options.overlays.count(candidate.string())) return true;
    std::error_code error;
    return fs::is_regular_file(candidate, error);
  };
  for (const ast::File& file : compilation_.files) {
    if (file.file == kNoFile) continue;
    fs::path importer = fs::absolute(compilation_.sources.file(file.file).path);
    for (const ast::Declaration& declaration : file.declarations) {
      auto* import = std::get_if<ast::Import>(&declaration);
      if (!import) continue;
      std::vector<fs::path> candidates;
      fs::path target(import->path);
      if (target.is_absolute()) {
        candidates.push_back(target);
      } else {
        candidates.push_back(importer.parent_path() / target);
        for (const std::string& dir : options.includeDirs)
          candidates.push_back(fs::path(dir) / target);
        candidates.push_back(
            fs::path(options.stdlibDir.empty() ? compiler::defaultStdlibDir() : options.stdlibDir) /
            target);
      }
      ImportLink link{import->pathSpan, {}};
      for (const fs::path& candidate : candidates) {
        fs::path normal = fs::absolute(candidate).lexically_normal();
        if (exists(normal)) {
          link.target = normal.string();
          break;
        }
      }
      imports_.push_back(std::move(link));
    }
  }
}

const Occurrence* Analysis::occurrenceAt(FileId file, std::uint32_t offset) const {
  const Occurrence* best = nullptr;
  bool bestInside = false;
  for (const Occurrence& occurrence : occurrences_) {
    const Span& span = occurrence.span;
    if (span.file != file || offset < span.begin || offset > span.end) continue;
    bool inside = offset < span.end;
    std::uint32_t width = span.end - span.begin;
    if (!best || (inside && !bestInside) ||
        (inside == bestInside && width < best->span.end - best->span.begin)) {
      best = &occurrence;
      bestInside = inside;
    }
  }
  return best;
}

const ImportLink* Analysis::importAt(FileId file, std::uint32_t offset) const {
  for (const ImportLink& link : imports_) {
    if (link.pathSpan.file == file && offset >= link.pathSpan.begin && offset <= link.pathSpan.end)
      return &link;
  }
  return nullptr;
}

std::vector<Occurrence> Analysis::occurrencesOf(std::size_t symbol) const {
  std::vector<Occurrence> found;
  for (const Occurrence& occurrence : occurrences_) {
    if (occurrence.symbol == symbol) found.push_back(occurrence);
  }
  std::stable_partition(found.begin(), found.end(),
                        [](const Occurrence& o) { return o.declaration; });
  return found;
}

std::string Analysis::uriOf(FileId file) const {
  if (file == root_) return uri_;
  return pathToUri(fs::absolute(compilation_.sources.file(file).path).lexically_normal().string());
}

Range Analysis::range(Span span) const {
  if (!span.valid() || span.file >= lines_.size()) return {};
  return lines(span.file).range(span.begin, span.end);
}

}  // namespace marie::lsp
