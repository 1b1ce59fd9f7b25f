// Declarations: every flag, sensor, enum, operation and macro of the program
// enters the one namespace (a redeclaration is an error with a note at the
// first); parameter types and defaults are resolved once all are known.
#include <algorithm>

#include <fmt/format.h>

#include "compiler/passes.hpp"
#include "compiler/values.hpp"

namespace marie::compiler {
namespace {

class Declarer {
 public:
  Declarer(Model& model, Diagnostics& diags) : model_(model), diags_(diags) {}

  void run() {
    declareBuiltins();
    std::vector<TreeSymbol> macros;
    for (const LoadedFile& file : model_.files) {
      for (const ast::Declaration& d : file.ast->declarations) {
        std::visit([&](const auto& item) { declare(item, file, macros); }, d);
      }
    }
    model_.trees.insert(model_.trees.end(), macros.begin(), macros.end());
    if (model_
            .hasMission) {  // a macro's symbol indexes Model::trees, which starts with the mission
      model_.names.forEach(
          [](Symbol& symbol) { symbol.index += symbol.kind == SymbolKind::Macro; });
    }
    for (std::size_t i = 0; i < operationAsts_.size(); ++i) resolveParameters(i);
  }

 private:
  // `enum side { left, right }` is built in: it is what wall following needs.
  void declareBuiltins() {
    model_.enums.push_back(EnumSymbol{"side", {"left", "right"}, false, true, Span{}});
    model_.names.tryEmplace("side", Symbol{SymbolKind::Enum, 0, Span{}});
  }

  bool enter(const ast::Ident& name, SymbolKind kind, std::uint32_t index) {
    auto [first, inserted] = model_.names.tryEmplace(name.text(), Symbol{kind, index, name.span});
    if (inserted) return true;
    Diagnostic& d = diags_.duplicate_declaration(name.span, name.text());
    if (first->name.valid()) {
      d.note(first->name, fmt::format("`{}` is first declared here", name.text()));
    } else {
      d.note(Span{}, fmt::format("`{}` is built in", name.text()));
    }
    return false;
  }

  void declare(const ast::Import&, const LoadedFile&, std::vector<TreeSymbol>&) {}
  void declare(const ast::World&, const LoadedFile&, std::vector<TreeSymbol>&) {}

  void declare(const ast::FlagBlock& block, const LoadedFile& file, std::vector<TreeSymbol>&) {
    for (const ast::FlagDeclaration& flag : block.flags) {
      auto index = static_cast<std::uint32_t>(model_.flags.size());
      if (!enter(flag.name, SymbolKind::Flag, index)) continue;
      model_.flags.push_back(
          FlagSymbol{flag.name.text(), block.sensors, flag.initial, file.isRoot, flag.name.span});
    }
  }

  void declare(const ast::EnumDeclaration& decl, const LoadedFile& file, std::vector<TreeSymbol>&) {
    auto index = static_cast<std::uint32_t>(model_.enums.size());
    if (!enter(decl.name, SymbolKind::Enum, index)) return;
    EnumSymbol symbol{decl.name.text(), {}, file.isRoot, false, decl.name.span};
    for (const ast::Ident& value : decl.values) {
      if (std::find(symbol.values.begin(), symbol.values.end(), value.text()) !=
          symbol.values.end()) {
        diags_.duplicate_member(value.span, value.text(),
                                fmt::format("enum `{}`", decl.name.text()));
        continue;
      }
      symbol.values.push_back(value.text());
    }
    model_.enums.push_back(std::move(symbol));
  }

  void declare(const ast::OperationDeclaration& decl, const LoadedFile&, std::vector<TreeSymbol>&) {
    auto index = static_cast<std::uint32_t>(model_.operations.size());
    if (!enter(decl.name, SymbolKind::Operation, index)) return;
    model_.operations.push_back(OperationSymbol{decl.name.text(), 0, 0, decl.name.span});
    operationAsts_.push_back(&decl);
  }

  void declare(const ast::Tree& tree, const LoadedFile& file, std::vector<TreeSymbol>& macros) {
    if (tree.isMission) {
      // Only the root `.plan` file's one mission runs; a misplaced one was
      // reported when the file was loaded.
      if (!file.isPlan || model_.hasMission) return;
      model_.hasMission = true;
      model_.trees.insert(model_.trees.begin(), TreeSymbol{&tree, true, ir::kNone});
      return;
    }
    auto index = static_cast<std::uint32_t>(macros.size());
    if (!enter(tree.name, SymbolKind::Macro, index)) return;
    macros.push_back(TreeSymbol{&tree, file.isRoot, ir::kNone});
  }

  void resolveParameters(std::size_t operation) {
    const ast::OperationDeclaration& decl = *operationAsts_[operation];
    OperationSymbol& symbol = model_.operations[operation];
    symbol.firstParameter = static_cast<std::uint32_t>(model_.parameters.size());
    for (const ast::Parameter& p : decl.parameters) {
      bool repeated = false;
      for (std::uint32_t i = symbol.firstParameter; i < model_.parameters.size(); ++i) {
        repeated = repeated || model_.parameters[i].name == p.name.text();
      }
      if (repeated) {
        diags_.duplicate_member(p.name.span, p.name.text(),
                                fmt::format("the parameters of `{}`", decl.name.text()));
        continue;
      }
      ParameterSymbol parameter;
      parameter.name = p.name.text();
      parameter.span = p.name.span;
      parameter.typeKnown = resolveType(p.type, parameter.type);
      if (p.defaultValue && parameter.typeKnown) {
        parameter.hasDefault = convertValue(model_, *p.defaultValue, parameter.type, p.name.text(),
                                            diags_, parameter.defaultValue);
      }
      // A default that does not check still counts as given, so that calls
      // leaving it out do not report a second, misleading error.
      parameter.hasDefault = parameter.hasDefault || p.defaultValue.has_value();
      model_.parameters.push_back(parameter);
    }
    symbol.parameterCount =
        static_cast<std::uint32_t>(model_.parameters.size()) - symbol.firstParameter;
  }

  bool resolveType(const ast::Ident& name, ir::Type& type) {
    if (builtinType(name.text(), type.kind)) return true;
    const Symbol* symbol = model_.names.find(name.text());
    if (symbol && symbol->kind == SymbolKind::Enum) {
      type.kind = ir::TypeKind::Enum;
      type.enumId = symbol->index;
      return true;
    }
    std::vector<std::string_view> candidates = {"bool",   "int",      "number", "string",
                                                "length", "duration", "angle",  "speed"};
    for (const EnumSymbol& e : model_.enums) candidates.push_back(e.name);
    Diagnostic& d = diags_.undeclared_type(name.span, name.text());
    std::string close = closestName(name.text(), candidates);
    if (!close.empty()) d.fix(name.span, close, fmt::format("did you mean `{}`?", close));
    return false;
  }

  Model& model_;
  Diagnostics& diags_;
  std::vector<const ast::OperationDeclaration*> operationAsts_;
};

}  // namespace

void declareSymbols(Model& model, Diagnostics& diags) {
  Declarer(model, diags).run();
}

}  // namespace marie::compiler
